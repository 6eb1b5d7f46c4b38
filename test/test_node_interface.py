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

"""params/yaw_node.yaml and the tables of docs/node.md are what the code says, never a copy."""

from fuzzy_yaw_ros import live, node_interface as ni
from fuzzy_yaw_ros.detection_types import REGISTRY
import pytest
import yaml


def test_the_params_file_and_the_docs_tables_are_generated():
    assert ni.PARAMS_FILE.read_text() == ni.params_yaml(), \
        'params/yaw_node.yaml drifted: python -m fuzzy_yaw_ros.node_interface --write'
    assert ni.DOC_FILE.read_text() == ni.with_tables(ni.DOC_FILE.read_text()), \
        'docs/node.md drifted: python -m fuzzy_yaw_ros.node_interface --write'
    assert ni.main([]) == 0


def test_the_params_file_holds_every_setting_and_every_detection_type():
    params = yaml.safe_load(ni.params_yaml())['/**']['ros__parameters']
    assert params == {name: s.default for name, s in live.SETTINGS.items()}
    table = ni.parameters_markdown()
    for name, t in REGISTRY.items():
        assert f'`{name}`' in table and t.msgtype in ni.endpoints_markdown()
    assert 'yolo_msgs/msg/DetectionArray' in ni.params_yaml()


def test_a_new_setting_changes_the_generated_texts(monkeypatch):
    before = (ni.params_yaml(), ni.parameters_markdown())
    monkeypatch.setitem(live.SETTINGS, 'new_knob', live.Setting(3, 'a knob', int_range=(0, 9)))
    after = (ni.params_yaml(), ni.parameters_markdown())
    assert '    new_knob: 3\n' in after[0] and '| `new_knob` | `3` | 0 .. 9 |' in after[1]
    assert after != before


def test_a_missing_marker_is_an_error():
    with pytest.raises(ValueError, match='no <!-- generated: endpoints'):
        ni.with_tables('# no tables here\n')
