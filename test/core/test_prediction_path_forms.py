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
The node's prediction path, written for speed, gives the bits of its earlier forms (kept here).

The trackers' update and predict inline _propagated, q_at and adapt_r (the earlier forms here
call the tracker's own methods, so a change to one of them alone fails these tests), the yaw
history's psi, rate and last_time, the command law without min/max, and the Predictor's capture
and publish-time bearing: the same values, to the bit, over whole pipelines with the gyro.
"""

from bisect import bisect_right
import math
from pathlib import Path
import struct

from fuzzy_yaw_ros.core import load_model
from fuzzy_yaw_ros.core.accel_tracker import AccelBearingTracker, MAX_HORIZON_S
from fuzzy_yaw_ros.core.tracker import _prediction, BearingTracker, YawHistory
from fuzzy_yaw_ros.live import candidates_from_roi, default_settings, LivePipeline
from fuzzy_yaw_ros.live import prediction as prediction_module
from fuzzy_yaw_ros.live.prediction import command_law, GYRO_STALE_S, PredictedOutput, Predictor
import numpy as np
import pytest


def _bits(value):
    """Floats as their bytes (the sign of zero, NaN), recursively; anything else as it is."""
    if isinstance(value, float):
        return struct.pack('<d', value)
    if isinstance(value, (tuple, list)):
        return tuple(_bits(v) for v in value)
    return value


def _cv_update_before(tr, t, azimuth_deg, r_scale=1.0):
    """BearingTracker.update as it was: _propagated and adapt_r called."""
    if tr.t is not None and (t - tr.t > tr.max_gap_s or t < tr.t):
        tr.restart()
        tr.restarts += 1
    if tr.t is None:      # (the start rate as now)
        tr.t, tr.a, tr.a_dot = t, azimuth_deg, tr.start_rate() if tr.start_rate else 0.0
        tr.p00, tr.p01, tr.p11 = r_scale * tr.r_est, 0.0, tr.init_rate_var
        return 0.0
    a, a_dot, p00, p01, p11 = tr._propagated(t - tr.t)
    nu = azimuth_deg - a
    s = p00 + r_scale * tr.r_est
    if nu * nu > tr.gate_sigma ** 2 * s:
        tr.restart()
        tr.restarts += 1
        return tr.update(t, azimuth_deg, r_scale)
    if tr.r_max > tr.r:
        tr.adapt_r((nu * nu - p00) / r_scale)
        s = p00 + r_scale * tr.r_est
    k0, k1 = p00 / s, p01 / s
    tr.a, tr.a_dot = a + k0 * nu, a_dot + k1 * nu
    tr.p00, tr.p01, tr.p11 = (1.0 - k0) * p00, (1.0 - k0) * p01, p11 - k1 * p01
    tr.t = t
    tr._innov2_sum += nu * nu
    tr._innov_n += 1
    return nu


def _predict_before(tr, t, psi_deg=0.0):
    if tr.t is None:
        raise ValueError('the tracker holds no target: update it first')
    dt = t - tr.t
    a, a_dot, p00, _, _ = tr._propagated(max(0.0, dt))
    return _prediction((a + psi_deg, a_dot, p00, dt))


def _accel_update_before(acc, t, azimuth_deg, r, gate_sigma=6.0):
    """AccelTracker.update as it was: _propagated called."""
    if acc.t is not None and t >= acc.t:
        a, a1, a2, p00, p01, p02, p11, p12, p22 = acc._propagated(t - acc.t)
        nu = azimuth_deg - a
        s = p00 + r
        if nu * nu <= gate_sigma * gate_sigma * s:
            k0, k1, k2 = p00 / s, p01 / s, p02 / s
            acc.x = (a + k0 * nu, a1 + k1 * nu, a2 + k2 * nu,
                     p00 - k0 * p00, p01 - k0 * p01, p02 - k0 * p02,
                     p11 - k1 * p01, p12 - k1 * p02, p22 - k2 * p02)
            acc.t = t
            return
    acc.t = t
    acc.x = (azimuth_deg, acc.start_rate() if acc.start_rate else 0.0, 0.0, r, 0.0, 0.0,
             acc.init_rate_var, 0.0, 300.0 ** 2)


class _CVBefore(BearingTracker):
    update = _cv_update_before
    predict = _predict_before


class _CABefore(AccelBearingTracker):
    """The trackers as they were, the acceleration filter's bearing from its azimuth()."""

    predict = _predict_before

    def update(self, t, azimuth_deg, r_scale=1.0):
        restarts = self.restarts
        nu = _cv_update_before(self, t, azimuth_deg, r_scale)
        acc = self.accel
        if acc.qj > 0.0 and (self.restarts == restarts or acc.t != t):
            _accel_update_before(acc, t, azimuth_deg, r_scale * self.r_est, self.gate_sigma)
        return nu

    def fresh_prediction(self, t, psi_deg=0.0):
        p = self.predict(t, psi_deg)
        acc = self.accel
        if acc.qj <= 0.0 or acc.t != self.t or p[3] > MAX_HORIZON_S:
            return p
        return _prediction((acc.azimuth(t) + psi_deg, p[1], p[2], p[3]))


def _state(tr):
    out = [tr.t, tr.a, tr.a_dot, tr.p00, tr.p01, tr.p11, tr.r_est, tr._r_avg, tr.restarts,
           tr._innov2_sum, tr._innov_n]
    if hasattr(tr, 'accel'):
        out += [tr.accel.t, tr.accel.x]
    return _bits(out)


def _frames(rng, n):
    """(t, azimuth, r_scale): a smooth track, jumps off the gate, gaps, steps back, NaN."""
    t, az, out = 1.0, 0.0, []
    for k in range(n):
        kind = k % 23
        t += (1 / 30 if kind else rng.uniform(0.3, 0.9)) + rng.normal(0, 0.002)
        if kind == 7:
            t -= 0.1                                  # before the last frame
        az += rng.normal(0, 0.4) + 0.02 * k % 5
        z = az + (rng.uniform(-40, 40) if kind in (3, 11) else 0.0)   # off the gate
        if kind == 17:
            z = (math.nan, math.inf)[k % 2]
        out.append((t, z, 16.0 if kind == 5 else 1.0))
    return out


@pytest.mark.parametrize('kind', ['cv', 'ca', 'ca_off'])
@pytest.mark.parametrize('adaptive', [True, False])
def test_the_trackers_update_and_predict_as_their_earlier_forms_bit_for_bit(kind, adaptive):
    kw = {'accel_deg_s2': 60.0, 'meas_deg': 0.5, 'rate_accel': 3.0,
          'meas_max_deg': 3.0 if adaptive else 0.0}
    if kind == 'cv':
        new, old = BearingTracker(**kw), _CVBefore(**kw)
    else:
        jerk = 1500.0 if kind == 'ca' else 0.0
        new, old = AccelBearingTracker(jerk, **kw), _CABefore(jerk, **kw)
    rng = np.random.default_rng(4)
    adapted = False
    for t, z, scale in _frames(rng, 1500):
        assert _bits(new.update(t, z, scale)) == _bits(old.update(t, z, scale))
        assert _state(new) == _state(old)
        adapted |= new.r_est > new.r
        for ahead in (0.034, 0.0, -0.01, 0.049, 0.06, 0.3):
            for psi in (0.0, -3.5):
                assert _bits(new.predict(t + ahead, psi)) == _bits(old.predict(t + ahead, psi))
                if kind != 'cv':
                    assert (_bits(new.fresh_prediction(t + ahead, psi))
                            == _bits(old.fresh_prediction(t + ahead, psi)))
    assert new.restarts > 100 and adapted == adaptive


@pytest.mark.parametrize('jerk', [1500.0, 0.0])
@pytest.mark.parametrize('adaptive', [True, False])
def test_update_predict_is_update_then_fresh_prediction_bit_for_bit(jerk, adaptive):
    kw = {'accel_deg_s2': 60.0, 'meas_deg': 0.5, 'rate_accel': 3.0,
          'meas_max_deg': 3.0 if adaptive else 0.0}
    new, old = AccelBearingTracker(jerk, **kw), _CABefore(jerk, **kw)
    for tr in (new, new.accel, old, old.accel):     # a start's rate, from start_rate
        tr.start_rate = lambda: -17.25
    rng = np.random.default_rng(6)
    aheads = (0.034, 0.0, -0.01, 0.049, 0.05, 0.06, 0.3, math.nan)
    adapted, accel_bearings = False, 0
    frames = _frames(rng, 3000)
    frames += [(math.nan, 1.0, 1.0), (frames[-1][0] + 0.03, 1.0, 1.0)]   # a NaN time, last
    for k, (t, z, scale) in enumerate(frames):
        ahead, psi = aheads[k % len(aheads)], (0.0, -3.5, 12.25)[k % 3]
        got = new.update_predict(t, z, scale, t + ahead, psi)
        old.update(t, z, scale)
        want = old.fresh_prediction(t + ahead, psi)
        assert _bits(got) == _bits(want) and type(got) is type(want), k
        assert _state(new) == _state(old), k
        adapted |= new.r_est > new.r
        accel_bearings += bool(jerk) and _bits(want) != _bits(old.predict(t + ahead, psi))
    assert new.restarts > 200 and adapted == adaptive
    assert (accel_bearings > 1000) == bool(jerk)


def _psi_before(h, t):
    n = len(h._t)
    if n == 0:
        return 0.0
    ts = h._t
    if t >= ts[-1]:
        return h._psi[-1] + h._rate[-1] * (t - ts[-1])
    if t <= ts[0]:
        return h._psi[0] + h._rate[0] * (t - ts[0])
    j = bisect_right(ts, t) - 1
    hh = ts[j + 1] - ts[j]
    f = (t - ts[j]) / hh
    r0, r1 = h._rate[j], h._rate[j + 1]
    return h._psi[j] + (t - ts[j]) * (r0 + 0.5 * f * (r1 - r0))


def _rate_before(h, t):
    """YawHistory.rate as it was: the newest sample from the lists, every interval bisected."""
    ts = h._t
    if not ts:
        return 0.0
    if t >= ts[-1]:
        return h._rate[-1]
    if t <= ts[0]:
        return h._rate[0]
    j = bisect_right(ts, t) - 1
    r0 = h._rate[j]
    return r0 + (t - ts[j]) / (ts[j + 1] - ts[j]) * (h._rate[j + 1] - r0)


def _add_before(h, t, rate):
    """YawHistory.add as it was: the newest sample read from the lists."""
    if not (math.isfinite(t) and math.isfinite(rate)):
        return False
    if h._t:
        t_last = h._t[-1]
        if t <= t_last:
            return False
        psi = h._psi[-1] + 0.5 * (h._rate[-1] + rate) * (t - t_last)
    else:
        psi = 0.0
    h._t.append(t)
    h._psi.append(psi)
    h._rate.append(rate)
    h.samples += 1
    if len(h._t) > 64 and h._t[32] < t - h.window_s:
        k = bisect_right(h._t, t - h.window_s) - 1
        del h._t[:k], h._psi[:k], h._rate[:k]
    return True


def test_the_yaw_history_as_before_and_its_last_time_the_newest_sample():
    rng = np.random.default_rng(8)
    h, old = YawHistory(window_s=1.0), YawHistory(window_s=1.0)
    assert h.last_time is None and _bits(h.psi(3.0)) == _bits(_psi_before(h, 3.0))
    assert h.rate(3.0) == _rate_before(h, 3.0) == 0.0
    t, asked_within = 0.0, 0
    for k in range(3000):
        t += rng.uniform(-0.002, 0.012)
        rate = (rng.normal(0, 1.0), math.nan, math.inf)[k % 97 % 3] if k % 97 < 3 else \
            rng.normal(0, 1.0)
        assert h.add(t, rate) == _add_before(old, t, rate)
        if k % 1000 == 999:
            h.clear()
            old._t, old._psi, old._rate = [], [], []
        assert _bits((h._t, h._psi, h._rate)) == _bits((old._t, old._psi, old._rate)), k
        assert h.last_time == (h._t[-1] if h._t else None)
        for asked in (t, t - 0.005, t + 0.04, t - 2.0, float(rng.uniform(t - 1.2, t + 0.1)),
                      float(rng.uniform(t - 0.03, t))):
            if h._t and asked == h._t[0]:
                continue
            asked_within += len(h) > 1 and h._t[0] < asked < h._t[-1]
            assert _bits(h.psi(asked)) == _bits(_psi_before(old, asked)), (k, asked)
            assert _bits(h.rate(asked)) == _bits(_rate_before(old, asked)), (k, asked)
        for s in h._t[-3:]:
            assert _bits(h.psi(s)) == _bits(_psi_before(old, s))
            assert _bits(h.rate(s)) == _bits(_rate_before(old, s))
    assert h.samples > 2500 and len(h) < 150 and asked_within > 5000


def _command_law_before(theta_deg, rate_deg_s, settings):
    command = -math.radians(settings['yaw_rate_gain'] * theta_deg
                            + settings['yaw_rate_feedforward'] * rate_deg_s)
    limit = math.radians(settings['max_yaw_rate_command_deg_s'])
    return max(-limit, min(limit, command))


def test_the_command_law_clamps_as_min_and_max_did():
    rng = np.random.default_rng(1)
    extremes = [0.0, -0.0, math.nan, math.inf, -math.inf, 1e308, -1e308]
    values = rng.normal(0, 40, 400).tolist() + extremes
    for limit in (90.0, 0.0, 30.0):
        s = dict(default_settings(), max_yaw_rate_command_deg_s=limit)
        for theta in values:
            for rate in (0.0, -0.0, 12.5, math.nan, -1e308):
                assert (_bits(command_law(theta, rate, s))
                        == _bits(_command_law_before(theta, rate, s))), (theta, rate, limit)


class _PredictorBefore(Predictor):
    """Predictor with the trackers, capture and publish-time bearing as they were."""

    def __init__(self, settings):
        super().__init__(settings)
        self.tracker, self.tentative = _CABefore(), _CABefore()
        for tr in (self.tracker, self.tentative):      # (a new track's start rate: as now)
            tr.start_rate = tr.accel.start_rate = self._start_rate_before
        self._old_cap = (None, None)
        self.apply(settings)

    def _start_rate_before(self):
        t_cap, _, gyro_ok = self._old_cap[1]
        return -math.degrees(_rate_before(self.yaw, t_cap)) if gyro_ok else 0.0

    def _capture(self, stamp_ns, now_ns):
        key, cap = self._old_cap
        if key == (stamp_ns, now_ns, self.yaw.samples):
            return cap
        t_now = now_ns * 1e-9
        t_cap = stamp_ns * 1e-9 if stamp_ns else t_now
        h = self.yaw
        last = h._t[-1] if h._t else None
        gyro_ok = last is not None and t_now - last <= GYRO_STALE_S
        cap = t_cap, math.degrees(_psi_before(h, t_cap)) if gyro_ok else 0.0, gyro_ok
        self._old_cap = ((stamp_ns, now_ns, self.yaw.samples), cap)
        return cap

    def bearing(self, theta, stamp_ns, now_ns, border=False):
        t_cap, psi_cap, gyro_ok = self._capture(stamp_ns, now_ns)
        self.tracker.update(t_cap, theta - psi_cap, 16.0 if border else 1.0)
        self.at_border, self._exit_noted, self._exiting = border, False, False
        return self._predicted(t_cap, now_ns, gyro_ok)

    def output(self, theta_out, stamp_ns, now_ns):
        p = self._last
        command = _command_law_before(theta_out, p[1], self.settings)
        if not self._exiting:
            self._box_command = command
        elif self._box_command and abs(self._box_command) >= self._exit_min:
            command = math.copysign(math.radians(self.settings['max_yaw_rate_command_deg_s']),
                                    self._box_command)
        return PredictedOutput(now_ns, stamp_ns, command, p[1], p[2])

    def _predicted(self, t_cap, now_ns, gyro_ok, box=True):
        s, yaw = self.settings, self.yaw
        horizon = now_ns * 1e-9 + s['prediction_lead_s'] - t_cap
        limit = s['prediction_max_horizon_s']
        if not 0.0 <= horizon <= limit:
            self.horizon_clamped += 1
            horizon = max(0.0, min(limit, horizon))
        t_pub = t_cap + horizon
        psi_pub = math.degrees(_psi_before(yaw, t_pub)) if gyro_ok else 0.0
        tr = self.tracker
        p = (tr.fresh_prediction if box else tr.predict)(t_pub, psi_pub)
        self.predicted += 1
        self.last_horizon_s = horizon
        self._last = p
        return p[0]


@pytest.mark.parametrize('association', ['restart', 'gated'])
@pytest.mark.parametrize('lead', [0.0, 0.02])
def test_whole_pipelines_predict_and_command_as_with_the_earlier_forms(association, lead):
    model = load_model(Path(__file__).resolve().parents[2] / 'params' / 'sugeno.json')
    settings = default_settings(prediction=True, prediction_association=association,
                                prediction_lead_s=lead, image_width=640, image_height=480)
    clock = [0]
    new, old = (LivePipeline(model, settings, now_ns=lambda: clock[0],
                             monotonic=lambda: clock[0] * 1e-9) for _ in range(2))
    old.predictor = _PredictorBefore(old.settings)
    rng = np.random.default_rng(5)
    stamp, x, outputs, exit_clamps = 10**12, 300.0, set(), 0
    for k in range(2500):
        stamp += 33_000_000 + int(rng.integers(-2, 3)) * 1_000_000
        if k % 211 == 0:
            stamp += 700_000_000                             # a gap: the track restarts
        x = min(620.0, max(-30.0, x + rng.normal(0, 6)))
        if k % 13 == 4:
            x = rng.uniform(0, 600)                          # off the track
        for source, rate in (('imu', 0.3 * math.sin(k / 40)), ('odom', 0.1)):
            if k % 300 < 150 or source == 'imu' and k % 300 < 200:      # stale now and then
                gyro_stamp = stamp + int(rng.integers(-20, 60)) * 1_000_000   # (beyond now too)
                assert (new.predictor.gyro(source, gyro_stamp, rate)
                        == old.predictor.gyro(source, gyro_stamp, rate))
        clock[0] = stamp + (40_000_000 if k % 50 else 400_000_000)      # a late frame
        cands = [] if k % 37 == 0 else [candidates_from_roi(int(x), 200, 60, 45, 'ugv')[0]]
        if k % 5 == 0:
            cands.append(candidates_from_roi(int(rng.uniform(0, 580)), 180, 50, 40, 'ugv')[0])
        got, want = new.frame(cands, stamp), old.frame(cands, stamp)
        assert _bits(got.value) == _bits(want.value) and got.reason == want.reason, k
        assert _bits(new.last_output) == _bits(old.last_output), k
        assert _bits(new.predictor.last_horizon_s) == _bits(old.predictor.last_horizon_s), k
        exit_clamps += (new.predictor._exiting and got.value is not None
                        and abs(new.last_output.command) == math.radians(90.0))
        outputs.add(got.reason)
        if k % 97 == 0:
            clock[0] += 900_000_000                          # the target timeout
            assert new.check_lost() == old.check_lost()
            assert _bits(new.last_output) == _bits(old.last_output)
    np_, op = new.predictor, old.predictor
    assert (np_.horizon_clamped, np_.predicted, np_.coasted, np_.gate_rejected) == \
        (op.horizon_clamped, op.predicted, op.coasted, op.gate_rejected)
    assert np_.predicted > 1500 and np_.horizon_clamped > 10
    assert (np_.coasted > 20 and np_.gate_rejected > 20 if association == 'gated'
            else np_.tracker.restarts > 20)
    assert None in outputs and len(outputs) >= 2
    assert exit_clamps > 10 if association == 'gated' else exit_clamps == 0
    assert prediction_module.TO_DEG * math.pi == 180.0


def test_the_exit_clamp_is_the_command_limit_to_the_bit():
    # output() signs its _command_limit (the setting * DEG) where it took math.radians of the
    # setting: the same bits over the setting's whole range
    rng = np.random.default_rng(3)
    values = [float(v) for v in range(1, 10001)] + rng.uniform(1.0, 10000.0, 20000).tolist()
    values += [0.1 * k for k in range(10, 100000, 7)]
    for v in values:
        assert _bits(v * prediction_module.DEG) == _bits(math.radians(v)), v
    for v in values[::97]:
        predictor = Predictor(default_settings(prediction=True, max_yaw_rate_command_deg_s=v))
        assert _bits(predictor._command_limit) == _bits(math.radians(v)), v
