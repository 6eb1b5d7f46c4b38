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
A 90 % interval per prediction: calibrated on held-out residuals, carried by the model file.

Coverage is checked on data the calibration never saw; the width follows the rules that fire.
"""

import json
from pathlib import Path

from fuzzy_yaw_ros.cli import main
from fuzzy_yaw_ros.core import load_model, save_model, SugenoYaw
from fuzzy_yaw_ros.core.uncertainty import calibrate, coverage, out_of_fold_predictions
from fuzzy_yaw_ros.data.csv_io import write_rows_csv
from fuzzy_yaw_ros.errors import ModelFileError
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]


def _noisy(n, seed):
    """Return inputs (c_x, area, aspect) and labels, noise 5x larger on the right half."""
    rng = np.random.default_rng(seed)
    X = np.column_stack([rng.uniform(0.12, 0.88, n), rng.uniform(0.002, 0.02, n),
                         rng.uniform(0.4, 1.2, n)])
    noise = np.where(X[:, 0] > 0.5, 1.0, 0.2) * rng.standard_normal(n)
    return X, 60.0 * (X[:, 0] - 0.5) + noise


def test_held_out_coverage_is_nominal_and_the_width_follows_the_noise():
    X, y = _noisy(3000, 1)
    pred = out_of_fold_predictions(lambda tr, te: SugenoYaw().fit(X[tr], y[tr]).predict(X[te]),
                                   len(y))
    interval = calibrate(X, y - pred)
    model = SugenoYaw().fit(X, y)
    Xt, yt = _noisy(4000, 2)                       # fresh data: never calibrated on
    hw = interval.half_width(Xt)
    cov, width = coverage(yt, model.predict(Xt), hw)
    assert 0.87 <= cov <= 0.93
    assert np.median(hw[Xt[:, 0] > 0.6]) > 2 * np.median(hw[Xt[:, 0] < 0.4])
    # Outside the training range the interval widens.
    far = Xt[:5].copy()
    far[:, 1] = 0.2
    assert (interval.half_width(far) > interval.half_width(Xt[:5])).all()
    for row, h in zip(Xt[:50], hw[:50]):
        assert interval.half_width_one(*row) == pytest.approx(h, rel=1e-12)


def _csv(path, X, y):
    cx, area, ar = X.T
    w, h = np.sqrt(area / ar), np.sqrt(area * ar)
    rows = [{'x1': repr(float(640 * (c - a / 2))), 'y1': repr(float(480 * (0.5 - b / 2))),
             'x2': repr(float(640 * (c + a / 2))), 'y2': repr(float(480 * (0.5 + b / 2))),
             'image_width': '640', 'image_height': '480', 'yaw_deg': repr(float(t))}
            for c, a, b, t in zip(cx, w, h, y)]
    write_rows_csv(path, ['x1', 'y1', 'x2', 'y2', 'image_width', 'image_height', 'yaw_deg'],
                   rows)
    return path


def test_fit_records_the_interval_and_evaluate_and_predict_report_it(tmp_path, capsys):
    X, y = _noisy(1500, 3)
    model_path = tmp_path / 'm.json'
    assert main(['fit', '--csv', str(_csv(tmp_path / 'tr.csv', X, y)), '--model', 'sugeno',
                 '--out', str(model_path)]) == 0
    record = json.loads(model_path.read_text())['uncertainty']
    assert record['nominal'] == 0.9 and len(record['rule_scale']) == 27
    Xt, yt = _noisy(1500, 4)
    assert main(['evaluate', '--csv', str(_csv(tmp_path / 'te.csv', Xt, yt)), '--model',
                 str(model_path), '--json', str(tmp_path / 'e.json')]) == 0
    out = capsys.readouterr().out
    metrics = json.loads((tmp_path / 'e.json').read_text())
    assert 0.87 <= metrics['interval_coverage_90'] <= 0.93
    assert metrics['interval_width_90_deg'] > 0
    assert f"coverage {metrics['interval_coverage_90']:.3f}" in out
    assert main(['predict', '--model', str(model_path), '--box', '400', '200', '440', '240',
                 '--image', '640', '480']) == 0
    captured = capsys.readouterr()
    pred = float(captured.out)
    lo, hi = (float(v) for v in captured.err.split('90% interval ')[1].split(' deg')[0]
              .split(' .. '))
    assert lo < pred < hi and hi - pred == pytest.approx(pred - lo, abs=2e-3)
    loaded = load_model(model_path)
    assert loaded.interval_.quantile_ == record['quantile']
    assert loaded.interval_.rule_scale_.tolist() == record['rule_scale']


def test_older_model_files_load_without_an_interval(tmp_path, capsys):
    X, y = _noisy(500, 5)
    old = tmp_path / 'old.json'
    save_model(SugenoYaw().fit(X, y), old)          # no interval: as files before it
    assert 'uncertainty' not in json.loads(old.read_text())
    assert getattr(load_model(old), 'interval_', None) is None
    assert main(['evaluate', '--csv', str(_csv(tmp_path / 'te.csv', X, y)), '--model', str(old),
                 '--json', str(tmp_path / 'e.json')]) == 0
    assert 'interval_coverage_90' not in json.loads((tmp_path / 'e.json').read_text())


@pytest.mark.parametrize('field, value, message', [
    ('quantile', -1.0, 'non-negative quantile'),
    ('rule_scale', [1.0] * 26, "'uncertainty.rule_scale': expected 27 numbers"),
    ('range', [[0, 1]] * 2, "'uncertainty.range': expected 3x2 numbers"),
    ('n_calibration', 'many', "'uncertainty.n_calibration': expected an integer"),
])
def test_a_bad_uncertainty_record_names_its_field(tmp_path, field, value, message):
    data = json.loads((REPO / 'params' / 'sugeno.json').read_text())
    data['uncertainty'][field] = value
    path = tmp_path / 'bad.json'
    path.write_text(json.dumps(data))
    with pytest.raises(ModelFileError, match=message.replace('(', r'\(')):
        load_model(path)


def test_the_live_pipeline_reports_the_std_and_the_share_of_wide_intervals(monkeypatch):
    from fuzzy_yaw_ros import live
    import fuzzy_yaw_ros.live.pipeline as pipeline_module
    from fuzzy_yaw_ros.core.uncertainty import std_from_half_width

    model = load_model(REPO / 'params' / 'sugeno.json')
    p = live.LivePipeline(model, live.default_settings(image_width=640, image_height=480,
                                                       output_units='deg'))
    box = (300.0, 180.0, 380.0, 300.0)
    assert p.frame([live.Candidate('ugv', 0.9, box)], 1).reason is None
    cx, area, ar = (340 / 640), (80 * 120) / (640 * 480), 120 / 80
    half = model.interval_.half_width_one(cx, area, ar)
    assert p.last_std == pytest.approx(std_from_half_width(half))
    assert 2 * half < 1.1            # (1.05 deg): not wide at a 1.1 deg threshold
    monkeypatch.setattr(pipeline_module, 'WIDE_INTERVAL_DEG', 1.1)
    low = (100.0, 400.0, 300.0, 470.0)           # near the camera, low in the image: wider
    assert p.frame([live.Candidate('ugv', 0.9, low)], 2).reason is None
    values = p.status(0)[2]
    assert values['wide_interval_frames'] == '1' and values['wide_interval_fraction'] == '0.5000'
    assert float(values['yaw_std']) == pytest.approx(p.last_std, rel=1e-5)
    old = SugenoYaw().fit(*_noisy(200, 9))        # no interval: said, not guessed
    q = live.LivePipeline(old, live.default_settings(image_width=640, image_height=480))
    q.frame([live.Candidate('ugv', 0.9, box)], 1)
    assert q.last_std is None
    assert 'unknown' in q.status(0)[2]['yaw_std']


def test_the_narrowest_interval_of_normal_errors_is_4_1_times_their_mae():
    """
    The floor of any calibrated 90 % interval (narrowest_width reads the errors themselves).

    Normal errors: 2 x 1.645 sigma over sqrt(2 / pi) sigma = 4.12 x the MAE whatever one
    width is chosen; two groups of known, different scales bring it down only where the
    groups' spreads differ; errors of one size need only 2 x.
    """
    from fuzzy_yaw_ros.core.uncertainty import difficulty_deciles, narrowest_width
    rng = np.random.default_rng(1)
    e = rng.standard_normal(100_000)
    assert narrowest_width(e) / np.abs(e).mean() == pytest.approx(4.12, abs=0.03)
    assert narrowest_width(np.ones(1000)) == 2.0
    scale = np.where(np.arange(100_000) % 2, 1.0, 0.1)
    mixed = scale * e
    one = narrowest_width(mixed)
    grouped = narrowest_width(mixed, scale > 0.5)
    assert grouped < one - 0.1                      # the groups tell the narrow rows apart
    # No per-group choice of half-widths is narrower (a brute force over both groups' widths).
    a, b = np.sort(np.abs(mixed[scale < 0.5])), np.sort(np.abs(mixed[scale > 0.5]))
    best = min((len(a) * 2 * a[i] + len(b) * 2 * b[j]) / len(mixed)
               for i in range(0, len(a), 250) for j in range(0, len(b), 250)
               if (i + 1 + j + 1) / len(mixed) >= 0.9)
    assert grouped <= best + 1e-12
    deciles = [8, 0, 4, 2, 6, 9, 1, 5, 3, 7]
    assert list(difficulty_deciles([5.0, 1.0, 3.0, 2.0, 4.0] * 2)) == deciles
