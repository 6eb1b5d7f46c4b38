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

"""scripts/setup.sh's choices, in its dry run: which Python and which pins, per kind of machine."""

import os
from pathlib import Path
import subprocess

REPO = Path(__file__).resolve().parents[1]


def dry_run(tmp_path, ros_prefix, fake_pythons=()):
    """Run setup.sh with FUZZY_YAW_SETUP_DRY_RUN=1; fake interpreters answer every check."""
    bin_dir = tmp_path / 'bin'
    bin_dir.mkdir(exist_ok=True)
    for name in fake_pythons:
        (bin_dir / name).write_text('#!/bin/sh\nexit 0\n')
        (bin_dir / name).chmod(0o755)
    env = dict(os.environ, FUZZY_YAW_ROS_PREFIX=str(ros_prefix), FUZZY_YAW_SETUP_DRY_RUN='1',
               VENV=str(tmp_path / 'venv'), PATH=f'{bin_dir}:{os.environ["PATH"]}')
    env.pop('PYTHON', None)
    return subprocess.run(['bash', 'scripts/setup.sh'], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=60)


def test_apt_jazzy_on_ubuntu_24_04_gets_its_python_3_12_numpy_and_opencv(tmp_path):
    prefix = tmp_path / 'opt/ros/jazzy'
    (prefix / 'lib/python3.12/site-packages').mkdir(parents=True)
    out = dry_run(tmp_path, prefix, fake_pythons=['python3.12'])
    assert out.returncode == 0, out.stderr
    assert 'with python3.12 (--system-site-packages)' in out.stdout
    # On stderr: scripts/demo.sh's stdout is the demo output the README shows, and no more.
    assert 'ROS 2 Jazzy found' in out.stderr and 'ROS 2 Jazzy found' not in out.stdout
    pins = (tmp_path / 'venv/constraints-noros.txt').read_text()
    assert 'numpy==' not in pins and 'opencv-python-headless==' not in pins
    installs = out.stdout.partition('pip install')[2]
    assert 'ros-jazzy-rclpy' not in installs and ' numpy ' not in installs
    assert 'opencv' not in installs and ' rosbags ' in installs
    assert not (tmp_path / 'venv/bin').exists()               # a dry run makes no venv


def test_without_ros_the_venv_is_python_3_11_with_the_ros_wheels(tmp_path):
    out = dry_run(tmp_path, tmp_path / 'no-ros-here')
    assert out.returncode == 0, out.stderr
    assert 'with python3.11 (no system site)' in out.stdout or 'with python3 (' in out.stdout
    assert '-c constraints.txt' in out.stdout and 'ros-jazzy-rclpy' in out.stdout


def test_apt_jazzy_without_its_python_says_which_one_it_needs(tmp_path):
    prefix = tmp_path / 'opt/ros/jazzy'
    (prefix / 'lib/python3.99/site-packages').mkdir(parents=True)
    out = dry_run(tmp_path, prefix)
    assert out.returncode == 1
    assert out.stderr.strip() == (f'setup: need Python 3.99 (ROS 2 Jazzy in {prefix} is '
                                  'built for it)')


def test_a_first_setup_says_so_before_it_installs_and_prints_nothing_on_stdout(tmp_path):
    """The install is quiet for minutes: a line first, on stderr (demo.sh's stdout is its own)."""
    bin_dir = tmp_path / 'bin'
    bin_dir.mkdir()
    # python3.11 answers the version check; `-m venv DIR` makes DIR/bin/python, which
    # answers every pip install: the script's own steps run, nothing is installed.
    (bin_dir / 'python3.11').write_text(
        '#!/bin/sh\nif [ "$2" = venv ]; then for d; do :; done; mkdir -p "$d/bin"\n'
        '  printf \'#!/bin/sh\\nexit 0\\n\' > "$d/bin/python"; chmod +x "$d/bin/python"; fi\n')
    (bin_dir / 'python3.11').chmod(0o755)
    venv = tmp_path / 'venv'
    env = dict(os.environ, FUZZY_YAW_ROS_PREFIX=str(tmp_path / 'no-ros-here'), VENV=str(venv),
               PATH=f'{bin_dir}:{os.environ["PATH"]}')
    env.pop('PYTHON', None)
    env.pop('FUZZY_YAW_SETUP_DRY_RUN', None)
    out = subprocess.run(['bash', 'scripts/setup.sh'], cwd=REPO, env=env,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout == ''
    lines = out.stderr.splitlines()
    assert lines[0].startswith(f'setup: installing the pinned packages into {venv} (first use')
    assert lines[-1] == f'setup: {venv} ready' and (venv / '.fuzzy_yaw_setup').is_file()
    again = subprocess.run(['bash', 'scripts/setup.sh'], cwd=REPO, env=env,
                           capture_output=True, text=True, timeout=60)
    assert again.returncode == 0 and again.stdout == again.stderr == ''   # done: silent
