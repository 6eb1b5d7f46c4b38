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
The flight's realism options: what a real airframe and detector add to the arena's.

Tilt, time-correlated box errors, competing false positives and occlusion bursts, each a
FlightConfig field and a `fly` option, on by default, 0 = off (docs/flight.md, the loop).
Their draws have seed streams of their own: all at 0 is the flight without them, bit for bit.
"""

import math

import numpy as np

from ..data.simulator import UGV_CLASS, ugv_scores

GRAVITY_M_S2 = 9.80665
# FlightConfig fields of the realism options: (field, fly option, default, help).
OPTIONS = (
    ('tilt', '--tilt', 1.0, 'airframe tilt while translating: pitch/roll = atan(a/g) of '
     'the stand-off acceleration times this (0 = level flight)'),
    ('box_bias_px', '--box-bias-px', 2.0, 'time-correlated box error: each edge drifts '
     'with this standard deviation, px (0 = off)'),
    ('box_bias_tau_s', '--box-bias-tau-s', 1.0, 'correlation time of the box bias, s'),
    ('competing_fp_rate', '--competing-fp-rate', 0.02, 'per-frame probability of a false '
     "positive of the UGV's class scored like the UGV (0 = off)"),
    ('occlusion_rate_hz', '--occlusion-rate-hz', 0.1, 'occlusion bursts per second (the '
     "UGV's detection missed throughout; 0 = off)"),
    ('occlusion_s', '--occlusion-s', 0.5, 'mean duration of an occlusion burst, s'),
)
N_STREAMS = 3     # seed streams the options draw from (after the scenario's own)


def realism_from_args(args) -> dict:
    """Return the realism fields of FlightConfig from parsed `fly` options."""
    return {field: getattr(args, option[2:].replace('-', '_')) for field, option, _, _
            in OPTIONS}


def realism_problems(flight) -> list:
    """Return (ok, message) checks of the realism fields (FlightConfig.validate)."""
    return [
        (all(math.isfinite(getattr(flight, f)) for f, _, _, _ in OPTIONS),
         'the realism options must be finite'),
        (0.0 <= flight.tilt <= 2.0, '--tilt must be in [0, 2]'),
        (flight.box_bias_px >= 0.0 and flight.box_bias_tau_s > 0.0,
         '--box-bias-px must be >= 0 and --box-bias-tau-s positive'),
        (0.0 <= flight.competing_fp_rate < 1.0, '--competing-fp-rate must be in [0, 1)'),
        (flight.occlusion_rate_hz >= 0.0 and flight.occlusion_s > 0.0,
         '--occlusion-rate-hz must be >= 0 and --occlusion-s positive'),
    ]


def box_bias(rng, n_frames: int, frame_t: np.ndarray, sigma_px: float,
             tau_s: float) -> np.ndarray:
    """(n_frames, 4) per-edge bias, px: a stationary Ornstein-Uhlenbeck process at frame_t."""
    z = rng.normal(0.0, 1.0, (n_frames, 4))
    out = np.empty((n_frames, 4))
    if n_frames == 0:
        return out
    out[0] = sigma_px * z[0]
    decay = np.exp(-np.diff(frame_t) / tau_s)
    for k in range(1, n_frames):
        d = decay[k - 1]
        out[k] = d * out[k - 1] + sigma_px * math.sqrt(1.0 - d * d) * z[k]
    return out


def occluded_frames(rng, frame_t: np.ndarray, rate_hz: float, mean_s: float) -> np.ndarray:
    """(F,) bool: the frames inside an occlusion burst (Poisson starts, exponential lengths)."""
    out = np.zeros(len(frame_t), dtype=bool)
    if rate_hz <= 0.0 or not len(frame_t):
        return out
    t, end = float(frame_t[0]), float(frame_t[-1])
    while True:
        t += rng.exponential(1.0 / rate_hz)
        if t > end:
            return out
        length = rng.exponential(mean_s)
        out |= (frame_t >= t) & (frame_t < t + length)
        t += length


def competing_false_positives(rng, sim, false_positives: list, rate: float) -> None:
    """Append to each frame's list, with probability `rate`, a UGV-class box scored as the UGV."""
    w, h = sim.image_size
    n = len(false_positives)
    hits = rng.random(n) < rate
    draws = rng.random((n, 4))
    scores = ugv_scores(np.ones(n), rng.beta(6.0, 2.0, n))   # the UGV's own score law
    for k in np.flatnonzero(hits):
        bw = 30.0 + 120.0 * draws[k, 0]
        bh = bw * (0.5 + 0.5 * draws[k, 1])
        x1, y1 = draws[k, 2] * (w - bw), draws[k, 3] * (h - bh)
        score = float(scores[k])
        false_positives[k].append((UGV_CLASS, score, (float(x1), float(y1),
                                                      float(x1 + bw), float(y1 + bh))))


def apply_realism(flight, sim, rngs, frame_t, draws, false_positives) -> None:
    """Add the realism options' draws to a scenario's (`rngs`: N_STREAMS generators)."""
    rng_bias, rng_fp, rng_occ = rngs
    n = len(frame_t)
    if flight.box_bias_px > 0.0:
        draws['noise'] = draws['noise'] + box_bias(rng_bias, n, frame_t, flight.box_bias_px,
                                                   flight.box_bias_tau_s)
    if flight.competing_fp_rate > 0.0:
        competing_false_positives(rng_fp, sim, false_positives, flight.competing_fp_rate)
    occluded = occluded_frames(rng_occ, frame_t, flight.occlusion_rate_hz, flight.occlusion_s)
    if occluded.any():
        draws['miss'] = np.where(occluded, -1.0, draws['miss'])   # below any miss rate
    draws['occluded'] = occluded


def tilt_angles(accel_world: np.ndarray, yaw: float, scale: float) -> tuple:
    """
    Return (pitch, roll) rad of an airframe accelerating by `accel_world` (x, y m/s^2).

    ROS body FLU with ZYX angles: positive pitch is nose down (speeds up forward), positive
    roll right side down (speeds up to the right), so roll = -atan(a_left / g).
    """
    c, s = math.cos(yaw), math.sin(yaw)
    a_fwd = c * accel_world[0] + s * accel_world[1]
    a_left = -s * accel_world[0] + c * accel_world[1]
    return (scale * math.atan2(a_fwd, GRAVITY_M_S2), -scale * math.atan2(a_left, GRAVITY_M_S2))
