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
The detection-stamp rule of the live pipeline (docs/node.md, under faults).

0 = unset; a small step back is out of order (dropped), a large one the source's clock
jumping (counted, accepted); `max_detection_age` drops old frames.
"""

OUT_OF_ORDER = 'out_of_order'
TOO_OLD = 'too_old'
STAMP_JUMP = 'stamp_jump'  # not a drop: StampOrder's word for "accept, filters restart"


class StampOrder:
    """The detection-stamp rule of the module doc."""

    def __init__(self):
        self.newest_ns = None

    def check(self, stamp_ns: int, jump_threshold_s: float) -> str | None:
        """Return None (in order or unset), OUT_OF_ORDER (drop) or STAMP_JUMP (accept)."""
        if stamp_ns == 0:
            return None
        newest = self.newest_ns
        if newest is not None and stamp_ns < newest \
                and (newest - stamp_ns) * 1e-9 <= jump_threshold_s:
            return OUT_OF_ORDER
        self.newest_ns = stamp_ns
        return STAMP_JUMP if newest is not None and stamp_ns < newest else None
