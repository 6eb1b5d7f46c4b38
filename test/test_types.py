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

"""The annotations of the package hold: mypy checks it all (setup.cfg, [mypy])."""

from pathlib import Path
import subprocess
import sys

from optional import need

REPO = Path(__file__).resolve().parents[1]


def test_the_package_passes_the_type_checker():
    need('mypy')
    proc = subprocess.run([sys.executable, '-m', 'mypy', '--config-file', 'setup.cfg'],
                          cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.startswith('Success: no issues found in ')
