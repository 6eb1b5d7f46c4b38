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

Library functions take `progress`, a tqdm-like factory (total=, desc=, unit=) or None for
silence; commands pass terminal_progress() (a bar on a terminal only) or use StepBar.
"""

import sys
from typing import Any, Callable


def terminal_progress() -> Callable[..., Any] | None:
    """Return a tqdm factory when stderr is a terminal, else None (quiet in pipes and CI)."""
    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm
    return lambda **kw: tqdm(file=sys.stderr, mininterval=0.5, **kw)


class StepBar:
    """
    A terminal bar over steps that are not messages, each named as it starts.

    For commands that count fits (benchmark) or simulated seconds (fly) and show
    what is running beside the bar. Silent when stderr is not a terminal:
    `shown` is then False, so that a command can print its own lines instead.
    progress: None = terminal_progress(), False = silent, or a bar factory.
    """

    def __init__(self, total, desc, unit, progress=None):
        factory = terminal_progress() if progress is None else progress
        self._bar = factory(total=total, desc=desc, unit=unit, leave=False) if factory else None
        self._done = 0

    @property
    def shown(self) -> bool:
        """Tell whether a bar is drawn."""
        return self._bar is not None

    def step(self, label: str, n: int = 1) -> None:
        """Count `n` steps done, the last of them named `label`."""
        if self._bar is not None:
            self._bar.set_postfix_str(label)
            self._bar.update(n)

    def segment(self, label: str, length: float) -> Callable[[float], None] | None:
        """
        Start the next `length` units of the total, named `label`.

        Returns report(position within the segment), which moves the bar, or
        None when silent (so a hot loop can skip reporting).
        """
        if self._bar is None:
            return None
        self._bar.set_postfix_str(label)
        base = self._done
        self._done += length

        def report(position: float) -> None:
            self._bar.n = round(base + position)
            self._bar.refresh()
        return report

    def close(self) -> None:
        """Close the bar (it leaves no line behind)."""
        if self._bar is not None:
            self._bar.close()
