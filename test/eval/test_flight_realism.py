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

"""The flight's realism options: tilt, drifting box errors, competing false positives, bursts."""

from dataclasses import fields
import math

from fuzzy_yaw_ros import cli
from fuzzy_yaw_ros.data.simulator import SimConfig, UGV_CLASS
from fuzzy_yaw_ros.eval.flight import (controllers_from, FlightConfig, fly, in_process_node,
                                       make_scenario)
from fuzzy_yaw_ros.eval.flight_realism import GRAVITY_M_S2, OPTIONS, tilt_angles
from fuzzy_yaw_ros.eval.flight_scene import scene_defaults
from fuzzy_yaw_ros.live import default_settings
import numpy as np
import pytest

OFF = {'tilt': 0.0, 'box_bias_px': 0.0, 'competing_fp_rate': 0.0, 'occlusion_rate_hz': 0.0}


def scenario(seconds=20.0, seed=2, **flight):
    base = scene_defaults()
    sim = SimConfig(**dict({f.name: getattr(base, f.name) for f in fields(base)},
                           seconds=seconds, seed=seed))
    return make_scenario(sim, FlightConfig(**flight))


def _oracle_flight(scn):
    c, = controllers_from([], ['oracle'])
    return fly(scn, in_process_node(c, None, scn, default_settings()))


def test_every_option_is_on_by_default_and_each_turns_off_alone():
    d = FlightConfig()
    assert all(getattr(d, field) == default > 0 for field, _, default, _ in OPTIONS)
    assert d.standoff_m > 0                        # the UAV translates (and so tilts)
    off, on = scenario(**OFF), scenario(**dict(OFF, occlusion_rate_hz=0.5))
    assert np.array_equal(off.draws['noise'], on.draws['noise'])      # nothing else moves
    assert off.false_positives == on.false_positives
    assert not off.draws['occluded'].any() and on.draws['occluded'].any()


def test_box_bias_drifts_with_its_correlation_time():
    off, on = scenario(60.0, **OFF), scenario(60.0, **dict(OFF, box_bias_px=3.0))
    bias = on.draws['noise'] - off.draws['noise']
    assert bias.std() == pytest.approx(3.0, rel=0.25)
    dt = np.median(np.diff(on.frame_t))
    lag1 = np.mean([np.corrcoef(bias[:-1, j], bias[1:, j])[0, 1] for j in range(4)])
    assert lag1 == pytest.approx(math.exp(-dt / 1.0), abs=0.02)     # tau 1 s, not iid
    assert np.array_equal(off.draws['miss'], on.draws['miss'])


def test_occlusion_bursts_miss_the_ugv_in_runs_while_it_stays_in_view():
    scn = scenario(60.0, **dict(OFF, occlusion_rate_hz=0.3, occlusion_s=0.8))
    occ = scn.draws['occluded']
    starts = np.flatnonzero(occ[1:] & ~occ[:-1])
    assert 8 <= len(starts) <= 35                                   # ~0.3 /s over 60 s
    assert occ.mean() == pytest.approx(0.3 * 0.8 / (1 + 0.3 * 0.8), abs=0.1)
    flight = _oracle_flight(scn)
    seen = np.isfinite(flight.ugv_box[:, 0])
    assert not seen[occ].any()                                      # missed throughout
    assert flight.in_view[starts + 1].mean() > 0.5                  # yet mostly in view


def test_competing_false_positives_score_like_the_ugv_and_win_the_selection():
    scn = scenario(30.0, **dict(OFF, competing_fp_rate=0.2))
    base = scenario(30.0, **OFF)
    extra = [fp[len(b):] for fp, b in zip(scn.false_positives, base.false_positives)]
    hits = [e for e in extra if e]
    assert len(hits) / len(extra) == pytest.approx(0.2, abs=0.05)
    scores = np.array([s for e in hits for c, s, _ in e])
    assert all(c == UGV_CLASS for e in hits for c, _, _ in e)
    assert 0.6 <= scores.min() and scores.max() <= 0.99 and scores.mean() > 0.8
    flight = _oracle_flight(scn)
    frames = [k for k, e in enumerate(extra) if e and np.isfinite(flight.ugv_box[k, 0])]
    wrong = np.abs(flight.estimate_deg[frames] - flight.bearing_deg[frames]) > 1e-6
    assert 0.2 < wrong.mean() < 0.8                  # the node picked the false one often


def test_tilt_follows_the_standoff_acceleration():
    pitch, roll = tilt_angles(np.array([2.0, 0.0]), 0.0, 1.0)
    assert pitch == pytest.approx(math.atan(2.0 / GRAVITY_M_S2)) and roll == 0.0
    pitch, roll = tilt_angles(np.array([0.0, 2.0]), 0.0, 1.0)      # to the left: left side down
    assert pitch == pytest.approx(0.0, abs=1e-15)
    assert roll == pytest.approx(-math.atan(2.0 / GRAVITY_M_S2))
    pitch, roll = tilt_angles(np.array([0.0, 2.0]), math.pi / 2, 1.0)  # facing +y: forward
    assert pitch == pytest.approx(math.atan(2.0 / GRAVITY_M_S2))
    level = _oracle_flight(scenario(**OFF))
    scn = scenario(**dict(OFF, tilt=1.0))
    tilted = _oracle_flight(scn)
    extra = np.degrees(tilted.uav_ypr[:, 1:] - level.uav_ypr[:, 1:])
    assert np.abs(extra).max() > 1.0                                 # it tilts while it moves
    # The extra pitch is atan(a/g) of the stand-off's forward acceleration (body frame).
    offset = tilted.uav_pos[:, :2] - np.asarray(scn.sim.uav_position[:2]) - scn.hover[0][:, :2]
    dt = np.diff(tilted.pose_t)[0]
    a = np.diff(offset, 2, axis=0) / dt ** 2
    yaw = tilted.uav_ypr[1:-1, 0]
    a_fwd = np.cos(yaw) * a[:, 0] + np.sin(yaw) * a[:, 1]
    moving = np.abs(a_fwd) > 0.3
    assert moving.sum() > 20
    assert np.corrcoef(a_fwd[moving], extra[1:-1, 0][moving])[0, 1] > 0.8
    assert np.abs(extra[:, 0]).max() <= math.degrees(math.atan(
        np.abs(a_fwd).max() / GRAVITY_M_S2)) + 0.5


@pytest.mark.parametrize('extra, needle', [
    (['--tilt', '3'], '--tilt must be in [0, 2]'),
    (['--box-bias-tau-s', '0'], '--box-bias-tau-s positive'),
    (['--competing-fp-rate', '1'], '--competing-fp-rate must be in [0, 1)'),
    (['--occlusion-rate-hz', 'nan'], 'must be finite'),
])
def test_fly_refuses_bad_realism_options(tmp_path, capsys, extra, needle):
    assert cli.main(['fly', '--out', str(tmp_path / 'f'), '--seconds', '2'] + extra) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err


def test_the_gated_node_does_not_take_a_competing_false_positive():
    """
    The oracle node, with competing false positives on a fifth of the frames.

    With today's association (the highest score) it answers a false positive's bearing on
    some frames the UGV is detected in; gated, every answer is the UGV's own (the oracle's
    exact bearing), and an occlusion is coasted instead of publishing nothing.
    """
    scn = scenario(10.0, **dict(OFF, competing_fp_rate=0.2, occlusion_rate_hz=0.3))
    c, = controllers_from([], ['oracle'])
    flights = {mode: fly(scn, in_process_node(c, None, scn, default_settings(
        prediction_association=mode))) for mode in ('restart', 'gated')}
    err = {mode: np.abs(f.estimate_deg - f.bearing_deg)[np.isfinite(f.estimate_deg)
                                                        & np.isfinite(f.ugv_box[:, 0])]
           for mode, f in flights.items()}
    assert (err['restart'] > 5.0).sum() >= 5
    assert len(err['gated']) > 200 and err['gated'].max() < 1e-9
    gated, restart = flights['gated'].node_counters, flights['restart'].node_counters
    assert restart['published'] == restart['accepted']             # silent while unseen
    assert gated['published'] > gated['accepted']                   # coasted frames too


class _GyroProbe:
    """A node that only listens to the gyro (it never answers: the UAV does not turn)."""

    name = 'probe'

    def __init__(self):
        self.samples = []

    def gyro(self, t, stamp_ns, rate):
        self.samples.append((t, rate))

    def camera_info(self, t, camera):
        pass

    def captured(self, *args):
        pass

    def detections(self, *args):
        pass

    def answers(self, t):
        return []

    def counters(self):
        return {}

    def estimates(self, n_frames):
        return np.full(n_frames, np.nan)


def test_the_gyro_measures_the_bodys_yaw_rate_hover_wander_included():
    # The UAV is not commanded: its yaw is the hover's wander alone, which the node's gyro
    # must see (before, it got the commanded turn's rate only: zero here).
    scn = scenario(seconds=4.0)
    probe = _GyroProbe()
    flight = fly(scn, probe)
    t, rate = np.array(probe.samples).T
    assert np.array_equal(t, scn.pose_t) and np.array_equal(rate, flight.gyro_z)
    yaw = flight.uav_ypr[:, 0]
    assert np.ptp(yaw) > math.radians(0.1)
    # Each sample is the rate over the period before it: its integral is the body's yaw.
    integrated = yaw[0] + np.concatenate([[0.0], np.cumsum(rate[1:] * np.diff(t))])
    assert np.max(np.abs(integrated - yaw)) < 1e-9
    assert np.all(flight.yaw_rate == 0.0)     # the commanded turn's rate (the effort metric)
