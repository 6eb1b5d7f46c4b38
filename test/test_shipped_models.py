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

"""The shipped models are current: refitting from the shipped recording gives them."""

import json
from pathlib import Path

from fuzzy_yaw_ros.cli import main
from fuzzy_yaw_ros.core import load_model
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize('name, kind, extra', [('sugeno', 'sugeno', []),
                                               ('mamdani', 'mamdani', []),
                                               ('sugeno_camera', 'sugeno',
                                                ['--features', 'camera'])])
def test_shipped_model_is_refit_from_the_sample_bag(name, kind, extra, tmp_path, monkeypatch,
                                                    capsys):
    monkeypatch.chdir(REPO)      # provenance records the bag path relative to the repo
    out = tmp_path / f'{name}.json'
    assert main(['fit', 'bags/sample_arena', '--model', kind, *extra, '--out', str(out)]) == 0
    shipped = json.loads((REPO / 'params' / f'{name}.json').read_text())
    refit = json.loads(out.read_text())
    assert refit == shipped, ('params/%s.json is stale: run scripts/fit_shipped_models.sh' % name)
    camera, = shipped['cameras']          # the sample's one camera, as its CameraInfo says
    assert (camera['width'], camera['height'], camera['pitch_deg']) == (640, 480, 25.0)
    assert camera['n_samples'] == shipped['n_train']
    prov = shipped['provenance']
    assert prov['recordings'] == ['bags/sample_arena'] and prov['n_samples'] > 6000
    assert len(prov['recordings_fingerprint']['bags/sample_arena']) == 64
    # the command that made it, whole, reproduces it: the pitch comes from the bag's /tf_static
    assert prov['command'] == ' '.join(['fuzzy-yaw', 'fit', 'bags/sample_arena', '--model', kind,
                                        *extra])


def test_shipped_models_load_and_predict():
    for kind in ('sugeno', 'mamdani'):
        model = load_model(REPO / 'params' / f'{kind}.json')
        assert model.kind == kind
        right, left = model.predict(np.array([[0.8, 0.02, 0.6], [0.2, 0.02, 0.6]]))
        assert right > 3 and left < -3          # a target right of centre turns right
