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
Inputs outside the training range: one definition for fit, evaluate, predict and the node.

The training set's own fraction is recorded at fit time, so a user can tell what is normal
(about a quarter, since the box is q05..q95 of each input); older files say it is unknown.
"""

import json
from pathlib import Path

from fuzzy_yaw_ros import cli, live
from fuzzy_yaw_ros.core import box_features, load_model, MamdaniYaw, model_inputs, save_model
from fuzzy_yaw_ros.core import SugenoYaw
from fuzzy_yaw_ros.core.camera import camera_features, CameraModel
from fuzzy_yaw_ros.core.camera_sugeno import CameraSugenoYaw
from fuzzy_yaw_ros.core.training_range import outside_box, outside_rows
from fuzzy_yaw_ros.data.csv_io import read_samples_csv
from fuzzy_yaw_ros.errors import ModelFileError
import numpy as np
import pytest
from synthetic import synthetic_boxes, synthetic_inputs, write_csv

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope='module')
def data():
    return synthetic_inputs(1000, seed=5)


def _brute_outside(X, box):
    """Spell the definition out: any input below its q05 or above its q95."""
    return np.array([any(not lo <= v <= hi for v, (lo, hi) in zip(row, box)) for row in X])


@pytest.mark.parametrize('cls', [SugenoYaw, MamdaniYaw])
def test_fit_records_the_share_of_its_own_rows_outside_its_box(cls, data):
    X, y = data
    model = cls().fit(X, y)
    box = model.training_box()
    expected = _brute_outside(X, box)
    assert np.array_equal(outside_rows(model, X), expected)
    assert model.train_out_of_range_fraction_ == expected.mean()
    # q05..q95 of three inputs: between 10 % (all outliers in the same rows) and 30 %.
    assert 0.10 <= model.train_out_of_range_fraction_ <= 0.30


def test_a_camera_model_bounds_bearing_area_and_aspect_ratio(tmp_path):
    boxes, yaw = synthetic_boxes(600, seed=9)
    camera = CameraModel(640, 480, 500.0, 500.0, 320.0, 240.0, (), 'plumb_bob', 20.0)
    F = camera_features(boxes, camera)
    model = CameraSugenoYaw().fit(F, yaw)
    expected = _brute_outside(F[:, [0, 2, 3]], model.training_box())
    assert model.train_out_of_range_fraction_ == expected.mean() > 0
    # The elevation and border flag are no inputs of the box: moving them changes nothing.
    moved = F.copy()
    moved[:, 1] += 100.0
    moved[:, 4] = 1.0 - moved[:, 4]
    assert np.array_equal(outside_rows(model, moved), expected)
    path = tmp_path / 'camera.json'
    save_model(model, path)
    assert load_model(path).train_out_of_range_fraction_ == model.train_out_of_range_fraction_


def test_the_node_counts_exactly_the_rows_evaluate_counts(model_files):
    model = load_model(model_files['sugeno'])
    boxes, _ = synthetic_boxes(300, seed=3)
    boxes = np.vstack([boxes, [[0.0, 0.0, 600.0, 30.0], [1.0, 1.0, 639.0, 479.0]]])
    pipeline = live.LivePipeline(model, live.default_settings(image_width=640,
                                                              image_height=480))
    for i, box in enumerate(boxes):
        pipeline.frame([live.Candidate('ugv', 0.9, tuple(map(float, box)))], (i + 1) * 10**8)
    X = model_inputs(box_features(boxes, 640, 480))
    expected = outside_rows(model, X)
    assert pipeline.counters.accepted == len(boxes)
    assert pipeline.counters.out_of_range == int(expected.sum()) > 0
    _, _, values = pipeline.status(1)
    assert values['out_of_training_range'] == str(int(expected.sum()))
    assert values['out_of_training_range_fraction_train'] == \
        f'{model.train_out_of_range_fraction_:.4f}'


def test_outside_box_is_inclusive_at_the_bounds():
    box = np.array([[0.0, 1.0], [2.0, 3.0], [4.0, 5.0]])
    X = np.array([[0.0, 3.0, 4.0], [1.0, 2.0, 5.0], [-1e-12, 2.5, 4.5], [0.5, 2.5, 5.0 + 1e-9]])
    assert outside_box(X, box).tolist() == [False, False, True, True]


def test_a_file_without_the_fraction_loads_and_says_it_is_unknown(data, tmp_path, model_files):
    X, y = data
    path = tmp_path / 'old.json'
    save_model(SugenoYaw().fit(X, y), path)
    d = json.loads(path.read_text())
    assert 0 < d.pop('train_out_of_range_fraction') < 1
    path.write_text(json.dumps(d))
    old = load_model(path)
    assert old.train_out_of_range_fraction_ is None
    again = tmp_path / 'again.json'
    save_model(old, again)                    # still unknown: nothing made up
    assert 'train_out_of_range_fraction' not in json.loads(again.read_text())
    pipeline = live.LivePipeline(old, live.default_settings(image_width=640, image_height=480))
    assert pipeline.status(0)[2]['out_of_training_range_fraction_train'] == 'unknown'


@pytest.mark.parametrize('value, needle', [
    (1.5, 'expected a fraction in \\[0, 1\\], got 1.5'), (-0.1, 'expected a fraction'),
    ('0.25', 'expected a finite number')])
def test_a_bad_fraction_is_refused_naming_the_field(data, tmp_path, value, needle):
    X, y = data
    path = tmp_path / 'm.json'
    save_model(MamdaniYaw().fit(X, y), path)
    d = json.loads(path.read_text())
    d['train_out_of_range_fraction'] = value
    path.write_text(json.dumps(d))
    with pytest.raises(ModelFileError, match=f"'train_out_of_range_fraction': {needle}"):
        load_model(path)


def test_evaluate_prints_the_share_outside_beside_the_training_share(tmp_path, capsys):
    train, test = tmp_path / 'train.csv', tmp_path / 'test.csv'
    write_csv(train, n=600, seed=1)
    write_csv(test, n=400, seed=2, width=1280, height=960)   # a larger image: smaller boxes
    model = tmp_path / 'm.json'
    assert cli.main(['fit', '--csv', str(train), '--model', 'sugeno', '--out', str(model)]) == 0
    fitted = load_model(model)
    capsys.readouterr()
    shares = []
    for csv, n in ((train, 600), (test, 400)):
        assert cli.main(['evaluate', '--csv', str(csv), '--model', str(model)]) == 0
        line = capsys.readouterr().out.splitlines()[-1]
        k = int(outside_rows(fitted, read_samples_csv(csv).X).sum())
        shares.append(k / n)
        assert line == (f'outside the training range: {k} of {n} rows ({k / n:.1%}) have an '
                        'input outside the training box; the training set itself has '
                        f'{fitted.train_out_of_range_fraction_:.1%} outside (its box is q05..q95 '
                        'per input)')
    assert shares[0] == fitted.train_out_of_range_fraction_ < 0.3 < 0.6 < shares[1]


def test_evaluate_and_predict_with_an_older_model_file(tmp_path, capsys):
    csv = tmp_path / 's.csv'
    write_csv(csv, n=300, seed=3)
    model = tmp_path / 'm.json'
    assert cli.main(['fit', '--csv', str(csv), '--model', 'mamdani', '--out', str(model)]) == 0
    d = json.loads(model.read_text())
    del d['train_out_of_range_fraction']
    model.write_text(json.dumps(d))
    capsys.readouterr()
    assert cli.main(['evaluate', '--csv', str(csv), '--model', str(model)]) == 0
    assert capsys.readouterr().out.splitlines()[-1].endswith(
        "the training set's own fraction is unknown (the model file predates it: refit to "
        'record it)')
    assert cli.main(['predict', '--model', str(model), '--box', '0', '0', '600', '30',
                     '--image', '640', '480']) == 0
    out, err = capsys.readouterr()
    assert len(out.splitlines()) == 1 and np.isfinite(float(out))
    assert err.startswith('note: outside the training range: ') and 'unknown' in err


def test_predict_says_which_input_is_outside_and_nothing_inside(capsys):
    shipped = REPO / 'params' / 'sugeno.json'
    fraction = load_model(shipped).train_out_of_range_fraction_
    assert 0.2 < fraction < 0.3     # q05..q95 of three inputs: about a quarter is normal
    assert cli.main(['predict', '--model', str(shipped), '--box', '300', '200', '360', '260',
                     '--image', '640', '480']) == 0
    err = capsys.readouterr().err                      # only the interval (docs/camera.md)
    assert err.startswith('note: 90% interval ') and len(err.splitlines()) == 1
    assert cli.main(['predict', '--model', str(shipped), '--box', '0', '0', '600', '30',
                     '--image', '640', '480']) == 0
    out, err = capsys.readouterr()
    assert len(out.splitlines()) == 1                 # stdout stays one number
    outside, interval = err.splitlines()
    assert outside == ('note: outside the training range: aspect_ratio 0.05 not in [0.593346, '
                       '1.06355]; the training set itself has '
                       f'{fraction:.1%} outside (its box is q05..q95 per input)')
    assert interval.startswith('note: 90% interval ')


def test_shipped_models_record_their_training_fraction():
    for name in ('sugeno', 'mamdani', 'sugeno_camera'):
        model = load_model(REPO / 'params' / f'{name}.json')
        assert 0.2 < model.train_out_of_range_fraction_ < 0.35, name
