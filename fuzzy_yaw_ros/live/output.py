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

"""The output convention of yaw_correction (docs/conventions.md): REP-103 radians by default."""

import math


def to_output(theta_deg: float, units: str = 'rad', sign: str = 'positive_left') -> float:
    """Convert model degrees positive-right to the configured output convention."""
    value = -theta_deg if sign == 'positive_left' else theta_deg
    return math.radians(value) if units == 'rad' else value


def from_output(value: float, units: str = 'rad', sign: str = 'positive_left') -> float:
    """Invert to_output: back to model degrees positive-right."""
    deg = math.degrees(value) if units == 'rad' else value
    return -deg if sign == 'positive_left' else deg


def convention_text(units: str, sign: str) -> str:
    """Say the output convention in words, as the node logs and reports it."""
    words = 'radians' if units == 'rad' else 'degrees'
    side = ('positive = turn left (REP-103)' if sign == 'positive_left'
            else 'positive = target right (model space)')
    return f'{words}, {side}'
