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

"""The camera feature set and its Sugeno model on simulated sessions of different cameras."""

import json
import os

from fuzzy_yaw_ros import cli
from fuzzy_yaw_ros.core import load_model, SugenoYaw
from fuzzy_yaw_ros.core.camera import camera_features
from fuzzy_yaw_ros.core.camera_sugeno import (BOX_BASE, CameraSugenoYaw, choose_ridge,
                                              RIDGE_GRID)
from fuzzy_yaw_ros.core.features import box_features
from fuzzy_yaw_ros.data.cameras import CAMERA_COLUMNS, camera_row_fields
from fuzzy_yaw_ros.data.csv_io import COLUMNS, read_samples_csv, write_rows_csv
from fuzzy_yaw_ros.data.simulator import SimConfig, simulate
from fuzzy_yaw_ros.eval.protocol import split_indices
import numpy as np
from optional import need
import pytest

# Three quite different cameras: size, focal length, distortion and pitch.
CAMERAS = {
    'vga60': {'image_size': (640, 480), 'focal_px': 320.0 / np.tan(np.radians(30.0)),
              'camera_pitch_deg': 25.0, 'seed': 11},
    'hd75': {'image_size': (1280, 720), 'focal_px': 640.0 / np.tan(np.radians(37.5)),
             'camera_pitch_deg': 15.0, 'seed': 12},
    'wide100': {'image_size': (640, 480), 'focal_px': 320.0 / np.tan(np.radians(50.0)),
                'camera_pitch_deg': 32.0, 'distortion': (-0.25, 0.06, 0.0005, -0.0005, 0.0),
                'seed': 13},
}


def _session(name, seconds=90.0):
    cfg = SimConfig(seconds=seconds, **CAMERAS[name])
    sim = simulate(cfg)
    ok = np.isfinite(sim.ugv_box[:, 0])
    return cfg.camera, sim.ugv_box[ok], sim.truth_bearing_deg[ok]


@pytest.fixture(scope='module')
def sessions():
    return {name: _session(name) for name in CAMERAS}


def _mae(a, b):
    return float(np.mean(np.abs(np.asarray(a) - b)))


def test_camera_model_transfers_where_paper_features_do_not(sessions):
    for train in CAMERAS:
        cam, boxes, y = sessions[train]
        model = CameraSugenoYaw().fit(camera_features(boxes, cam), y)
        paper = SugenoYaw().fit(box_features(boxes, cam.width, cam.height)[:, [0, 2, 3]], y)
        for test in CAMERAS:
            if test == train:
                continue
            tcam, tboxes, ty = sessions[test]
            f = camera_features(tboxes, tcam)
            pinhole = _mae(f[:, 0], ty)
            got = _mae(model.predict(f, own_camera=False), ty)
            assert got < pinhole, (train, test, got, pinhole)
            assert got < 0.6, (train, test, got)
            x = box_features(tboxes, tcam.width, tcam.height)[:, [0, 2, 3]]
            wrong = _mae(paper.predict(x), ty)
            assert wrong > 2 * got, (train, test, wrong, got)


def test_in_camera_accuracy_is_close_to_the_paper_model(sessions):
    for name in CAMERAS:
        cam, boxes, y = sessions[name]
        tr, te = split_indices(len(y), 0, 0.7)
        f = camera_features(boxes, cam)
        x = box_features(boxes, cam.width, cam.height)[:, [0, 2, 3]]
        ours = _mae(CameraSugenoYaw().fit(f[tr], y[tr]).predict(f[te]), y[te])
        paper = _mae(SugenoYaw().fit(x[tr], y[tr]).predict(x[te]), y[te])
        assert ours <= 1.15 * paper, (name, ours, paper)


def test_one_box_path_and_the_residual_clamp(sessions):
    cam, boxes, y = sessions['wide100']
    f = camera_features(boxes, cam)
    model = CameraSugenoYaw().fit(f, y)
    assert model.border_ is not None and model.n_border_ >= 30
    for own in (True, False):
        batch = model.predict(f[:300], own_camera=own)
        one = [model.predict_one(r[0], r[2], r[3], r[4], own, r[5]) for r in f[:300]]
        np.testing.assert_allclose(one, batch, rtol=0, atol=1e-12)
    # On a foreign camera a border box gets the pinhole bearing alone.
    border = f[:, 4] > 0
    np.testing.assert_array_equal(model.predict(f[border], own_camera=False), f[border, 0])
    # Far outside the training range the correction is the one at its edge.
    lo, hi = model.interior_.range_[0]
    far = np.array([[hi + 40.0, 0.0, 0.02, 1.0, 0.0, hi + 40.0],
                    [hi + 80.0, 0.0, 0.02, 1.0, 0.0, hi + 80.0]])
    r = model.residual(far)
    assert r[0] == r[1] and abs(r[0]) < 5.0
    # The base is the target centre's bearing (column 5), a model file's older base column 0.
    shifted = far.copy()
    shifted[:, 0] += 1.0
    assert np.all(model.predict(shifted) == model.predict(far))
    model.base_ = BOX_BASE
    assert np.all(model.predict(shifted) == model.predict(far) + 1.0)


def test_the_ridge_is_chosen_on_later_stretches_of_the_flight():
    rng = np.random.default_rng(5)
    X = np.column_stack([rng.uniform(-30, 30, 800), rng.uniform(0.01, 0.1, 800),
                         rng.uniform(0.5, 1.5, 800)])
    noise = rng.normal(0.0, 0.2, 800)
    # What holds on every stretch is kept (a small ridge) ...
    assert choose_ridge(X, 0.5 * np.sin(X[:, 0] / 10.0) + noise) < 0.3
    # ... what holds only where it was seen is not: a drift over the flight's time.
    assert choose_ridge(X, np.linspace(-1, 1, 800) + noise) == RIDGE_GRID[-1]


def _camera_csv(path, sessions, names, with_cameras=True):
    rows = []
    for name in names:
        cam, boxes, y = sessions[name]
        for b, label in zip(boxes[:400], y[:400]):
            row = {'x1': repr(float(b[0])), 'y1': repr(float(b[1])), 'x2': repr(float(b[2])),
                   'y2': repr(float(b[3])), 'image_width': str(int(cam.width)),
                   'image_height': str(int(cam.height)), 'yaw_deg': repr(float(label))}
            if with_cameras:
                row.update(camera_row_fields(cam))
            rows.append(row)
    names_out = ['x1', 'y1', 'x2', 'y2', 'image_width', 'image_height', 'yaw_deg']
    write_rows_csv(path, names_out + (list(CAMERA_COLUMNS) if with_cameras else []), rows)
    return path


def test_csv_camera_columns_round_trip_and_old_csvs_still_read(tmp_path, sessions):
    path = _camera_csv(tmp_path / 'two.csv', sessions, ['vga60', 'wide100'])
    s = read_samples_csv(path)
    assert list(s.cameras) == [sessions['vga60'][0], sessions['wide100'][0]]
    assert list(np.bincount(s.camera_index)) == [400, 400]
    old = _camera_csv(tmp_path / 'old.csv', sessions, ['vga60'], with_cameras=False)
    assert read_samples_csv(old).cameras is None
    bad = tmp_path / 'bad.csv'
    bad.write_text('x1,y1,x2,y2,image_width,image_height,yaw_deg,fx,fy\n'
                   '1,2,30,40,640,480,1.0,500,500\n')
    with pytest.raises(Exception, match='fx,fy,cx,cy'):
        read_samples_csv(bad)
    from fuzzy_yaw_ros.data.csv_io import write_samples_csv
    again = tmp_path / 'again.csv'
    write_samples_csv(again, s)
    text = again.read_text().splitlines()[0].split(',')
    assert text == list(COLUMNS) + list(CAMERA_COLUMNS)
    assert read_samples_csv(again).cameras == s.cameras


def test_fit_features_camera_cli(tmp_path, sessions, capsys):
    path = _camera_csv(tmp_path / 'one.csv', sessions, ['vga60'])
    out = tmp_path / 'cam.json'
    assert cli.main(['fit', '--csv', str(path), '--model', 'sugeno', '--features', 'camera',
                     '--out', str(out)]) == 0
    data = json.loads(out.read_text())
    assert data['feature_set'] == 'camera'
    assert data['inputs'] == ['bearing', 'area', 'aspect_ratio']
    assert data['cameras'][0]['n_samples'] == 400
    assert data['cameras'][0]['fx'] == pytest.approx(sessions['vga60'][0].fx)
    model = load_model(out)
    cam, boxes, y = sessions['vga60']
    f = camera_features(boxes[:50], cam)
    np.testing.assert_array_equal(model.predict(f), CameraSugenoYaw().fit(
        camera_features(boxes[:400], cam), y[:400]).predict(f))
    capsys.readouterr()
    assert cli.main(['explain', str(out)]) == 0
    text = capsys.readouterr().out
    assert text.count('IF bearing is') >= 27 and 'THEN residual =' in text
    # Evaluate on another camera: a camera model needs no warning.
    other = _camera_csv(tmp_path / 'other.csv', sessions, ['hd75'])
    assert cli.main(['evaluate', '--csv', str(other), '--model', str(out)]) == 0
    assert 'warning' not in capsys.readouterr().err


def test_fit_features_camera_without_intrinsics_is_one_clear_error(tmp_path, sessions,
                                                                   capsys):
    path = _camera_csv(tmp_path / 'old.csv', sessions, ['vga60'], with_cameras=False)
    out = tmp_path / 'cam.json'
    assert cli.main(['fit', '--csv', str(path), '--model', 'sugeno', '--features', 'camera',
                     '--out', str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'needs the camera intrinsics' in err[0] and 'fx,fy,cx,cy' in err[0]
    assert not out.exists()


def test_mixed_camera_paper_fit_warns_and_foreign_evaluation_warns(tmp_path, sessions,
                                                                   capsys):
    mixed = _camera_csv(tmp_path / 'mixed.csv', sessions, ['vga60', 'hd75'])
    out = tmp_path / 'paper.json'
    assert cli.main(['fit', '--csv', str(mixed), '--model', 'sugeno', '--out', str(out)]) == 0
    err = capsys.readouterr().err
    assert 'warning: fitting paper' in err and '2 cameras' in err and '1280x720' in err
    assert [c['n_samples'] for c in json.loads(out.read_text())['cameras']] == [400, 400]
    one = _camera_csv(tmp_path / 'one.csv', sessions, ['vga60'])
    assert cli.main(['fit', '--csv', str(one), '--model', 'sugeno', '--out', str(out)]) == 0
    wide = _camera_csv(tmp_path / 'wide.csv', sessions, ['wide100'])
    capsys.readouterr()
    assert cli.main(['evaluate', '--csv', str(wide), '--model', str(out)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('warning: this paper-feature model')
    assert cli.main(['evaluate', '--csv', str(one), '--model', str(out)]) == 0
    assert capsys.readouterr().err == ''
    cam = sessions['wide100'][0]
    assert cli.main(['predict', '--model', str(out), '--box', '100', '100', '160', '150',
                     '--image', '640', '480', '--camera', str(cam.fx), str(cam.fy),
                     str(cam.cx), str(cam.cy)]) == 0
    assert 'warning: this paper-feature model' in capsys.readouterr().err


def test_camera_model_file_round_trip_and_validation(tmp_path, sessions):
    from fuzzy_yaw_ros.core import model_to_dict, save_model
    from fuzzy_yaw_ros.core.model_file import model_from_dict
    from fuzzy_yaw_ros.errors import ModelFileError

    cam, boxes, y = sessions['wide100']
    f = camera_features(boxes, cam)
    model = CameraSugenoYaw().fit(f, y)
    model.cameras_ = [(cam, len(y))]
    save_model(model, tmp_path / 'm.json')
    back = load_model(tmp_path / 'm.json')
    for own in (True, False):
        np.testing.assert_array_equal(back.predict(f, own_camera=own),
                                      model.predict(f, own_camera=own))
    assert back.cameras_ == [(cam, len(y))]
    d = model_to_dict(model)
    del d['camera_sugeno']['interior']['clamp']['area']
    with pytest.raises(ModelFileError, match='camera_sugeno.interior.clamp.area'):
        model_from_dict(d)
    d = model_to_dict(model)
    d['cameras'][0]['fx'] = -1.0
    with pytest.raises(ModelFileError, match=r'cameras\[0\]'):
        model_from_dict(d)
    d = model_to_dict(model)
    d['kind'] = 'mamdani'
    with pytest.raises(ModelFileError, match='sugeno model only'):
        model_from_dict(d)


def test_extract_writes_the_camera_info_intrinsics_and_pitch(tmp_path, capsys):
    from fuzzy_yaw_ros.data.bag import decode_camera_info, open_bag
    from fuzzy_yaw_ros.data.bag.extractors import generic_camera_info
    from fuzzy_yaw_ros.data.typestore import default_typestore

    bag = tmp_path / 'wide'
    assert cli.main(['simulate', '--out', str(bag), '--seconds', '4', '--seed', '5',
                     '--hfov-deg', '95', '--camera-pitch-deg', '30',
                     '--distortion', '-0.2', '0.04', '0.001', '0', '0']) == 0
    # The fast CameraInfo decoder reads what the generic path reads, K and D included.
    with open_bag(bag) as b:
        raw = next(iter(b.messages(['/camera/camera_info']))).rawdata
    fast = decode_camera_info(raw)
    assert fast == generic_camera_info(default_typestore().deserialize_cdr(
        raw, 'sensor_msgs/msg/CameraInfo'))
    assert fast.d == (-0.2, 0.04, 0.001, 0.0, 0.0) and fast.k[0] > 0
    out = tmp_path / 'wide.csv'
    assert cli.main(['extract', str(bag), '--camera-pitch', '30', '--out', str(out)]) == 0
    s = read_samples_csv(out)
    cam, = s.cameras
    assert (cam.width, cam.height, cam.pitch_deg, cam.d) == (640, 480, 30.0, fast.d)
    assert cam.fx == pytest.approx(320.0 / np.tan(np.radians(47.5)))
    assert (s.camera_index == 0).all()
    # The same recording read with --image-size (no CameraInfo): no intrinsics, one error.
    capsys.readouterr()
    assert cli.main(['fit', str(bag), '--image-size', '640', '480', '--model', 'sugeno',
                     '--features', 'camera', '--out', str(tmp_path / 'm.json')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert 'needs the camera intrinsics' in err[-1] and not (tmp_path / 'm.json').exists()


def test_transfer_command_writes_matrices_report_and_figure(tmp_path, sessions, capsys):
    need('matplotlib')
    a = _camera_csv(tmp_path / 'vga60.csv', sessions, ['vga60'])
    b = _camera_csv(tmp_path / 'wide100.csv', sessions, ['wide100'])
    out = tmp_path / 'transfer'
    assert cli.main(['transfer', str(a), str(b), '--out', str(out)]) == 0
    results = json.loads((out / 'results.json').read_text())
    assert [s['name'] for s in results['sessions']] == ['vga60.csv', 'wide100.csv']
    mae = results['mae_deg']
    assert set(mae) == {'sugeno', 'camera', 'pinhole'}
    for i, j in ((0, 1), (1, 0)):
        assert mae['camera'][i][j] < mae['pinhole'][i][j] < mae['sugeno'][i][j]
    assert results['summary']['camera']['pairs_not_below_pinhole'] == []
    # The narrowest intervals (oracles on the test errors): one width, then one per decile.
    narrow = results['narrowest_width_90_deg']['camera']
    assert all(0 < narrow[i][j][1] <= narrow[i][j][0] for i, j in ((0, 1), (1, 0)))
    least = min(narrow[i][j][0] / mae['camera'][i][j] for i, j in ((0, 1), (1, 0)))
    assert results['summary']['camera']['narrowest_one_width_over_mae_off_diagonal_min'] == \
        pytest.approx(least, rel=1e-12)
    assert 'Narrowest 90 % interval any calibration' in (out / 'report.md').read_text()
    assert '| vga60.csv |' in (out / 'report.md').read_text()
    assert (out / 'transfer.png').read_bytes()[:4] == b'\x89PNG'
    old = _camera_csv(tmp_path / 'old.csv', sessions, ['hd75'], with_cameras=False)
    assert cli.main(['transfer', str(a), str(old), '--out', str(tmp_path / 'x')]) == 2
    assert 'needs the camera intrinsics' in capsys.readouterr().err


def test_transfer_names_sessions_apart_and_owns_its_output(tmp_path, sessions, capsys):
    """day1/s.csv and day2/s.csv are two sessions; a rerun replaces its own output whole."""
    need('matplotlib')
    from fuzzy_yaw_ros.outdir import owner
    for day, cam in (('day1', 'vga60'), ('day2', 'wide100')):
        (tmp_path / day).mkdir()
        _camera_csv(tmp_path / day / 's.csv', sessions, [cam])
    out = tmp_path / 'transfer'
    args = ['transfer', str(tmp_path / 'day1' / 's.csv'), str(tmp_path / 'day2' / 's.csv'),
            '--out', str(out)]
    assert cli.main(args) == 0
    results = json.loads((out / 'results.json').read_text())
    assert [s['name'] for s in results['sessions']] == ['day1/s.csv', 'day2/s.csv']
    assert '| day2/s.csv |' in (out / 'report.md').read_text()
    assert owner(out) == 'transfer'
    (out / 'stale.txt').write_text('older run')
    assert cli.main(args) == 0 and not (out / 'stale.txt').exists()
    assert sorted(os.listdir(tmp_path)) == ['day1', 'day2', 'transfer']


def test_benchmark_pinhole_baseline_needs_intrinsics(tmp_path, sessions, capsys):
    need('matplotlib')
    path = _camera_csv(tmp_path / 'one.csv', sessions, ['wide100'])
    out = tmp_path / 'bench'
    assert cli.main(['benchmark', '--csv', str(path), '--models', 'sugeno,pinhole',
                     '--splits', '1', '--min-timing-seconds', '0', '--out', str(out)]) == 0
    result = json.loads((out / 'results.json').read_text())
    cam, boxes, y = sessions['wide100']
    _, te = split_indices(400, 0, 0.7)
    bearing = camera_features(boxes[:400], cam)[:, 0]
    got = result['splits'][0]['models']['pinhole']['mae']
    assert got == pytest.approx(_mae(bearing[te], y[:400][te]), abs=1e-12)
    assert 'Pinhole bearing' in (out / 'report.md').read_text()
    old = _camera_csv(tmp_path / 'old.csv', sessions, ['wide100'], with_cameras=False)
    capsys.readouterr()
    assert cli.main(['benchmark', '--csv', str(old), '--models', 'pinhole', '--splits', '1',
                     '--out', str(tmp_path / 'b2')]) == 2
    assert 'needs the camera intrinsics' in capsys.readouterr().err


@pytest.fixture
def vga_camera_model(tmp_path, sessions, capsys):
    """Fit a camera model on the vga60 session (pitch 25 deg)."""
    out = tmp_path / 'cam.json'
    assert cli.main(['fit', '--csv', str(_camera_csv(tmp_path / 'one.csv', sessions, ['vga60'])),
                     '--model', 'sugeno', '--features', 'camera', '--out', str(out)]) == 0
    capsys.readouterr()
    return out


def test_predict_defaults_to_the_camera_models_training_pitch_as_the_node_does(
        vga_camera_model, sessions, capsys):
    cam = sessions['vga60'][0]
    argv = ['predict', '--model', str(vga_camera_model), '--box', '100', '100', '160', '150',
            '--image', '640', '480', '--camera', str(cam.fx), str(cam.fy), str(cam.cx),
            str(cam.cy)]
    answers = {}
    for extra in ([], ['--camera-pitch', '25'], ['--camera-pitch', '0']):
        assert cli.main(argv + extra) == 0
        out, err = capsys.readouterr()
        answers[tuple(extra)] = float(out)
        assert 'camera pitch' in err
    assert answers[()] == answers[('--camera-pitch', '25')]
    assert answers[()] != answers[('--camera-pitch', '0')]
    assert cli.main(argv) == 0
    assert "camera pitch 25 deg (the model file's training camera)" in capsys.readouterr().err


def test_evaluate_warns_when_level_data_meet_a_tilted_camera_model(
        vga_camera_model, tmp_path, sessions, capsys):
    tilted = _camera_csv(tmp_path / 'tilted.csv', sessions, ['vga60'])
    assert cli.main(['evaluate', '--csv', str(tilted), '--model', str(vga_camera_model)]) == 0
    assert 'warning' not in capsys.readouterr().err
    level = tmp_path / 'level.csv'
    level.write_text(tilted.read_text().replace(',25.0\n', ',0.0\n'))
    assert read_samples_csv(level).cameras[0].pitch_deg == 0.0
    assert cli.main(['evaluate', '--csv', str(level), '--model', str(vga_camera_model)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["warning: the data's camera pitch is 0 deg (none recorded? give "
                   '--camera-pitch DEG for a tilted camera); this camera model was fitted at '
                   '25 deg']


def test_evaluate_of_a_camera_model_without_intrinsics_names_the_model(
        vga_camera_model, tmp_path, sessions, capsys):
    old = _camera_csv(tmp_path / 'old.csv', sessions, ['vga60'], with_cameras=False)
    assert cli.main(['evaluate', '--csv', str(old), '--model', str(vga_camera_model)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'this camera-feature model needs the camera intrinsics' in err[0]
    assert '--features' not in err[0]
