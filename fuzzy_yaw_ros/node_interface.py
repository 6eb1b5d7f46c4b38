# Copyright 2026 fuzzy_yaw_ros maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The node's interface as data: its endpoints and parameters, and the texts made from them.

Generates params/yaw_node.yaml and docs/node.md's tables (with live/settings.py; a test fails
on drift). Regenerate: python -m fuzzy_yaw_ros.node_interface --write
"""

from pathlib import Path
import sys
import textwrap
from typing import Any, NamedTuple, Sequence

import yaml

from .detection_types import REGISTRY
from .live.mount import TF_STATIC_TOPIC
from .live.settings import RELIABLE_INPUT_DEPTH, SETTINGS
from .msgtypes import CAMERA_INFO, TF_MESSAGE, YAW_STAMPED

CAMERA_INFO_TOPIC = 'camera/camera_info'
YAW_TOPIC = 'yaw_correction'
YAW_STAMPED_TOPIC = 'yaw_correction_stamped'
YAW_STD_TOPIC = 'yaw_correction_std'
# With prediction: true (ros/prediction_io.py uses these names).
IMU_TOPIC = 'imu'
ODOM_TOPIC = 'odom'
COMMAND_TOPIC = 'yaw_rate_command'
CAPTURE_STAMP_TOPIC = 'yaw_correction_capture_stamp'
SENSOR_QOS = 'sensor data: best effort, keep last 5, volatile'
OUTPUT_QOS = 'reliable, keep last 10, volatile'
REPO = Path(__file__).resolve().parents[1]
PARAMS_FILE = REPO / 'params' / 'yaw_node.yaml'
DOC_FILE = REPO / 'docs' / 'node.md'


class Endpoint(NamedTuple):
    """One topic or service of the node."""

    direction: str   # sub, pub or srv
    name: str        # relative names can be remapped; namespaces apply
    msgtype: str
    qos: str
    what: str


def endpoints() -> list[Endpoint]:
    """Return the node's endpoints: the detection inputs come from the registry."""
    inputs: dict[str, list] = {}
    for t in REGISTRY.values():
        inputs.setdefault(t.topic, []).append(t)
    rows = [Endpoint('sub', topic, ' or '.join(t.msgtype for t in types), SENSOR_QOS,
                     'detections, detection_type ' + ' | '.join(t.name for t in types))
            for topic, types in inputs.items()]
    return rows + [
        Endpoint('sub', CAMERA_INFO_TOPIC, CAMERA_INFO, SENSOR_QOS,
                 'image size and intrinsics (or image_width/image_height)'),
        Endpoint('sub', TF_STATIC_TOPIC, TF_MESSAGE, 'reliable, transient local, keep last 100',
                 "the camera mount: the chain of CameraInfo's frame_id (camera_mount auto; "
                 'read when tf2_msgs is installed)'),
        Endpoint('pub', YAW_TOPIC, 'std_msgs/msg/Float64', OUTPUT_QOS,
                 'the yaw correction (output_units, output_sign)'),
        Endpoint('pub', YAW_STD_TOPIC, 'std_msgs/msg/Float64', OUTPUT_QOS,
                 "the standard deviation of each tracked frame's yaw_correction, output_units "
                 "(the model's 90 % interval half-width / 1.645, before smoothing and "
                 'clamping; a camera model on a camera it was not fitted on: its '
                 'other-camera interval, docs/camera.md); only with a model file that has '
                 'an interval'),
        Endpoint('pub', YAW_STAMPED_TOPIC, YAW_STAMPED, OUTPUT_QOS,
                 'the yaw as a rotation about z of stamped_frame_id (REP-103, radians), '
                 "stamped with the detection's capture stamp (publish_stamped)"),
        Endpoint('sub', IMU_TOPIC, 'sensor_msgs/msg/Imu', SENSOR_QOS,
                 'the gyro (angular_velocity.z) for prediction (prediction); the attitude '
                 '(orientation, attitude_source imu)'),
        Endpoint('sub', ODOM_TOPIC, 'nav_msgs/msg/Odometry', SENSOR_QOS,
                 'or the gyro from odometry (twist.twist.angular.z) (prediction); the attitude '
                 '(pose.pose.orientation) and height (pose.pose.position.z), attitude_source '
                 'odom'),
        Endpoint('pub', COMMAND_TOPIC, 'geometry_msgs/msg/TwistStamped', 'reliable, keep last 10',
                 'the yaw-rate command, twist.angular.z rad/s, REP-103 (prediction)'),
        Endpoint('pub', CAPTURE_STAMP_TOPIC, 'sensor_msgs/msg/TimeReference',
                 'reliable, keep last 10', "the detection's capture stamp of each output "
                 '(prediction)'),
        Endpoint('pub', '/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray',
                 'reliable, keep last 10', 'one status at 1 Hz'),
        Endpoint('srv', '~/reload_model', 'std_srvs/srv/Trigger', '',
                 'reload model_path from disk'),
    ]


def _sentence(text):
    return text[0].upper() + text[1:] + ('' if text.endswith('.') else '.')


def _startup_only():
    return [name for name, s in SETTINGS.items() if s.startup_only]


def params_yaml() -> str:
    """Return the text of params/yaw_node.yaml: every parameter with its default."""
    lines = [
        '# yaw_node parameters, every one with its default. Generated from the settings table',
        '# (fuzzy_yaw_ros/live/settings.py): python -m fuzzy_yaw_ros.node_interface --write.',
        '# Keyed /** so that they apply to the node under any name and namespace (one UAV per',
        '# namespace):',
        '#   ros2 run fuzzy_yaw_ros yaw_node --ros-args -r __ns:=/uav1 --params-file '
        'params/yaw_node.yaml',
        '#',
        '# Output convention: yaw_correction (std_msgs/msg/Float64) is by default REP-103,',
        '# radians, positive = turn LEFT (CCW), i.e. -radians(theta) where theta is the',
        "# model's bearing in degrees, positive = target to the RIGHT (docs/conventions.md).",
        '#',
        '# Endpoints (relative names: remap them, e.g. -r detections:=/camera/boxes;',
        '# namespaces apply), docs/node.md:',
    ]
    for e in endpoints():
        lines.append(f'#   {e.direction} {e.name}: {e.msgtype}' + (f'; {e.qos}' if e.qos else ''))
    lines += [
        f'# With input_qos: reliable the inputs are reliable, keep last {RELIABLE_INPUT_DEPTH}.',
        '# Set at startup only (read-only after: give them here, or as launch arguments):',
        f'# {", ".join(_startup_only())}.',
        '/**:',
        '  ros__parameters:',
    ]
    for name, s in SETTINGS.items():
        lines += textwrap.wrap(_sentence(s.description), 88, initial_indent='    # ',
                               subsequent_indent='    # ')
        value = yaml.safe_dump({name: s.default}, default_flow_style=False).strip()
        lines.append(f'    {value}')
    return '\n'.join(lines) + '\n'


def _cell(text):
    return str(text).replace('|', '\\|')


def endpoints_markdown() -> str:
    """Return the endpoint table of docs/node.md."""
    rows = ['| | name | type | QoS | what |', '|---|---|---|---|---|']
    rows += [f'| {e.direction} | `{e.name}` | `{e.msgtype}` | {e.qos or "—"} | {_cell(e.what)} |'
             for e in endpoints()]
    return '\n'.join(rows) + '\n'


def _allowed(s):
    if s.choices:
        return ' \\| '.join(f'`{c}`' for c in s.choices)
    bounds = s.float_range or s.int_range
    return f'{bounds[0]:g} .. {bounds[1]:g}' if bounds else '—'


def parameters_markdown() -> str:
    """Return the parameter table of docs/node.md."""
    rows = ['| parameter | default | allowed | startup only | what it does |',
            '|---|---|---|---|---|']
    for name, s in SETTINGS.items():
        default = yaml.safe_dump(s.default, default_flow_style=True).strip()
        default = default.removesuffix('\n...').removesuffix('...').strip()
        rows.append(f'| `{name}` | `{default}` | {_allowed(s)} | '
                    f'{"yes" if s.startup_only else ""} | {_cell(_sentence(s.description))} |')
    return '\n'.join(rows) + '\n'


BEGIN = '<!-- generated: {} (python -m fuzzy_yaw_ros.node_interface --write) -->\n'
END = '<!-- end of generated {} -->\n'
TABLES = {'endpoints': endpoints_markdown, 'parameters': parameters_markdown}


def with_tables(text: str) -> str:
    """Return the markdown `text` with each generated table between its markers made anew."""
    for key, make in TABLES.items():
        begin, end = BEGIN.format(key), END.format(key)
        head, found, rest = text.partition(begin)
        if not found:
            raise ValueError(f'no {begin.strip()} marker')
        _, found, tail = rest.partition(end)
        if not found:
            raise ValueError(f'no {end.strip()} marker')
        text = head + begin + make() + end + tail
    return text


def main(argv: Sequence[Any] | None = None) -> int:
    """Check (no arguments) or rewrite (--write) the generated files; 1 when one is stale."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv not in ([], ['--write']):
        print('usage: python -m fuzzy_yaw_ros.node_interface [--write]', file=sys.stderr)
        return 2
    write = argv == ['--write']
    wanted = {PARAMS_FILE: params_yaml(), DOC_FILE: with_tables(DOC_FILE.read_text())}
    stale = [path for path, text in wanted.items() if path.read_text() != text]
    for path in stale:
        if write:
            path.write_text(wanted[path])
        print(f'{path.relative_to(REPO)}: {"rewritten" if write else "out of date"}')
    return 1 if stale and not write else 0


if __name__ == '__main__':
    sys.exit(main())
