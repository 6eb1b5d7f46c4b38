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

"""launch/yaw_node.launch.py: read without launch (ast), and loaded where launch_ros imports."""

import ast
import importlib.util
from pathlib import Path

from fuzzy_yaw_ros import live
from fuzzy_yaw_ros.ros import yaw_node as yn
import pytest

REPO = Path(__file__).resolve().parents[2]
LAUNCH = REPO / 'launch' / 'yaw_node.launch.py'
EXPECTED_ARGUMENTS = ['namespace', 'params_file', 'model_path', 'detection_type',
                      'detections_topic', 'roi_topic', 'camera_info_topic', 'yaw_topic',
                      'yaw_stamped_topic']
NODE_TOPICS = {yn.DETECTIONS_TOPIC, yn.ROI_TOPIC, yn.CAMERA_INFO_TOPIC, yn.YAW_TOPIC,
               yn.YAW_STAMPED_TOPIC}


def assigned(tree, name):
    (node,) = [n.value for n in tree.body if isinstance(n, ast.Assign)
               and [t.id for t in n.targets if isinstance(t, ast.Name)] == [name]]
    return node


def test_declared_arguments_remaps_and_node_without_importing_launch():
    tree = ast.parse(LAUNCH.read_text(), str(LAUNCH))
    arguments = assigned(tree, 'ARGUMENTS').elts
    names = [a.elts[0].value for a in arguments]
    assert names == EXPECTED_ARGUMENTS
    defaults = {a.elts[0].value: a.elts[1].value for a in arguments
                if isinstance(a.elts[1], ast.Constant)}
    assert defaults['detection_type'] == live.SETTINGS['detection_type'].default
    assert defaults['model_path'] == live.SETTINGS['model_path'].default
    remaps = ast.literal_eval(assigned(tree, 'REMAPS'))
    assert {topic for topic, _ in remaps} == NODE_TOPICS
    for topic, argument in remaps:  # by default a remap changes nothing
        assert argument in names and defaults[argument] == topic
    (call,) = [n for n in ast.walk(tree) if isinstance(n, ast.Call)
               and getattr(n.func, 'id', None) == 'Node']
    kwargs = {k.arg: k.value for k in call.keywords}
    assert {k: kwargs[k].value for k in ('package', 'executable', 'name')} == {
        'package': 'fuzzy_yaw_ros', 'executable': 'yaw_node', 'name': 'yaw_node'}
    assert "'yaw_node = fuzzy_yaw_ros.entry:yaw_node'" in (REPO / 'setup.py').read_text()
    assert {'namespace', 'parameters', 'remappings'} <= set(kwargs)
    assert "glob('launch/*.launch.py')" in (REPO / 'setup.py').read_text()  # installed


def test_launch_description_loads_with_launch_ros():
    pytest.importorskip('launch_ros', reason='launch and launch_ros are not on the package '
                        'index; the ast test above checks the file without them')
    spec = importlib.util.spec_from_file_location('yaw_node_launch', LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    assert [a.name for a in description.get_launch_arguments()] == EXPECTED_ARGUMENTS
