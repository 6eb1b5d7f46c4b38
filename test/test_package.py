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

"""package.xml against what the package imports: rosdep can install what runs."""

import ast
from pathlib import Path
import xml.etree.ElementTree as ET

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / 'fuzzy_yaw_ros'
# Imported Python distributions -> their rosdistro rosdep keys. mcap has no key of its
# own: mcap-ros2-support is the key that brings it; lz4 has none at all: rosbags (and mcap)
# depend on it, so the rosbags key brings it; zstandard neither: mcap depends on it.
PIP_KEYS = {'numpy': 'python3-numpy', 'rosbags': 'python3-rosbags-pip',
            'mcap': 'mcap-ros2-support', 'tqdm': 'python3-tqdm', 'yaml': 'python3-yaml',
            'lz4': 'python3-rosbags-pip', 'zstandard': 'mcap-ros2-support',
            'cv2': 'python3-opencv'}
# Optional, imported only when used and said so: the eval extra (declared as test depends),
# yolo_msgs (detection_type yolo; not in rosdistro).
OPTIONAL = {'sklearn', 'matplotlib', 'threadpoolctl', 'yolo_msgs'}
# Every rosdep key rosdistro has for Ubuntu 24.04 + Jazzy (test/make_rosdep_snapshot.py).
SNAPSHOT = REPO / 'test' / 'rosdep_snapshot.txt'
DEPEND_KINDS = ('depend', 'build_depend', 'buildtool_depend', 'build_export_depend',
                'exec_depend', 'test_depend', 'doc_depend')
ROS_PACKAGES = {'rclpy', 'rcl_interfaces', 'lifecycle_msgs', 'std_msgs', 'sensor_msgs',
                'geometry_msgs', 'nav_msgs', 'diagnostic_msgs', 'std_srvs', 'vision_msgs',
                'builtin_interfaces', 'ament_index_python', 'rosgraph_msgs'}


def depends(kind):
    root = ET.parse(REPO / 'package.xml').getroot()
    return {e.text.strip() for e in root.iter(kind)}


def imported_top_level(paths):
    names = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names.update(a.name.split('.')[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names.add(node.module.split('.')[0])
    return names


def test_every_import_has_its_run_dependency():
    import sys
    imported = imported_top_level(PACKAGE.rglob('*.py'))
    third_party = {n for n in imported if n not in sys.stdlib_module_names
                   and n != 'fuzzy_yaw_ros'}
    exec_depends = depends('exec_depend')
    missing = [n for n in sorted(third_party - OPTIONAL)
               if (PIP_KEYS.get(n) if n not in ROS_PACKAGES else n) not in exec_depends]
    assert missing == []
    assert third_party - OPTIONAL <= set(PIP_KEYS) | ROS_PACKAGES, 'an import nobody mapped'


def snapshot_keys():
    """Return {rosdep key: what it installs on noble} of the rosdistro snapshot."""
    lines = SNAPSHOT.read_text().splitlines()
    return dict(line.split(' ', 1) for line in lines if line and not line.startswith('#'))


def test_every_rosdep_key_resolves_in_the_rosdistro_snapshot():
    """What `rosdep install --from-paths src --ignore-src -y` needs: every key has a rule."""
    keys = set().union(*(depends(kind) for kind in DEPEND_KINDS))
    known = snapshot_keys()
    assert len(known) > 4000 and 'rclpy' in known            # a real snapshot, not a list
    assert sorted(k for k in keys if k not in known) == []
    assert set(PIP_KEYS.values()) <= set(known)


def test_opencv_is_a_run_dependency_that_only_the_core_imports():
    """Undistortion uses OpenCV when installed (core.camera); the node never imports it."""
    node_files = list((PACKAGE / 'ros').glob('*.py')) + list((PACKAGE / 'live').glob('*.py'))
    assert 'cv2' not in imported_top_level(node_files)
    assert 'python3-opencv' in depends('exec_depend')
    assert {'python3-sklearn', 'python3-matplotlib'} <= depends('test_depend')
    assert {'launch', 'launch_ros'} <= depends('exec_depend')  # the installed launch file


def test_release_metadata_author_changelog_and_the_trainer_under_ros2_run():
    root = ET.parse(REPO / 'package.xml').getroot()
    assert root.findtext('author').strip()
    # one maintainer identity, the same in package.xml, setup.py and CONTRIBUTING.md, and not
    # the .invalid placeholder (bloom and the ROS buildfarm mail the maintainer)
    maintainer = root.find('maintainer')
    name, email = maintainer.text.strip(), maintainer.get('email')
    assert not email.endswith('.invalid') and '@' in email
    setup_py = (REPO / 'setup.py').read_text()
    assert f"maintainer='{name}'" in setup_py and f"maintainer_email='{email}'" in setup_py
    assert f'{name} <{email}>' in (REPO / 'CONTRIBUTING.md').read_text()
    assert root.find('author').get('email') == email
    version = root.findtext('version')
    changelog = (REPO / 'CHANGELOG.rst').read_text()
    assert 'Changelog for package fuzzy_yaw_ros' in changelog
    assert f'\n{version} (' in changelog                  # catkin_generate_changelog's format
    # console scripts go to lib/fuzzy_yaw_ros (setup.cfg), so `ros2 run` finds fuzzy-yaw too
    assert 'install_scripts=$base/lib/fuzzy_yaw_ros' in (REPO / 'setup.cfg').read_text()
    assert "'fuzzy-yaw = fuzzy_yaw_ros.entry:fuzzy_yaw'" in (REPO / 'setup.py').read_text()
    assert 'ros2 run fuzzy_yaw_ros fuzzy-yaw' in (REPO / 'README.md').read_text()
