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

"""core.accel_tracker: the publish bearing of an accelerating target, the CV filter unchanged."""

import copy

from fuzzy_yaw_ros.core.accel_tracker import AccelBearingTracker, AccelTracker, MAX_HORIZON_S
from fuzzy_yaw_ros.core.tracker import BearingTracker
from fuzzy_yaw_ros.live.prediction import Predictor
from fuzzy_yaw_ros.live.settings import default_settings
import numpy as np
import pytest

FPS = 30.0
HORIZON_S = 0.034
EPOCH_NS = 1_700_000_000 * 10 ** 9


def test_the_propagation_is_f_p_f_transposed_plus_the_white_jerk_noise():
    tr = AccelTracker(1500.0)
    a = np.random.default_rng(1).normal(size=(3, 3))
    p = a @ a.T
    tr.x = (1.0, 2.0, 3.0, p[0, 0], p[0, 1], p[0, 2], p[1, 1], p[1, 2], p[2, 2])
    dt = 0.033
    f = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    q = 1500.0 ** 2 * np.array([[dt ** 5 / 20, dt ** 4 / 8, dt ** 3 / 6],
                                [dt ** 4 / 8, dt ** 3 / 3, dt ** 2 / 2],
                                [dt ** 3 / 6, dt ** 2 / 2, dt]])
    want = f @ p @ f.T + q
    got = tr._propagated(dt)
    assert got[:3] == pytest.approx(list(f @ [1.0, 2.0, 3.0]))
    assert got[3:] == pytest.approx([want[0, 0], want[0, 1], want[0, 2], want[1, 1],
                                     want[1, 2], want[2, 2]], rel=1e-12)


def _accelerating(jerk, alpha=400.0, seconds=1.5, noise_deg=0.3, seed=2):
    """Publish-time errors (fresh, CV) on a bearing accelerating at alpha deg/s^2."""
    rng = np.random.default_rng(seed)
    tr, plain = AccelBearingTracker(jerk_deg_s3=jerk), BearingTracker()
    fresh, cv = [], []
    for k in range(int(seconds * FPS)):
        t = k / FPS
        z = 0.5 * alpha * t * t + rng.normal(0.0, noise_deg)
        tr.update(t, z)
        plain.update(t, z)
        truth = 0.5 * alpha * (t + HORIZON_S) ** 2
        fresh.append(tr.fresh_prediction(t + HORIZON_S)[0] - truth)
        cv.append(tr.predict(t + HORIZON_S)[0] - truth)
        assert tr.predict(t + HORIZON_S) == plain.predict(t + HORIZON_S)   # CV unchanged
    return np.abs(fresh[int(FPS):]), np.abs(cv[int(FPS):])     # after the first second


def test_an_accelerating_bearing_is_published_without_the_constant_velocity_lag():
    fresh, cv = _accelerating(1500.0)
    assert cv.mean() > 0.3                        # the CV filter lags an accelerating bearing
    assert fresh.mean() < 0.5 * cv.mean()


def test_without_a_jerk_the_publish_bearing_is_the_constant_velocity_filters():
    fresh, cv = _accelerating(0.0)
    assert np.array_equal(fresh, cv)


def test_a_copy_has_its_own_acceleration_filter():
    tr = AccelBearingTracker(jerk_deg_s3=1500.0)
    for k in range(10):
        tr.update(k / FPS, 2.0 * k)
    trial = copy.copy(tr)
    trial.update(10 / FPS, 50.0)
    assert tr.accel.t == 9 / FPS and trial.accel.t == 10 / FPS
    assert tr.fresh_prediction(10 / FPS)[0] != trial.fresh_prediction(10 / FPS)[0]


def test_a_frame_off_the_gate_restarts_both_filters_on_it_once():
    tr = AccelBearingTracker(jerk_deg_s3=1500.0)
    for k in range(10):
        tr.update(k / FPS, 0.1 * k)
    restarts = tr.restarts
    tr.update(10 / FPS, 40.0)                       # far off the gate: another target
    assert tr.restarts == restarts + 1
    acc = tr.accel
    assert (acc.t, *acc.x[:3]) == (10 / FPS, 40.0, 0.0, 0.0)
    assert acc.x[3] == tr.p00 == tr.r_est             # the frame taken once, not twice


def test_the_acceleration_filter_answers_only_close_to_its_box():
    tr = AccelBearingTracker(jerk_deg_s3=1500.0)
    for k in range(30):
        t = k / FPS
        tr.update(t, 0.5 * 400.0 * t * t)
    t = 29 / FPS
    near, late = t + HORIZON_S, t + MAX_HORIZON_S + 0.01
    assert tr.fresh_prediction(near)[0] != tr.predict(near)[0]
    assert tr.fresh_prediction(late) == tr.predict(late)   # a late frame: the CV filter's


def _published(jerk, latency_s, alpha=400.0, seconds=1.5, seed=3):
    """Return a Predictor's published errors (deg) on a bearing accelerating at alpha deg/s^2."""
    pr = Predictor(default_settings(prediction=True, prediction_publish_jerk_deg_s3=jerk))
    rng = np.random.default_rng(seed)
    errors = []
    for k in range(int(seconds * FPS)):
        t = k / FPS
        now = t + latency_s
        got = pr.bearing(0.5 * alpha * t * t + rng.normal(0.0, 0.3), EPOCH_NS + round(t * 1e9),
                         EPOCH_NS + round(now * 1e9))
        errors.append(got - 0.5 * alpha * now * now)
    return np.abs(errors[int(FPS):])


def test_the_publish_jerk_setting_reaches_the_nodes_predictor():
    cv = _published(0.0, HORIZON_S)
    accel = _published(1500.0, HORIZON_S)
    assert accel.mean() < 0.5 * cv.mean()
    late = HORIZON_S + MAX_HORIZON_S      # every frame published late: the CV filter's bearing
    assert np.array_equal(_published(1500.0, late), _published(0.0, late))
