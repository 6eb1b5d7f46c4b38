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


"""`fuzzy-yaw calibration-check`: its options; the check is eval/calibration.py's."""

from typing import Any

from .options import add_source_arguments
from ..eval.calibration import cmd_calibration_check


def register(subparsers: Any) -> None:
    """Add `fuzzy-yaw calibration-check`."""
    p = subparsers.add_parser(
        'calibration-check', help='which of the camera calibration values look wrong?',
        description='From labelled samples (a recording with motion capture, or a samples CSV '
        'with camera columns), fit the camera pitch, the yaw offset and the focal scale that '
        'best explain the labels with the pinhole bearing, and name the given values that '
        'look wrong (docs/camera.md#calibration-check).')
    add_source_arguments(p)
    p.add_argument('--json', metavar='OUT.json', help='also write the fits and checks')
    p.set_defaults(func=cmd_calibration_check)
