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
launch/*.launch.py without launch (loaded as modules: they import launch only when launching).

launch and launch_ros are not on the package index; where they import, the descriptions are
also built. What launch_ros does with `parameters=` (a file as --params-file, a dict as a
generated parameters file after it, in that order) is done here by hand, on the real node.
"""

import ast
import importlib.util
from pathlib import Path

from fuzzy_yaw_ros import live
from fuzzy_yaw_ros.ros import yaw_node as yn
from fuzzy_yaw_ros.ros.yaw_lifecycle_node import YawLifecycleNode
import pytest
from ros_fixtures import RosHarness
import yaml

REPO = Path(__file__).resolve().parents[2]
LAUNCH = REPO / 'launch' / 'yaw_node.launch.py'
LIFECYCLE_LAUNCH = REPO / 'launch' / 'yaw_lifecycle_node.launch.py'
EXPECTED_ARGUMENTS = ['namespace', 'params_file', 'model_path', 'detection_type', 'input_qos',
                      'publish_stamped', 'use_sim_time', 'log_level', 'lifecycle', 'autostart',
                      'detections_topic', 'roi_topic', 'camera_info_topic', 'yaw_topic',
                      'yaw_stamped_topic']
NODE_TOPICS = {yn.DETECTIONS_TOPIC, yn.ROI_TOPIC, yn.CAMERA_INFO_TOPIC, yn.YAW_TOPIC,
               yn.YAW_STAMPED_TOPIC}


def load(path):
    spec = importlib.util.spec_from_file_location(path.name.replace('.', '_'), path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def defaults(module):
    return {name: default for name, default, _ in module.ARGUMENTS}


def test_declared_arguments_and_remaps():
    module = load(LAUNCH)
    assert [name for name, _, _ in module.ARGUMENTS] == EXPECTED_ARGUMENTS
    values = defaults(module)
    assert {topic for topic, _ in module.REMAPS} == NODE_TOPICS
    for topic, argument in module.REMAPS:  # by default a remap changes nothing
        assert values[argument] == topic
    for name in module.PARAMETER_ARGUMENTS:  # parameters of the node, or use_sim_time
        assert name in live.SETTINGS or name == 'use_sim_time'
    assert "glob('launch/*.launch.py')" in (REPO / 'setup.py').read_text()  # installed
    tree = ast.parse(LIFECYCLE_LAUNCH.read_text())
    assert "'lifecycle', 'true'" in ast.unparse(tree)


def test_the_users_params_file_wins_over_the_argument_defaults():
    """A file saying roi + sugeno.json comes up as roi + sugeno.json (not the launch defaults)."""
    module = load(LAUNCH)
    assert module.node_parameters('user.yaml', defaults(module)) == ['user.yaml']
    given = dict(defaults(module), model_path='/m.json', publish_stamped='false',
                 use_sim_time='True')
    assert module.node_parameters('user.yaml', given) == [
        'user.yaml', {'model_path': '/m.json', 'publish_stamped': False, 'use_sim_time': True}]
    with pytest.raises(ValueError, match='publish_stamped'):
        module.node_parameters('f', dict(given, publish_stamped='maybe'))


def _start(parameters, tmp_path, node_class=yn.YawNode):
    """Start the node with `parameters` as launch_ros passes them: one params file each."""
    args = ['--ros-args']
    for i, p in enumerate(parameters):
        if isinstance(p, dict):
            path = tmp_path / f'launch_params_{i}.yaml'
            path.write_text(yaml.safe_dump({'/**': {'ros__parameters': p}}))
            p = path
        args += ['--params-file', str(p)]
    harness = RosHarness(args=args)
    return harness, harness.add(node_class(context=harness.context))


def test_a_user_file_and_a_parameter_dump_come_up_as_they_say(model_files, tmp_path):
    module = load(LAUNCH)
    user = tmp_path / 'user.yaml'
    user.write_text(yaml.safe_dump({'/**': {'ros__parameters': {
        'detection_type': 'roi', 'model_path': str(model_files['sugeno']),
        'publish_stamped': False, 'image_width': 640, 'image_height': 480}}}))
    harness, node = _start(module.node_parameters(str(user), defaults(module)), tmp_path)
    try:
        assert node.pipeline.settings['detection_type'] == 'roi'
        assert str(node.pipeline.model.path) == str(model_files['sugeno'])
        dump = {'yaw_node': {'ros__parameters': {
            name: node.get_parameter(name).value for name in live.SETTINGS}}}
    finally:
        harness.close()
    dumped = tmp_path / 'dump.yaml'
    dumped.write_text(yaml.safe_dump(dump))
    given = dict(defaults(module), use_sim_time='true')
    harness, node = _start(module.node_parameters(str(dumped), given), tmp_path)
    try:
        assert str(node.pipeline.model.path) == str(model_files['sugeno'])  # not lost
        assert node.pipeline.settings['publish_stamped'] is False
        assert node.get_parameter('use_sim_time').value is True
    finally:
        harness.close()


def test_the_lifecycle_launch_autostarts_the_managed_node(model_files, tmp_path):
    module = load(LAUNCH)
    user = tmp_path / 'user.yaml'
    user.write_text(yaml.safe_dump({'/**': {'ros__parameters': {
        'detection_type': 'roi', 'model_path': str(model_files['sugeno'])}}}))
    parameters = module.node_parameters(str(user), defaults(module)) + [{'autostart': True}]
    harness, node = _start(parameters, tmp_path, YawLifecycleNode)
    try:
        assert node.pipeline is not None and node._sub is not None   # configured and active
        assert node.describe_parameter('autostart').read_only
    finally:
        harness.close()
    harness, node = _start(module.node_parameters(str(user), defaults(module)), tmp_path,
                           YawLifecycleNode)
    try:
        assert node.pipeline is None                                 # autostart off: waits
    finally:
        harness.close()


def test_launch_description_loads_with_launch_ros():
    pytest.importorskip('launch_ros', reason='launch and launch_ros are not on the package '
                        'index; the tests above check the files without them')
    description = load(LAUNCH).generate_launch_description()
    assert [a.name for a in description.get_launch_arguments()] == EXPECTED_ARGUMENTS
    load(LIFECYCLE_LAUNCH).generate_launch_description()
