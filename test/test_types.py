"""The annotations of core and data hold: mypy checks them (setup.cfg, [mypy])."""

from pathlib import Path
import subprocess
import sys

REPO = Path(__file__).resolve().parents[1]


def test_core_and_data_pass_the_type_checker():
    proc = subprocess.run([sys.executable, '-m', 'mypy', '--config-file', 'setup.cfg'],
                          cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.startswith('Success: no issues found in ')
