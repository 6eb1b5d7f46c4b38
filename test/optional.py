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
The optional libraries some tests need, and what happens without them.

A plain ROS workspace (`colcon test`) has pytest, numpy and OpenCV but not the
benchmark's or the property tests' libraries: there those tests skip, and the
skip says how to get them. scripts/test.sh (and so CI, .ci/run) installs every
one of them and sets FUZZY_YAW_ALL_TESTS=1: there a missing library is an error,
so CI never passes by skipping one of them. (ROS 2's launch_ros is not on the package
index: its one test, in test_launch.py, skips in the pip venv and runs on a ROS machine.)
"""

import importlib
import os

import pytest

ALL_TESTS = 'FUZZY_YAW_ALL_TESTS'
_TEST_REQS = 'pip install -r requirements/test.txt -c constraints.txt'
_EVAL_REQS = "pip install -c constraints.txt '.[eval]'"
# module -> (what needs it, how to get it); bash scripts/setup.sh installs them all.
LIBRARIES = {
    'hypothesis': ('the property and fuzz tests', _TEST_REQS),
    'mypy': ('the type check', _TEST_REQS),
    'skfuzzy': ('the differential tests against scikit-fuzzy', _TEST_REQS),
    'simpful': ('the differential tests against simpful', _TEST_REQS),
    'sklearn': ("the benchmark's regression baselines", _EVAL_REQS),
    'matplotlib': ("the benchmark's figures", _EVAL_REQS),
}


def need(module):
    """
    Import an optional test library, or skip the calling test (module) without it.

    Under FUZZY_YAW_ALL_TESTS=1 (scripts/test.sh, CI) nothing skips: a missing
    library raises ImportError and the test fails.
    """
    what, how = LIBRARIES[module]
    if os.environ.get(ALL_TESTS) == '1':
        try:
            return importlib.import_module(module)
        except ImportError as exc:
            raise ImportError(f'{module} is missing but {ALL_TESTS}=1 (scripts/test.sh, CI) '
                              f'runs every test: {how} ({exc})') from exc
    return pytest.importorskip(module, reason=f'{module} is not installed (needed by {what}): '
                               f'{how}, or bash scripts/setup.sh')
