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


"""The optional libraries of the `eval` extra: one line before any work when one is missing."""

from typing import Any

from .baselines import BASELINES
from ..errors import FuzzyYawError

EXTRA_HINT = "install the package's 'eval' extra (pip install .[eval])"


def require_eval_extra(command: str, models: tuple[Any, ...] = ()) -> None:
    """One line before any work when a figure or baseline library is missing (not a traceback)."""
    needed = [('matplotlib', 'matplotlib')]
    if any(m in BASELINES for m in models):
        needed.insert(0, ('sklearn', 'scikit-learn'))
    for module, name in needed:
        try:
            __import__(module)
        except ImportError:
            raise FuzzyYawError(f'{name} is not installed: {command} needs it; '
                                f'{EXTRA_HINT}') from None
