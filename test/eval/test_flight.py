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

"""`fuzzy-yaw fly`: the closed loop, its controllers, outputs, recording and failure modes."""

import csv
import json
import math
from pathlib import Path
import sys

from fuzzy_yaw_ros import cli
from fuzzy_yaw_ros.core import load_model
from fuzzy_yaw_ros.data.csv_io import read_samples_csv
from fuzzy_yaw_ros.data.simulator import SimConfig
from fuzzy_yaw_ros.eval.flight import (controllers_from, flight_metrics, FlightConfig, fly,
                                       in_process_node, make_scenario, write_flight_bag)
from fuzzy_yaw_ros.eval.flight_scene import scene_defaults
from fuzzy_yaw_ros.live import default_model_path, default_settings, PAPER_MODEL
import numpy as np
from optional import need
import pytest
from ros_fixtures import live_flight

SUGENO = str(default_model_path(PAPER_MODEL))


# The loop's mechanics are tested on the plain scene: hover, no realism options (those have
# their own tests in test_flight_realism.py); a test turns one on by naming it.
PLAIN = {'standoff_m': 0.0, 'tilt': 0.0, 'box_bias_px': 0.0, 'competing_fp_rate': 0.0,
         'occlusion_rate_hz': 0.0}
PLAIN_ARGS = ['--standoff-m', '0', '--tilt', '0', '--box-bias-px', '0',
              '--competing-fp-rate', '0', '--occlusion-rate-hz', '0']


def scenario(seconds=15.0, seed=0, scene=None, **flight):
    sim = SimConfig(**dict(_fields(scene_defaults()), seconds=seconds, seed=seed,
                           **(scene or {})))
    return make_scenario(sim, FlightConfig(**dict(PLAIN, **flight)))


def _fields(cfg):
    from dataclasses import fields
    return {f.name: getattr(cfg, f.name) for f in fields(cfg)}


def flights(scn, names, settings=None):
    models = [n for n in names if n.endswith('.json')]
    out = {}
    for c in controllers_from(models, [n for n in names if not n.endswith('.json')]):
        model = load_model(c.model_path) if c.law == 'model' else None
        out[c.name] = fly(scn, in_process_node(c, model, scn, settings or default_settings()))
    return out


@pytest.fixture(scope='module')
def crossing():
    """Fast crossings for 20 s: every controller but `none` must turn to keep up."""
    scn = scenario(20.0, scenario='crossing', seed=1)
    return scn, flights(scn, [SUGENO, 'oracle', 'pinhole', 'none'])


def test_same_seed_same_flight_other_seed_other_flight():
    a = flights(scenario(8.0, seed=4), [SUGENO])['sugeno']
    b = flights(scenario(8.0, seed=4), [SUGENO])['sugeno']
    c = flights(scenario(8.0, seed=5), [SUGENO])['sugeno']
    for name in ('uav_ypr', 'yaw_rate', 'bearing_deg', 'in_view', 'ugv_box'):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.outputs == b.outputs and a.detections == b.detections
    assert len(a.outputs) > 100
    assert not np.allclose(a.uav_ypr[:, 0], c.uav_ypr[:, 0])


def test_controllers_on_the_same_scenario(crossing):
    scn, f = crossing
    m = {name: flight_metrics(fl) for name, fl in f.items()}
    for name in ('sugeno', 'oracle', 'pinhole'):
        assert m[name]['in_view_fraction'] >= 0.97, (name, m[name])
        assert m[name]['yaw_rate_rms_deg_s'] > 10.0
    assert m['none']['in_view_fraction'] < m['oracle']['in_view_fraction'] - 0.3
    assert m['none']['yaw_rate_rms_deg_s'] == 0.0 and not f['none'].outputs
    # All fly the same UGV and frame times; only the UAV's heading differs.
    np.testing.assert_array_equal(f['sugeno'].ugv_xy, f['none'].ugv_xy)
    np.testing.assert_array_equal(f['sugeno'].frame_t, f['none'].frame_t)
    assert m['sugeno']['bearing_rms_deg'] <= 1.5 * m['oracle']['bearing_rms_deg']


def _outputs_by_frame(fl, scn):
    """Model-degree outputs (positive right) of the frames that produced one, in order."""
    delay = scn.flight.node_delay_ms / 1e3
    arrivals = scn.frame_recv + delay
    out = {}
    for t, value in fl.outputs:
        k = int(np.argmin(np.abs(arrivals - t)))
        assert abs(arrivals[k] - t) < 1e-9
        out[k] = -math.degrees(value)
    return out


def test_oracle_answers_the_motion_capture_bearing_and_pinhole_comes_close(crossing):
    scn, f = crossing
    oracle = _outputs_by_frame(f['oracle'], scn)
    assert len(oracle) > 300
    for k, value in oracle.items():
        if np.isfinite(f['oracle'].ugv_box[k, 0]):      # the node chose the UGV's box
            assert value == pytest.approx(f['oracle'].bearing_deg[k], abs=1e-9)
    pinhole = _outputs_by_frame(f['pinhole'], scn)
    err = [abs(v - f['pinhole'].bearing_deg[k]) for k, v in pinhole.items()]
    assert len(err) > 300 and np.median(err) < 0.5 and max(err) < 4.0


def test_lost_target_zero_stops_the_turn_silent_holds_it():
    """
    Too slow to follow the crossings: the target is lost.

    `zero` stops turning, `silent` keeps the last command. (No false positives: the node would take
    one for the target.)
    """
    scn = scenario(20.0, seed=1, scene={'false_positive_rate': 0.0}, scenario='crossing',
                   max_yaw_rate_deg_s=10.0)
    runs = {b: flights(scn, ['oracle'], default_settings(lost_target_behavior=b))['oracle']
            for b in ('silent', 'zero')}
    settled = {}
    for behavior, fl in runs.items():
        out = ~fl.in_view
        assert out.sum() > 60, behavior
        # Frames out of view for over 1.5 s (timeout 0.5 s + a few yaw time constants).
        run = np.zeros(len(out))
        for k in range(1, len(out)):
            run[k] = run[k - 1] + (fl.frame_t[k] - fl.frame_t[k - 1]) if out[k] else 0.0
        frames = np.flatnonzero(run > 1.5)
        assert len(frames) > 10, behavior
        rate = np.interp(fl.frame_t[frames], fl.pose_t, np.degrees(fl.yaw_rate))
        settled[behavior] = np.abs(rate)
    assert settled['zero'].max() < 0.5
    assert np.median(settled['silent']) > 5.0


def test_standoff_translation_keeps_the_distance():
    base = flights(scenario(20.0, seed=1), ['oracle'])['oracle']
    kept = flights(scenario(20.0, seed=1, standoff_m=3.0), ['oracle'])['oracle']
    err = {}
    for name, fl in (('hover', base), ('standoff', kept)):
        d = np.hypot(*(fl.ugv_xy - fl.uav_pos[:, :2]).T)
        err[name] = np.median(np.abs(d[len(d) // 4:] - 3.0))
    assert np.ptp(base.uav_pos[:, 0]) < 0.05 < np.ptp(kept.uav_pos[:, 0])
    assert err['standoff'] < 0.5 * err['hover'] and err['standoff'] < 0.4


def test_recorded_flight_reads_back_with_the_flight_labels(tmp_path):
    scn = scenario(12.0, seed=3, scenario='crossing')
    fl = flights(scn, [SUGENO])['sugeno']
    bag = tmp_path / 'flight'
    counts = write_flight_bag(scn, fl, bag)
    assert counts['/detections'] == len(fl.frame_t)
    out = tmp_path / 'flight.csv'
    assert cli.main(['extract', str(bag), '--out', str(out)]) == 0
    with open(out) as f:
        rows = list(csv.DictReader(f))
    frames = fl.frame_t + scn.sim.start_epoch     # the CSV's stamps are float seconds
    matched = 0
    for r in rows:
        k = int(np.argmin(np.abs(frames - float(r['stamp']))))
        assert abs(frames[k] - float(r['stamp'])) < 1e-6
        assert float(r['yaw_deg']) == pytest.approx(fl.bearing_deg[k], abs=0.2)
        matched += 1
    assert matched == int(np.isfinite(fl.ugv_box[:, 0]).sum()) > 300
    assert np.abs(np.degrees(fl.yaw_rate)).max() > 30.0   # ego-motion in the recording


def test_fly_command_writes_results_report_and_figures(tmp_path, capsys):
    need('matplotlib')
    out = tmp_path / 'fly'
    args = ['fly', '--out', str(out), '--seconds', '6', '--seeds', '2', '--seed', '7',
            '--controllers', 'oracle,none', '--model', SUGENO, '--gains', '2.5']
    assert cli.main(args) == 0
    text = capsys.readouterr().out
    assert 'sugeno' in text and 'oracle' in text
    res = json.loads((out / 'results.json').read_text())
    assert res['seeds'] == [7, 8]
    assert list(res['controllers']) == ['sugeno', 'oracle', 'none']
    for m in res['controllers'].values():
        assert set(m) >= {'in_view_fraction', 'bearing_abs_mean_deg', 'bearing_rms_deg',
                          'bearing_p95_deg', 'losses', 'reacquire_median_s',
                          'yaw_rate_rms_deg_s', 'n_frames'}
        assert m['n_frames'] == 2 * 174
    assert res['config']['flight']['gain'] == FlightConfig().gain
    assert res['config']['scene']['seconds'] == 6.0
    assert res['config']['node']['lost_target_behavior'] == 'silent'
    assert len(res['per_seed']['sugeno']) == 2
    assert set(res['targets']) == {'sugeno', 'none'}
    report = (out / 'report.md').read_text()
    for fig in ('top_view.png', 'bearing.png', 'in_view.png'):
        assert (out / fig).stat().st_size > 5000 and f'({fig})' in report
    # Same arguments, same numbers (the output directory is replaced).
    first = res['controllers']
    assert cli.main(args) == 0
    assert json.loads((out / 'results.json').read_text())['controllers'] == first


@pytest.mark.parametrize('extra, needle', [
    (['--model', 'missing.json'], 'missing.json'),
    (['--gain', '-1'], '--gain'),
    (['--seeds', '0'], '--seeds'),
    (['--controllers', 'oracle,autopilot'], 'autopilot'),
    (['--node-param', 'min_score=2'], 'min_score'),
    (['--node-param', 'selection=closest'], 'selection'),
    (['--node-param', 'yaw_topic=x'], 'yaw_topic'),
    (['--crossing-speed', '2', '1'], '--crossing-speed'),
    (['--mix', 'waypoint=1,orbit=2'], '--mix'),
    (['--mix', 'waypoint'], '--mix'),
    (['--record-controller', 'oracle'], '--record'),
    (['--hfov-deg', 'nan'], '--hfov-deg'),
    (['--yaw-tau-s', 'inf'], 'finite'),
])
def test_fly_bad_input_is_one_line_and_exit_2(tmp_path, capsys, extra, needle):
    out = tmp_path / 'fly'
    assert cli.main(['fly', '--out', str(out), '--seconds', '2'] + extra) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('fuzzy-yaw fly: error:'), err
    assert needle in err[0]
    assert not out.exists()


def test_fly_refuses_to_replace_a_directory_that_is_not_its_output(tmp_path, capsys):
    out = tmp_path / 'precious'
    out.mkdir()
    (out / 'notes.txt').write_text('keep me')
    assert cli.main(['fly', '--out', str(out), '--seconds', '2', '--controllers',
                     'none']) == 2
    assert 'not a fly output' in capsys.readouterr().err
    assert (out / 'notes.txt').read_text() == 'keep me'


def test_live_node_flies_like_the_in_process_pipeline(tmp_path, vision_msgs_install):
    """
    The model in a real yaw_node child process over loopback DDS, on the flight's clock.

    The same frames in view, every frame answered, the same flight.
    """
    need('matplotlib')
    camera = str(default_model_path('sugeno_camera.json'))
    res = live_flight(tmp_path, [
        '--seconds', '8', '--seed', '1', '--scenario', 'crossing', '--controllers', '',
        '--model', SUGENO, '--model', camera, '--gains', '2.5'] + PLAIN_ARGS)
    for name in ('sugeno', 'sugeno_camera'):      # a paper and a camera-feature model
        live = res['live'][name]
        assert live['outputs'] == live['in_process_outputs'] > 200, name
        assert live['in_view_difference_fraction'] <= 0.01, name
        counters = live['node_counters']     # matched by stamp, nothing lost
        assert counters['outputs_lost'] == {'count': 0, 'frames': []}, name
        assert counters['outputs_unmatched'] == 0 and counters['node_published'] > 200, name
        assert counters['pacing']['waits_timed_out'] == 0, name
        assert live['metrics']['correction_error_deg'] < 0.5, name
        for key in ('yaw_rate_rms_deg_s', 'bearing_rms_all_deg'):   # the same flight
            assert live['metrics'][key] == pytest.approx(res['controllers'][name][key],
                                                         rel=0.01), (name, key)
    assert 'Live node against in-process' in (Path(res['out']) / 'report.md').read_text()


@pytest.fixture(scope='module')
def camera_model():
    """
    Return the shipped camera-feature Sugeno, fitted on the sample (640x480, 60 deg.

    Pitch 25).
    """
    return str(default_model_path('sugeno_camera.json'))


def test_camera_model_keeps_tracking_on_another_lens_where_the_paper_model_errs(camera_model):
    """
    A wide, barrel-distorted 1280x720 lens: the camera-feature model's corrections stay right.

    The paper model's image-normalised features now mean other bearings.
    """
    lens = {'image_size': (1280, 720), 'focal_px': 640.0,
            'distortion': (-0.25, 0.06, 0.0, 0.0, 0.0)}
    scn = scenario(20.0, seed=1, scene=lens, scenario='crossing')
    f = flights(scn, [SUGENO, camera_model, 'oracle'])
    m = {name: flight_metrics(fl) for name, fl in f.items()}
    cam, paper, oracle = m['sugeno_camera'], m['sugeno'], m['oracle']
    assert cam['in_view_fraction'] >= 0.97
    assert cam['correction_error_deg'] < 0.5 < 2.0 < paper['correction_error_deg']
    assert cam['bearing_rms_deg'] <= 1.1 * oracle['bearing_rms_deg']
    assert paper['bearing_rms_deg'] > 1.3 * oracle['bearing_rms_deg']
    # On the training camera both are right.
    home = flights(scenario(20.0, seed=1, scenario='crossing'), [SUGENO, camera_model])
    for fl in home.values():
        assert flight_metrics(fl)['correction_error_deg'] < 0.5


def test_fly_record_writes_a_recording_that_evaluate_reads(tmp_path, capsys):
    need('matplotlib')
    bag, out = tmp_path / 'bag', tmp_path / 'fly'
    assert cli.main(['fly', '--out', str(out), '--seconds', '5', '--controllers', 'oracle,none',
                     '--record', str(bag), '--record-controller', 'oracle', '--gains', '2.5',
                     '--camera-pitch-deg', '21']) == 0
    res = json.loads((out / 'results.json').read_text())
    assert res['record']['controller'] == 'oracle'
    assert res['record']['messages']['/detections'] == res['controllers']['oracle']['n_frames']
    assert res['record']['messages']['/tf_static'] == 1
    capsys.readouterr()
    # extract finds the flight's camera mount on /tf_static.
    assert cli.main(['extract', str(bag), '--out', str(tmp_path / 'flight.csv')]) == 0
    assert 'camera pitch: 21 deg from /tf_static' in capsys.readouterr().err
    cam, = read_samples_csv(tmp_path / 'flight.csv').cameras
    assert cam.pitch_deg == pytest.approx(21.0, abs=1e-9)
    assert cli.main(['evaluate', str(bag), '--model', SUGENO]) == 0
    assert 'MAE' in capsys.readouterr().out
    # A second flight does not overwrite the recording.
    assert cli.main(['fly', '--out', str(tmp_path / 'again'), '--seconds', '2', '--record',
                     str(bag)]) == 2
    assert 'exists' in capsys.readouterr().err


def test_live_flight_without_vision_msgs_says_how_to_get_it(monkeypatch):
    from fuzzy_yaw_ros.ros.flight_live import fly_live, LiveFlightError
    monkeypatch.setitem(sys.modules, 'vision_msgs.msg', None)  # as in a bare pip venv
    with pytest.raises(LiveFlightError) as exc:
        fly_live(None, None, None)
    text = str(exc.value)
    for words in ('vision_msgs package is not importable here', 'ros-jazzy-vision-msgs',
                  'colcon workspace', 'source .cache/vision_msgs/env.sh'):
        assert words in text
