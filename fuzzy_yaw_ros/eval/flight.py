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
Closed-loop flight: whether the yaw correction keeps a moving UGV in view.

The simulator's arena with a turning UAV: each published correction becomes a yaw-rate
command the UAV follows with a first-order lag, integrated exactly between events
(docs/flight.md, the loop). Scenarios: eval.flight_scene; controllers: eval.flight_node.
No rclpy: ros/flight_live.py flies the same loop with the real yaw_node.
"""

from dataclasses import asdict, dataclass
import heapq
import math
from typing import Any, Optional

import numpy as np

from .flight_node import (BUILTIN_CONTROLLERS, Controller, controllers_from,  # noqa: F401
                          in_process_node, InProcessNode, node_settings_for, OracleModel,
                          PinholeModel, through_message)
from .flight_realism import tilt_angles
from .flight_scene import (FlightConfig, LEG_KINDS, make_scenario, MIXED_LEGS,  # noqa: F401
                           Scenario, SCENARIOS, scene_camera)
from ..data.simulator import (body_to_optical, detect, DISTRACTOR_CLASS, person_at,
                              PERSON_SIZE, POSE_RATE_HZ, project_boxes, rot_zyx, UGV_CLASS,
                              ugv_scores, visible_box)
from ..data.simulator import config_record as scene_record, Simulation, write_bag
from ..data.sync import relative_bearing_deg

UAV_WALL_MARGIN_M = 0.5


# Event kinds, in the order they are handled when they fall on the same time.
COMMAND, POSE, CAPTURE, INFO, DETECTIONS = range(5)


def _camera_pose(sim, pos, ypr, r_bc):
    """(camera centre (1, 3), world-from-optical rotation (1, 3, 3)) of a body pose."""
    r_wb = rot_zyx(ypr[0], ypr[1], ypr[2])
    return pos[None, :] + r_wb @ np.asarray(sim.camera_offset_m), r_wb @ r_bc


class _Yaw:
    """The UAV's yaw: rate follows the command with a first-order lag, integrated exactly."""

    def __init__(self, psi, tau):
        self.psi, self.rate, self.command, self.tau = psi, 0.0, 0.0, tau

    def advance(self, h):
        if h <= 0.0:
            return
        e = math.exp(-h / self.tau)
        d = self.rate - self.command
        self.psi += self.command * h + d * self.tau * (1.0 - e)
        self.rate = self.command + d * e


@dataclass
class Flight:
    """What one controller did on one scenario."""

    controller: str
    pose_t: np.ndarray        # (P,)
    uav_pos: np.ndarray       # (P, 3) true body position
    uav_ypr: np.ndarray       # (P, 3) true yaw (unwrapped), pitch, roll
    yaw_rate: np.ndarray      # (P,) rad/s, CCW
    frame_t: np.ndarray       # (F,)
    bearing_deg: np.ndarray   # (F,) true bearing of the UGV from the camera axis
    in_view: np.ndarray       # (F,) bool: the noise-free box is detectable (no miss drawn)
    detections: list          # (F,) [(class_id, score, box)] as published
    ugv_box: np.ndarray       # (F, 4) published UGV box, NaN when not detected
    visible_fraction: np.ndarray
    outputs: list             # [(t, value)] yaw corrections as they reached the autopilot
    node_counters: dict
    ugv_xy: np.ndarray        # (P, 2) the UGV's path
    estimate_deg: np.ndarray  # (F,) the node's answer to each frame (model degrees), or NaN
    elapsed_s: float = 0.0    # wall time of the flight
    # (N, 5) per frame answer: publish time, frame, value, true bearing and the UAV's yaw
    # rate (deg/s) at the publish time; None when the node does not tell (live)
    publish: Optional[np.ndarray] = None
    # (P,) rad/s, CCW: what the gyro measured (the body's yaw rate, hover wander included)
    gyro_z: Optional[np.ndarray] = None


def fly(scn, node=None, progress=None):
    """
    Fly `scn` with `node` (None = no yaw control); return a Flight.

    `node` is a link to the node (InProcessNode or the live one): it is told
    every CameraInfo and detection frame at its arrival time and the UAV's yaw rate at
    every pose sample (its gyro), and answers with (time, value, command): yaw corrections
    in the node's output convention and, from a node that commands (prediction, oracle_ff),
    the yaw-rate command itself.
    """
    return _Loop(scn, node, progress).run()


class _Loop:
    """One flight's state and its event handlers (fly's loop)."""

    def __init__(self, scn, node, progress):
        sim, fc = scn.sim, scn.flight
        self.scn, self.node, self.progress = scn, node, progress
        self.r_bc = body_to_optical(sim.camera_pitch_deg, sim.camera_yaw_offset_deg)
        self.camera = scene_camera(sim)
        self.home = np.asarray(sim.uav_position, dtype=float)
        self.yaw = _Yaw(math.radians(sim.uav_heading_deg), fc.yaw_tau_s)
        self.max_rate = math.radians(fc.max_yaw_rate_deg_s)
        self.offset = np.zeros(3)        # stand-off translation from the hover set point
        self.velocity = np.zeros(3)
        self.tilt = (0.0, 0.0)           # (pitch, roll) rad of the stand-off's acceleration
        self.half = np.asarray(sim.arena_size, dtype=float) / 2.0 - UAV_WALL_MARGIN_M
        n_pose, n_frames = len(scn.pose_t), len(scn.frame_t)
        self.uav_pos, self.uav_ypr = np.empty((n_pose, 3)), np.empty((n_pose, 3))
        self.rates, self.gyro_z = np.empty(n_pose), np.empty(n_pose)
        self.bearing, self.in_view = np.empty(n_frames), np.zeros(n_frames, dtype=bool)
        self.vis_all, self.ugv_box = np.zeros(n_frames), np.full((n_frames, 4), np.nan)
        self.detections = [None] * n_frames
        self.outputs = []
        self.commands = []               # heap of (time, seq, value, command)
        self._seq = 0
        self.now = 0.0
        self.stamp0 = int(round(sim.start_epoch * 1e9))
        self.clock_offset = sim.camera_clock_offset_ms / 1e3

    def events(self):
        """Return every event of the flight, (time, kind, index), in the order handled."""
        scn = self.scn
        events = [(t, POSE, i) for i, t in enumerate(scn.pose_t.tolist())]
        events += [(t, CAPTURE, k) for k, t in enumerate(scn.frame_t.tolist())]
        if self.node is not None:
            events += [(t, INFO, k) for k, t in enumerate(scn.info_recv.tolist())]
            events += [(t, DETECTIONS, k) for k, t in enumerate(scn.frame_recv.tolist())]
        events.sort()
        return events

    def run(self):
        """Handle every event; return the Flight."""
        node, scn = self.node, self.scn
        handlers = {POSE: self.pose, CAPTURE: self.capture, INFO: self.info,
                    DETECTIONS: self.frame}
        for t, kind, i in self.events():
            self.apply_commands(t)
            self.advance(t)
            handlers[kind](t, i)
            if node is not None:
                self.take(node.answers(t))
        n_frames = len(scn.frame_t)
        return Flight(node.name if node is not None else 'none', scn.pose_t, self.uav_pos,
                      self.uav_ypr, self.rates, scn.frame_t, self.bearing, self.in_view,
                      self.detections, self.ugv_box, self.vis_all, self.outputs,
                      node.counters() if node is not None else {}, scn.ugv[:, :2],
                      node.estimates(n_frames) if node is not None
                      else np.full(n_frames, np.nan),
                      publish=self.publish_truth(getattr(node, 'published', None)),
                      gyro_z=self.gyro_z)

    def publish_truth(self, published: Optional[list]) -> Optional[np.ndarray]:
        """(N, 5) the answers with the true bearing and yaw rate at their publish time."""
        if published is None:
            return None
        out = np.full((len(published), 5), np.nan)
        if not len(published):
            return out
        out[:, :3] = np.asarray(published, dtype=float)
        out[:, 3], out[:, 4] = truth_at(self.scn, self.uav_pos, self.uav_ypr, self.rates,
                                        out[:, 0])
        return out

    def apply_commands(self, t):
        """Every correction that reached the autopilot by time t sets the yaw-rate command."""
        fc, commands = self.scn.flight, self.commands
        while commands and commands[0][0] <= t:
            t_cmd, _, value, command = heapq.heappop(commands)
            self.advance(t_cmd)
            if command is None:
                if value is None:
                    continue
                command = fc.gain * self.node.yaw_left_rad(value)
            self.yaw.command = max(-self.max_rate, min(self.max_rate, command))

    def advance(self, t):
        """Integrate the yaw (and the stand-off translation) up to time t."""
        h = t - self.now
        if h > 0:
            self.yaw.advance(h)
            if self.scn.flight.standoff_m > 0:
                home, half = self.home, self.half
                self.offset[:] = self.offset + self.velocity * h
                self.offset[:2] = np.clip(self.offset[:2], -half - home[:2], half - home[:2])
            self.now = t

    def take(self, answers):
        """Queue the node's answers for the autopilot."""
        for t_out, value, command in answers:
            self._seq += 1
            heapq.heappush(self.commands, (t_out, self._seq, value, command))
            if value is not None:
                self.outputs.append((t_out, value))

    def _bracket(self, t):
        j = min(max(int(t * POSE_RATE_HZ), 0), len(self.scn.pose_t) - 2)
        return j, (t - self.scn.pose_t[j]) * POSE_RATE_HZ

    def body_at(self, t):
        """Return the UAV body's (position, yaw/pitch/roll) at time t."""
        hover_pos, hover_ypr = self.scn.hover
        j, f = self._bracket(t)
        wander = hover_pos[j] + (hover_pos[j + 1] - hover_pos[j]) * f
        att = hover_ypr[j] + (hover_ypr[j + 1] - hover_ypr[j]) * f
        return (self.home + self.offset + wander,
                np.array([self.yaw.psi + att[0], att[1] + self.tilt[0], att[2] + self.tilt[1]]))

    def ugv_at(self, t):
        """Return the UGV's (centre, heading) at time t."""
        scn = self.scn
        j, f = self._bracket(t)
        g = scn.ugv[j] + (scn.ugv[j + 1] - scn.ugv[j]) * f
        return np.array([g[0], g[1], scn.sim.ugv_size[2] / 2.0]), g[2]

    def pose(self, t, i):
        """Record the UAV at a 100 Hz pose sample; steer the stand-off."""
        hover_pos, hover_ypr = self.scn.hover
        fc = self.scn.flight
        pos = self.home + self.offset + hover_pos[i]
        if fc.standoff_m > 0:
            dt = 1.0 / POSE_RATE_HZ
            old = self.velocity.copy()
            self.velocity[:] = _standoff_velocity(fc, pos, self.scn.ugv[i], self.velocity, dt)
            if fc.tilt > 0:   # the airframe tilts to accelerate (eval.flight_realism)
                self.tilt = tilt_angles((self.velocity - old) / dt, self.yaw.psi, fc.tilt)
        ypr = np.array([self.yaw.psi + hover_ypr[i, 0], hover_ypr[i, 1] + self.tilt[0],
                        hover_ypr[i, 2] + self.tilt[1]])
        self.uav_pos[i], self.uav_ypr[i], self.rates[i] = pos, ypr, self.yaw.rate
        self.gyro_z[i] = self.gyro_rate(i)
        if self.node is not None:
            self.node.gyro(t, self.stamp0 + int(round(t * 1e9)), float(self.gyro_z[i]))
        if self.progress is not None and i % 100 == 0:
            self.progress(t)

    def gyro_rate(self, i: int) -> float:
        """
        Return what the UAV's gyro measures at pose sample i (rad/s, positive = left).

        The body's true yaw rate: the commanded turn's plus the hover's yaw wander's (over the
        last sample period, as an IMU averaging over its period reports it).
        """
        wander = self.scn.hover[1][:, 0]
        return self.yaw.rate + (float(wander[i] - wander[i - 1]) * POSE_RATE_HZ if i else 0.0)

    def capture(self, t, i):
        """Capture frame i: the truth, and what the detector will publish."""
        sim, scn = self.scn.sim, self.scn
        pos, ypr = self.body_at(t)
        cam_pos, r_wc = _camera_pose(sim, pos, ypr, self.r_bc)
        g_pos, g_yaw = self.ugv_at(t)
        raw, front = project_boxes(sim, cam_pos, r_wc, g_pos[None, :], np.array([g_yaw]),
                                   sim.ugv_size)
        clean, clean_vis = visible_box(sim, raw, front)
        self.in_view[i] = bool(front[0] and clean_vis[0] >= sim.min_visible_fraction
                               and clean[0, 2] - clean[0, 0] >= 3.0
                               and clean[0, 3] - clean[0, 1] >= 3.0)
        self.bearing[i] = relative_bearing_deg(g_pos[0] - pos[0], g_pos[1] - pos[1], ypr[0],
                                               sim.camera_yaw_offset_deg)
        self.detections[i], self.vis_all[i], box = _frame_detections(scn, i, raw, front,
                                                                     cam_pos, r_wc, t)
        if box is not None:
            self.ugv_box[i] = box
        if self.node is not None:
            self.node.captured(i, self.bearing[i], box, self._bearing_rate(t, pos))

    def _bearing_rate(self, t, pos, h=0.005):
        """Return the UGV's true bearing rate in the yaw-stabilised frame (deg/s, + = right)."""
        a = [self.ugv_at(s)[0] for s in (t - h, t + h)]
        az = [math.atan2(g[1] - pos[1], g[0] - pos[0]) for g in a]
        d = (az[1] - az[0] + math.pi) % (2.0 * math.pi) - math.pi
        return -math.degrees(d / (2.0 * h))

    def info(self, t, i):
        """Hand the node a CameraInfo."""
        self.node.camera_info(t, self.camera)

    def frame(self, t, i):
        """Hand the node frame i's detections."""
        stamp_ns = self.stamp0 + int(round((self.scn.frame_t[i] + self.clock_offset) * 1e9))
        self.node.detections(t, i, self.detections[i], stamp_ns)


def truth_at(scn: Any, uav_pos: np.ndarray, uav_ypr: np.ndarray, rates: np.ndarray,
             t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (true bearing deg, UAV yaw rate deg/s) at times t from a flight's 100 Hz truth."""
    pose_t = scn.pose_t
    x, y = (np.interp(t, pose_t, uav_pos[:, j]) for j in (0, 1))
    yaw = np.interp(t, pose_t, uav_ypr[:, 0])
    gx, gy = (np.interp(t, pose_t, scn.ugv[:, j]) for j in (0, 1))
    offset = scn.sim.camera_yaw_offset_deg
    bearing = [relative_bearing_deg(a, b, c, offset) for a, b, c in zip(gx - x, gy - y, yaw)]
    return np.asarray(bearing, dtype=float), np.degrees(np.interp(t, pose_t, rates))


def _standoff_velocity(fc, pos, ugv, velocity, dt):
    """Horizontal velocity towards/away from the UGV (motion capture), first-order."""
    d = np.array([ugv[0] - pos[0], ugv[1] - pos[1], 0.0])
    dist = math.hypot(d[0], d[1])
    if dist < 1e-6:
        return velocity
    speed = fc.standoff_gain * (dist - fc.standoff_m)
    speed = max(-fc.max_speed_m_s, min(fc.max_speed_m_s, speed))
    target = d / dist * speed
    return velocity + (target - velocity) * min(1.0, dt / fc.speed_tau_s)


def _frame_detections(scn, k, raw, front, cam_pos, r_wc, t):
    """
    Return the detector's output of frame k.

    (candidates in output order, visible fraction, box).
    """
    sim, d = scn.sim, scn.draws
    boxes, vis, seen = detect(sim, raw, front, d['noise'][k:k + 1], d['miss'][k:k + 1])
    dets, box = [], None
    if seen[0]:
        box = tuple(map(float, boxes[0]))
        dets.append((UGV_CLASS, float(ugv_scores(vis, d['score'][k:k + 1])[0]), box))
    if scn.person is not None:
        p_pos, p_yaw = person_at(scn.pose_t, scn.person, np.array([t]))
        p_raw, p_front = project_boxes(sim, cam_pos, r_wc, p_pos, p_yaw, PERSON_SIZE)
        p_boxes, _, p_seen = detect(sim, p_raw, p_front, d['person_noise'][k:k + 1],
                                    d['person_miss'][k:k + 1])
        if p_seen[0]:
            dets.append((DISTRACTOR_CLASS, float(d['person_score'][k]),
                         tuple(map(float, p_boxes[0]))))
    dets.extend(scn.false_positives[k])
    if len(dets) > 1:                      # detector output order is not by score
        order = np.argsort(d['order'][k, :len(dets)], kind='stable')
        dets = [dets[j] for j in order]
    return dets, float(vis[0]), box


# --- metrics --------------------------------------------------------------------------

def out_of_view_runs(flight):
    """(losses, durations of the out-of-view runs that ended in view, in seconds)."""
    v, t = flight.in_view, flight.frame_t
    losses, durations, left = 0, [], None
    for k in range(1, len(v)):
        if v[k - 1] and not v[k]:
            losses += 1
            left = t[k - 1]
        elif v[k] and not v[k - 1] and left is not None:
            durations.append(float(t[k] - left))
            left = None
    return losses, durations


def flight_metrics(flights):
    """Return the metrics of one flight or of several pooled (same controller, several seeds)."""
    flights = [flights] if isinstance(flights, Flight) else list(flights)
    bearing = np.concatenate([f.bearing_deg[f.in_view] for f in flights])
    n_frames = sum(len(f.in_view) for f in flights)
    in_view = sum(int(f.in_view.sum()) for f in flights)
    losses, durations = 0, []
    for f in flights:
        n, d = out_of_view_runs(f)
        losses += n
        durations += d
    rates = np.degrees(np.concatenate([f.yaw_rate for f in flights]))
    publish = _publish_errors(flights)
    every = np.abs(np.concatenate([f.bearing_deg for f in flights]))   # in view or not
    a = np.abs(bearing)
    err = np.concatenate([np.abs(f.estimate_deg - f.bearing_deg)[
        np.isfinite(f.estimate_deg) & np.isfinite(f.ugv_box[:, 0])] for f in flights])
    return {
        'in_view_fraction': in_view / n_frames if n_frames else 0.0,
        'bearing_abs_mean_deg': float(a.mean()) if len(a) else None,
        'bearing_rms_deg': float(np.sqrt(np.mean(a * a))) if len(a) else None,
        'bearing_p95_deg': float(np.percentile(a, 95)) if len(a) else None,
        'losses': losses,
        'reacquire_median_s': float(np.median(durations)) if durations else None,
        'yaw_rate_rms_deg_s': float(np.sqrt(np.mean(rates * rates))),
        'n_frames': n_frames,
        'correction_error_deg': float(err.mean()) if len(err) else None,
        # Centring over every frame, a frame out of view counting with its true bearing.
        'bearing_rms_all_deg': float(np.sqrt(np.mean(every * every))) if len(every) else None,
        'within_2deg_fraction': float(np.mean(every <= 2.0)) if len(every) else 0.0,
        'within_5deg_fraction': float(np.mean(every <= 5.0)) if len(every) else 0.0,
        **publish,
    }


FAST_TURN_DEG_S = 60.0


def _publish_errors(flights):
    """
    Open-loop error at the publish time: mean |answer - true bearing then| (deg).

    Over the answers to frames with a detected UGV: all of them, and those published while the
    UAV turned faster than FAST_TURN_DEG_S. Empty when a flight does not tell (live).
    """
    if any(f.publish is None for f in flights):
        return {}
    rows = [f.publish[np.isfinite(f.ugv_box[f.publish[:, 1].astype(int), 0])]
            for f in flights if len(f.publish)]
    rows = np.concatenate(rows) if rows else np.empty((0, 5))
    err = np.abs(rows[:, 2] - rows[:, 3])
    fast = np.abs(rows[:, 4]) > FAST_TURN_DEG_S
    return {'publish_error_deg': float(err.mean()) if len(err) else None,
            'publish_error_fast_deg': float(err[fast].mean()) if fast.any() else None,
            'fast_turn_answers': int(fast.sum())}


def config_record(sim, flight, settings):
    """Return the full configuration as JSON-ready dicts."""
    return {'scene': scene_record(sim), 'flight': asdict(flight), 'node': dict(settings)}


def write_flight_bag(scn, flight, out, gyro=True):
    """
    Write one flight as a rosbag2 recording (the simulator's writer); {topic: count}.

    The poses are the flight's true ones plus the scenario's motion-capture
    noise, the detections and CameraInfo those the node got, so `extract`
    labels each frame with (up to that noise) the bearing the flight knows, and
    the camera mount goes on /tf_static, so `extract` finds the pitch. With
    `gyro`, /imu carries the gyro's yaw rate at every pose sample (Flight.gyro_z: what
    the node's `imu` input got in flight) and the true attitude.
    """
    sim = scn.sim
    n = len(scn.pose_t)
    ugv_pos = np.column_stack([scn.ugv[:, :2], np.full(n, sim.ugv_size[2] / 2.0)])
    ugv_ypr = np.column_stack([scn.ugv[:, 2], np.zeros((n, 2))])
    (uav_dp, uav_da), (ugv_dp, ugv_da) = scn.pose_noise
    record = Simulation(
        sim, scn.pose_t, (flight.uav_pos, flight.uav_ypr), (ugv_pos, ugv_ypr),
        (flight.uav_pos + uav_dp, flight.uav_ypr + uav_da), (ugv_pos + ugv_dp, ugv_ypr + ugv_da),
        scn.pose_recv[0], scn.pose_recv[1], scn.frame_t,
        scn.frame_t + sim.camera_clock_offset_ms / 1e3, scn.frame_recv, scn.info_recv,
        flight.detections, flight.ugv_box, flight.bearing_deg, flight.visible_fraction,
        gyro_z=np.asarray(flight.yaw_rate if flight.gyro_z is None else flight.gyro_z,
                          dtype=float) if gyro else None)
    return write_bag(record, out, tf_static='/tf_static')  # the mount, as simulate --tf-static
