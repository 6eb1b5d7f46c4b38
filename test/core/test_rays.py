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
Boxes whose rays have no level-frame bearing are dropped and counted, never a whole-run abort.

Beyond nadir, behind the camera, folded by the lens: per reason, in fit, evaluate, transfer
and the live pipeline; the message names the geometry.
"""

import json
import math
from pathlib import Path

from fuzzy_yaw_ros import live
from fuzzy_yaw_ros.cli import main
from fuzzy_yaw_ros.core import load_model
from fuzzy_yaw_ros.core.camera import (BEHIND_CAMERA, BEYOND_NADIR, camera_features,
                                       camera_features_checked, CameraModel)
from fuzzy_yaw_ros.core.camera_one import camera_features_one
from fuzzy_yaw_ros.data.cameras import camera_row_fields, usable_camera_samples
from fuzzy_yaw_ros.data.csv_io import read_samples_csv, write_rows_csv
from fuzzy_yaw_ros.errors import InputError
from fuzzy_yaw_ros.eval.transfer import run_transfer
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
# A 1280x800, 120 deg barrel lens pitched down 40 deg: the bottom rows look past nadir.
F120 = 640 / math.tan(math.radians(60))
STEEP = CameraModel(1280, 800, F120, F120, 640, 400, (-0.1, 0.01, 0, 0, 0), 'plumb_bob', 40)
NADIR_BOX = (600.0, 700.0, 700.0, 799.0)
# An equidistant lens whose model stops being monotonic: OpenCV maps the outer ring behind.
FOLDING_FISHEYE = CameraModel(640, 480, 200, 200, 320, 240, (-0.3, 0, 0, 0), 'equidistant', 0)
BEHIND_BOX = (560.0, 230.0, 600.0, 250.0)


def test_each_reason_is_named_and_the_message_says_the_geometry():
    F, reasons = camera_features_checked(np.array([NADIR_BOX, (600, 300, 700, 400)]), STEEP)
    assert list(reasons) == [BEYOND_NADIR, '']
    assert np.isnan(F[0]).all() and np.isfinite(F[1]).all()
    with pytest.raises(InputError) as err:
        camera_features(np.array([NADIR_BOX]), STEEP)
    assert err.value.reason == BEYOND_NADIR
    text = str(err.value)
    assert 'beyond straight down (nadir' in text and 'horizon plane' not in text
    _, reasons = camera_features_checked(np.array([BEHIND_BOX]), FOLDING_FISHEYE)
    assert list(reasons) == [BEHIND_CAMERA]


@pytest.mark.parametrize('camera', [STEEP, FOLDING_FISHEYE])
def test_the_live_one_box_path_gives_the_batch_reason(camera):
    rng = np.random.default_rng(3)
    x1 = rng.uniform(0, camera.width - 40, 400)
    y1 = rng.uniform(0, camera.height - 40, 400)
    boxes = np.column_stack([x1, y1, x1 + rng.uniform(5, 40, 400), y1 + rng.uniform(5, 40, 400)])
    F, reasons = camera_features_checked(boxes, camera)
    assert (reasons != '').any() and (reasons == '').any()
    for box, f, reason in zip(boxes, F, reasons):
        if reason:
            with pytest.raises(InputError) as err:
                camera_features_one(*box, camera)
            assert err.value.reason == reason
        else:
            assert camera_features_one(*box, camera) == pytest.approx(tuple(f), abs=1e-9)


def _steep_csv(path, n=300, bad=7, seed=0):
    """Write a CSV of STEEP boxes (labels: the pinhole bearing), `bad` of them past nadir."""
    rng = np.random.default_rng(seed)
    x1 = rng.uniform(50, 1100, n)
    y1 = rng.uniform(150, 500, n)
    boxes = np.column_stack([x1, y1, x1 + rng.uniform(40, 120, n), y1 + rng.uniform(30, 90, n)])
    boxes[:bad] = NADIR_BOX
    bearing = np.full(n, np.nan)
    F, _ = camera_features_checked(boxes, STEEP)
    bearing[bad:] = F[bad:, 0] + rng.normal(0, 0.2, n - bad)
    bearing[:bad] = 0.0
    cam = camera_row_fields(STEEP)
    rows = [dict(cam, **{k: repr(float(v)) for k, v in zip(('x1', 'y1', 'x2', 'y2'), b)},
                 image_width='1280', image_height='800', yaw_deg=repr(float(y)))
            for b, y in zip(boxes, bearing)]
    write_rows_csv(path, ['x1', 'y1', 'x2', 'y2', 'image_width', 'image_height', 'yaw_deg',
                          *cam], rows)
    return path


def test_fit_and_evaluate_drop_and_count_instead_of_aborting(tmp_path, capsys):
    csv_path = _steep_csv(tmp_path / 'steep.csv')
    model = tmp_path / 'm.json'
    assert main(['fit', '--csv', str(csv_path), '--model', 'sugeno', '--features', 'camera',
                 '--out', str(model)]) == 0
    err = capsys.readouterr().err
    assert 'dropped 7 of 300 boxes without a level-frame bearing: beyond_nadir 7' in err
    prov = json.loads(model.read_text())['provenance']
    assert prov['dropped_no_bearing'] == {BEYOND_NADIR: 7} and prov['n_samples'] == 293
    assert main(['evaluate', '--csv', str(csv_path), '--model', str(model),
                 '--json', str(tmp_path / 'e.json')]) == 0
    assert 'beyond_nadir 7' in capsys.readouterr().err
    metrics = json.loads((tmp_path / 'e.json').read_text())
    assert metrics['n'] == 293 and metrics['dropped_no_bearing'] == {BEYOND_NADIR: 7}


def test_only_boxes_without_a_bearing_is_one_clear_error(tmp_path, capsys):
    csv_path = _steep_csv(tmp_path / 'steep.csv', n=5, bad=5)
    assert main(['fit', '--csv', str(csv_path), '--model', 'sugeno', '--features', 'camera',
                 '--out', str(tmp_path / 'm.json')]) != 0
    err = capsys.readouterr().err
    assert 'no box has a level-frame bearing' in err and 'beyond_nadir 5' in err
    assert not (tmp_path / 'm.json').exists()


def test_transfer_drops_per_session_and_reports_it(tmp_path):
    a = read_samples_csv(_steep_csv(tmp_path / 'a.csv', seed=1))
    b = read_samples_csv(_steep_csv(tmp_path / 'b.csv', bad=0, seed=2))
    res = run_transfer([('a', a), ('b', b)], models=('camera', 'pinhole'))
    assert [s['dropped_no_bearing'] for s in res['sessions']] == [{BEYOND_NADIR: 7}, {}]
    assert [s['n_samples'] for s in res['sessions']] == [293, 300]
    assert all(math.isfinite(v) for row in res['mae_deg']['camera'] for v in row)
    kept, F, counts = usable_camera_samples(a)
    assert len(kept) == len(F) == 293 and counts == {BEYOND_NADIR: 7}


def test_the_live_pipeline_counts_rays_past_nadir_and_keeps_going():
    model = load_model(REPO / 'params' / 'sugeno_camera.json')
    p = live.LivePipeline(model, live.default_settings(image_width=1280, image_height=800,
                                                       camera_pitch_deg=40.0,
                                                       camera_mount='parameter'))
    p.camera_info(1280, 800, STEEP.K.ravel().tolist(), STEEP.d, 'plumb_bob')
    assert p.frame([live.Candidate('ugv', 0.9, NADIR_BOX)], 1).value is None
    assert p.counters.rejected[BEYOND_NADIR] == 1
    ok = p.frame([live.Candidate('ugv', 0.9, (600.0, 300.0, 700.0, 400.0))], 2)
    assert ok.reason is None and math.isfinite(ok.value)


def test_benchmark_with_the_pinhole_drops_and_counts_instead_of_aborting(tmp_path, capsys):
    csv_path = _steep_csv(tmp_path / 'steep.csv')
    out = tmp_path / 'bench'
    assert main(['benchmark', '--csv', str(csv_path), '--models', 'sugeno,pinhole',
                 '--splits', '1', '--out', str(out)]) == 0
    assert 'dropped 7 of 300 boxes without a level-frame bearing: beyond_nadir 7' in \
        capsys.readouterr().err
    results = json.loads((out / 'results.json').read_text())
    assert results['data']['dropped_no_bearing'] == {BEYOND_NADIR: 7}
    assert results['data']['n_samples'] == 293
