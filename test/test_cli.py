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

"""The fuzzy-yaw command line on CSV data: results, files and clear errors."""

import csv
import json
from pathlib import Path
import subprocess
import sys

from fuzzy_yaw_ros.cli import main
from fuzzy_yaw_ros.core import box_features, compute_metrics, load_model, model_inputs
import numpy as np
import pytest
from synthetic import write_csv


@pytest.fixture
def samples(tmp_path):
    return write_csv(tmp_path / 'all.csv', n=700, seed=8)


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_provenance_records_the_command_but_not_where_it_wrote(capsys, tmp_path, samples):
    for out_option in (['--out', str(tmp_path / 'a b.json')], [f'--out={tmp_path}/c.json']):
        rc, _, _ = run(capsys, 'fit', '--csv', samples, '--model', 'sugeno', *out_option,
                       '--label-mode', 'relative')
        assert rc == 0
        path = out_option[-1].split('=', 1)[-1]
        assert load_model(path).provenance['command'] == (
            f'fuzzy-yaw fit --csv {samples} --model sugeno --label-mode relative')


def test_split_fit_evaluate_predict_explain(capsys, tmp_path, samples):
    tr, te = tmp_path / 'train.csv', tmp_path / 'test.csv'
    rc, out, _ = run(capsys, 'split', '--csv', samples, '--seed', 3, '--train', tr, '--test', te)
    assert rc == 0 and '490 train' in out and '210 test' in out
    with open(tr) as f:
        assert sum(1 for _ in f) == 491
    for kind in ('sugeno', 'mamdani'):
        model_path = tmp_path / f'{kind}.json'
        rc, out, _ = run(capsys, 'fit', '--csv', tr, '--model', kind, '--out', model_path)
        assert rc == 0 and f'fitted {kind} on 490 samples' in out
        model = load_model(model_path)
        assert model.provenance['n_samples'] == 490 and model.provenance['source_sha256']

        pred_csv, metrics_json = tmp_path / f'{kind}_pred.csv', tmp_path / f'{kind}_m.json'
        rc, out, _ = run(capsys, 'evaluate', '--csv', te, '--model', model_path,
                         '--predictions', pred_csv, '--json', metrics_json)
        assert rc == 0 and 'MAE' in out
        with open(te) as f:
            rows_in = list(csv.DictReader(f))
        with open(pred_csv) as f:
            rows_out = list(csv.DictReader(f))
        assert len(rows_out) == len(rows_in)
        for a, b in zip(rows_in, rows_out):
            assert {k: b[k] for k in a} == a          # input rows repeated, in order
        pred = np.array([float(r['yaw_pred_deg']) for r in rows_out])
        boxes = np.array([[float(r[k]) for k in ('x1', 'y1', 'x2', 'y2')] for r in rows_in])
        X = model_inputs(box_features(boxes, 640, 480))
        assert np.array_equal(pred, model.predict(X))
        metrics = json.loads(metrics_json.read_text())
        assert set(metrics) == {'mae', 'rmse', 'maxae', 'acc_1', 'acc_3', 'acc_5',
                                'side_consistency', 'n', 'interval_coverage_90',
                                'interval_width_90_deg'}
        y = np.array([float(r['yaw_deg']) for r in rows_in])
        interval = {k: metrics.pop(k) for k in ('interval_coverage_90', 'interval_width_90_deg')}
        assert metrics == compute_metrics(y, pred, X[:, 0], model.train_cx_median_)
        assert 0.0 < interval['interval_width_90_deg'] and 0.5 < interval['interval_coverage_90']

        rc, out, _ = run(capsys, 'predict', '--model', model_path, '--box', 400, 200, 480, 260,
                         '--image', 640, 480)
        x = model_inputs(box_features([[400, 200, 480, 260]], 640, 480))[0]
        assert rc == 0 and float(out) == model.predict_one(*map(float, x))

    rc, out, _ = run(capsys, 'explain', tmp_path / 'mamdani.json', '--box', 10, 200, 60, 260,
                     '--image', 640, 480)
    assert rc == 0
    assert 'IF c_x is Left AND area is Near AND aspect_ratio is Tall THEN yaw is SharpLeft' in out
    assert 'firing strengths' in out and 'R01' in out
    rc, out, _ = run(capsys, 'explain', tmp_path / 'sugeno.json')
    assert rc == 0 and 'THEN yaw = ' in out and 'q05=' in out


def test_sugeno_on_held_out_data_is_accurate(capsys, tmp_path, samples):
    tr, te = tmp_path / 'tr.csv', tmp_path / 'te.csv'
    run(capsys, 'split', '--csv', samples, '--seed', 0, '--train', tr, '--test', te)
    run(capsys, 'fit', '--csv', tr, '--model', 'sugeno', '--out', tmp_path / 's.json')
    run(capsys, 'evaluate', '--csv', te, '--model', tmp_path / 's.json', '--json',
        tmp_path / 'm.json')
    m = json.loads((tmp_path / 'm.json').read_text())
    assert m['mae'] < 1.0 and m['n'] == 210


def _bad_csv(tmp_path, header, rows):
    path = tmp_path / 'bad.csv'
    path.write_text(header + '\n' + '\n'.join(rows) + '\n')
    return path


GOOD = '0,100,100,200,180,640,480,3.5'
HEADER = 'stamp,x1,y1,x2,y2,image_width,image_height,yaw_deg'


@pytest.mark.parametrize('header,rows,needle', [
    ('stamp,x1,y1,x2,image_width,image_height,yaw_deg', ['0,1,2,3,640,480,1'], 'missing column'),
    ('x1,y1,x2,y2,image_width,image_height', ['1,2,30,40,640,480'], 'missing column: yaw_deg'),
    (HEADER, [GOOD, '0,100,nan,200,180,640,480,1'], 'line 3, column y1: non-finite'),
    (HEADER, [GOOD, GOOD, '0,100,100,90,180,640,480,1'], 'line 4, column x2: degenerate box'),
    (HEADER, [GOOD, '0,100,100,200,180,640,480,abc'], 'line 3, column yaw_deg: not a number'),
    (HEADER, [GOOD, '0,100,100,200,180,640,480,'], 'line 3, column yaw_deg: empty'),
    ('c_x,area,aspect_ratio,yaw_deg', ['0.5,0.0,1,1'], 'line 2, column area: must be positive'),
    (HEADER, [], 'no data rows'),
])
def test_bad_csv_is_one_clear_line_and_no_output(capsys, tmp_path, header, rows, needle):
    path = _bad_csv(tmp_path, header, rows)
    out_model = tmp_path / 'model.json'
    rc, out, err = run(capsys, 'fit', '--csv', path, '--model', 'sugeno', '--out', out_model)
    assert rc == 2
    assert needle in err and str(path) in err
    assert err.count('\n') == 1
    assert not out_model.exists()


def test_bad_model_file_and_no_outputs(capsys, tmp_path, samples):
    model = tmp_path / 'm.json'
    model.write_text('{"format": "fuzzy_yaw_ros/model"')
    pred, metrics = tmp_path / 'p.csv', tmp_path / 'm.json.out'
    rc, _, err = run(capsys, 'evaluate', '--csv', samples, '--model', model,
                     '--predictions', pred, '--json', metrics)
    assert rc == 2 and 'not valid JSON' in err and str(model) in err and err.count('\n') == 1
    assert not pred.exists() and not metrics.exists()
    rc, _, err = run(capsys, 'predict', '--model', tmp_path / 'absent.json', '--box', 1, 2, 3, 4,
                     '--image', 640, 480)
    assert rc == 2 and 'cannot read model file' in err


def test_degenerate_box_on_predict(capsys, tmp_path, samples):
    run(capsys, 'fit', '--csv', samples, '--model', 'sugeno', '--out', tmp_path / 's.json')
    rc, out, err = run(capsys, 'predict', '--model', tmp_path / 's.json', '--box', 50, 10, 40, 20,
                       '--image', 640, 480)
    assert rc == 2 and 'x2 <= x1' in err and out == ''


def test_feature_only_csv_is_accepted(capsys, tmp_path):
    path = tmp_path / 'feat.csv'
    rng = np.random.default_rng(0)
    with open(path, 'w') as f:
        f.write('c_x,area,aspect_ratio,yaw_deg\n')
        for _ in range(100):
            cx = rng.uniform(0.1, 0.9)
            f.write(f'{cx},{rng.uniform(0.01, 0.1)},{rng.uniform(0.5, 1.5)},{(cx - 0.5) * 50}\n')
    rc, out, _ = run(capsys, 'fit', '--csv', path, '--model', 'mamdani', '--out',
                     tmp_path / 'm.json')
    assert rc == 0


def test_console_script_and_help():
    for args in (['--help'], ['fit', '--help'], ['evaluate', '--help'], ['split', '--help'],
                 ['predict', '--help'], ['explain', '--help']):
        res = subprocess.run([sys.executable, '-m', 'fuzzy_yaw_ros.cli', *args],
                             capture_output=True, text=True, timeout=60)
        assert res.returncode == 0 and 'usage: fuzzy-yaw' in res.stdout
    assert 'positive = target to the right' in subprocess.run(
        [sys.executable, '-m', 'fuzzy_yaw_ros.cli', '--help'], capture_output=True,
        text=True, timeout=60).stdout


# ---------------------------------------------------------------- paths and options

@pytest.fixture
def bag(tmp_path):
    out = tmp_path / 'sim'
    assert main(['simulate', '--out', str(out), '--seconds', '2', '--seed', '4']) == 0
    return out


@pytest.mark.parametrize('argv, needle', [
    (['split', '--csv', '{all}', '--seed', '0', '--train', '{all}', '--test', '{d}/t.csv'],
     '--train {all} is the input --csv'),
    (['split', '--csv', '{all}', '--seed', '0', '--train', '{d}/a.csv', '--test', '{d}/a.csv'],
     '--train and --test are the same file'),
    (['fit', '--csv', '{all}', '--model', 'sugeno', '--out', '{all}'],
     '--out {all} is the input --csv'),
    (['evaluate', '--csv', '{all}', '--model', '{d}/m.json', '--predictions', '{d}/m.json'],
     '--predictions {d}/m.json is the input --model'),
    (['evaluate', '--csv', '{all}', '--model', '{d}/m.json', '--predictions', '{d}/p.csv',
      '--json', '{d}/p.csv'], '--predictions and --json are the same file'),
    (['benchmark', '--csv', '{all}', '--out', '{d}'], 'contains the input --csv'),
])
def test_an_output_never_overwrites_an_input_or_another_output(capsys, tmp_path, samples, argv,
                                                               needle):
    assert main(['fit', '--csv', str(samples), '--model', 'sugeno',
                 '--out', str(tmp_path / 'm.json')]) == 0
    before = {p: p.read_bytes() for p in tmp_path.iterdir()}
    fill = {'all': samples, 'd': tmp_path}
    rc, out, err = run(capsys, *[a.format(**fill) for a in argv])
    assert rc == 2 and err.count('\n') == 1 and needle.format(**fill) in err, err
    assert {p: p.read_bytes() for p in tmp_path.iterdir()} == before  # nothing new, nothing lost


def test_an_output_inside_an_input_recording_is_refused(capsys, bag):
    meta = bag / 'metadata.yaml'
    before = meta.read_bytes()
    rc, _, err = run(capsys, 'extract', bag, '--out', meta)
    assert rc == 2 and f'is inside the input BAG {bag}' in err
    assert meta.read_bytes() == before


def test_a_missing_output_directory_is_reported_before_reading(capsys, tmp_path, bag,
                                                               monkeypatch):
    from fuzzy_yaw_ros.cli import data
    read = []
    monkeypatch.setattr(data, 'load_recordings', lambda *a, **k: read.append(a))
    out = tmp_path / 'no_such_dir' / 's.csv'
    rc, _, err = run(capsys, 'extract', bag, '--out', out)
    assert rc == 2 and err.count('\n') == 1 and not read
    assert f'--out {out}: directory {out.parent} does not exist' in err
    assert '.tmp' not in err


def test_atomic_write_names_the_final_path_not_its_temporary_file(tmp_path):
    from fuzzy_yaw_ros.atomic import atomic_write_text
    target = tmp_path / 'absent' / 'x.txt'
    with pytest.raises(FileNotFoundError) as info:
        atomic_write_text(target, 'x')
    assert info.value.filename == str(target)


def test_evaluate_writes_both_outputs_or_none(capsys, tmp_path, samples, monkeypatch):
    import errno

    from fuzzy_yaw_ros.cli import app as cli
    model, pred, metrics = tmp_path / 'm.json', tmp_path / 'p.csv', tmp_path / 'm.out.json'
    assert main(['fit', '--csv', str(samples), '--model', 'sugeno', '--out', str(model)]) == 0

    def disk_full(path, text):
        raise OSError(errno.ENOSPC, 'No space left on device', str(path))
    monkeypatch.setattr(cli, 'atomic_write_text', disk_full)  # --json fails after --predictions
    rc, _, err = run(capsys, 'evaluate', '--csv', samples, '--model', model,
                     '--predictions', pred, '--json', metrics)
    assert rc == 2 and 'No space left on device' in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ['all.csv', 'm.json']  # no temp file
    monkeypatch.undo()
    rc, _, _ = run(capsys, 'evaluate', '--csv', samples, '--model', model,
                   '--predictions', pred, '--json', metrics)
    assert rc == 0 and pred.exists() and metrics.exists()


@pytest.mark.parametrize('argv, needle', [
    (['split', '--csv', 'a.csv', '--seed', '0', '--train-frac', '1.5', '--train', 'b', '--test',
      'c'], 'argument --train-frac: must be strictly between 0 and 1, got 1.5'),
    (['split', '--csv', 'a.csv', '--seed', '-1', '--train', 'b', '--test', 'c'],
     'argument --seed: must be an integer >= 0'),
    (['predict', '--model', 'm', '--box', '1', '2', '3', 'nan', '--image', '640', '480'],
     'argument --box: must be a finite number'),
    (['predict', '--model', 'm', '--box', '1', '2', '3', '4', '--image', '0', '480'],
     'argument --image: must be > 0'),
    (['extract', 'bag', '--out', 'x.csv', '--max-gap', '-0.1'], 'argument --max-gap: must be > 0'),
    (['extract', 'bag', '--out', 'x.csv', '--min-score', '2'], 'argument --min-score: must be in'),
    (['extract', 'bag', '--out', 'x.csv', '--image-size', '640', 'inf'], 'argument --image-size'),
    (['benchmark', '--csv', 'a.csv', '--splits', '0'], 'argument --splits: must be an integer'),
    (['benchmark', '--csv', 'a.csv', '--min-timing-seconds', '-1'], '--min-timing-seconds'),
    (['replay', 'bag', '--rate', '-2'], 'argument --rate: must be >= 0'),
    (['replay', 'bag', '--rate', 'nan'], 'argument --rate: must be a finite number'),
    (['simulate', '--out', 'x', '--seed', '-5'], 'argument --seed: must be an integer >= 0'),
])
def test_numeric_options_are_checked_by_the_parser(capsys, argv, needle):
    with pytest.raises(SystemExit) as info:
        main(argv)
    err = capsys.readouterr().err
    assert info.value.code == 2 and err.count('\n') == 1 and needle in err, err
    assert err.startswith(f'fuzzy-yaw {argv[0]}: error: ')


def test_extract_lists_only_the_options_it_takes(capsys):
    for command, has_csv in (('extract', False), ('fit', True), ('evaluate', True)):
        with pytest.raises(SystemExit):
            main([command, '--help'])
        assert ('--csv SAMPLES.csv' in capsys.readouterr().out) == has_csv, command
    with pytest.raises(SystemExit) as info:
        main(['extract', '--csv', 's.csv', '--out', 'x.csv'])
    assert info.value.code == 2 and capsys.readouterr().err.count('\n') == 1


def test_a_closed_pipe_ends_quietly():
    """`fuzzy-yaw info BAG | head -1`: the reader goes away before the output is written."""
    from bagkit import REAL_BAGS
    proc = subprocess.Popen([sys.executable, '-m', 'fuzzy_yaw_ros', 'info',
                             str(REAL_BAGS / 'mcap_cdr_test')], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    proc.stdout.close()
    err = proc.stderr.read()
    assert proc.wait(timeout=60) == 141 and err == '', err  # 128 + SIGPIPE, like head's writers


# ---------------------------------------------------------------- the paper's label mode

def test_a_paper_label_model_states_its_sign_and_evaluate_holds_to_it(capsys, tmp_path, bag):
    """
    Check that --label-mode paper labels (positive-LEFT) are said and honoured.

    The model file, evaluate, predict and explain say so, and evaluate refuses
    labels of the other convention unless told.
    """
    paper, relative = tmp_path / 'paper.json', tmp_path / 'relative.json'
    rc, out, _ = run(capsys, 'fit', bag, '--model', 'sugeno', '--label-mode', 'paper',
                     '--out', paper)
    assert rc == 0 and 'positive = LEFT' in out
    assert json.loads(paper.read_text())['label_convention']['positive'].startswith('left')
    assert load_model(paper).label_mode == 'paper'
    assert run(capsys, 'fit', bag, '--model', 'sugeno', '--out', relative)[0] == 0
    assert load_model(relative).label_mode == 'relative'

    rc, out, err = run(capsys, 'evaluate', bag, '--model', paper)
    assert rc == 2 and err.count('\n') == 1, err
    assert 'fitted on paper labels' in err and '--label-mode paper' in err
    metrics = {}
    for name, model, extra in (('paper', paper, ['--label-mode', 'paper']),
                               ('relative', relative, [])):
        path = tmp_path / f'{name}.metrics.json'
        rc, out, err = run(capsys, 'evaluate', bag, '--model', model, '--json', path, *extra)
        assert rc == 0, err
        assert ('positive = LEFT' in out.splitlines()[0]) == (name == 'paper')
        metrics[name] = json.loads(path.read_text())
    # The same geometry in the two conventions: equally good fits, the same sides.
    assert metrics['paper']['mae'] < 1.0
    assert abs(metrics['paper']['side_consistency']
               - metrics['relative']['side_consistency']) < 5.0

    box = ['--box', 500, 200, 560, 240, '--image', 640, 480]  # right of the image centre
    rc, out, err = run(capsys, 'predict', '--model', relative, *box)
    assert rc == 0 and float(out) > 1 and 'label mode' not in err   # (err: outside the range)
    rc, out, err = run(capsys, 'predict', '--model', paper, *box)
    assert rc == 0 and float(out) < -1 and 'positive = LEFT' in err
    rc, out, _ = run(capsys, 'explain', paper)
    assert rc == 0 and 'positive = LEFT' in out.splitlines()[0]


def test_a_model_file_with_an_unknown_label_convention_is_refused(tmp_path, samples):
    from fuzzy_yaw_ros.core.model_file import ModelFileError
    path = tmp_path / 'm.json'
    assert main(['fit', '--csv', str(samples), '--model', 'mamdani', '--out', str(path)]) == 0
    data = json.loads(path.read_text())
    data['label_convention']['positive'] = 'up'
    path.write_text(json.dumps(data))
    with pytest.raises(ModelFileError, match='label_convention.positive'):
        load_model(path)


def test_bench_benchmark_help_is_a_usage_not_a_traceback():
    proc = subprocess.run([sys.executable, 'bench/bench_benchmark.py', '--help'],
                          cwd=Path(__file__).resolve().parents[1], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.startswith('usage:'), proc.stderr


def test_fly_help_names_the_mix_kinds_apart_from_the_scenarios(capsys):
    from fuzzy_yaw_ros.eval.flight import LEG_KINDS, SCENARIOS
    with pytest.raises(SystemExit):
        main(['fly', '--help'])
    text = ' '.join(capsys.readouterr().out.split())
    mix = text[text.index('--mix KIND=W,...'):]
    assert all(kind in mix for kind in LEG_KINDS)
    assert 'waypoint' not in SCENARIOS and 'not the arena scenario' in mix
    assert 'mixed (all of them' not in text


def test_fly_help_says_a_commanding_node_flies_its_own_yaw_rate_command(capsys):
    with pytest.raises(SystemExit):
        main(['fly', '--help'])
    text = ' '.join(capsys.readouterr().out.split())
    description = text[:text.index('options:')]
    assert 'oracle_ff' in description and 'yaw_rate_command' in description
    assert 'realism' in description and '--gains' in description
