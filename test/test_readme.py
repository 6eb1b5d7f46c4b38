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

"""What the README says about the repository holds: its layout and the scripts' domain id."""

from pathlib import Path
import re
import subprocess

REPO = Path(__file__).resolve().parents[1]
README = (REPO / 'README.md').read_text()


def test_the_layout_names_every_script():
    layout = README[README.index('## Layout'):]
    layout = layout[:layout.index('\n## ', 1)]
    block = re.search(r'\nscripts/ (.*?)\n(?=\S)', layout, re.S).group(1)
    for path in (REPO / 'scripts').iterdir():
        assert path.name in block, path.name


def _domain(**env):
    return subprocess.run(['bash', '-c', 'source scripts/ros_env.sh; echo $ROS_DOMAIN_ID'],
                          cwd=REPO, env=env, capture_output=True, text=True,
                          check=True).stdout.strip()


def test_the_scripts_domain_id_precedence_is_the_readmes():
    text = ' '.join(README.split())
    assert ('(`FUZZY_YAW_DOMAIN_ID` if set, else an already-set `ROS_DOMAIN_ID`, else 77; '
            '`scripts/ros_env.sh`)') in text
    assert _domain(FUZZY_YAW_DOMAIN_ID='12', ROS_DOMAIN_ID='5') == '12'
    assert _domain(ROS_DOMAIN_ID='5') == '5'
    assert _domain() == '77'


def test_the_commands_the_first_steps_use_are_on_the_path_the_readme_says():
    """
    After the two commands, `fuzzy-yaw ...` and `yaw_node ...`: the README says how.

    (test_executables_on_path: setup puts both in .venv/bin, and fuzzy-yaw runs from there.)
    """
    text = ' '.join(README.split())
    said = re.search(r'`source \.venv/bin/activate` then puts `fuzzy-yaw` and `yaw_node` on PATH',
                     text)
    assert said and 'fuzzy-yaw info ' in text and 'yaw_node --ros-args' in text
