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
Predictive bearing tracking: where the target is at the publish time, not at capture.

YawHistory integrates the gyro into the UAV's yaw; BearingTracker runs a constant-velocity
Kalman filter on the target's azimuth in that yaw-stabilised frame and answers the bearing
and its rate at any time (docs/prediction.md, the tracker). Plain floats: runs per frame.
"""

from bisect import bisect_right
import functools
import math
from math import isfinite
from typing import NamedTuple, Optional


class Prediction(NamedTuple):
    """The tracker's answer for one time."""

    bearing_deg: float        # positive = target right of the camera axis
    rate_deg_s: float         # d(azimuth)/dt in the yaw-stabilised frame, positive = rightward
    variance_deg2: float      # of bearing_deg
    horizon_s: float          # how far the answer is extrapolated beyond the last frame


# Radians per degree: rate_accel * DEG * rate_deg_s² is an acceleration in deg/s².
DEG = math.pi / 180.0

# adaptive R: the frames over which the measurement variance estimate averages (~1 s at 30 Hz).
R_ADAPT_FRAMES = 30.0

# Built from one tuple: NamedTuple's own __new__ is a Python-level call (this runs per frame).
# tuple_new(Prediction, values) is the cheapest (_prediction(values), a partial, adds a call).
tuple_new = tuple.__new__
_prediction = functools.partial(tuple_new, Prediction)


class YawHistory:
    """The UAV's yaw integrated from gyro samples (trapezoids), over a sliding window."""

    def __init__(self, window_s: float = 2.0) -> None:
        self.window_s = window_s
        self._t: list = []       # sample times, s (increasing)
        self._psi: list = []     # yaw at each sample, rad
        self._rate: list = []    # rate at each sample, rad/s
        self.samples = 0
        self.last_time: Optional[float] = None   # the newest sample's time (s), or None
        # the newest sample's yaw (rad) and rate (rad/s), 0 without samples
        self.last_psi = self.last_rate = 0.0

    def __len__(self) -> int:
        return len(self._t)

    def clear(self) -> None:
        """Forget every sample (a clock jump of the gyro's source)."""
        self._t, self._psi, self._rate = [], [], []
        self.last_time = None
        self.last_psi = self.last_rate = 0.0

    def add(self, t: float, rate: float) -> bool:
        """Add a sample (s, rad/s); False (ignored) when not newer than the last one."""
        if not (isfinite(t) and isfinite(rate)):
            return False
        t_last = self.last_time         # (the newest sample's, as _t[-1], _psi[-1], _rate[-1])
        if t_last is not None:
            if t <= t_last:
                return False
            psi = self.last_psi + 0.5 * (self.last_rate + rate) * (t - t_last)
        else:
            psi = 0.0
        ts = self._t
        ts.append(t)
        self._psi.append(psi)
        self._rate.append(rate)
        self.last_time, self.last_psi, self.last_rate = t, psi, rate
        self.samples += 1
        if len(ts) > 64 and ts[32] < t - self.window_s:
            # Drop the samples older than the window, a batch at a time (lists, for bisect).
            k = bisect_right(ts, t - self.window_s) - 1
            del ts[:k], self._psi[:k], self._rate[:k]
        return True

    def rate(self, t: float) -> float:
        """Return the UAV's yaw rate, rad/s, at time t: linear between samples, 0 without any."""
        t_last = self.last_time     # (the newest sample's, as _t[-1]; _rate[-1] is last_rate)
        if t_last is None:
            return 0.0
        if t >= t_last:
            return self.last_rate
        ts, rates = self._t, self._rate
        if t <= ts[0]:
            return rates[0]
        j = len(ts) - 2     # the last interval (a frame's capture time, most often), else bisect
        if t < ts[j]:
            j = bisect_right(ts, t) - 1
        r0 = rates[j]
        return r0 + (t - ts[j]) / (ts[j + 1] - ts[j]) * (rates[j + 1] - r0)

    def psi(self, t: float) -> float:
        """Return the yaw (rad) at time t; beyond the samples the end rates hold."""
        t_last = self.last_time
        if t_last is None:
            return 0.0
        if t >= t_last:
            return self.last_psi + self.last_rate * (t - t_last)
        ts = self._t
        if t <= ts[0]:
            return self._psi[0] + self._rate[0] * (t - ts[0])
        j = len(ts) - 2     # the last interval (a frame's capture time, most often), else bisect
        if t < ts[j]:
            j = bisect_right(ts, t) - 1
        tj = ts[j]
        f = (t - tj) / (ts[j + 1] - tj)
        rates = self._rate
        r0 = rates[j]
        # The rate is linear between samples: integrate it exactly up to t.
        return self._psi[j] + (t - tj) * (r0 + 0.5 * f * (rates[j + 1] - r0))


class BearingTracker:
    """
    A constant-velocity Kalman filter on the target's azimuth in the yaw-stabilised frame.

    `accel_deg_s2`: the spectral density's square root of the azimuth's acceleration
    (how fast the bearing rate may change); `meas_deg`: one frame's bearing error (1 sigma);
    `init_rate_deg_s`: the prior spread of the rate at (re)start; a frame more than
    `gate_sigma` innovation sigmas off, or more than `max_gap_s` after the last, restarts
    the filter (another target, or the target back after a loss). It starts at the rate
    `start_rate()` returns (deg/s; set the attribute, a callable), 0 while it is None.

    `meas_max_deg` > `meas_deg` estimates the measurement variance from the innovations
    (`r_est`, between meas_deg² and meas_max_deg²; adapt_r()): a noisier estimator than
    meas_deg says is then filtered and gated for the noise it has.

    `rate_accel` > 0 lets the acceleration grow with the rate: a target passing at constant
    velocity has |ä| = 2 tan(β) ȧ² (β its angle from the closest approach, ȧ in rad/s), so a
    fast-moving bearing is also a fast-changing one. The process noise's density is then
    accel_deg_s2² + (rate_accel · ȧ² · π/180)², ȧ the filter's own rate in deg/s (q_at();
    docs/prediction.md).
    """

    def __init__(self, accel_deg_s2: float = 60.0, meas_deg: float = 0.5,
                 init_rate_deg_s: float = 30.0, gate_sigma: float = 6.0,
                 max_gap_s: float = 0.5, meas_max_deg: float = 0.0,
                 rate_accel: float = 0.0) -> None:
        self.q = accel_deg_s2 ** 2
        self.q_rate = (rate_accel * DEG) ** 2
        self.r = meas_deg ** 2
        self.r_max = max(self.r, meas_max_deg ** 2)
        self.r_est = self._r_avg = self.r   # the measurement variance in use, its average
        self.init_rate_var = init_rate_deg_s ** 2
        self.gate_sigma = gate_sigma    # (a property: its square kept for the gate)
        self.max_gap_s = max_gap_s
        # A callable returning the rate (deg/s) a (re)started filter starts with, or None: 0.
        self.start_rate = None
        self.restart()
        self.restarts = 0
        self._innov2_sum = 0.0
        self._innov_n = 0

    def restart(self) -> None:
        """Forget the target (the next frame starts the filter afresh)."""
        self.t: Optional[float] = None
        self.a = self.a_dot = 0.0
        self.p00 = self.p01 = self.p11 = 0.0

    @property
    def gate_sigma(self) -> float:
        """Innovation sigmas beyond which a frame restarts the filter."""
        return self._gate_sigma

    @gate_sigma.setter
    def gate_sigma(self, value: float) -> None:
        self._gate_sigma = value
        self._gate2 = value ** 2

    @property
    def started(self) -> bool:
        """Whether the filter holds a target."""
        return self.t is not None

    def innovation_rms_deg(self) -> float:
        """Return the RMS of the innovations since the last call (NaN without any); resets."""
        n, s = self._innov_n, self._innov2_sum
        self._innov_n, self._innov2_sum = 0, 0.0
        return math.sqrt(s / n) if n else float('nan')

    def q_at(self, rate_deg_s: float) -> float:
        """Return the process noise density (deg²/s³) at a bearing rate (deg/s)."""
        r2 = rate_deg_s * rate_deg_s
        return self.q + self.q_rate * r2 * r2

    def _propagated(self, dt: float) -> tuple:
        """Return (a, a_dot, p00, p01, p11) propagated by dt seconds."""
        q = self.q_at(self.a_dot)
        p00 = self.p00 + dt * (2.0 * self.p01 + dt * self.p11) + q * dt ** 3 / 3.0
        p01 = self.p01 + dt * self.p11 + q * dt * dt / 2.0
        p11 = self.p11 + q * dt
        return self.a + self.a_dot * dt, self.a_dot, p00, p01, p11

    def innovation2(self, t: float, azimuth_deg: float, r_scale: float = 1.0) -> float:
        """
        Return the squared innovation of an azimuth at t over its variance (no update).

        r_scale: this frame's measurement variance in units of r_est (see update).
        """
        if self.t is None:
            raise ValueError('the tracker holds no target: update it first')
        a, _, p00, _, _ = self._propagated(max(0.0, t - self.t))
        nu = azimuth_deg - a
        return nu * nu / (p00 + r_scale * self.r_est)

    def update(self, t: float, azimuth_deg: float, r_scale: float = 1.0) -> float:
        """
        Take one frame's azimuth (deg) captured at t (s); return the innovation (deg).

        r_scale: this frame's measurement variance is r_scale * r_est (a frame known to be
        worse than the others, e.g. a box cut by the image border).
        """
        t_last = self.t
        if t_last is not None and (t - t_last > self.max_gap_s or t < t_last):
            self.restart()
            self.restarts += 1
            t_last = None
        if t_last is None:
            return self._start(t, azimuth_deg, r_scale)
        # _propagated(t - t_last), inline (this runs per frame)
        dt, a_dot, p01, p11 = t - t_last, self.a_dot, self.p01, self.p11
        r2 = a_dot * a_dot
        q = self.q + self.q_rate * r2 * r2
        dp11, qdt = dt * p11, q * dt      # (each written twice in _propagated)
        p00 = self.p00 + dt * (2.0 * p01 + dp11) + q * dt ** 3 / 3.0
        p01 = p01 + dp11 + qdt * dt / 2.0
        p11 = p11 + qdt
        a = self.a + a_dot * dt
        nu = azimuth_deg - a
        s = p00 + r_scale * self.r_est
        if nu * nu > self._gate2 * s:        # gate_sigma ** 2
            self.restart()
            self.restarts += 1
            return self._start(t, azimuth_deg, r_scale)
        r_max, r = self.r_max, self.r
        if r_max > r:       # adapt_r((nu * nu - p00) / r_scale), inline
            avg = self._r_avg
            avg += ((nu * nu - p00) / r_scale - avg) / R_ADAPT_FRAMES
            self._r_avg = avg
            avg = avg if avg > r else r         # min(r_max, max(r, avg)), NaN as they take it
            self.r_est = r_est = avg if avg < r_max else r_max
            s = p00 + r_scale * r_est
        k0, k1 = p00 / s, p01 / s
        self.a, self.a_dot = a + k0 * nu, a_dot + k1 * nu
        self.p00, self.p01, self.p11 = (1.0 - k0) * p00, (1.0 - k0) * p01, p11 - k1 * p01
        self.t = t
        self._innov2_sum += nu * nu
        self._innov_n += 1
        return nu

    def _start(self, t, azimuth_deg, r_scale):
        """Start the filter (restarted) on one frame: its azimuth, start_rate; return 0.0."""
        self.t, self.a = t, azimuth_deg
        self.a_dot = self.start_rate() if self.start_rate is not None else 0.0
        self.p00, self.p01, self.p11 = r_scale * self.r_est, 0.0, self.init_rate_var
        return 0.0

    def adapt_r(self, sample_deg2: float) -> None:
        """
        Move r_est toward one sample of the measurement variance, ν² − P₀₀ (deg²).

        An innovation's expected square is P₀₀ + R (P₀₀ propagated, as the filter models it),
        so ν² − P₀₀ is a sample of R: its exponential average over R_ADAPT_FRAMES frames,
        kept within [r, r_max], is the estimate (innovation-based adaptive estimation;
        docs/prediction.md).
        """
        self._r_avg += (sample_deg2 - self._r_avg) / R_ADAPT_FRAMES
        self.r_est = min(self.r_max, max(self.r, self._r_avg))

    def set_noise(self, q: float, r: float, r_max: float, q_rate: float = 0.0) -> None:
        """
        Take new noise levels (variances, deg²/s³ and deg²): the filter restarts.

        q_rate: (rate_accel in 1/deg)², the rate-dependent part of the process noise.
        """
        self.q, self.r, self.r_max, self.q_rate = q, r, max(r, r_max), q_rate
        self.r_est = self._r_avg = r
        self.restart()

    def share_noise(self, other: 'BearingTracker') -> None:
        """Take `other`'s measurement variance estimate (the same detector, another track)."""
        self.r_est, self._r_avg = other.r_est, other._r_avg

    def predict(self, t: float, psi_deg: float = 0.0) -> Prediction:
        """Return the bearing at time t, the camera's yaw then being psi_deg (the gyro's)."""
        if self.t is None:
            raise ValueError('the tracker holds no target: update it first')
        dt = t - self.t
        d = dt if dt > 0.0 else 0.0     # _propagated(max(0.0, dt)), inline: a and p00
        a_dot = self.a_dot
        r2 = a_dot * a_dot
        q = self.q + self.q_rate * r2 * r2
        p00 = self.p00 + d * (2.0 * self.p01 + d * self.p11) + q * d ** 3 / 3.0
        return tuple_new(Prediction, (self.a + a_dot * d + psi_deg, a_dot, p00, dt))
