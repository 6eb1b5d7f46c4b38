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
Prediction (setting `prediction`): the bearing for the publish time, and a yaw-rate command.

Each frame's bearing goes into core.tracker; the pipeline publishes the bearing predicted for
now + prediction_lead_s and the yaw_rate_command law's output (docs/prediction.md).
"""

import functools
import math
from typing import Any, NamedTuple, Optional

from ..core.tracker import BearingTracker, YawHistory

GYRO_SOURCES = ('imu', 'odom')
# A gyro older than this is not used: the tracker falls back to the detections alone.
GYRO_STALE_S = 0.5


def command_law(theta_deg: float, rate_deg_s: float, settings: dict[str, Any]) -> float:
    """
    Return the yaw-rate command (rad/s, positive = turn left) of the module doc.

    theta_deg: the bearing (positive = target right); rate_deg_s: the target's bearing rate
    in the yaw-stabilised frame (positive = moving right).
    """
    command = -math.radians(settings['yaw_rate_gain'] * theta_deg
                            + settings['yaw_rate_feedforward'] * rate_deg_s)
    limit = math.radians(settings['max_yaw_rate_command_deg_s'])
    return max(-limit, min(limit, command))


class PredictedOutput(NamedTuple):
    """What a published value was predicted from (the node's extra outputs)."""

    stamp_ns: int            # the publish time: header.stamp of the stamped outputs
    capture_stamp_ns: int    # the detection's header stamp the value came from (0 = unset)
    command: Optional[float]  # yaw_rate_command, rad/s positive = turn left; None = none
    rate_deg_s: float        # the target's bearing rate (yaw-stabilised, positive = right)
    variance_deg2: float     # of the predicted bearing


_output = functools.partial(tuple.__new__, PredictedOutput)


class Predictor:
    """The tracker, the gyro and the command law of one pipeline."""

    def __init__(self, settings):
        self.yaw = YawHistory()
        self.tracker = BearingTracker()
        self.apply(settings)
        self.gyro_in = dict.fromkeys(GYRO_SOURCES, 0)
        self.gyro_rejected = 0
        self.source = ''
        self.predicted = 0
        self.horizon_clamped = 0
        self.last_horizon_s = float('nan')

    def apply(self, settings: dict[str, Any]) -> None:
        """Take the prediction settings (the tracker's noise levels restart it)."""
        self.settings = settings
        tr = self.tracker
        accel, meas = settings['prediction_accel_deg_s2'], settings['prediction_meas_deg']
        if (tr.q, tr.r) != (accel ** 2, meas ** 2):
            tr.q, tr.r = accel ** 2, meas ** 2
            tr.restart()
        tr.max_gap_s = settings['target_timeout']

    def restart(self) -> None:
        """Forget the target (filters restart: a stamp jump, a lost target)."""
        self.tracker.restart()

    def gyro(self, source: str, stamp_ns: int, rate: float) -> bool:
        """Take one gyro sample (source 'imu' or 'odom'); False when not used."""
        if not math.isfinite(rate) or stamp_ns <= 0:
            self.gyro_rejected += 1
            return False
        self.gyro_in[source] += 1
        if source != self.source:
            # The IMU, once heard, is preferred; odometry serves while there is no IMU.
            if self.source == 'imu' and not self._stale(stamp_ns * 1e-9):
                return False
            self.source = source
            self.yaw.clear()          # another origin of the yaw: the tracker starts again
            self.tracker.restart()
        if not self.yaw.add(stamp_ns * 1e-9, rate):
            if self.yaw.last_time is not None and stamp_ns * 1e-9 < self.yaw.last_time - 1.0:
                self.yaw.clear()          # the source's clock jumped back: start again
                self.tracker.restart()
                return self.yaw.add(stamp_ns * 1e-9, rate)
            return False
        return True

    def _stale(self, t):
        last = self.yaw.last_time
        return last is None or t - last > GYRO_STALE_S

    def bearing(self, theta: float, stamp_ns: int, now_ns: int) -> float:
        """Track theta (deg) captured at stamp_ns; return (bearing at publish time, t_pub s)."""
        s = self.settings
        t_now = now_ns * 1e-9
        t_cap = stamp_ns * 1e-9 if stamp_ns else t_now
        yaw = self.yaw
        last = yaw.last_time
        gyro_ok = last is not None and t_now - last <= GYRO_STALE_S
        psi_cap = math.degrees(yaw.psi(t_cap)) if gyro_ok else 0.0
        self.tracker.update(t_cap, theta - psi_cap)
        horizon = t_now + s['prediction_lead_s'] - t_cap
        limit = s['prediction_max_horizon_s']
        if not 0.0 <= horizon <= limit:
            self.horizon_clamped += 1
            horizon = max(0.0, min(limit, horizon))
        t_pub = t_cap + horizon
        psi_pub = math.degrees(yaw.psi(t_pub)) if gyro_ok else 0.0
        p = self.tracker.predict(t_pub, psi_pub)
        self.predicted += 1
        self.last_horizon_s = horizon
        self._last = p
        return p[0]

    def output(self, theta_out: float, stamp_ns: int, now_ns: int) -> PredictedOutput:
        """Return the PredictedOutput of a published bearing theta_out (model degrees)."""
        p = self._last
        return _output((now_ns, stamp_ns, command_law(theta_out, p[1], self.settings), p[1],
                        p[2]))

    def lost_output(self, now_ns: int) -> PredictedOutput | None:
        """Return the PredictedOutput at a target loss (a zero command, or None)."""
        if self.settings['yaw_rate_lost_behavior'] != 'zero':
            return None
        return _output((now_ns, 0, 0.0, 0.0, math.nan))

    def status(self, now_ns: int) -> Any:
        """Return the diagnostics' prediction entries."""
        t = now_ns * 1e-9
        last = self.yaw.last_time
        rms = self.tracker.innovation_rms_deg()
        return {
            'prediction': 'on',
            'gyro_source': self.source or 'none (detections alone)',
            'gyro_age_s': f'{t - last:.3f}' if last is not None else 'never',
            'gyro_in.imu': str(self.gyro_in['imu']),
            'gyro_in.odom': str(self.gyro_in['odom']),
            'gyro_rejected': str(self.gyro_rejected),
            'tracker_innovation_rms_deg': f'{rms:.3f}' if math.isfinite(rms) else 'n/a',
            'tracker_restarts': str(self.tracker.restarts),
            'prediction_horizon_s': f'{self.last_horizon_s:.4f}',
            'prediction_horizon_clamped': str(self.horizon_clamped),
        }
