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
The seeded hostile-recording suite (hostile_inputs.py) meets its targets.

No traceback, every run under 10 s, peak RSS under 512 MB for inputs under
1 MB, and exit 0 only when every declared message was read or the loss was
reported in numbers.
"""

import json
from pathlib import Path
import subprocess
import sys

import pytest

HERE = Path(__file__).resolve().parents[1]   # test/


@pytest.mark.parametrize('seed', [12, 2026])
def test_hostile_recordings_meet_the_targets(tmp_path, seed):
    child = subprocess.run([sys.executable, str(HERE / 'hostile_inputs.py'), str(tmp_path),
                            str(seed), '30'], capture_output=True, text=True, timeout=600,
                           cwd=HERE.parent)
    assert child.returncode == 0, child.stderr[-3000:]
    result = json.loads(child.stdout.strip().splitlines()[-1])
    assert result['runs'] == 3 * (4 + 30)
    assert result['problems'] == [], '\n'.join(result['problems'])


def test_the_suites_memory_peak_is_its_own_not_its_parents():
    """Growth shows even in a child of a process bigger than the child ever gets."""
    held = bytearray(300 << 20)  # zero pages are not resident until written
    held[::4096] = b'\x01' * len(held[::4096])
    code = ('import hostile_inputs as h\n'
            'base = h.rss_mb()\n'
            'grown = bytearray(100 << 20)\n'
            'grown[::4096] = b"\\x01" * len(grown[::4096])\n'
            'print(h.peak_rss_mb() - base)')
    child = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                           timeout=60, cwd=HERE)
    del held
    assert child.returncode == 0, child.stderr[-2000:]
    assert 90 < float(child.stdout) < 150
