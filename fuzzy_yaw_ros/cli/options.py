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


"""Where samples come from (BAG or --csv) and how recordings are read: one set of options."""

from typing import Any

from . import argtypes
from ..data.limits import DEFAULT_MAX_MESSAGE_MIB
from ..parallel import default_jobs


def add_source_arguments(parser: Any, csv: bool = True) -> None:
    """Positional BAG arguments or (with `csv`) --csv, plus the recording options."""
    parser.add_argument('bags', nargs='*' if csv else '+', metavar='BAG',
                        help='rosbag2 directories (sqlite3 or MCAP) or .mcap files')
    if csv:
        parser.add_argument('--csv', metavar='SAMPLES.csv', nargs='+',
                            help='samples CSVs (as extract writes) instead of recordings; '
                            'several are read as one, one after the other (extract --out-dir '
                            'writes one per recording)')
    add_recording_arguments(parser)


def add_recording_arguments(parser: Any) -> None:
    """Return the options that say how recordings are read (topics, target, sync, labels)."""
    g = parser.add_argument_group(
        'recordings', 'how BAG recordings are read (defaults: the topics of docs/conventions.md); '
        'the per-recording summary goes to stderr')
    g.add_argument('--config', metavar='FILE.yaml',
                   help='YAML file with any of these options (keys as the flags, with _ or -); '
                   'flags given on the command line win')
    g.add_argument('--detections-topic', metavar='TOPIC',
                   help='vision_msgs/msg/Detection2DArray topic (default /detections)')
    g.add_argument('--roi-topic', metavar='TOPIC',
                   help='sensor_msgs/msg/RegionOfInterest topic, used when the detections '
                   'topic is absent; no stamp, so the bag receive time is used '
                   '(default /detections/roi)')
    g.add_argument('--camera-info-topic', metavar='TOPIC',
                   help='sensor_msgs/msg/CameraInfo topic for the image size '
                   '(default /camera/camera_info)')
    g.add_argument('--uav-pose-topic', metavar='TOPIC',
                   help='UAV PoseStamped or TransformStamped topic (default /vicon/uav/uav)')
    g.add_argument('--ugv-pose-topic', metavar='TOPIC',
                   help='UGV PoseStamped or TransformStamped topic (default /vicon/ugv/ugv)')
    g.add_argument('--tf-static-topic', metavar='TOPIC',
                   help='tf2_msgs/msg/TFMessage topic whose static transforms give the camera '
                   'mount: the pitch of the CameraInfo header.frame_id when --camera-pitch is '
                   'not given (default /tf_static)')
    g.add_argument('--image-size', nargs=2, type=argtypes.positive, metavar=('W', 'H'),
                   help='image size in pixels; overrides CameraInfo')
    g.add_argument('--class-id', metavar='ID',
                   help="target class id (default 'ugv'; '' accepts any class)")
    g.add_argument('--min-score', type=argtypes.unit_interval, metavar='S',
                   help='minimum detection score (default 0)')
    g.add_argument('--max-gap', type=argtypes.positive, metavar='SECONDS',
                   help='drop a detection when a pose sample bracketing its stamp is '
                   'farther than this (default 0.05 s)')
    g.add_argument('--label-mode', choices=('relative', 'paper'),
                   help='relative (default): bearing in the camera frame, positive right; '
                   "paper: the paper's literal world-frame atan2(dy, dx), positive LEFT in a "
                   'z-up REP-103 frame. For a samples CSV: the convention of its yaw_deg labels')
    g.add_argument('--camera-yaw-offset', dest='camera_yaw_offset_deg', type=argtypes.finite,
                   metavar='DEG', help='camera mounting yaw on the UAV body, CCW-positive '
                   '(default 0)')
    g.add_argument('--camera-pitch', dest='camera_pitch_deg', type=argtypes.finite,
                   metavar='DEG', help='camera mounting down-tilt, degrees, positive = '
                   'looking down; recorded with the intrinsics of each CameraInfo camera (the '
                   'camera feature set uses it; extract writes it to camera_pitch_deg). '
                   "Default: the mount the recording's /tf_static gives the CameraInfo "
                   'frame, or 0 when it has no /tf_static; given, it wins')
    g.add_argument('--salvage', action='store_true', default=None,
                   help='use the readable part of damaged recordings and report the loss')
    add_read_limit_argument(g)
    add_jobs_argument(g)


def add_jobs_argument(parser: Any) -> None:
    """Add -j/--jobs: how many recordings (or tasks) run at once, in worker processes."""
    parser.add_argument('-j', '--jobs', type=argtypes.count, metavar='N',
                        help="worker processes: recordings (and the benchmark's fits) at "
                        'once; the output is the same for every N (default: the cores, '
                        f'{default_jobs()} here)')


def add_read_limit_argument(parser: Any) -> None:
    """Add --max-message-mib: how far a compressed message (or MCAP chunk) may inflate."""
    parser.add_argument('--max-message-mib', type=argtypes.positive, metavar='MIB',
                        help='the most a compressed message may inflate to, in MiB; an MCAP '
                        'chunk may hold twice that and never more than it declares '
                        f'(default {DEFAULT_MAX_MESSAGE_MIB})')
