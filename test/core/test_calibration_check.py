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

"""`fuzzy-yaw calibration-check`: which given calibration values explain the labels."""

import json

from fuzzy_yaw_ros.cli import main
from fuzzy_yaw_ros.data.cameras import camera_row_fields
from fuzzy_yaw_ros.data.csv_io import write_rows_csv
from fuzzy_yaw_ros.data.simulator import SimConfig, simulate
import numpy as np
import pytest


@pytest.fixture(scope='module')
def truth():
    cfg = SimConfig(seconds=40, seed=6, camera_offset_m=(0.0, 0.0, 0.0))
    sim = simulate(cfg)
    seen = np.isfinite(sim.ugv_box[:, 0])
    return cfg.camera, sim.ugv_box[seen], sim.truth_bearing_deg[seen]


def _csv(path, camera, boxes, labels):
    cam = camera_row_fields(camera)
    rows = [dict(cam, **{k: repr(float(v)) for k, v in zip(('x1', 'y1', 'x2', 'y2'), b)},
                 image_width='640', image_height='480', yaw_deg=repr(float(y)))
            for b, y in zip(boxes, labels)]
    write_rows_csv(path, ['x1', 'y1', 'x2', 'y2', 'image_width', 'image_height', 'yaw_deg',
                          *cam], rows)
    return str(path)


def _verdicts(tmp_path, capsys, camera, boxes, labels):
    out = tmp_path / 'c.json'
    assert main(['calibration-check', '--csv', _csv(tmp_path / 's.csv', camera, boxes, labels),
                 '--json', str(out)]) == 0
    text = capsys.readouterr().out
    report, = json.loads(out.read_text())
    return {c['name']: c['verdict'] for c in report['checks']}, text


def test_the_true_calibration_is_ok(tmp_path, capsys, truth):
    verdicts, text = _verdicts(tmp_path, capsys, *truth)
    assert set(verdicts.values()) == {'ok'}
    assert 'the given calibration explains the labels' in text


@pytest.mark.parametrize('wrong, name', [('focal', 'focal_scale'), ('offset', 'yaw_offset_deg'),
                                         ('level', 'pitch_deg')])
def test_a_wrong_value_is_named(tmp_path, capsys, truth, wrong, name):
    from dataclasses import replace
    camera, boxes, labels = truth
    if wrong == 'focal':
        camera = replace(camera, fx=camera.fx * 1.08, fy=camera.fy * 1.08)
    elif wrong == 'offset':
        labels = labels + 2.0
    else:
        camera = replace(camera, pitch_deg=0.0)
    verdicts, text = _verdicts(tmp_path, capsys, camera, boxes, labels)
    assert verdicts[name] != 'ok' and 'looks wrong' in text
    assert [n for n, v in verdicts.items() if v != 'ok'] == [name]
