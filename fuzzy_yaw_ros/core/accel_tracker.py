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

"""The publish bearing in a fast turn: a constant-acceleration filter beside the CV one."""

import copy
from typing import Any

from .tracker import BearingTracker, Prediction, R_ADAPT_FRAMES, tuple_new

# The prior spread (1 sigma, deg/s^2) of the azimuth's acceleration when the filter starts.
INIT_ACCEL_DEG_S2 = 300.0
# The acceleration filter answers a bearing at most this far (s) past its box: the node's
# latency from capture to publish (~34 ms; 99 % of the frames of the realism-on flights within
# 50 ms). A frame delivered later (a latency spike, often right after a gap) is extrapolated
# by the CV filter: a quadratic fitted on a few frames is wild extrapolated further
# (docs/prediction.md).
MAX_HORIZON_S = 0.05
_INIT_ACCEL_VAR = INIT_ACCEL_DEG_S2 ** 2


class AccelTracker:
    """
    A constant-acceleration Kalman filter on the azimuth: state (a, a', a'').

    `jerk_deg_s3`: the square root of the white jerk's spectral density. The measurement
    variance is the CV filter's (passed per update: its adaptive estimate).
    """

    def __init__(self, jerk_deg_s3: float, init_rate_deg_s: float = 30.0) -> None:
        self.qj = jerk_deg_s3 ** 2
        self.init_rate_var = init_rate_deg_s ** 2
        self.start_rate = None      # as BearingTracker.start_rate
        self.restart()

    def restart(self) -> None:
        """Forget the target."""
        self.t: Any = None
        # (a, a', a'', p00, p01, p02, p11, p12, p22): the state and its covariance's upper
        # triangle, one tuple (one attribute to read and write per frame).
        self.x = (0.0,) * 9

    def _propagated(self, dt: float) -> tuple:
        """Return x propagated by dt: (F x, F P F' + Q)."""
        a, a1, a2, p00, p01, p02, p11, p12, p22 = self.x
        h2 = 0.5 * dt * dt
        r00 = p00 + dt * p01 + h2 * p02     # (F P) row 0
        r01 = p01 + dt * p11 + h2 * p12
        r02 = p02 + dt * p12 + h2 * p22
        r11, r12 = p11 + dt * p12, p12 + dt * p22   # (F P) row 1, columns 1-2
        q, d2 = self.qj, dt * dt
        return (a + a1 * dt + a2 * h2, a1 + a2 * dt, a2,
                r00 + dt * r01 + h2 * r02 + q * d2 * d2 * dt / 20.0,
                r01 + dt * r02 + q * d2 * d2 / 8.0,
                r02 + q * d2 * dt / 6.0,
                r11 + dt * r12 + q * d2 * dt / 3.0,
                r12 + q * d2 / 2.0,
                p22 + q * dt)

    def update(self, t: float, azimuth_deg: float, r: float, gate_sigma: float = 6.0) -> tuple:
        """
        Take one frame's azimuth (deg) captured at t (s), measurement variance r (deg²).

        A frame more than gate_sigma innovation sigmas off restarts the filter on it. Return
        the new x.
        """
        t_last = self.t
        if t_last is not None and t >= t_last:
            # _propagated(t - t_last), inline (this runs per frame)
            dt = t - t_last
            a, a1, a2, p00, p01, p02, p11, p12, p22 = self.x
            # the products _propagated writes more than once computed once (the same bits)
            h2, dp12 = 0.5 * dt * dt, dt * p12
            r00 = p00 + dt * p01 + h2 * p02
            r01 = p01 + dt * p11 + h2 * p12
            r02 = p02 + dp12 + h2 * p22
            r11, r12 = p11 + dp12, p12 + dt * p22
            d2 = dt * dt
            qd2 = self.qj * d2
            qd4, qd3 = qd2 * d2, qd2 * dt
            a, a1 = a + a1 * dt + a2 * h2, a1 + a2 * dt
            p00 = r00 + dt * r01 + h2 * r02 + qd4 * dt / 20.0
            p01 = r01 + dt * r02 + qd4 / 8.0
            p02 = r02 + qd3 / 6.0
            p11 = r11 + dt * r12 + qd3 / 3.0
            p12 = r12 + qd2 / 2.0
            p22 = p22 + self.qj * dt
            nu = azimuth_deg - a
            s = p00 + r
            if nu * nu <= gate_sigma * gate_sigma * s:
                k0, k1, k2 = p00 / s, p01 / s, p02 / s      # the Kalman gain
                self.x = x = (a + k0 * nu, a1 + k1 * nu, a2 + k2 * nu,
                              p00 - k0 * p00, p01 - k0 * p01, p02 - k0 * p02,
                              p11 - k1 * p01, p12 - k1 * p02, p22 - k2 * p02)
                self.t = t
                return x
        self.t = t
        self.x = x = (azimuth_deg, self.start_rate() if self.start_rate is not None else 0.0,
                      0.0, r, 0.0, 0.0, self.init_rate_var, 0.0, _INIT_ACCEL_VAR)
        return x

    def azimuth(self, t: float) -> float:
        """Return the azimuth at time t, in degrees (t not before the last frame)."""
        dt = max(0.0, t - self.t)
        a, a1, a2 = self.x[:3]
        return a + dt * (a1 + 0.5 * dt * a2)


class AccelBearingTracker(BearingTracker):
    """
    The CV BearingTracker, with an AccelTracker fed the same frames for the publish bearing.

    In a fast turn the target's azimuth (yaw-stabilised) accelerates and the CV filter's rate
    lags it: the bearing it predicts ~34 ms ahead is off by the lag. The acceleration filter
    follows it, but extrapolated far (a coast, a late frame) it is wild: it answers only the
    publish bearing of a frame with a box, at most MAX_HORIZON_S past it (docs/prediction.md).

    Everything the CV filter does is unchanged (its update, gate, restarts, rate); `jerk_deg_s3`
    0 turns the second filter off. fresh_prediction() is predict() with the bearing of the
    acceleration filter, for the frame just taken.
    """

    def __init__(self, jerk_deg_s3: float = 0.0, **kwargs: Any) -> None:
        self.accel = AccelTracker(jerk_deg_s3)    # (BearingTracker.__init__ restarts it)
        super().__init__(**kwargs)
        self.accel.init_rate_var = self.init_rate_var      # the CV filter's rate prior

    def __copy__(self) -> 'AccelBearingTracker':
        new = self.__class__.__new__(self.__class__)
        new.__dict__.update(self.__dict__)
        new.accel = copy.copy(self.accel)
        return new

    def set_jerk(self, jerk_deg_s3: float) -> None:
        """Take a new jerk level (the acceleration filter restarts)."""
        self.accel.qj = jerk_deg_s3 ** 2
        self.accel.restart()

    def restart(self) -> None:
        """Forget the target in both filters."""
        super().restart()
        self.accel.restart()

    def update(self, t: float, azimuth_deg: float, r_scale: float = 1.0) -> float:
        """
        BearingTracker.update, the acceleration filter updated with the same frame.

        A restart of the CV filter (restart()) restarts this one too: it starts on the frame.
        """
        nu = BearingTracker.update(self, t, azimuth_deg, r_scale)
        acc = self.accel
        if acc.qj > 0.0:
            acc.update(t, azimuth_deg, r_scale * self.r_est, self._gate_sigma)
        return nu

    def update_predict(self, t: float, azimuth_deg: float, r_scale: float, t_pub: float,
                       psi_pub: float) -> Prediction:
        """
        update(t, azimuth_deg, r_scale), then return fresh_prediction(t_pub, psi_pub).

        The same bits, in one call (this runs per frame): both filters' updates, a start or
        restart (beyond max_gap_s, a step back, off the gate) and the prediction inline, the
        new state in locals.
        """
        t_last = self.t
        if t_last is None or t - t_last > self.max_gap_s or t < t_last:
            fresh = True
        else:               # BearingTracker.update's propagation and gate, inline
            dt, a_dot, p01, p11 = t - t_last, self.a_dot, self.p01, self.p11
            r2 = a_dot * a_dot
            q = self.q + self.q_rate * r2 * r2
            dp11, qdt = dt * p11, q * dt      # (each written twice in update)
            p00 = self.p00 + dt * (2.0 * p01 + dp11) + q * dt ** 3 / 3.0
            p01 = p01 + dp11 + qdt * dt / 2.0
            p11 = p11 + qdt
            a = self.a + a_dot * dt
            nu = azimuth_deg - a
            nu2 = nu * nu
            r_est = self.r_est
            s = p00 + r_scale * r_est
            fresh = nu2 > self._gate2 * s
        if fresh:           # a start, or a restart of both filters
            if t_last is not None:
                self.restart()
                self.restarts += 1
            r_est, a = self.r_est, azimuth_deg
            a_dot = self.start_rate() if self.start_rate is not None else 0.0
            p00, p01, p11 = r_scale * r_est, 0.0, self.init_rate_var
        else:
            r_max, r = self.r_max, self.r
            if r_max > r:
                avg = self._r_avg
                avg += ((nu2 - p00) / r_scale - avg) / R_ADAPT_FRAMES
                self._r_avg = avg
                avg = avg if avg > r else r
                self.r_est = r_est = avg if avg < r_max else r_max
                s = p00 + r_scale * r_est
            k0, k1 = p00 / s, p01 / s
            a, a_dot = a + k0 * nu, a_dot + k1 * nu
            p00, p01, p11 = (1.0 - k0) * p00, (1.0 - k0) * p01, p11 - k1 * p01
            self._innov2_sum += nu2
            self._innov_n += 1
        self.t, self.a, self.a_dot, self.p00, self.p01, self.p11 = t, a, a_dot, p00, p01, p11
        # predict(t_pub)'s variance, and its bearing unless the acceleration filter gives it
        dp = t_pub - t
        d = dp if dp > 0.0 else 0.0
        r2 = a_dot * a_dot
        q = self.q + self.q_rate * r2 * r2
        var = p00 + d * (2.0 * p01 + d * p11) + q * d ** 3 / 3.0
        acc = self.accel
        if acc.qj <= 0.0:
            return tuple_new(Prediction, (a + a_dot * d + psi_pub, a_dot, var, dp))
        x = acc.update(t, azimuth_deg, r_scale * r_est, self._gate_sigma)
        if dp > MAX_HORIZON_S or acc.t != t:
            return tuple_new(Prediction, (a + a_dot * d + psi_pub, a_dot, var, dp))
        return tuple_new(Prediction, (x[0] + d * (x[1] + 0.5 * d * x[2]) + psi_pub, a_dot, var,
                                      dp))

    def fresh_prediction(self, t: float, psi_deg: float = 0.0) -> Prediction:
        """
        Return predict(t, psi_deg) with the acceleration filter's bearing, when it has one.

        It has one when it took the CV filter's last frame and t is at most MAX_HORIZON_S
        past it.
        """
        p = self.predict(t, psi_deg)
        acc = self.accel
        if acc.qj <= 0.0 or acc.t != self.t or p[3] > MAX_HORIZON_S:
            return p
        dt = p[3]       # t - acc.t (acc.t is self.t): acc.azimuth(t), inline
        dt = dt if dt > 0.0 else 0.0
        a, a1, a2 = acc.x[:3]
        return tuple_new(Prediction, (a + dt * (a1 + 0.5 * dt * a2) + psi_deg, p[1], p[2], p[3]))
