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
Progress reporting: one convention for every long-running command.

Library functions take `progress`, a factory called like tqdm(total=..., desc=...,
unit=...) that returns a bar with update(n) and close(), or None for silence.
Commands pass terminal_progress(): a bar on a terminal, nothing in pipes and CI.
"""

import sys


def terminal_progress():
    """Return a tqdm factory when stderr is a terminal, else None (quiet in pipes and CI)."""
    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm
    return lambda **kw: tqdm(file=sys.stderr, mininterval=0.5, **kw)
