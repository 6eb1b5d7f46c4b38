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

"""colcon test writes no caches into the source tree and uses the machine's vision_msgs."""

import sys

import pytest
from workspace import cache_root, real_message_package, REPO, use_cache_root


def test_under_colcon_test_the_caches_go_to_the_build_directory(tmp_path, monkeypatch):
    build = tmp_path / 'build' / 'fuzzy_yaw_ros'
    # colcon test: pytest -o cache_dir=<build_base>/.pytest_cache, run in the source tree
    root = cache_root(REPO, str(build / '.pytest_cache'))
    assert root == build
    assert cache_root(REPO, '.pytest_cache') == REPO     # scripts/test.sh: the checkout
    hypothesis = pytest.importorskip('hypothesis')
    monkeypatch.delenv('FUZZY_YAW_CACHE_DIR', raising=False)
    monkeypatch.delenv('MYPY_CACHE_DIR', raising=False)
    import hypothesis.configuration as hypothesis_configuration
    before = hypothesis.settings._current_profile
    home = vars(hypothesis_configuration)['__hypothesis_home_directory']
    try:
        use_cache_root(root)
        database = hypothesis.settings.default.database
        assert str(build / '.hypothesis') in str(database.path)
        from hypothesis.configuration import storage_directory
        assert storage_directory('constants').path == build / '.hypothesis' / 'constants'
    finally:
        hypothesis.settings.load_profile(before)
        hypothesis_configuration.set_hypothesis_home_dir(home)
    import os
    assert os.environ['FUZZY_YAW_CACHE_DIR'] == str(build / '.cache')
    assert os.environ['MYPY_CACHE_DIR'] == str(build / '.mypy_cache')
    sys.path.insert(0, str(REPO / 'test' / 'vision_msgs_compat'))
    import build as stand_in
    assert stand_in.cache_dir() == build / '.cache' / 'vision_msgs'


def test_a_real_vision_msgs_is_used_and_a_stand_in_is_not_taken_for_one(tmp_path, monkeypatch):
    machine = tmp_path / 'opt' / 'site-packages' / 'fake_real_msgs'
    machine.mkdir(parents=True)
    (machine / '__init__.py').write_text('')
    monkeypatch.syspath_prepend(str(machine.parent))
    assert real_message_package('fake_real_msgs')
    stand_in = tmp_path / 'cache' / 'fake_stand_in_msgs' / 'install' / 'fake_stand_in_msgs'
    stand_in.mkdir(parents=True)
    (stand_in / '__init__.py').write_text('')
    monkeypatch.syspath_prepend(str(stand_in.parent))
    monkeypatch.setenv('FUZZY_YAW_CACHE_DIR', str(tmp_path / 'cache'))
    assert not real_message_package('fake_stand_in_msgs')
    assert not real_message_package('no_such_msgs_package')
