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

"""`fuzzy-yaw replay`: registered with the CLI; rclpy is imported only when it runs."""

from typing import Any

from . import argtypes
from .options import add_recording_arguments
from ..live import FLIGHT_NODE_SETTINGS

# The node settings replay may change (--node-param): not those it fixes to compare the
# node's answers raw (no clamp, smoothing, rate limit; silent at a loss; model degrees), nor
# the recording options' (--class-id, --min-score).
REPLAY_NODE_SETTINGS = tuple(n for n in FLIGHT_NODE_SETTINGS if n not in (
    'target_class_id', 'min_score', 'lost_target_behavior', 'max_abs_yaw_deg', 'smoothing',
    'ema_alpha', 'max_yaw_rate_deg_s', 'output_units', 'output_sign', 'attitude_max_age'))


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        'replay', help='replay a recording through a live yaw_node over DDS and compare '
        'with the offline model and the motion-capture labels')
    p.add_argument('bags', nargs='+', metavar='BAG',
                   help='rosbag2 directories (sqlite3 or MCAP) or .mcap files')
    p.add_argument('--model', metavar='MODEL.json',
                   help="model file for the node (default: the node's own, "
                   'params/sugeno_camera.json)')
    p.add_argument('--rate', type=argtypes.non_negative, default=0.0, metavar='X',
                   help='publish at X times real time (default 0: as fast as the node '
                   'keeps up, with flow control)')
    add_recording_arguments(p)
    p.add_argument('--roi', action='store_true',
                   help='send the boxes as RegionOfInterest even if vision_msgs is importable')
    p.add_argument('--in-process', action='store_true',
                   help='run the node in this process on its own executor thread instead '
                   'of as a child process')
    p.add_argument('--prediction', action='store_true',
                   help="run the node with prediction on: the recording's sensor_msgs/Imu "
                   'goes to its imu input and its clock follows the log times (/clock, '
                   'use_sim_time); its outputs carry the publish time and are matched to '
                   'frames through yaw_correction_capture_stamp')
    p.add_argument('--node-param', action='append', default=[], metavar='NAME=VALUE',
                   help='run the node with this setting (the plan of its answers too), e.g. '
                   'prediction_association=gated: ' + ', '.join(REPLAY_NODE_SETTINGS))
    p.add_argument('--yaws', metavar='OUT.csv',
                   help='write every received yaw with its detection stamp and the offline value')
    p.set_defaults(func=_run, **argtypes.paths(inputs=('bags', 'model', 'config'),
                                               outputs=('yaws',)))


def _run(args):
    from .node_params import node_overrides
    from ..ros.replay import run_replay
    args.node_overrides = node_overrides(args.node_param, REPLAY_NODE_SETTINGS,
                                         'a node setting replay takes')
    run_replay(args)
