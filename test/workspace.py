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
Where the tests keep what they cache, and which message packages are the machine's own.

`colcon test` runs pytest in the source tree with `-o cache_dir=<build>/.pytest_cache`:
the vision_msgs/yolo_msgs stand-in builds, hypothesis' examples and mypy's cache then go
beside it, in the build directory, not into the source tree. A plain run (scripts/test.sh)
keeps them in the checkout (.cache/, .hypothesis/, .mypy_cache/), as before.
"""

import importlib.util
import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def cache_root(rootpath, cache_dir):
    """Return the directory pytest's cache_dir is in: the checkout, or colcon's build dir."""
    cache = Path(cache_dir)
    return (cache if cache.is_absolute() else Path(rootpath) / cache).parent


def use_cache_root(root):
    """Point the stand-in builds, mypy and hypothesis at `root` (only when it is not REPO)."""
    if Path(root).resolve() != REPO.resolve():
        os.environ.setdefault('FUZZY_YAW_CACHE_DIR', str(Path(root) / '.cache'))
        os.environ.setdefault('MYPY_CACHE_DIR', str(Path(root) / '.mypy_cache'))
    try:
        import hypothesis
        from hypothesis.configuration import set_hypothesis_home_dir
        from hypothesis.database import DirectoryBasedExampleDatabase
    except ImportError:
        return
    set_hypothesis_home_dir(Path(root) / '.hypothesis')   # its constants cache, for one
    hypothesis.settings.register_profile('fuzzy_yaw', database=DirectoryBasedExampleDatabase(
        str(Path(root) / '.hypothesis' / 'examples')))
    hypothesis.settings.load_profile('fuzzy_yaw')


def real_message_package(name):
    """Whether `name` (vision_msgs, yolo_msgs) imports from the machine, not a test stand-in."""
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        return False
    if spec is None or not spec.submodule_search_locations:
        return False
    cache = Path(os.environ.get('FUZZY_YAW_CACHE_DIR', REPO / '.cache')).resolve()
    return not any(Path(p).resolve().is_relative_to(cache) or Path(p).resolve().is_relative_to(
        REPO / '.cache') for p in spec.submodule_search_locations)
