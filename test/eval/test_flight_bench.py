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

"""The flight benchmark: reference controllers, the gain sweep, paired statistics, prediction."""

from dataclasses import fields, replace
import json
import math
import re
from types import SimpleNamespace

from fuzzy_yaw_ros import cli
from fuzzy_yaw_ros.cli.fly import _check_live_outputs
from fuzzy_yaw_ros.core import load_model
from fuzzy_yaw_ros.data.simulator import SimConfig
from fuzzy_yaw_ros.errors import LiveFlightError
from fuzzy_yaw_ros.eval import flight_report, flight_stats
from fuzzy_yaw_ros.eval.flight import (controllers_from, flight_metrics, FlightConfig, fly,
                                       in_process_node, make_scenario)
from fuzzy_yaw_ros.eval.flight_scene import scene_defaults
from fuzzy_yaw_ros.live import default_model_path, default_settings, PAPER_MODEL
import numpy as np
from optional import need
import pytest
from ros_fixtures import live_flight

SUGENO = str(default_model_path(PAPER_MODEL))
# The benchmark's mechanics on the plain scene: hover, no realism options
# (test_flight_realism.py tests those).
PLAIN = {'standoff_m': 0.0, 'tilt': 0.0, 'box_bias_px': 0.0, 'competing_fp_rate': 0.0,
         'occlusion_rate_hz': 0.0}
PLAIN_ARGS = ['--standoff-m', '0', '--tilt', '0', '--box-bias-px', '0',
              '--competing-fp-rate', '0', '--occlusion-rate-hz', '0']
CAMERA = str(default_model_path('sugeno_camera.json'))


def scenario(seconds=8.0, seed=1, **flight):
    base = scene_defaults()
    sim = SimConfig(**dict({f.name: getattr(base, f.name) for f in fields(base)},
                           seconds=seconds, seed=seed))
    return make_scenario(sim, FlightConfig(**dict(PLAIN, **flight)))


def fly_all(scn, names, settings=None):
    models = [n for n in names if n.endswith('.json')]
    out = {}
    for c in controllers_from(models, [n for n in names if not n.endswith('.json')]):
        model = load_model(c.model_path) if c.law == 'model' else None
        node = in_process_node(c, model, scn, settings or default_settings())
        out[c.name] = (fly(scn, node), node)
    return out


@pytest.fixture(scope='module')
def crossing():
    return fly_all(scenario(scenario='crossing', gain=8.0),
                   ['oracle', 'oracle_ff', 'ibvs', 'noisy:2', 'none'])


def test_reference_controllers_answer_what_they_claim(crossing):
    est = {n: f.estimate_deg - f.bearing_deg for n, (f, _) in crossing.items() if n != 'none'}
    ugv = np.isfinite(crossing['oracle'][0].ugv_box[:, 0])
    oracle_err = est['oracle'][ugv & np.isfinite(est['oracle'])]
    assert np.abs(oracle_err).max() < 1e-9                       # the truth at capture
    noisy = est['noisy:2'][ugv & np.isfinite(est['noisy:2'])]
    assert 1.6 < noisy.std() < 2.4 and abs(noisy.mean()) < 0.4     # N(0, 2 deg) per frame
    ibvs = est['ibvs'][ugv & np.isfinite(est['ibvs'])]
    assert np.abs(ibvs).mean() > 0.1                              # blind to lens and pitch
    # oracle_ff commands the rate itself (the node's law), oracle leaves it to the autopilot.
    ff, oracle = crossing['oracle_ff'][0], crossing['oracle'][0]
    assert len(ff.outputs) == len(oracle.outputs) > 150
    m = {n: flight_metrics(f) for n, (f, _) in crossing.items()}
    assert m['oracle_ff']['bearing_rms_all_deg'] < 0.8 * m['oracle']['bearing_rms_all_deg']


def test_centring_metrics_count_every_frame(crossing):
    f = crossing['none'][0]
    m = flight_metrics(f)
    b = np.abs(f.bearing_deg)
    assert m['bearing_rms_all_deg'] == pytest.approx(math.sqrt(np.mean(b * b)))
    assert m['within_2deg_fraction'] == pytest.approx(np.mean(b <= 2.0))
    assert m['within_5deg_fraction'] == pytest.approx(np.mean(b <= 5.0))
    assert m['in_view_fraction'] < 0.9                       # out-of-view frames count too
    assert m['bearing_rms_all_deg'] > m['bearing_rms_deg']


def test_mean_ci95_is_the_student_t_interval():
    stats = pytest.importorskip('scipy.stats')
    rng = np.random.default_rng(3)
    for n in (2, 5, 10, 31, 40, 200):
        v = rng.normal(1.0, 2.0, n)
        got = flight_stats.mean_ci95(v)
        lo, hi = stats.t.interval(0.95, n - 1, loc=v.mean(), scale=stats.sem(v))
        assert got['mean'] == pytest.approx(v.mean())
        half = (hi - lo) / 2
        assert got['ci95'] == pytest.approx([lo, hi], abs=2e-4 * half)
    assert flight_stats.mean_ci95([1.0]) == {'mean': 1.0, 'ci95': None, 'n': 1}


def test_prediction_in_the_loop_centres_better_and_uses_the_gyro():
    scn = scenario(scenario='crossing', gain=8.0)
    off = fly_all(scn, [CAMERA])['sugeno_camera']
    on = fly_all(scn, [CAMERA], default_settings(prediction=True))['sugeno_camera']
    assert off[1].pipeline.predictor is None
    predictor = on[1].pipeline.predictor
    assert predictor.source == 'imu' and predictor.gyro_in['imu'] > 700     # 100 Hz, 8 s
    a, b = flight_metrics(off[0]), flight_metrics(on[0])
    assert b['bearing_rms_all_deg'] < 0.75 * a['bearing_rms_all_deg']
    assert b['in_view_fraction'] >= a['in_view_fraction']


def test_open_loop_error_at_the_publish_time_is_what_prediction_removes():
    scn = scenario(seconds=20.0, scenario='crossing', gain=24.0)
    off = fly_all(scn, [CAMERA])['sugeno_camera'][0]
    on = fly_all(scn, [CAMERA], default_settings(prediction=True))['sugeno_camera'][0]
    for f in (off, on):
        t, k = f.publish[:, 0], f.publish[:, 1].astype(int)
        assert len(f.publish) > 300 and np.all(t > f.frame_t[k])     # after the capture
        # The truth at the publish time is the flight's bearing carried on by its motion.
        assert np.abs(f.publish[:, 3] - f.bearing_deg[k]).mean() > 0.05
    a, b = flight_metrics(off), flight_metrics(on)
    assert b['publish_error_deg'] < 0.6 * a['publish_error_deg']
    assert a['fast_turn_answers'] > 10 and b['fast_turn_answers'] > 10
    assert b['publish_error_fast_deg'] < 0.75 * a['publish_error_fast_deg']
    # A flight that cannot tell (the live node) reports none.
    assert 'publish_error_deg' not in flight_metrics(replace(off, publish=None))


def test_fly_results_carry_the_sweep_best_gains_and_paired_intervals(tmp_path, capsys):
    need('matplotlib')
    out = tmp_path / 'fly'
    assert cli.main(['fly', '--out', str(out), '--seconds', '5', '--seeds', '3', '--seed', '4',
                     '--gains', '2.5,8', '--gain', '4', '--controllers', 'oracle,noisy:2,none',
                     '--model', SUGENO, '--node-param', 'prediction=true'] + PLAIN_ARGS) == 0
    res = json.loads((out / 'results.json').read_text())
    assert res['seeds'] == [4, 5, 6] and res['gains'] == [2.5, 8.0]
    names = ['sugeno', 'oracle', 'noisy:2', 'none']
    assert list(res['controllers']) == names and res['config']['node']['prediction'] is True
    for n in names:
        sweep = res['gain_sweep'][n]
        assert set(sweep) == {'2.5', '8'}
        best = res['controllers'][n]['best_gain']
        assert sweep[f'{best:g}'] == min(sweep.values())
        assert res['controllers'][n]['bearing_rms_all_deg'] == sweep[f'{best:g}']
        assert res['fixed_gain'][n]['gain'] == 4.0
        assert {'within_2deg_fraction', 'within_5deg_fraction'} <= set(res['controllers'][n])
    for n in ('sugeno', 'noisy:2', 'none'):
        p = res['paired_vs_oracle'][n]
        d = [a['bearing_rms_all_deg'] - b['bearing_rms_all_deg']
             for a, b in zip(res['per_seed'][n], res['per_seed']['oracle'])]
        assert p['mean'] == pytest.approx(np.mean(d)) and p['n'] == 3
        lo, hi = p['ci95']
        assert lo < p['mean'] < hi
        x = np.log([a['bearing_rms_all_deg'] / b['bearing_rms_all_deg']
                    for a, b in zip(res['per_seed'][n], res['per_seed']['oracle'])])
        walsh = [(x[i] + x[j]) / 2 for i in range(3) for j in range(i, 3)]
        assert p['ratio'] == pytest.approx(np.mean(np.exp(x)))
        assert p['ratio_hl'] == pytest.approx(math.exp(np.median(walsh)))
        assert p['ratio_hl_ci95'] is None                        # 3 seeds: too few for 95 %
    assert res['paired_vs_oracle']['none']['ci95'][0] > 0        # no control is worse
    report = (out / 'report.md').read_text()
    assert 'Gain sweep' in report and 'Paired per seed' in report


_CELL_SPLIT = re.compile(r'(?<!\\)\|')


def test_report_tables_render_header_and_rows_have_equal_cells(tmp_path):
    need('matplotlib')
    out = tmp_path / 'fly'
    assert cli.main(['fly', '--out', str(out), '--seconds', '3', '--gains', '2.5',
                     '--controllers', 'oracle,none', '--model', SUGENO]) == 0
    tables, current = [], []
    for line in (out / 'report.md').read_text().splitlines() + ['']:
        if line.startswith('|'):
            current.append(len(_CELL_SPLIT.split(line)))
        elif current:
            tables.append(current)
            current = []
    assert len(tables) >= 4
    for cells in tables:
        assert len(set(cells)) == 1, cells       # header, rule and rows: as many cells
    assert '\\|bearing\\| mean' in (out / 'report.md').read_text()


def test_top_view_legend_names_the_ugv_path(crossing):
    need('matplotlib')
    from fuzzy_yaw_ros.eval.figures import _pyplot
    plt = _pyplot()
    f = crossing['oracle'][0]
    fig = flight_report.top_view_figure(plt, f, {'config': {'scene': {
        'camera_yaw_offset_deg': 0.0}}, 'seeds': [1]})
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    plt.close(fig)
    assert any(label.startswith('UGV path') for label in labels), labels


@pytest.mark.parametrize('extra, needle', [
    (['--gains', '2,-1'], '--gains'),
    (['--controllers', 'noisy:0'], 'noisy:SIGMA'),
    (['--controllers', 'noisy:x'], 'noisy:SIGMA'),
    (['--node-param', 'prediction=maybe'], 'prediction'),
])
def test_fly_refuses_bad_sweep_and_reference_options(tmp_path, capsys, extra, needle):
    assert cli.main(['fly', '--out', str(tmp_path / 'f'), '--seconds', '2'] + extra) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err


def test_lost_live_outputs_are_named_counted_and_fail_the_run():
    from fuzzy_yaw_ros.ros.flight_live import lost_outputs
    link = SimpleNamespace(node_published=10, n_received=7, frame_values={0: 0.1, 2: 0.2},
                           stamp_to_frame={100: 0, 200: 1, 300: 2, 400: 3})
    lost = lost_outputs(link)
    assert lost == {'count': 3, 'frames': [1, 3]}
    result = {'live': {'sugeno': {'node_counters': {'outputs_lost': lost}}}}
    with pytest.raises(LiveFlightError, match=r'sugeno: 3 .* never arrived .*1, 3'):
        _check_live_outputs(result)
    link.n_received = 10
    _check_live_outputs({'live': {'sugeno': {'node_counters': {
        'outputs_lost': lost_outputs(link)}}}})


def test_pacing_counts_the_events_the_flight_sent_late():
    from fuzzy_yaw_ros.ros.flight_live import Pacing
    pacing = Pacing(late_s=0.05)
    for lateness in (-0.2, 0.0, 0.049, 0.01):
        pacing.add(lateness)
    assert pacing.record() == {'events': 4, 'late_events': 0, 'late_threshold_s': 0.05,
                               'max_late_s': 0.049, 'real_time': True}
    pacing.add(0.3)
    assert pacing.record()['late_events'] == 1 and pacing.record()['real_time'] is False
    assert pacing.record()['max_late_s'] == 0.3


def test_live_node_with_prediction_flies_like_in_process(tmp_path, vision_msgs_install):
    """--live with prediction: the node gets the UAV's gyro, outputs are matched by stamp."""
    need('matplotlib')
    res = live_flight(tmp_path, [
        '--seconds', '8', '--seed', '1', '--scenario', 'crossing', '--controllers', '',
        '--model', CAMERA, '--gains', '8', '--gain', '8', '--node-param', 'prediction=true']
        + PLAIN_ARGS)
    live = res['live']['sugeno_camera']
    assert live['in_view_difference_fraction'] <= 0.01
    counters = live['node_counters']
    assert counters['outputs_lost'] == {'count': 0, 'frames': []}
    assert counters['outputs_unmatched'] == 0 and counters['node_published'] > 200
    # On the flight's clock the node answered every frame the flight needed at its time,
    # with the flight's gain in its command law: the same flight.
    assert counters['pacing']['waits'] >= 200 and counters['pacing']['waits_timed_out'] == 0
    for key in ('bearing_rms_all_deg', 'yaw_rate_rms_deg_s', 'publish_error_deg'):
        assert live['metrics'][key] == pytest.approx(
            res['controllers']['sugeno_camera'][key], rel=0.02), key
    assert counters['node_diagnostics']['gyro_source'] == 'imu'
