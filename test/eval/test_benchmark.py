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
`fuzzy-yaw benchmark`.

The protocol cannot leak, splits and seeds are the paper's, results reproduce, and the report and
figures are really written.
"""

import json
import math
import os
from pathlib import Path
import subprocess
import sys

from fuzzy_yaw_ros.cli import main
from fuzzy_yaw_ros.core.metrics import METRIC_KEYS
from fuzzy_yaw_ros.errors import FuzzyYawError
from fuzzy_yaw_ros.eval import extras
from fuzzy_yaw_ros.eval.baselines import fitted_state
from fuzzy_yaw_ros.eval.benchmark import MODEL_NAMES, parse_models, run_benchmark, summarize
from fuzzy_yaw_ros.eval.protocol import split_indices
import numpy as np
from optional import need
import pytest
from synthetic import synthetic_inputs, write_csv

REPO = Path(__file__).resolve().parents[2]

FAST = ('mamdani', 'sugeno', 'linear', 'ridge')


def states(extras):
    return {name: fitted_state(model) for name, model in extras['fitted'].items()}


def same_state(a, b):
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def test_protocol_cannot_leak_test_rows_into_any_fitted_parameter():
    """
    Perturb every test row (features and labels).

    No fitted parameter of any of the seven models moves. Perturb the train labels: every model
    moves.
    """
    need('sklearn')
    X, y = synthetic_inputs(200, seed=3)
    seed = 11
    train_idx, test_idx = split_indices(len(X), seed)
    base = states(run_benchmark(X, y, seed=seed, splits=1, min_timing_s=0)[1])
    assert set(base) == set(MODEL_NAMES)
    assert all(len(s) > 0 for s in base.values())

    rng = np.random.default_rng(0)
    X_bad, y_bad = X.copy(), y.copy()
    X_bad[test_idx, 0] = rng.uniform(0.0, 1.0, len(test_idx))
    X_bad[test_idx, 1] *= 50.0
    X_bad[test_idx, 2] = rng.uniform(0.1, 9.0, len(test_idx))
    y_bad[test_idx] += 300.0
    perturbed = states(run_benchmark(X_bad, y_bad, seed=seed, splits=1, min_timing_s=0)[1])
    for name in MODEL_NAMES:
        assert same_state(base[name], perturbed[name]), name

    y_train_moved = y.copy()
    y_train_moved[train_idx] += 1.0
    moved = states(run_benchmark(X, y_train_moved, seed=seed, splits=1, min_timing_s=0)[1])
    for name in MODEL_NAMES:
        assert not same_state(base[name], moved[name]), f'{name}: check has no teeth'


@pytest.mark.parametrize('n', [10, 11, 301])
def test_split_sizes_and_recorded_seeds(n):
    X, y = synthetic_inputs(n, seed=1)
    result, extras = run_benchmark(X, y, seed=7, splits=3, models=('sugeno',), min_timing_s=0)
    k = math.floor(0.7 * n + 1e-9)
    assert result['protocol']['split_seeds'] == [7, 8, 9]
    for j, split in enumerate(result['splits']):
        assert split['seed'] == 7 + j
        assert (split['n_train'], split['n_test']) == (k, n - k)
        assert split['models']['sugeno']['n'] == n - k
    rep = extras['index']
    train_idx, test_idx = split_indices(n, 7 + rep)
    assert np.array_equal(extras['train_idx'], train_idx)
    assert np.array_equal(extras['test_idx'], test_idx)
    assert sorted(np.r_[extras['train_idx'], extras['test_idx']].tolist()) == list(range(n))


def test_same_seed_reproduces_every_metric_and_another_seed_does_not():
    need('sklearn')
    X, y = synthetic_inputs(250, seed=2)
    models = ('mamdani', 'sugeno', 'rf', 'mlp', 'svr')

    def metrics(seed):
        result, _ = run_benchmark(X, y, seed=seed, splits=2, models=models, min_timing_s=0)
        return [{m: {k: s['models'][m][k] for k in METRIC_KEYS} for m in models}
                for s in result['splits']], result

    first, result = metrics(5)
    again, _ = metrics(5)
    other, _ = metrics(6)
    assert first == again
    assert first[1] == other[0]          # split 1 of seed 5 is split 0 of seed 6
    assert first[0] != other[0]
    # The summary is mean and std with ddof=1 over the splits.
    maes = [s['models']['sugeno']['mae'] for s in result['splits']]
    assert result['summary']['sugeno']['mae']['mean'] == pytest.approx(np.mean(maes))
    assert result['summary']['sugeno']['mae']['std'] == pytest.approx(np.std(maes, ddof=1))


def test_one_split_has_no_std():
    need('sklearn')
    X, y = synthetic_inputs(60)
    result, _ = run_benchmark(X, y, splits=1, models=('linear',), min_timing_s=0)
    assert summarize(result['splits'], ('linear',))['linear']['mae']['std'] is None


def test_models_option_is_validated_and_ordered():
    assert parse_models('svr, Sugeno,mamdani') == ('mamdani', 'sugeno', 'svr')
    with pytest.raises(FuzzyYawError, match='unknown model.*xgboost'):
        parse_models('sugeno,xgboost')


def test_missing_scikit_learn_names_the_eval_extra(monkeypatch):
    need('matplotlib')
    import builtins
    real_import = builtins.__import__

    def no_sklearn(name, *args, **kwargs):
        if name.split('.')[0] == 'sklearn':
            raise ImportError('No module named sklearn')
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, '__import__', no_sklearn)
    with pytest.raises(FuzzyYawError, match=r'scikit-learn.*pip install \.\[eval\]'):
        extras.require_eval_extra('the benchmark', ('sugeno', 'svr'))
    extras.require_eval_extra('the benchmark', ('mamdani', 'sugeno'))  # ours need no sklearn


@pytest.mark.parametrize('command', [
    ['fly', '--seconds', '1', '--out', 'OUT'],
    ['transfer', 'A.csv', 'B.csv', '--out', 'OUT'],
    ['benchmark', 'A.csv', '--models', 'mamdani,sugeno', '--out', 'OUT'],
])
def test_commands_with_figures_say_one_line_without_matplotlib(command, tmp_path):
    """Run the CLI with matplotlib hidden: one line naming it, non-zero exit, nothing written."""
    code = ('import sys; sys.modules["matplotlib"] = None; from fuzzy_yaw_ros import cli; '
            'sys.exit(cli.main(sys.argv[1:]))')
    out = tmp_path / 'out'
    argv = [str(out) if a == 'OUT' else str(tmp_path / a) if a.endswith('.csv') else a
            for a in command]
    proc = subprocess.run([sys.executable, '-c', code, *argv], capture_output=True, text=True,
                          timeout=120, cwd=tmp_path)
    assert proc.returncode != 0, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and 'matplotlib is not installed' in lines[0], proc.stderr
    assert 'pip install .[eval]' in lines[0] and not out.exists()


def _png_is_real(path, min_w=400, min_h=250):
    import cv2
    img = cv2.imread(str(path))
    assert img is not None, path
    h, w = img.shape[:2]
    assert w >= min_w and h >= min_h, (path, img.shape)
    assert img.std() > 5.0, path
    assert (img < 250).mean() > 0.01, f'{path} is (almost) all white'
    return img


def test_full_benchmark_all_seven_models_writes_report_and_figures(tmp_path, capsys):
    need('sklearn')
    need('matplotlib')
    csv = write_csv(tmp_path / 'samples.csv', n=240, seed=4)
    out = tmp_path / 'bench'
    rc = main(['benchmark', '--csv', str(csv), '--splits', '2', '--seed', '3',
               '--out', str(out), '--min-timing-seconds', '0'])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    # Terminal: a table with every model, and a progress line per split on stderr.
    for label in ('Mamdani', 'Takagi-Sugeno', 'Linear Regression', 'Ridge Regression', 'SVR',
                  'Random Forest', 'Shallow MLP'):
        assert label in captured.out
    assert captured.err.count('split ') == 2 and '(seed 3,' in captured.err

    doc = json.loads((out / 'results.json').read_text())
    assert doc['package_version']
    assert doc['data']['source'] == str(csv) and len(doc['data']['csv_sha256']) == 64
    assert doc['protocol']['split_seeds'] == [3, 4]
    assert doc['protocol']['summary_std_ddof'] == 1
    assert [s['seed'] for s in doc['splits']] == [3, 4]
    for split in doc['splits']:
        assert (split['n_train'], split['n_test']) == (168, 72)
        assert set(split['models']) == set(MODEL_NAMES)
        for m in split['models'].values():
            assert m['infer_ms_per_sample'] > 0 and m['fit_s'] > 0 and m['infer_runs'] >= 3
    assert set(doc['summary']) == set(MODEL_NAMES)
    assert doc['paper']['accuracy']['sugeno']['mae'] == [0.140, 0.003]
    assert len(doc['qualitative']) == 3

    report = (out / 'report.md').read_text()
    assert 'The data differ' in report
    assert '0.140 ± 0.003' in report            # the paper's Sugeno MAE beside ours
    for name in doc['figures'].values():
        assert f']({name})' in report
        _png_is_real(out / name)
    assert set(doc['figures']) == {'mamdani_scatter', 'mamdani_errors', 'sugeno_scatter',
                                   'sugeno_errors', 'memberships', 'qualitative'}
    panel = _png_is_real(out / doc['figures']['qualitative'])
    assert panel.shape[1] == 3 * 560 + 2 * 8
    lines = (out / 'predictions.csv').read_text().splitlines()
    assert len(lines) == 1 + 72 and 'pred_sugeno_deg' in lines[0]
    assert not [p for p in os.listdir(tmp_path) if p.startswith('.bench')]


def test_features_only_csv_and_replacing_a_previous_report(tmp_path):
    need('matplotlib')
    X, y = synthetic_inputs(120, seed=5)
    csv = tmp_path / 'feats.csv'
    csv.write_text('c_x,area,aspect_ratio,yaw_deg\n' + ''.join(
        f'{float(a)!r},{float(b)!r},{float(c)!r},{float(t)!r}\n'
        for (a, b, c), t in zip(X, y)))
    out = tmp_path / 'bench'
    args = ['benchmark', '--csv', str(csv), '--splits', '1', '--models', 'mamdani,sugeno',
            '--out', str(out), '--min-timing-seconds', '0']
    assert main(args) == 0
    first = json.loads((out / 'results.json').read_text())
    assert set(first['summary']) == {'mamdani', 'sugeno'}
    _png_is_real(out / 'fig_qualitative.png')        # boxes rebuilt from the features
    (out / 'stale.txt').write_text('from an older run')
    assert main(args + ['--seed', '9']) == 0
    assert json.loads((out / 'results.json').read_text())['protocol']['seed'] == 9
    assert not (out / 'stale.txt').exists()
    assert sorted(os.listdir(tmp_path)) == ['bench', 'feats.csv']


def test_failure_leaves_no_half_report(tmp_path, monkeypatch, capsys):
    need('matplotlib')
    csv = write_csv(tmp_path / 'samples.csv', n=80)
    out = tmp_path / 'bench'
    from fuzzy_yaw_ros.eval import figures

    def broken(*args, **kwargs):
        raise FuzzyYawError('figure failed on purpose')

    monkeypatch.setattr(figures, 'make_figures', broken)
    rc = main(['benchmark', '--csv', str(csv), '--models', 'sugeno', '--splits', '1',
               '--out', str(out), '--min-timing-seconds', '0'])
    assert rc == 2 and 'figure failed on purpose' in capsys.readouterr().err
    assert sorted(os.listdir(tmp_path)) == ['samples.csv']


def test_bad_input_and_foreign_out_dir_exit_2_and_touch_nothing(tmp_path, capsys):
    need('sklearn')
    need('matplotlib')
    bad = tmp_path / 'bad.csv'
    bad.write_text('c_x,area,aspect_ratio,yaw_deg\n0.5,0.01,1.0,2.0\n0.4,nan,1.0,1.0\n')
    out = tmp_path / 'bench'
    assert main(['benchmark', '--csv', str(bad), '--out', str(out)]) == 2
    assert 'line 3, column area' in capsys.readouterr().err
    assert not out.exists()

    csv = write_csv(tmp_path / 'samples.csv', n=60)
    mine = tmp_path / 'mine'
    mine.mkdir()
    (mine / 'notes.txt').write_text('keep me')
    assert main(['benchmark', '--csv', str(csv), '--out', str(mine)]) == 2
    assert 'not a benchmark output' in capsys.readouterr().err
    assert os.listdir(mine) == ['notes.txt']

    assert main(['benchmark', '--csv', str(csv), '--models', 'lasso', '--out', str(out)]) == 2
    assert 'unknown model(s) lasso' in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:  # refused by the parser, before anything is read
        main(['benchmark', '--csv', str(csv), '--splits', '0', '--out', str(out)])
    assert info.value.code == 2 and '--splits' in capsys.readouterr().err
    assert not out.exists()
