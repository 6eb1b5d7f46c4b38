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
The flight's world: the closed loop's constants and one seed's scenario.

All that is not the controller is drawn from the seed before the flight, so every controller
of a seed flies the same scenario (docs/flight.md, scenarios).
"""

from dataclasses import dataclass, replace
import math
from typing import Any

import numpy as np

from .flight_realism import apply_realism, N_STREAMS as N_REALISM_STREAMS, realism_problems
from ..data.simulator import (add_false_positives, FRAME_RATE_HZ, person_walk, POSE_RATE_HZ,
                              SimConfig, uav_hover, Walker)
from ..errors import SettingsError

SCENARIOS = ('mixed', 'arena', 'crossing', 'stop_reverse', 'close_pass')
# Leg kinds of the scripted scenarios, and their weights in `mixed`.
MIXED_LEGS = (('waypoint', 0.35), ('crossing', 0.25), ('stop_reverse', 0.2),
              ('close_pass', 0.2))
LEG_KINDS = tuple(k for k, _ in MIXED_LEGS)
WALL_MARGIN_M = 0.4        # the UGV stays this far inside the arena walls


def scene_defaults() -> SimConfig:
    """
    Return the flight's scene.

    The simulator's, for 120 s, with a distractor and false positives, and the UGV kept beyond 1.6
    m (nearer, it leaves through the bottom of the image, which no yaw controller can prevent).
    """
    return SimConfig(seconds=120.0, distractors=True, false_positive_rate=0.02,
                     range_m=(1.6, 6.0))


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
    standoff_m: float = 2.5             # translate to keep this distance; 0 = hover
    standoff_gain: float = 0.8          # 1/s: speed command per metre of distance error
    max_speed_m_s: float = 1.0
    speed_tau_s: float = 0.4
    # The realism options (eval.flight_realism; 0 = off).
    tilt: float = 1.0                   # airframe tilt while translating (x atan(a/g))
    box_bias_px: float = 2.0            # time-correlated box error, per edge (1 sigma)
    box_bias_tau_s: float = 1.0
    competing_fp_rate: float = 0.02     # per frame: a UGV-class box scored like the UGV
    occlusion_rate_hz: float = 0.1      # occlusion bursts (UGV missed throughout)
    occlusion_s: float = 0.5

    def validate(self) -> 'FlightConfig':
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
            *realism_problems(self),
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


def make_scenario(sim, flight):
    """Draw one seed's scenario (no I/O)."""
    sim.validate()
    flight.validate()
    rngs = [np.random.default_rng(s)
            for s in np.random.SeedSequence(sim.seed).spawn(8 + N_REALISM_STREAMS)]
    rng_uav, rng_ugv, rng_cam, rng_det, rng_dis, rng_meas, rng_fp, rng_order = rngs[:8]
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
    apply_realism(flight, sim, rngs[8:], frame_t, draws, false_positives)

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


def scene_camera(sim: SimConfig) -> Any:
    """Return the simulated camera as the camera geometry module describes it."""
    return sim.camera   # (its lens model too: plumb_bob, rational_polynomial, equidistant)
