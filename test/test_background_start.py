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

"""A suite started in the background (`bash scripts/test.sh &`) still tests Ctrl-C."""

import os
from pathlib import Path
import signal
import subprocess
import sys

HERE = Path(__file__).resolve().parent


def test_commands_started_by_a_backgrounded_suite_can_be_interrupted(tmp_path):
    """
    A script's `cmd &` starts the job with SIGINT ignored, and every child inherits that.

    The inner run starts the suite's conftest that way and checks what a command it
    starts sees: the default disposition (Python's KeyboardInterrupt), not "ignored".
    """
    probe = tmp_path / 'test_probe.py'
    probe.write_text(
        'import signal, subprocess, sys\n'
        'def test_child_sees_default_sigint():\n'
        '    out = subprocess.run([sys.executable, "-c", "import signal; '
        'print(signal.getsignal(signal.SIGINT) is signal.SIG_IGN)"],\n'
        '                         capture_output=True, text=True, check=True).stdout\n'
        '    assert out == "False\\n"\n')
    (tmp_path / 'conftest.py').write_text((HERE / 'conftest.py').read_text())
    run = subprocess.run(
        [sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider', str(probe)],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
        env={**os.environ, 'PYTHONPATH': str(HERE)},
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert run.returncode == 0, run.stdout + run.stderr
    assert '1 passed' in run.stdout
