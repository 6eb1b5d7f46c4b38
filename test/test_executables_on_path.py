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

"""After scripts/setup.sh the executables are on the activated venv's PATH, as the README uses."""

import os
from pathlib import Path
import subprocess
import sys

import pytest

VENV = Path(sys.prefix)


@pytest.mark.skipif(not (VENV / '.fuzzy_yaw_setup').exists(),
                    reason='not run from the venv that scripts/setup.sh makes')
@pytest.mark.parametrize('name', ['fuzzy-yaw', 'yaw_node', 'yaw_lifecycle_node'])
def test_setup_puts_the_executables_in_the_venv_bin(name):
    exe = VENV / 'bin' / name
    assert exe.is_file() and os.access(exe, os.X_OK), exe
    # The same program `ros2 run fuzzy_yaw_ros NAME` starts.
    assert exe.resolve() == (VENV / 'lib' / 'fuzzy_yaw_ros' / name).resolve()


@pytest.mark.skipif(not (VENV / '.fuzzy_yaw_setup').exists(),
                    reason='not run from the venv that scripts/setup.sh makes')
def test_fuzzy_yaw_runs_from_path_of_the_activated_venv():
    env = dict(os.environ, PATH=f'{VENV / "bin"}{os.pathsep}{os.environ.get("PATH", "")}')
    out = subprocess.run(['fuzzy-yaw', '--help'], env=env, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert 'extract' in out.stdout and 'fit' in out.stdout
