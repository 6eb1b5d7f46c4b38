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

"""core.tracker on synthetic motion: constant rate, a step in rate, the UAV's own turn."""

import math

from fuzzy_yaw_ros.core.tracker import BearingTracker, YawHistory
import numpy as np
import pytest

FPS = 30.0
LATENCY_S = 0.05


def _run(azimuth, uav_rate_deg_s=0.0, seconds=3.0, noise_deg=0.3, seed=0):
    """
    Track a target at world azimuth azimuth(t) (deg, clockwise) from a UAV yawing left.

    Return rows (t, predicted bearing at t + latency, true bearing then, bearing measured at
    capture, rate estimate, variance).
    """
    rng = np.random.default_rng(seed)
    gyro, tracker = YawHistory(), BearingTracker()
    w = math.radians(uav_rate_deg_s)
    out = []
    for k in range(int(seconds * FPS)):
        t = k / FPS
        for j in range(4):                      # 120 Hz gyro up to the publish time
            gyro.add(t + j / 120.0, w)
        theta = azimuth(t) + uav_rate_deg_s * t + rng.normal(0.0, noise_deg)
        tracker.update(t, theta - math.degrees(gyro.psi(t)))
        t_pub = t + LATENCY_S
        p = tracker.predict(t_pub, math.degrees(gyro.psi(t_pub)))
        out.append((t, p.bearing_deg, azimuth(t_pub) + uav_rate_deg_s * t_pub, theta,
                    p.rate_deg_s, p.variance_deg2))
    return np.array(out)


def test_constant_rate_target_is_predicted_to_the_publish_time():
    r = _run(lambda t: 5.0 + 40.0 * t)
    late = r[r[:, 0] > 1.0]
    predicted = np.abs(late[:, 1] - late[:, 2]).mean()
    at_capture = np.abs(late[:, 3] - late[:, 2]).mean()      # what the node says today
    assert at_capture > 1.8                                  # 40 deg/s x 50 ms = 2 deg lag
    assert predicted < 0.5 and predicted < at_capture / 4
    assert np.abs(late[:, 4] - 40.0).mean() < 4.0             # the bearing rate
    assert (late[:, 5] > 0).all() and np.isfinite(late[:, 5]).all()


def test_step_in_rate_is_followed_within_half_a_second():
    r = _run(lambda t: 40.0 * max(0.0, t - 1.0))
    before = r[(r[:, 0] > 0.5) & (r[:, 0] < 1.0)]
    after = r[r[:, 0] > 1.5]
    assert np.abs(before[:, 4]).mean() < 4.0
    assert np.abs(after[:, 4] - 40.0).mean() < 5.0
    assert np.abs(after[:, 1] - after[:, 2]).mean() < 0.5


def test_the_uavs_own_turn_leads_instead_of_lagging():
    """
    Keep a static target while the UAV turns left at 60 deg/s.

    The target drifts right in the image; the prediction is where it is at the publish time,
    its azimuth rate ~0.
    """
    r = _run(lambda t: -10.0, uav_rate_deg_s=60.0)
    late = r[r[:, 0] > 0.3]
    err_pred = late[:, 1] - late[:, 2]
    err_capture = late[:, 3] - late[:, 2]
    assert err_capture.mean() < -2.5                 # capture value lags by 60 x 0.05 deg
    assert abs(err_pred.mean()) < 0.15
    assert np.abs(late[:, 4]).mean() < 5.0           # the target itself does not move


def test_yaw_history_integrates_a_linear_rate_exactly():
    g = YawHistory()
    for k in range(101):
        t = k / 100.0
        g.add(t, 2.0 * t)                         # psi = t^2
    for t in (0.0, 0.123, 0.5, 0.999):
        assert g.psi(t) == pytest.approx(t * t, abs=1e-12)
    assert g.psi(1.1) == pytest.approx(1.0 + 2.0 * 0.1)    # the last rate holds beyond
    assert not g.add(0.5, 1.0) and not g.add(2.0, float('nan'))
    for t in (0.0, 0.123, 0.5, 0.999):
        assert g.rate(t) == pytest.approx(2.0 * t, abs=1e-12)
    assert g.rate(1.5) == 2.0 and g.rate(-1.0) == 0.0 and YawHistory().rate(1.0) == 0.0


def test_a_started_filter_takes_its_start_rate():
    tr = BearingTracker()
    tr.update(0.0, 1.0)
    assert tr.a_dot == 0.0                          # without one, a zero rate
    tr.start_rate = lambda: -40.0
    tr.update(1.0, 30.0)                            # a long gap: restarted
    assert tr.restarts == 1 and tr.a_dot == -40.0
    assert tr.predict(1.1).bearing_deg == pytest.approx(26.0)


def test_a_jump_beyond_the_gate_or_a_long_gap_restarts_the_filter():
    tr = BearingTracker()
    for k in range(30):
        tr.update(k / FPS, 1.0)
    assert tr.restarts == 0
    tr.update(1.0, 25.0)                            # another target: 24 deg off
    assert tr.restarts == 1 and tr.predict(1.0).bearing_deg == pytest.approx(25.0)
    tr.update(2.0, 25.0)                            # a second later: the target came back
    assert tr.restarts == 2
    with pytest.raises(ValueError):
        BearingTracker().predict(0.0)


def test_innovation2_is_the_gate_distance_without_an_update():
    tr = BearingTracker()
    for k in range(10):
        tr.update(k / 30.0, 2.0 + 10.0 * k / 30.0)
    state = (tr.t, tr.a, tr.a_dot, tr.p00)
    d2 = tr.innovation2(10 / 30.0, 6.0)
    assert (tr.t, tr.a, tr.a_dot, tr.p00) == state            # nothing changed
    a, _, p00, _, _ = tr._propagated(1 / 30.0)
    assert d2 == pytest.approx((6.0 - a) ** 2 / (p00 + tr.r))
    assert tr.innovation2(10 / 30.0, a) == pytest.approx(0.0)


@pytest.mark.parametrize('sigma', [1.0, 2.0])
def test_the_measurement_variance_is_estimated_from_the_innovations(sigma):
    """A noisier estimator than meas_deg says: estimated R tracks its noise, the gate holds."""
    def track(meas_max_deg):
        rng, tr = np.random.default_rng(3), BearingTracker(meas_max_deg=meas_max_deg,
                                                           gate_sigma=4.0)
        r_est = []
        for k in range(900):
            tr.update(k / FPS, 20.0 * k / FPS + rng.normal(0.0, sigma))
            r_est.append(tr.r_est)
        return tr, np.mean(r_est[300:])

    (fixed, _), (adaptive, r_mean) = track(0.0), track(3.0)
    assert fixed.r_est == fixed.r == 0.25 and fixed.restarts > 15      # tuned for 0.5 deg
    # (a little low: the filter's process noise covers manoeuvres this target does not make)
    assert 0.8 * sigma < math.sqrt(r_mean) < 1.05 * sigma
    assert adaptive.restarts <= 4               # while the estimate rises from the floor
    a, _, p00, _, _ = adaptive._propagated(1 / FPS)
    assert adaptive.innovation2(adaptive.t + 1 / FPS, a + 1.0) == pytest.approx(
        1.0 / (p00 + adaptive.r_est))                 # the gate uses the estimate


def test_the_estimated_variance_stays_within_its_floor_and_ceiling():
    rng = np.random.default_rng(4)
    quiet, loud = (BearingTracker(meas_deg=0.5, meas_max_deg=3.0, gate_sigma=50.0)
                   for _ in range(2))
    for k in range(900):
        quiet.update(k / FPS, 5.0 + rng.normal(0.0, 0.1))      # better than the floor says
        loud.update(k / FPS, 5.0 + rng.normal(0.0, 8.0))       # worse than the ceiling
    assert quiet.r_est == 0.25 and loud.r_est == 9.0
    other = BearingTracker(meas_deg=0.5, meas_max_deg=3.0)
    other.share_noise(loud)
    assert other.r_est == 9.0
    other.set_noise(3600.0, 0.25, 9.0)                         # new settings: estimate reset
    assert other.r_est == 0.25 and not other.started


def test_a_frame_with_a_larger_variance_moves_the_filter_less():
    """update(r_scale=16): the gain of a frame known to be worse (a box cut by the border)."""
    def after(r_scale):
        tr = BearingTracker()
        for k in range(30):
            tr.update(k / FPS, 10.0 * k / FPS)
        a, _, p00, _, _ = tr._propagated(1 / FPS)
        d2 = tr.innovation2(1.0, a + 2.0, r_scale)
        nu = tr.update(1.0, a + 2.0, r_scale)
        return tr.a - a, nu * p00 / (p00 + r_scale * tr.r), d2, 4.0 / (p00 + r_scale * tr.r)

    (moved1, gain1, d1, want1), (moved16, gain16, d16, want16) = after(1.0), after(16.0)
    assert moved1 == pytest.approx(gain1) and moved16 == pytest.approx(gain16)
    assert moved16 < 0.25 * moved1
    assert d1 == pytest.approx(want1) and d16 == pytest.approx(want16)


def _close_pass(rate_accel, noise_deg=0.0, seed=0, d_m=3.0, v_m_s=6.0, horizon_s=0.034):
    """
    Track a target passing at v_m_s, d_m from the UAV at its closest (noise-free or not).

    Return (errors of the bearing predicted horizon_s ahead, the true bearing rate), per frame.
    """
    rng = np.random.default_rng(seed)
    tr = BearingTracker(rate_accel=rate_accel)

    def az(t):
        return math.degrees(math.atan2(v_m_s * (t - 1.5), d_m))

    err, rate = [], []
    for k in range(int(3.0 * FPS)):
        t = k / FPS
        tr.update(t, az(t) + rng.normal(0.0, noise_deg))
        err.append(abs(tr.predict(t + horizon_s).bearing_deg - az(t + horizon_s)))
        rate.append(abs(az(t + 1e-4) - az(t - 1e-4)) / 2e-4)
    return np.array(err), np.array(rate)


def test_a_rate_dependent_acceleration_follows_a_fast_pass_without_the_lag():
    """
    rate_accel: a target passing at constant velocity accelerates with its rate squared.

    A fast bearing (> 60 deg/s, up to 115) is followed with well under half the lag of the
    constant-acceleration filter; a slow one is filtered as before.
    """
    err0, rate = _close_pass(0.0)
    err3, _ = _close_pass(3.0)
    fast = rate > 60.0
    assert fast.sum() > 20 and rate.max() > 110.0
    assert err0[fast].mean() > 0.3                       # the constant-q filter lags
    assert err3[fast].mean() < 0.45 * err0[fast].mean()
    assert err3[fast].max() < 0.5 * err0[fast].max()
    slow0, slow_rate = _close_pass(0.0, noise_deg=0.5, d_m=40.0)
    slow3, _ = _close_pass(3.0, noise_deg=0.5, d_m=40.0)
    assert slow_rate.max() < 10.0
    # (3 x pi/180 x 10^2)^2 ~ 27 << 60^2: the same filter, within a few hundredths of a degree
    assert np.abs(slow3 - slow0).max() < 0.05
    assert abs(slow3.mean() - slow0.mean()) < 0.005


def test_q_at_adds_the_rate_dependent_acceleration_in_quadrature():
    tr = BearingTracker(accel_deg_s2=60.0, rate_accel=2.0)
    assert tr.q_at(0.0) == pytest.approx(3600.0)
    assert tr.q_at(-90.0) == pytest.approx(3600.0 + (2.0 * math.radians(90.0) * 90.0) ** 2)
    assert BearingTracker(accel_deg_s2=60.0).q_at(90.0) == pytest.approx(3600.0)
    tr.set_noise(100.0, 0.25, 0.25)                 # new settings: no rate-dependent part
    assert tr.q_at(90.0) == pytest.approx(100.0)
