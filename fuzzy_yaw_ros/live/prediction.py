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

import copy
import math
from typing import Any, NamedTuple, Optional, Sequence

from ..core.accel_tracker import AccelBearingTracker
from ..core.tracker import DEG, tuple_new, YawHistory

GYRO_SOURCES = ('imu', 'odom')
# A gyro older than this is not used: the tracker falls back to the detections alone.
GYRO_STALE_S = 0.5
# prediction_association gated: a new track's frames are at most this far apart (s).
TENTATIVE_MAX_GAP_S = 0.2
# A box within this many pixels of the image's edge is cut by it: the visible part's bearing
# is not the target's. The tracker takes it with BORDER_R_SCALE times the measurement
# variance (4x the error), and with prediction a track whose last box was such a box is not
# coasted: the target left the image (it is not occluded in it).
BORDER_PX = 1.0
BORDER_R_SCALE = 16.0
# Degrees per radian: x * TO_DEG is math.degrees(x), the same bits, without the call.
TO_DEG = 180.0 / math.pi
# prediction, gated: a box more than this many innovation sigmas off the track's prediction
# (inside the gate) updates it, but if the next frame has no box for the track the coast
# goes on from the track as it was before that box: one outlying box (a false positive next
# to the target as it is hidden) does not set the rate the coast extrapolates.
OUTLIER_SIGMA = 3.0


def at_border(box: tuple[float, ...], width: float, height: float) -> bool:
    """Whether a box (x1, y1, x2, y2, pixels) touches the image's edge (BORDER_PX)."""
    return (box[0] <= BORDER_PX or box[1] <= BORDER_PX or box[2] >= width - BORDER_PX
            or box[3] >= height - BORDER_PX)


def command_law(theta_deg: float, rate_deg_s: float, settings: dict[str, Any]) -> float:
    """
    Return the yaw-rate command (rad/s, positive = turn left) of the module doc.

    theta_deg: the bearing (positive = target right); rate_deg_s: the target's bearing rate
    in the yaw-stabilised frame (positive = moving right).
    """
    command = -((settings['yaw_rate_gain'] * theta_deg
                 + settings['yaw_rate_feedforward'] * rate_deg_s) * DEG)     # math.radians
    limit = settings['max_yaw_rate_command_deg_s'] * DEG
    # max(-limit, min(limit, command)): a NaN command gives +limit, as they do
    command = command if command < limit else limit
    return command if command > -limit else -limit


class PredictedOutput(NamedTuple):
    """What a published value was predicted from (the node's extra outputs)."""

    stamp_ns: int            # the publish time: header.stamp of the stamped outputs
    capture_stamp_ns: int    # the detection's header stamp the value came from (0 = unset)
    command: Optional[float]  # yaw_rate_command, rad/s positive = turn left; None = none
    rate_deg_s: float        # the target's bearing rate (yaw-stabilised, positive = right)
    variance_deg2: float     # of the predicted bearing


class Predictor:
    """The tracker, the gyro and the command law of one pipeline."""

    def __init__(self, settings):
        self.yaw = YawHistory()
        self.tracker = AccelBearingTracker()
        self.tentative = AccelBearingTracker()   # gated: a new track, until it is confirmed
        self.tentative_hits = 0
        self._gap = False           # gated: the last frame gave the track no box
        self._held = None           # gated: the track with the box after a gap, unconfirmed
        self.gate_rejected = 0      # gated: frames whose boxes were all off the track
        self.coasted = 0            # gated: values published from the prediction alone
        self.at_border = False      # the track's last box touched the image's edge
        self._exit_noted = False    # (border_exits counts each exit once)
        self.border_exits = 0       # prediction, gated: exits through the edge (the target left)
        self._exiting = False       # coasting after such an exit (yaw_rate_exit_behavior clamp)
        self._box_command = 0.0     # the last command before it (rad/s): the exit's side
        self._before = None         # the track before an outlying box (OUTLIER_SIGMA), or None
        self.outliers_dropped = 0   # prediction, gated: such boxes a coast went on without
        for tr in (self.tracker, self.tentative):
            tr.start_rate = tr.accel.start_rate = self._start_rate
        self.apply(settings)
        self.gyro_in = dict.fromkeys(GYRO_SOURCES, 0)
        self.gyro_rejected = 0
        self.source = ''
        self.predicted = 0
        self.horizon_clamped = 0
        self.last_horizon_s = float('nan')
        self._cap_key = None        # (stamp_ns, now_ns, gyro samples) of _capture's answer
        self._cap = None
        self._frame = (0.0, False)  # the frame's capture time and gyro freshness (_start_rate)

    def apply(self, settings: dict[str, Any]) -> None:
        """Take the prediction settings (the tracker's noise levels restart it)."""
        self.settings = settings
        noise = (settings['prediction_accel_deg_s2'] ** 2, settings['prediction_meas_deg'] ** 2,
                 settings['prediction_meas_max_deg'] ** 2,
                 (settings['prediction_rate_accel'] * DEG) ** 2)
        for tr in (self.tracker, self.tentative):
            if (tr.q, tr.r, tr.r_max, tr.q_rate) != (noise[0], noise[1], max(noise[1:3]),
                                                     noise[3]):
                tr.set_noise(*noise)
            if tr.accel.qj != settings['prediction_publish_jerk_deg_s3'] ** 2:
                tr.set_jerk(settings['prediction_publish_jerk_deg_s3'])
            tr.max_gap_s = settings['target_timeout']
        self.gated = settings['prediction_association'] == 'gated'
        # bearing() and output() read these (per frame) as attributes
        self._lead_s, self._max_horizon_s = (settings['prediction_lead_s'],
                                             settings['prediction_max_horizon_s'])
        self._gain, self._feedforward = (settings['yaw_rate_gain'],
                                         settings['yaw_rate_feedforward'])
        self._command_limit = settings['max_yaw_rate_command_deg_s'] * DEG
        self._exit_min = settings['yaw_rate_exit_min_deg_s'] * DEG
        # how long after its last box a track coasts (coast, _frames_to_confirm)
        self._coast_limit = min(settings['prediction_coast_s'], settings['target_timeout'])

    def restart(self) -> None:
        """Forget the target (filters restart: a stamp jump, a lost target)."""
        self.tracker.restart()
        self.tentative.restart()
        self.tentative_hits = 0
        self._gap, self._held, self._before = False, None, None
        self.at_border = self._exiting = False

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
            self.restart()
        if not self.yaw.add(stamp_ns * 1e-9, rate):
            if self.yaw.last_time is not None and stamp_ns * 1e-9 < self.yaw.last_time - 1.0:
                self.yaw.clear()          # the source's clock jumped back: start again
                self.restart()
                return self.yaw.add(stamp_ns * 1e-9, rate)
            return False
        return True

    def _stale(self, t):
        last = self.yaw.last_time
        return last is None or t - last > GYRO_STALE_S

    def _capture(self, stamp_ns, now_ns):
        """(capture time s, the UAV's yaw then in degrees, whether the gyro is fresh)."""
        yaw = self.yaw
        key = (stamp_ns, now_ns, yaw.samples)
        if key == self._cap_key:      # associate's, for published
            return self._cap
        t_now = now_ns * 1e-9
        t_cap = stamp_ns * 1e-9 if stamp_ns else t_now
        last = yaw.last_time
        gyro_ok = last is not None and t_now - last <= GYRO_STALE_S
        self._cap_key = key
        self._cap = cap = t_cap, yaw.psi(t_cap) * TO_DEG if gyro_ok else 0.0, gyro_ok
        self._frame = t_cap, gyro_ok
        return cap

    def _start_rate(self):
        """
        Return the rate (deg/s) a track starts with: the target's, still in the camera.

        A new track's azimuth rate is not known; a following UAV turns with its target, so the
        target's bearing in the camera moves far less than its azimuth (on the realism-on
        flights RMS 8-9 against 17-21 deg/s, 16-21 against 66-70 in fast turns): the prior is the
        azimuth rate that keeps the bearing still, minus the UAV's yaw rate at the capture
        (zero without a fresh gyro; the filter's rate prior keeps its spread).
        """
        t_cap, gyro_ok = self._frame
        return -self.yaw.rate(t_cap) * TO_DEG if gyro_ok else 0.0

    def bearing(self, theta: float, stamp_ns: int, now_ns: int, border: bool = False) -> float:
        """
        Track theta (deg) captured at stamp_ns; return the bearing at the publish time.

        _capture, the tracker's update and _predicted in one (the same bits; this runs per
        frame): the publish time first, then the tracker's update_predict.
        """
        t_now = now_ns * 1e-9
        t_cap = stamp_ns * 1e-9 if stamp_ns else t_now
        horizon = t_now + self._lead_s - t_cap
        limit = self._max_horizon_s
        if not 0.0 <= horizon <= limit:
            self.horizon_clamped += 1
            horizon = max(0.0, min(limit, horizon))
        t_pub = t_cap + horizon
        yaw = self.yaw
        last = yaw.last_time
        if last is not None and t_now - last <= GYRO_STALE_S:
            self._frame = t_cap, True
            psi_cap = yaw.psi(t_cap) * TO_DEG     # psi(t_pub) beyond the newest sample, inline:
            psi_pub = ((yaw.last_psi + yaw.last_rate * (t_pub - last)) * TO_DEG if t_pub >= last
                       else yaw.psi(t_pub) * TO_DEG)
        else:
            self._frame = t_cap, False
            psi_cap = psi_pub = 0.0
        self._last = p = self.tracker.update_predict(
            t_cap, theta - psi_cap, BORDER_R_SCALE if border else 1.0, t_pub, psi_pub)
        self.at_border, self._exit_noted, self._exiting = border, False, False
        self.predicted += 1
        self.last_horizon_s = horizon
        return p[0]

    def associate(self, thetas: list, stamp_ns: int, now_ns: int,
                  border: Sequence[bool] = ()) -> Optional[int]:
        """
        Gated association: the index of the frame's bearing (deg) the track takes, or None.

        thetas[0] is the target choice's box. The box nearest the track's prediction within
        prediction_gate_sigma updates it; without one the frame feeds a tentative track
        (the box nearest it, else the first), which replaces the track once it has
        prediction_confirm_frames consistent frames (prediction_replace_frames while the track
        still coasts: _frames_to_confirm). None: nothing to publish from this frame
        (coast() may still). Call published() next when an index is returned. border[i]:
        box i touches the image's edge (at_border; BORDER_R_SCALE).
        """
        t_cap, psi_cap, _ = self._capture(stamp_ns, now_ns)
        az = [theta - psi_cap for theta in thetas]
        scale = [BORDER_R_SCALE if b else 1.0 for b in border] or [1.0] * len(az)
        k = self._associate(t_cap, az, scale)
        if k is not None:
            self.at_border, self._exit_noted = bool(border) and border[k], False
        return k

    def _associate(self, t_cap, az, scale):
        gate2 = self.settings['prediction_gate_sigma'] ** 2
        max_age = self.settings['target_timeout']
        held, self._held = self._held, None
        if held is not None:
            held = held[1]
            k, _ = self._nearest(held, t_cap, az, scale, gate2, max_age)
            if k is not None:               # the box after the gap is confirmed: take both
                self.tracker, self._gap, self._before = held, False, None
                self.tracker.update(t_cap, az[k], scale[k])
                return k
        k, d2 = self._nearest(self.tracker, t_cap, az, scale, gate2, max_age)
        if k is not None:
            if not self._gap:
                # An outlying box is kept aside until the next frame (coast); prediction only.
                self._before = (copy.copy(self.tracker) if d2 > OUTLIER_SIGMA * OUTLIER_SIGMA
                                and self.settings['prediction'] else None)
                self.tracker.update(t_cap, az[k], scale[k])
                return k
            # After a gap one box could be a false positive near the track, and a wrong rate
            # would then steer the coast: it waits for the next frame to agree.
            trial = copy.copy(self.tracker)
            trial.update(t_cap, az[k], scale[k])
            self._held = (t_cap, trial)
            return None
        self._gap = True
        if self.tracker.started:
            self.gate_rejected += 1
        tent = self.tentative
        tent.share_noise(self.tracker)     # the detector's noise, whichever track it feeds
        k, _ = self._nearest(tent, t_cap, az, scale, gate2, min(max_age, TENTATIVE_MAX_GAP_S))
        if k is None:
            tent.restart()
            k, self.tentative_hits = 0, 0
        tent.update(t_cap, az[k], scale[k])
        self.tentative_hits += 1
        if self.tentative_hits < self._frames_to_confirm(t_cap):
            return None
        self.tracker, self.tentative = tent, self.tracker     # confirmed: the new track
        self.tentative.restart()
        self._before = None
        self.tentative_hits, self._gap = 0, False
        return k

    def _frames_to_confirm(self, t_cap):
        """
        Return the frames a tentative track needs to become the track at t_cap.

        prediction_confirm_frames; with prediction, while the track still coasts (t_cap
        within the coast's limit of its last box), prediction_replace_frames if more: during
        an occlusion two false positives a few frames apart make a consistent pair (a new
        track's rate is unknown, its gate wide), and the pair taking over from the hidden
        target turned the UAV away from it.
        """
        s, tr = self.settings, self.tracker
        need = s['prediction_confirm_frames']
        if s['prediction'] and tr.started and s['prediction_replace_frames'] > need:
            if 0.0 <= t_cap - tr.t <= self._coast_limit:
                return s['prediction_replace_frames']
        return need

    @staticmethod
    def _nearest(tr, t_cap, az, scale, gate2, max_age):
        """(index of the azimuth nearest tr's prediction within the gate, or None; its d²)."""
        if not tr.started or not 0.0 <= t_cap - tr.t <= max_age:
            return None, math.inf
        d2 = [tr.innovation2(t_cap, a, r) for a, r in zip(az, scale)]
        k = min(range(len(d2)), key=d2.__getitem__)
        return (k, d2[k]) if d2[k] <= gate2 else (None, d2[k])

    def published(self, stamp_ns: int, now_ns: int) -> float:
        """Return the bearing at the publish time of the track just updated (associate)."""
        t_cap, _, gyro_ok = self._capture(stamp_ns, now_ns)
        self._exiting = False
        return self._predicted(t_cap, now_ns, gyro_ok)

    def coast(self, stamp_ns: int, now_ns: int, publish_time: bool = True) -> Optional[float]:
        """
        Return the track's bearing for a frame without a gated box, or None.

        For the publish time (publish_time; else for the frame's capture time: prediction
        off). Gated only, for at most prediction_coast_s (and target_timeout) past the last
        gated box: the prediction and the gyro carry the target through a short occlusion,
        its variance growing; beyond, None (the target is lost at target_timeout). For the
        publish time after a box at the image's edge (the target left the image) per
        yaw_rate_exit_behavior: hold, None; clamp, coasted, the command at the clamp (output).
        The track before an outlying box (OUTLIER_SIGMA) the last frame took is the one coasted.
        """
        if self._before is not None:
            if publish_time:
                self.tracker = self._before
                self.outliers_dropped += 1
            self._before = None
        tr = self.tracker
        if not (self.gated and tr.started):
            return None
        t_cap, psi_cap, gyro_ok = self._capture(stamp_ns, now_ns)
        self._gap = True
        if self._held is not None and self._held[0] != t_cap:
            self._held = None    # a box held after a gap is confirmed by the next frame or never
        if not 0.0 <= t_cap - tr.t <= self._coast_limit:
            return None
        if publish_time and self.at_border:
            self.border_exits += not self._exit_noted
            self._exit_noted = True
            if self.settings['yaw_rate_exit_behavior'] == 'hold':
                return None
        self._exiting = publish_time and self.at_border
        self.coasted += 1
        if not publish_time:
            return self.tracker.predict(t_cap, psi_cap)[0]
        return self._predicted(t_cap, now_ns, gyro_ok, box=False)

    def _predicted(self, t_cap, now_ns, gyro_ok, box=True):
        """
        Return the tracker's bearing for the publish time of a frame captured at t_cap.

        box: the frame's box updated the track (its bearing from the acceleration filter,
        core.accel_tracker); a coast's is the constant-velocity filter's.
        """
        s, yaw = self.settings, self.yaw
        t_now = now_ns * 1e-9
        horizon = t_now + s['prediction_lead_s'] - t_cap
        limit = s['prediction_max_horizon_s']
        if not 0.0 <= horizon <= limit:
            self.horizon_clamped += 1
            horizon = max(0.0, min(limit, horizon))
        t_pub = t_cap + horizon
        psi_pub = yaw.psi(t_pub) * TO_DEG if gyro_ok else 0.0
        p = (self.tracker.fresh_prediction(t_pub, psi_pub) if box
             else self.tracker.predict(t_pub, psi_pub))
        self.predicted += 1
        self.last_horizon_s = horizon
        self._last = p
        return p[0]

    def output(self, theta_out: float, stamp_ns: int, now_ns: int) -> PredictedOutput:
        """
        Return the PredictedOutput of a published bearing theta_out (model degrees).

        Coasting after an exit through the image's edge (yaw_rate_exit_behavior clamp) the
        command is the clamp, signed as the last command before the exit: the target left
        the image faster than the UAV turned after it, and what it does beyond the edge
        (a UGV passing under the UAV swings round ever faster) no extrapolation of the
        track follows. Only if that command was at least yaw_rate_exit_min_deg_s: a slower
        one's sign is noise (a centred UGV leaving through the bottom), the law's command.
        """
        p = self._last
        # command_law(theta_out, p[1], self.settings), inline
        command = -((self._gain * theta_out + self._feedforward * p[1]) * DEG)
        limit = self._command_limit
        command = command if command < limit else limit
        command = command if command > -limit else -limit
        if not self._exiting:
            self._box_command = command
        elif self._box_command and abs(self._box_command) >= self._exit_min:
            command = math.copysign(limit, self._box_command)
        return tuple_new(PredictedOutput, (now_ns, stamp_ns, command, p[1], p[2]))

    def lost_output(self, now_ns: int) -> PredictedOutput | None:
        """Return the PredictedOutput at a target loss (a zero command, or None)."""
        if self.settings['yaw_rate_lost_behavior'] != 'zero':
            return None
        return tuple_new(PredictedOutput, (now_ns, 0, 0.0, 0.0, math.nan))

    def status(self, now_ns: int) -> Any:
        """Return the diagnostics' prediction entries."""
        t = now_ns * 1e-9
        last = self.yaw.last_time
        rms = self.tracker.innovation_rms_deg()
        return {
            'prediction': 'on' if self.settings['prediction'] else 'off (a gated tracker)',
            'gyro_source': self.source or 'none (detections alone)',
            'gyro_age_s': f'{t - last:.3f}' if last is not None else 'never',
            'gyro_in.imu': str(self.gyro_in['imu']),
            'gyro_in.odom': str(self.gyro_in['odom']),
            'gyro_rejected': str(self.gyro_rejected),
            'tracker_innovation_rms_deg': f'{rms:.3f}' if math.isfinite(rms) else 'n/a',
            'tracker_meas_deg': f'{math.sqrt(self.tracker.r_est):.3f}',
            'tracker_restarts': str(self.tracker.restarts),
            'prediction_horizon_s': f'{self.last_horizon_s:.4f}',
            'prediction_horizon_clamped': str(self.horizon_clamped),
            'prediction_association': self.settings['prediction_association'],
            'tracker_gate_rejected': str(self.gate_rejected),
            'tracker_coasted': str(self.coasted),
            'tracker_border_exits': str(self.border_exits),
            'tracker_outliers_dropped': str(self.outliers_dropped),
        }
