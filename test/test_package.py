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
# own: mcap-ros2-support is the key that brings it.
PIP_KEYS = {'numpy': 'python3-numpy', 'rosbags': 'python3-rosbags-pip',
            'mcap': 'mcap-ros2-support', 'tqdm': 'python3-tqdm', 'yaml': 'python3-yaml',
            'lz4': 'python3-lz4'}
# Optional, imported only when used and said so: the eval extra, OpenCV (simulator images,
# figures, lens undistortion), yolo_msgs (detection_type yolo; not in rosdistro).
OPTIONAL = {'sklearn', 'matplotlib', 'threadpoolctl', 'cv2', 'yolo_msgs'}
ROS_PACKAGES = {'rclpy', 'rcl_interfaces', 'lifecycle_msgs', 'std_msgs', 'sensor_msgs',
                'geometry_msgs', 'nav_msgs', 'diagnostic_msgs', 'std_srvs', 'vision_msgs',
                'builtin_interfaces', 'ament_index_python'}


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


def test_the_node_does_not_import_opencv_and_does_not_depend_on_it():
    node_files = list((PACKAGE / 'ros').glob('*.py')) + list((PACKAGE / 'live').glob('*.py'))
    assert 'cv2' not in imported_top_level(node_files)
    assert 'python3-opencv' not in depends('exec_depend')
    assert {'launch', 'launch_ros'} <= depends('exec_depend')  # the installed launch file
