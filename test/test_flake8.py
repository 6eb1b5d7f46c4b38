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
ament_flake8 on the whole package, run in a child process.

flake8 checks files in a forked multiprocessing pool; forking a process that
already runs DDS threads (the rclpy tests before this one) can hang the pool,
so the check runs in a fresh interpreter whose only job it is.
"""

from pathlib import Path
import subprocess
import sys

import pytest

CHECK = ('import sys\n'
         'from ament_flake8.main import main_with_errors\n'
         'rc, errors = main_with_errors(argv=[])\n'
         'print("ERRORS:", len(errors), *errors, sep="\\n")\n'
         'sys.exit(rc)\n')


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    proc = subprocess.run([sys.executable, '-c', CHECK], cwd=Path(__file__).resolve().parents[1],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, \
        'Found code style errors / warnings:\n' + proc.stdout.partition('ERRORS:')[2] + \
        proc.stderr[-2000:]
