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

The arena, camera, detector and hover of `fuzzy-yaw simulate` (data.simulator),
but the UAV turns: every yaw correction the node publishes becomes a yaw-rate
command  psi_dot_cmd = clamp(gain * yaw_correction, +-max_yaw_rate)  (radians,
positive = turn left, REP-103), and the yaw rate follows it with a first-order
lag (time constant yaw_tau_s), integrated exactly between events. The camera
captures at 30 Hz; each frame's detections reach the node after the detector's
latency, the node's answer reaches the autopilot `node_delay_ms` later; the
node's target timeout runs every 50 ms. When the node says nothing (target
lost with lost_target_behavior=silent) the last command holds; with `zero` the
node's 0.0 stops the turn. Optionally the UAV also translates, on motion
capture, to keep a stand-off distance from the UGV.

Everything that is not the controller is drawn before the flight from the
seed (the UGV's path, hover wander, frame times, detector noise, misses,
scores, latencies, distractor, false positives), so every controller of one
seed flies the same scenario, and a run is deterministic.

Controllers: a model file (through the node's own pipeline, fuzzy_yaw_ros.live,
exactly as the node runs it), `oracle` (the same pipeline with the model
replaced by the motion-capture bearing of the frame: the limit), `pinhole`
(the calibrated pinhole bearing of the box centre, no training) and `none`
(no yaw control: the floor).

No rclpy here: the live variant (ros/flight_live.py) drives the same loop with
the real yaw_node process at the other end of a loopback DDS link.
"""

from dataclasses import asdict, dataclass, replace
import heapq
import math

import numpy as np

from ..data.simulator import (add_false_positives, body_to_optical, detect, DISTRACTOR_CLASS,
                              FRAME_RATE_HZ, person_at, PERSON_SIZE, person_walk, POSE_RATE_HZ,
                              project_boxes, rot_zyx, SimConfig, uav_hover, UGV_CLASS, ugv_scores,
                              visible_box, Walker)
from ..data.sync import relative_bearing_deg
from ..errors import SettingsError

SCENARIOS = ('mixed', 'arena', 'crossing', 'stop_reverse', 'close_pass')
# Leg kinds of the scripted scenarios, and their weights in `mixed`.
MIXED_LEGS = (('waypoint', 0.35), ('crossing', 0.25), ('stop_reverse', 0.2),
              ('close_pass', 0.2))
LEG_KINDS = tuple(k for k, _ in MIXED_LEGS)
LOST_CHECK_S = 0.05        # the node's target-timeout timer period
WALL_MARGIN_M = 0.4        # the UGV stays this far inside the arena walls
UAV_WALL_MARGIN_M = 0.5


@dataclass(frozen=True)
class FlightConfig:
    """The closed loop's constants (every one a `fly` option)."""

    scenario: str = 'mixed'
    gain: float = 2.5                   # 1/s: yaw-rate command per radian of correction
    max_yaw_rate_deg_s: float = 90.0    # command clamp
    yaw_tau_s: float = 0.25             # first-order yaw-rate response
    node_delay_ms: float = 1.0          # detection arrival -> correction at the autopilot
    spread_deg: float = 100.0           # UGV goals within +-spread of the initial heading
    crossing_speed_m_s: tuple = (2.0, 3.0)
    crossing_distance_m: tuple = (1.6, 3.0)  # the crossings' distance from the UAV
    pass_distance_m: tuple = (1.4, 2.0)  # closest approach of a close pass
    keep_out_m: float = 1.35            # the UGV stops rather than come nearer the UAV
    ugv_accel_m_s2: float = 2.0         # scripted legs: |acceleration|
    ugv_turn_rate_deg_s: float = 90.0   # scripted legs: turn in place between legs
    mix: tuple = MIXED_LEGS             # leg kinds and weights of `mixed`
    standoff_m: float = 0.0             # 0 = hover in place
    standoff_gain: float = 0.8          # 1/s: speed command per metre of distance error
    max_speed_m_s: float = 1.0
    speed_tau_s: float = 0.4

    def validate(self):
        """Raise SettingsError naming the first bad setting."""
        checks = (
            (self.scenario in SCENARIOS, f'--scenario must be one of {", ".join(SCENARIOS)}'),
            (self.gain > 0, '--gain must be positive'),
            (self.max_yaw_rate_deg_s > 0, '--max-yaw-rate-deg-s must be positive'),
            (self.yaw_tau_s > 0, '--yaw-tau-s must be positive'),
            (self.node_delay_ms >= 0, '--node-delay-ms must be >= 0'),
            (0 < self.spread_deg <= 180, '--spread-deg must be in (0, 180]'),
            (0 < self.crossing_speed_m_s[0] <= self.crossing_speed_m_s[1],
             '--crossing-speed needs 0 < MIN <= MAX'),
            (0 < self.crossing_distance_m[0] <= self.crossing_distance_m[1],
             '--crossing-distance needs 0 < MIN <= MAX'),
            (0 < self.pass_distance_m[0] <= self.pass_distance_m[1],
             '--pass-distance needs 0 < MIN <= MAX'),
            (self.keep_out_m >= 0, '--keep-out-m must be >= 0'),
            (self.ugv_accel_m_s2 > 0 and self.ugv_turn_rate_deg_s > 0,
             '--ugv-accel and --ugv-turn-rate-deg-s must be positive'),
            (all(k in LEG_KINDS and w >= 0 for k, w in self.mix)
             and sum(w for _, w in self.mix) > 0,
             f'--mix needs KIND=WEIGHT items of {", ".join(LEG_KINDS)}, weights >= 0, '
             'not all zero'),
            (self.standoff_m >= 0, '--standoff-m must be >= 0'),
            (self.standoff_gain > 0 and self.max_speed_m_s > 0 and self.speed_tau_s > 0,
             '--standoff-gain, --max-speed-m-s and --speed-tau-s must be positive'),
        )
        values = (self.gain, self.max_yaw_rate_deg_s, self.yaw_tau_s, self.node_delay_ms,
                  self.spread_deg, *self.crossing_speed_m_s, *self.crossing_distance_m,
                  *self.pass_distance_m,
                  self.keep_out_m, self.ugv_accel_m_s2, self.ugv_turn_rate_deg_s,
                  *(w for _, w in self.mix), self.standoff_m, self.standoff_gain,
                  self.max_speed_m_s, self.speed_tau_s)
        if not all(math.isfinite(v) for v in values):
            raise SettingsError('numeric options must be finite')
        for ok, message in checks:
            if not ok:
                raise SettingsError(message)
        return self


# --- the scenario: everything but the controller -------------------------------------

@dataclass
class Scenario:
    """One seed's world, the same for every controller (times in s from the start)."""

    sim: SimConfig
    flight: FlightConfig
    pose_t: np.ndarray          # (P,) 100 Hz
    ugv: np.ndarray             # (P, 3) x, y, heading (unwrapped)
    hover: tuple                # (position wander (P, 3), (yaw, pitch, roll) wander (P, 3))
    person: object              # (P, 3) path of the distractor, or None
    frame_t: np.ndarray         # (F,) capture times
    frame_recv: np.ndarray      # (F,) detections reach the node
    info_recv: np.ndarray       # (F,) CameraInfo reaches the node
    draws: dict                 # per-frame detector draws (noise, misses, scores, order)
    false_positives: list       # per frame: [(class_id, score, box)]
    pose_recv: tuple            # (uav, ugv) (P,) receive times of the pose messages
    pose_noise: tuple           # (uav, ugv) ((P, 3) position, (P, 3) angle) noise

    @property
    def reference_yaw(self):
        """Return the camera's heading at the start (radians, CCW): the scenario's 'forward'."""
        return math.radians(self.sim.uav_heading_deg + self.sim.camera_yaw_offset_deg)


def make_scenario(sim, flight):
    """Draw one seed's scenario (no I/O)."""
    sim.validate()
    flight.validate()
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(sim.seed).spawn(8)]
    rng_uav, rng_ugv, rng_cam, rng_det, rng_dis, rng_meas, rng_fp, rng_order = rngs
    dt = 1.0 / POSE_RATE_HZ
    pose_t = np.arange(int(round(sim.seconds * POSE_RATE_HZ)) + 1) * dt
    level = replace(sim, uav_heading_deg=0.0, uav_heading_drift_deg_s=0.0)
    pos, ypr = uav_hover(level, rng_uav, pose_t)
    hover = (pos - np.asarray(sim.uav_position, dtype=float), ypr)
    ref = math.radians(sim.uav_heading_deg + sim.camera_yaw_offset_deg)
    if flight.scenario == 'arena':
        ugv = _arena_path(rng_ugv, sim, flight, pose_t, ref)
    else:
        ugv = _LegPath(rng_ugv, sim, flight, ref).run(pose_t)

    n_frames = int(math.floor((sim.seconds - 0.2) * FRAME_RATE_HZ))
    frame_t = 0.1 + np.arange(n_frames) / FRAME_RATE_HZ + rng_cam.normal(0, 3e-4, n_frames)
    draws = {'noise': rng_det.normal(0.0, sim.pixel_noise_px, (n_frames, 4)),
             'miss': rng_det.random(n_frames),
             'score': rng_det.beta(6.0, 2.0, n_frames),
             'order': rng_order.random((n_frames, 8))}
    person = None
    if sim.distractors:
        person = person_walk(sim, rng_dis, pose_t, np.full(len(pose_t), ref))
        draws.update(person_noise=rng_dis.normal(0, sim.pixel_noise_px, (n_frames, 4)),
                     person_miss=rng_dis.random(n_frames),
                     person_score=rng_dis.uniform(0.5, 0.95, n_frames))
    false_positives = [[] for _ in range(n_frames)]
    if sim.false_positive_rate > 0:
        add_false_positives(sim, rng_fp, false_positives)

    lo, hi = (x / 1e3 for x in sim.latency_ms)
    frame_recv = frame_t + lo + (hi - lo) * rng_meas.beta(2.0, 5.0, n_frames)
    frame_recv = np.maximum.accumulate(frame_recv + np.arange(n_frames) * 1e-9)
    info_recv = frame_t + rng_meas.uniform(1e-3, 3e-3, n_frames)
    p_lo, p_hi = (x / 1e3 for x in sim.pose_latency_ms)
    uav_recv = pose_t + rng_meas.uniform(p_lo, p_hi, len(pose_t))
    ugv_recv = uav_recv + rng_meas.uniform(5e-5, 3e-4, len(pose_t))
    noise = tuple((rng_meas.normal(0.0, sim.pose_noise_mm / 1e3, (len(pose_t), 3)),
                   rng_meas.normal(0.0, math.radians(sim.pose_noise_deg), (len(pose_t), 3)))
                  for _ in range(2))
    return Scenario(sim, flight, pose_t, ugv, hover, person, frame_t, frame_recv, info_recv,
                    draws, false_positives, (uav_recv, ugv_recv), noise)


class _StartInView(Walker):
    """The simulator's walker, starting near the camera axis (all controllers see it)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._first = True

    def waypoint(self, camera_yaw):
        """Return a random goal; the first one (the start) within +-10 deg of the axis."""
        if not self._first:
            return super().waypoint(camera_yaw)
        self._first = False
        r = self.rng.uniform(max(self.range_m[0], 2.0), max(self.range_m[0], 2.0) + 1.5)
        b = camera_yaw - math.radians(self.rng.uniform(-10.0, 10.0))
        return np.clip(self.uav_xy + r * np.array([math.cos(b), math.sin(b)]), self.lo, self.hi)


def _arena_path(rng, sim, flight, pose_t, ref):
    """Return the simulator's random-waypoint UGV, its goals spread about the start heading."""
    walker = _StartInView(rng, sim, sim.uav_position[:2], sim.ugv_speed_m_s, sim.range_m,
                          flight.spread_deg, sim.out_of_view_fraction, 0.15)
    return walker.run(pose_t, np.full(len(pose_t), ref))


def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class _LegPath:
    """
    A differential-drive UGV on straight legs.

    Turn in place, drive (forward or back) with a trapezoidal speed profile, pause. The leg kinds
    make the hard cases: fast crossings of the line of sight, stop-and-reverse, close passes. It
    stops rather than come within keep_out_m of the point below the UAV: nearer, it leaves through
    the bottom of the image, which no yaw controller prevents.
    """

    def __init__(self, rng, sim, flight, ref):
        self.rng, self.sim, self.flight, self.ref = rng, sim, flight, ref
        self.home = np.asarray(sim.uav_position[:2], dtype=float)
        half = np.asarray(sim.arena_size, dtype=float) / 2.0 - WALL_MARGIN_M
        self.lo, self.hi = -half, half
        mix = flight.mix if flight.scenario == 'mixed' else ((flight.scenario, 1.0),)
        weights = np.array([w for _, w in mix], dtype=float)
        self.kinds, self.weights = [k for k, _ in mix], weights / weights.sum()

    def _clip(self, p):
        return np.clip(p, self.lo, self.hi)

    def _goal(self):
        r = self.rng.uniform(*self.sim.range_m)
        b = self.ref - math.radians(self.rng.uniform(-self.flight.spread_deg,
                                                     self.flight.spread_deg))
        return self._clip(self.home + r * np.array([math.cos(b), math.sin(b)]))

    def _line_of_sight(self, p):
        d = p - self.home
        n = math.hypot(d[0], d[1])
        return d / n if n > 1e-6 else np.array([math.cos(self.ref), math.sin(self.ref)])

    def _leg(self, p):
        """Return the moves of the next leg from position p: [(kind, *args)]."""
        rng = self.rng
        kind = self.kinds[int(rng.choice(len(self.kinds), p=self.weights))]
        speed = self.sim.ugv_speed_m_s
        if kind == 'waypoint':
            q = self._goal()
            moves = [('goto', q, rng.uniform(*speed))]
            if rng.random() < 0.15:
                moves.append(('pause', rng.uniform(1.0, 4.0)))
            return moves
        if kind == 'crossing':     # to one end of a chord at distance d, then across it
            u = self._line_of_sight(p)
            n = rng.choice((-1.0, 1.0)) * np.array([-u[1], u[0]])
            mid = self.home + rng.uniform(*self.flight.crossing_distance_m) * u
            half = rng.uniform(1.5, 3.0)
            return [('goto', self._clip(mid - half * n), rng.uniform(*speed)),
                    ('goto', self._clip(mid + half * n),
                     rng.uniform(*self.flight.crossing_speed_m_s))]
        if kind == 'stop_reverse':
            q = self._goal()
            d = q - p
            length = math.hypot(d[0], d[1])
            fwd = min(length, rng.uniform(1.0, 2.5))
            q = p + (d / length * fwd if length > 1e-6 else 0.0)
            back = rng.uniform(0.6, 1.6)
            return [('goto', q, rng.uniform(0.6, 1.2)), ('pause', rng.uniform(0.3, 1.5)),
                    ('reverse', back, rng.uniform(0.4, 0.8)), ('pause', rng.uniform(0.5, 2.0))]
        u = self._line_of_sight(p)                       # close_pass
        side = rng.choice((-1.0, 1.0))
        c = self.home + rng.uniform(*self.flight.pass_distance_m) * side * np.array([-u[1], u[0]])
        d = c - p
        length = math.hypot(d[0], d[1])
        q = self._clip(c + (d / length if length > 1e-6 else u) * rng.uniform(1.0, 2.5))
        return [('goto', q, rng.uniform(0.6, 1.2))]

    def run(self, t):
        """(len(t), 3) x, y, heading at the 100 Hz times `t`."""
        rng = self.rng
        dt = 1.0 / POSE_RATE_HZ
        r0 = rng.uniform(max(self.sim.range_m[0], 2.0), max(self.sim.range_m[0], 2.0) + 1.5)
        b0 = self.ref - math.radians(rng.uniform(-10.0, 10.0))
        p = self._clip(self.home + r0 * np.array([math.cos(b0), math.sin(b0)]))
        phi = rng.uniform(-math.pi, math.pi)
        v = 0.0
        out = np.empty((len(t), 3))
        moves, states = [], []
        for i in range(len(t)):
            out[i] = p[0], p[1], phi
            while not states:
                if not moves:
                    moves = self._leg(p)
                states = self._states(moves.pop(0), p)
            p, phi, v, done = self._step(states[0], p, phi, v, dt)
            if done:
                states.pop(0)
        return out

    @staticmethod
    def _states(move, p):
        """Return a move as states: a goal is a turn in place, then a straight drive."""
        kind = move[0]
        if kind == 'pause':
            return [{'kind': 'pause', 'left': move[1]}]
        if kind == 'reverse':
            return [{'kind': 'drive', 'left': move[1], 'speed': move[2], 'sign': -1.0}]
        _, q, speed = move
        d = q - p
        dist = math.hypot(d[0], d[1])
        if dist < 0.05:
            return []
        return [{'kind': 'turn', 'heading': math.atan2(d[1], d[0])},
                {'kind': 'drive', 'left': dist, 'speed': speed, 'sign': 1.0}]

    def _step(self, s, p, phi, v, dt):
        """Advance one step of state `s`; return (p, phi, v, finished)."""
        if s['kind'] == 'pause':
            s['left'] -= dt
            return p, phi, 0.0, s['left'] <= 0.0
        if s['kind'] == 'turn':
            err = _wrap(s['heading'] - phi)
            limit = math.radians(self.flight.ugv_turn_rate_deg_s) * dt
            step = max(-limit, min(limit, err))
            return p, phi + step, 0.0, abs(err - step) < 1e-9
        accel = self.flight.ugv_accel_m_s2
        speed = min(s['speed'], math.sqrt(2.0 * accel * max(s['left'], 0.0)))
        v = min(speed, v + accel * dt)
        step = min(v * dt, s['left'])
        new = self._clip(p + s['sign'] * step * np.array([math.cos(phi), math.sin(phi)]))
        near = math.hypot(*(new - self.home))
        if near < self.flight.keep_out_m and near < math.hypot(*(p - self.home)):
            return p, phi, 0.0, True          # no nearer: it would leave through the bottom
        s['left'] -= step
        stuck = math.hypot(*(new - p)) < 0.5 * step
        return new, phi, v, s['left'] <= 1e-4 or stuck


# --- the closed loop ------------------------------------------------------------------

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


def fly(scn, node=None, progress=None):
    """
    Fly `scn` with `node` (None = no yaw control); return a Flight.

    `node` is a link to the node (InProcessNode or the live one): it is told
    every CameraInfo and detection frame at its arrival time and answers with
    (time, value) yaw corrections in the node's output convention.
    """
    sim, fc = scn.sim, scn.flight
    r_bc = body_to_optical(sim.camera_pitch_deg, sim.camera_yaw_offset_deg)
    camera = scene_camera(sim)
    home = np.asarray(sim.uav_position, dtype=float)
    hover_pos, hover_ypr = scn.hover
    yaw = _Yaw(math.radians(sim.uav_heading_deg), fc.yaw_tau_s)
    max_rate = math.radians(fc.max_yaw_rate_deg_s)
    offset = np.zeros(3)        # stand-off translation from the hover set point
    velocity = np.zeros(3)
    half = np.asarray(sim.arena_size, dtype=float) / 2.0 - UAV_WALL_MARGIN_M

    n_pose, n_frames = len(scn.pose_t), len(scn.frame_t)
    uav_pos, uav_ypr, rates = np.empty((n_pose, 3)), np.empty((n_pose, 3)), np.empty(n_pose)
    bearing, in_view = np.empty(n_frames), np.zeros(n_frames, dtype=bool)
    vis_all, ugv_box = np.zeros(n_frames), np.full((n_frames, 4), np.nan)
    detections = [None] * n_frames
    outputs = []
    stamp0 = int(round(sim.start_epoch * 1e9))
    clock_offset = sim.camera_clock_offset_ms / 1e3

    events = [(t, POSE, i) for i, t in enumerate(scn.pose_t.tolist())]
    events += [(t, CAPTURE, k) for k, t in enumerate(scn.frame_t.tolist())]
    if node is not None:
        events += [(t, INFO, k) for k, t in enumerate(scn.info_recv.tolist())]
        events += [(t, DETECTIONS, k) for k, t in enumerate(scn.frame_recv.tolist())]
    events.sort()
    commands = []               # heap of (time, seq, value)
    now = 0.0

    def advance(t):
        nonlocal now
        h = t - now
        if h > 0:
            yaw.advance(h)
            if fc.standoff_m > 0:
                offset[:] = offset + velocity * h
                offset[:2] = np.clip(offset[:2], -half - home[:2], half - home[:2])
            now = t

    def take(answers):
        for t_out, value in answers:
            heapq.heappush(commands, (t_out, len(outputs), value))
            outputs.append((t_out, value))

    def body_at(t):
        j, f = _bracket(t)
        wander = hover_pos[j] + (hover_pos[j + 1] - hover_pos[j]) * f
        att = hover_ypr[j] + (hover_ypr[j + 1] - hover_ypr[j]) * f
        return home + offset + wander, np.array([yaw.psi + att[0], att[1], att[2]])

    def ugv_at(t):
        j, f = _bracket(t)
        g = scn.ugv[j] + (scn.ugv[j + 1] - scn.ugv[j]) * f
        return np.array([g[0], g[1], sim.ugv_size[2] / 2.0]), g[2]

    def _bracket(t):
        j = min(max(int(t * POSE_RATE_HZ), 0), n_pose - 2)
        return j, (t - scn.pose_t[j]) * POSE_RATE_HZ

    for t, kind, i in events:
        while commands and commands[0][0] <= t:
            t_cmd, _, value = heapq.heappop(commands)
            advance(t_cmd)
            yaw.command = max(-max_rate, min(max_rate, fc.gain * node.yaw_left_rad(value)))
        advance(t)
        if kind == POSE:
            pos = home + offset + hover_pos[i]
            ypr = np.array([yaw.psi + hover_ypr[i, 0], hover_ypr[i, 1], hover_ypr[i, 2]])
            uav_pos[i], uav_ypr[i], rates[i] = pos, ypr, yaw.rate
            if fc.standoff_m > 0:
                velocity[:] = _standoff_velocity(fc, pos, scn.ugv[i], velocity,
                                                 1.0 / POSE_RATE_HZ)
            if progress is not None and i % 100 == 0:
                progress(t)
        elif kind == CAPTURE:
            pos, ypr = body_at(t)
            cam_pos, r_wc = _camera_pose(sim, pos, ypr, r_bc)
            g_pos, g_yaw = ugv_at(t)
            raw, front = project_boxes(sim, cam_pos, r_wc, g_pos[None, :], np.array([g_yaw]),
                                       sim.ugv_size)
            clean, clean_vis = visible_box(sim, raw, front)
            in_view[i] = bool(front[0] and clean_vis[0] >= sim.min_visible_fraction
                              and clean[0, 2] - clean[0, 0] >= 3.0
                              and clean[0, 3] - clean[0, 1] >= 3.0)
            bearing[i] = relative_bearing_deg(g_pos[0] - pos[0], g_pos[1] - pos[1], ypr[0],
                                              sim.camera_yaw_offset_deg)
            detections[i], vis_all[i], box = _frame_detections(scn, i, raw, front, cam_pos,
                                                               r_wc, t)
            if box is not None:
                ugv_box[i] = box
            if node is not None:
                node.captured(i, bearing[i], box)
        elif kind == INFO:
            node.camera_info(t, camera)
        else:
            stamp_ns = stamp0 + int(round((scn.frame_t[i] + clock_offset) * 1e9))
            node.detections(t, i, detections[i], stamp_ns)
        if node is not None:
            take(node.answers(t))
    return Flight(node.name if node is not None else 'none', scn.pose_t, uav_pos, uav_ypr,
                  rates, scn.frame_t, bearing, in_view, detections, ugv_box, vis_all, outputs,
                  node.counters() if node is not None else {}, scn.ugv[:, :2],
                  node.estimates(n_frames) if node is not None
                  else np.full(n_frames, np.nan))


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


# --- the node in this process ---------------------------------------------------------

class _ModelStandIn:
    """What the node's pipeline asks of a model besides predict_one."""

    provenance = {}
    label_mode = 'relative'  # its bearings are in model space (core.conventions)
    train_out_of_range_fraction_ = None   # no training set: its own share is unknown

    @staticmethod
    def training_box():
        """No training range: nothing counts as out of it."""
        return [(-math.inf, math.inf)] * 3


class _ChosenBox(_ModelStandIn):
    """
    A stand-in that needs the chosen box itself, not only its paper features.

    The pipeline hands a model only (c_x, area, aspect_ratio); the flight gives
    the stand-in the frame's boxes and it finds the one with those features.
    """

    def __init__(self, camera):
        self.camera = camera
        self.boxes = []

    def _chosen(self, c_x, area, aspect_ratio):
        from ..core.features import box_features_one
        w, h = self.camera.width, self.camera.height
        for box in self.boxes:
            f = box_features_one(*box, w, h)
            if float(f[0]) == c_x and float(f[2]) == area and float(f[3]) == aspect_ratio:
                return box
        return None


def _pinhole_bearing(box, camera):
    from ..core.camera import pinhole_bearing_one
    if box is None:
        return float('nan')
    return pinhole_bearing_one((box[0] + box[2]) / 2.0, (box[1] + box[3]) / 2.0, camera)


class OracleModel(_ChosenBox):
    """
    The node with a perfect bearing estimator: the limit of any model.

    For the UGV's own box it answers the motion-capture bearing of the frame;
    for a box the node took for the target that is not the UGV (a false
    positive) it answers where that box is (its pinhole bearing), as a
    perfect estimator on that box would. Target choice, timing, clamp and
    shaping stay the node's.
    """

    kind = 'oracle'
    path = 'motion capture'

    def __init__(self, camera):
        super().__init__(camera)
        self.bearing_deg = float('nan')
        self.ugv_box = None

    def predict_one(self, c_x, area, aspect_ratio):
        """Return the frame's true bearing if the chosen box is the UGV's."""
        box = self._chosen(c_x, area, aspect_ratio)
        if box is not None and box == self.ugv_box:
            return self.bearing_deg
        return _pinhole_bearing(box, self.camera)


class PinholeModel(_ModelStandIn):
    """
    The calibrated pinhole bearing instead of a model (no training).

    A camera-feature stand-in: the node's camera mode computes the chosen
    box's level-frame bearing from CameraInfo's K and D and the mounting
    pitch, and this answers it unchanged.
    """

    kind = 'pinhole'
    path = 'calibrated pinhole bearing'
    feature_set = 'camera'

    def predict_one(self, bearing, area, aspect_ratio, at_border=0.0, own_camera=True):
        """Return the pinhole bearing itself."""
        return bearing


def scene_camera(sim):
    """Return the simulated camera as the camera geometry module describes it."""
    from ..core.camera import CameraModel
    k = sim.camera_matrix
    return CameraModel(sim.image_size[0], sim.image_size[1], k[0, 0], k[1, 1], k[0, 2],
                       k[1, 2], sim.distortion, 'plumb_bob', sim.camera_pitch_deg)


def through_message(box):
    """Return the box as the node reads it back from a Detection2D (centre and size)."""
    x1, y1, x2, y2 = box
    cx, cy, hw, hh = (x1 + x2) / 2.0, (y1 + y2) / 2.0, (x2 - x1) / 2.0, (y2 - y1) / 2.0
    return (cx - hw, cy - hh, cx + hw, cy + hh)


class InProcessNode:
    """
    The node's own pipeline (fuzzy_yaw_ros.live) run on the flight's clock.

    Detection frames and CameraInfo go in at their arrival times; the target
    timeout is checked every LOST_CHECK_S as the node's timer does; each
    published value reaches the autopilot `delay_s` later.
    """

    def __init__(self, name, model, settings, delay_s, start_epoch):
        from ..live import Candidate, from_output, LivePipeline
        self.name, self.model, self.delay_s = name, model, delay_s
        self._candidate, self._from_output = Candidate, from_output
        self._t = 0.0
        self._epoch_ns = int(round(start_epoch * 1e9))
        self.pipeline = LivePipeline(model, settings, now_ns=self._now_ns,
                                     monotonic=lambda: self._t)
        self.settings = self.pipeline.settings
        self._next_check = LOST_CHECK_S
        self._pending = []
        self._bearing = {}
        self._estimates = {}

    def _now_ns(self):
        return self._epoch_ns + int(round(self._t * 1e9))

    def _until(self, t):
        while self._next_check <= t:
            self._t = self._next_check
            lost = self.pipeline.check_lost()
            if lost is not None and lost[1] is not None:
                self._pending.append((self._t + self.delay_s, lost[1]))
            self._next_check += LOST_CHECK_S
        self._t = t

    def captured(self, k, bearing_deg, ugv_box):
        """Note frame k's true bearing and UGV box (only the oracle uses them)."""
        if isinstance(self.model, OracleModel):
            self._bearing[k] = (bearing_deg,
                                None if ugv_box is None else through_message(ugv_box))

    def camera_info(self, t, camera):
        """Return the CameraInfo of `camera` (a core.camera CameraModel) arrives at time t."""
        self._until(t)
        self.pipeline.camera_info(camera.width, camera.height, camera.K.ravel().tolist(),
                                  camera.d, camera.distortion_model)

    def detections(self, t, k, dets, stamp_ns):
        """Frame k's detections arrive at time t."""
        self._until(t)
        if isinstance(self.model, OracleModel):
            self.model.bearing_deg, self.model.ugv_box = self._bearing.pop(k)
        cands = [self._candidate(c, s, through_message(b)) for c, s, b in dets]
        if isinstance(self.model, OracleModel):
            self.model.boxes = [c.box for c in cands]
        result = self.pipeline.frame(cands, stamp_ns)
        if result.value is not None:
            self._pending.append((t + self.delay_s, result.value))
            if result.reason is None:          # a yaw for this frame, not a lost-target 0
                self._estimates[k] = -math.degrees(self.yaw_left_rad(result.value))

    def answers(self, t):
        """Return the yaw corrections published up to time t, as (arrival time, value)."""
        self._until(t)
        out, self._pending = self._pending, []
        return out

    def yaw_left_rad(self, value):
        """Return a published value as a turn in radians, positive = left (CCW)."""
        s = self.settings
        return -math.radians(self._from_output(value, s['output_units'], s['output_sign']))

    def estimates(self, n_frames):
        """(n_frames,) the yaw (model degrees) the node answered per frame, NaN if none."""
        out = np.full(n_frames, np.nan)
        for k, v in self._estimates.items():
            out[k] = v
        return out

    def counters(self):
        """Return what the node counted (its diagnostics' numbers)."""
        c = self.pipeline.counters
        return {'messages_in': c.messages_in, 'accepted': c.accepted,
                'published': c.published, 'lost_events': c.lost_events,
                'out_of_training_range': c.out_of_range,
                'no_output': dict(sorted(c.no_output.items()))}


# --- controllers ----------------------------------------------------------------------

BUILTIN_CONTROLLERS = ('oracle', 'pinhole', 'none')


@dataclass(frozen=True)
class Controller:
    """A named way to turn: a model file, or one of BUILTIN_CONTROLLERS."""

    name: str
    kind: str                 # 'model' or a BUILTIN_CONTROLLERS name
    model_path: str = ''


def controllers_from(model_paths, builtin):
    """Return controllers of the --model files (named by file stem) and the built-in names."""
    out, names = [], set()
    for path in model_paths:
        from pathlib import Path
        stem = Path(path).stem or 'model'
        name, n = stem, 2
        while name in names or name in BUILTIN_CONTROLLERS:
            name, n = f'{stem}_{n}', n + 1
        names.add(name)
        out.append(Controller(name, 'model', str(path)))
    for name in builtin:
        if name not in BUILTIN_CONTROLLERS:
            raise SettingsError(f'--controllers: unknown controller {name!r} (one of '
                                f'{", ".join(BUILTIN_CONTROLLERS)})')
        if name in names:
            raise SettingsError(f'--controllers: {name} given twice')
        names.add(name)
        out.append(Controller(name, name))
    if not out:
        raise SettingsError('nothing to fly: give --model and/or --controllers')
    return out


def in_process_node(controller, model, scn, settings):
    """
    Return the InProcessNode of a controller, or None for `none`.

    `settings` are the node's; camera_pitch_deg left at "from the model file"
    becomes the flight's mounting pitch (the node is told where its camera is).
    """
    if controller.kind == 'none':
        return None
    if controller.kind == 'oracle':
        model = OracleModel(scene_camera(scn.sim))
    elif controller.kind == 'pinhole':
        model = PinholeModel()
    return InProcessNode(controller.name, model, node_settings_for(scn.sim, settings),
                         scn.flight.node_delay_ms / 1e3, scn.sim.start_epoch)


def node_settings_for(sim, settings):
    """Return the node's settings with the flight's camera pitch unless one was given."""
    from ..live import PITCH_FROM_MODEL
    settings = dict(settings)
    if settings.get('camera_pitch_deg', PITCH_FROM_MODEL) == PITCH_FROM_MODEL:
        settings['camera_pitch_deg'] = float(sim.camera_pitch_deg)
    return settings


# --- metrics --------------------------------------------------------------------------

METRICS = ('in_view_fraction', 'bearing_abs_mean_deg', 'bearing_rms_deg', 'bearing_p95_deg',
           'losses', 'reacquire_median_s', 'yaw_rate_rms_deg_s', 'n_frames',
           'correction_error_deg')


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
    """Return the METRICS of one flight or of several pooled (same controller, several seeds)."""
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
    }


def config_record(sim, flight, settings):
    """Return the full configuration as JSON-ready dicts."""
    from ..data.simulator import config_record as scene_record
    return {'scene': scene_record(sim), 'flight': asdict(flight), 'node': dict(settings)}


def write_flight_bag(scn, flight, out):
    """
    Write one flight as a rosbag2 recording (the simulator's writer); {topic: count}.

    The poses are the flight's true ones plus the scenario's motion-capture
    noise, the detections and CameraInfo those the node got, so `extract`
    labels each frame with (up to that noise) the bearing the flight knows, and
    the camera mount goes on /tf_static, so `extract` finds the pitch.
    """
    from ..data.simulator import Simulation, write_bag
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
        flight.detections, flight.ugv_box, flight.bearing_deg, flight.visible_fraction)
    return write_bag(record, out, tf_static='/tf_static')  # the mount, as simulate --tf-static
