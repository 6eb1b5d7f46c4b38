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


"""`fuzzy-yaw transfer`: its options; the run is eval/transfer.py's cmd_transfer."""

from typing import Any

from .argtypes import add_force_argument
from .options import add_recording_arguments
from ..eval.transfer import cmd_transfer


def register(subparsers: Any) -> None:
    """Add `fuzzy-yaw transfer`."""
    p = subparsers.add_parser(
        'transfer', help='fit on each camera session, evaluate on every other one',
        description='Fit the paper-feature Sugeno, the camera-feature Sugeno and the pinhole '
        'bearing on each session (recording or samples CSV with camera columns) and evaluate '
        'on every other; the diagonal is the in-camera 70/30 split. Writes DIR/results.json, '
        'DIR/report.md and DIR/transfer.png. MAE in degrees (positive = target right).')
    p.add_argument('inputs', nargs='+', metavar='REC_OR_CSV',
                   help='rosbag2 recordings or samples CSVs (.csv) with camera columns')
    p.add_argument('--out', required=True, metavar='DIR',
                   help='output directory (one an earlier transfer wrote is replaced, any other '
                   'is refused: see --force)')
    add_force_argument(p)
    p.add_argument('--camera-pitches', nargs='+', type=float, metavar='DEG',
                   help='mounting pitch of the recordings (one for all, or one per input); '
                   'CSVs carry theirs in camera_pitch_deg')
    add_recording_arguments(p)
    p.set_defaults(func=cmd_transfer)
