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
The executables fuzzy-yaw, yaw_node and yaw_lifecycle_node: signals held while they import.

SIGINT and SIGTERM stay blocked through the heavy imports; the command unblocks them once its
own handling is in place (docs/architecture.md, conventions). Imports nothing heavy itself.
"""

import importlib
import signal
import sys
from typing import Any

from .allocator import keep_chunk_buffers

HELD = frozenset({signal.SIGINT, signal.SIGTERM})


def run_held(module: str, function: str = 'main', first: Any = None) -> Any:
    """Import `module` with SIGINT/SIGTERM held, then call its `function(release_signals=mask)`."""
    held = signal.pthread_sigmask(signal.SIG_BLOCK, HELD)
    if first is not None:    # before the imports, signals held too
        first()
    target = getattr(importlib.import_module(module), function)
    return target(release_signals=held)


def fuzzy_yaw() -> Any:
    """
    Run the `fuzzy-yaw` command line (recordings are read with chunk buffers kept).

    `extract` of several recordings with -j starts its workers first (parallel.prestart).
    """
    keep_chunk_buffers()
    if sys.argv[1:2] != ['extract']:
        return run_held('fuzzy_yaw_ros.cli')
    from . import parallel
    try:
        return run_held('fuzzy_yaw_ros.cli', first=lambda: parallel.prestart(sys.argv[1:]))
    finally:
        parallel.drop_early()


def yaw_node() -> Any:
    """Run the live node (`ros2 run fuzzy_yaw_ros yaw_node`, or `yaw_node` in the venv)."""
    return run_held('fuzzy_yaw_ros.ros.yaw_node')


def yaw_lifecycle_node() -> Any:
    """Run the managed (lifecycle) node."""
    return run_held('fuzzy_yaw_ros.ros.yaw_lifecycle_node')
