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


"""The simulator's scene (no I/O): rotations, dynamics, projection, detector, one rng each."""

import functools
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .sync import relative_bearing_deg

# The scene settings: a simulator.SimConfig (Any here: simulator imports this module).
SceneConfig = Any
# Per frame: the detections, (class_id, score, (x1, y1, x2, y2)).
FrameDetections = list[list[tuple[str, float, tuple[float, ...]]]]

POSE_RATE_HZ = 100.0
FRAME_RATE_HZ = 30.0
UGV_CLASS = 'ugv'
DISTRACTOR_CLASS = 'person'
PERSON_SIZE = (0.35, 0.5, 1.7)                  # m: the distractor cuboid


# --- rotations -------------------------------------------------------------------------

def rot_zyx(yaw: ArrayLike, pitch: ArrayLike, roll: ArrayLike) -> np.ndarray:
    """(N, 3, 3) rotation matrices R = Rz(yaw) Ry(pitch) Rx(roll), angles in radians."""
    yaw, pitch, roll = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (yaw, pitch, roll))
    cy, sy, cp, sp, cr, sr = (np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch),
                              np.cos(roll), np.sin(roll))
    r = np.empty(yaw.shape + (3, 3))
    r[..., 0, 0] = cy * cp
    r[..., 0, 1] = cy * sp * sr - sy * cr
    r[..., 0, 2] = cy * sp * cr + sy * sr
    r[..., 1, 0] = sy * cp
    r[..., 1, 1] = sy * sp * sr + cy * cr
    r[..., 1, 2] = sy * sp * cr - cy * sr
    r[..., 2, 0] = -sp
    r[..., 2, 1] = cp * sr
    r[..., 2, 2] = cp * cr
    return r


def quat_zyx(yaw: ArrayLike, pitch: ArrayLike, roll: ArrayLike) -> np.ndarray:
    """(N, 4) quaternions (x, y, z, w) of rot_zyx(yaw, pitch, roll)."""
    hy, hp, hr = (np.asarray(a, dtype=float) / 2.0 for a in (yaw, pitch, roll))
    cy, sy, cp, sp, cr, sr = np.cos(hy), np.sin(hy), np.cos(hp), np.sin(hp), np.cos(hr), np.sin(hr)
    return np.stack([sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy,
                     cr * cp * cy + sr * sp * sy], axis=-1)


def body_to_optical(pitch_deg: float, yaw_offset_deg: float) -> np.ndarray:
    """Camera optical axes (x right, y down, z forward) expressed in the UAV body frame."""
    optical_in_level_camera = np.array([[0.0, 0.0, 1.0],     # optical x = -body y
                                        [-1.0, 0.0, 0.0],    # optical y = -body z
                                        [0.0, -1.0, 0.0]])   # optical z = body x
    mount = rot_zyx(math.radians(yaw_offset_deg), math.radians(pitch_deg), 0.0)[0]
    return mount @ optical_in_level_camera


def _wrap_pi(a):
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def true_bearing_deg(p_uav: ArrayLike, yaw_uav: ArrayLike, p_ugv: ArrayLike,
                     camera_yaw_offset_deg: float = 0.0) -> np.ndarray:
    """
    Ground-truth bearing of the UGV per frame, degrees, positive = right.

    The trainer's own label formula (data.sync) applied to the noise-free state.
    """
    d = np.asarray(p_ugv, dtype=float) - np.asarray(p_uav, dtype=float)
    return np.array([relative_bearing_deg(dx, dy, psi, camera_yaw_offset_deg)
                     for dx, dy, psi in zip(d[:, 0].tolist(), d[:, 1].tolist(),
                                            np.asarray(yaw_uav, dtype=float).tolist())])


# --- dynamics --------------------------------------------------------------------------

def _ou(rng, n, dim, sigma, tau, dt):
    """Stationary Ornstein-Uhlenbeck samples (n, dim): smooth wander with std `sigma`."""
    a = math.exp(-dt / tau)
    b = sigma * math.sqrt(1.0 - a * a)
    noise = rng.standard_normal((n, dim))
    out = np.empty((n, dim))
    out[0] = sigma * noise[0]
    for i in range(1, n):
        out[i] = a * out[i - 1] + b * noise[i]
    return out


def uav_hover(cfg: SceneConfig, rng: np.random.Generator,
              t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hover: set point + OU wander in position and attitude; heading (+ drift)."""
    dt = 1.0 / POSE_RATE_HZ
    n = len(t)
    pos = np.asarray(cfg.uav_position, dtype=float) + _ou(rng, n, 3, cfg.hover_jitter_mm / 1e3,
                                                          0.8, dt)
    att = _ou(rng, n, 3, math.radians(cfg.attitude_jitter_deg), 0.5, dt)
    yaw = (math.radians(cfg.uav_heading_deg) + math.radians(cfg.uav_heading_drift_deg_s) * t
           + att[:, 2] * 0.5)
    return pos, np.column_stack([yaw, att[:, 1], att[:, 0]])     # yaw, pitch, roll (unwrapped)


class Walker:
    """Unicycle that steers towards random waypoints: smooth speed and turn rate."""

    def __init__(self, rng, cfg, uav_xy, speed_range, range_m, fov_half_deg, out_fraction,
                 pause_prob):
        self.rng, self.cfg = rng, cfg
        self.uav_xy = np.asarray(uav_xy, dtype=float)
        self.speed_range, self.range_m = speed_range, range_m
        self.fov_half, self.out_fraction, self.pause_prob = fov_half_deg, out_fraction, pause_prob
        half = np.asarray(cfg.arena_size, dtype=float) / 2.0 - 0.4
        self.lo, self.hi = -half, half

    def waypoint(self, camera_yaw: float) -> np.ndarray:
        """Return a point at a random range and bearing (mostly inside the camera's FOV)."""
        r = self.rng.uniform(*self.range_m)
        if self.rng.random() < self.out_fraction:
            b = self.rng.uniform(self.fov_half + 8.0, self.fov_half + 30.0)
            b *= self.rng.choice((-1, 1))
        else:
            b = self.rng.uniform(-0.9, 0.9) * self.fov_half
        world = camera_yaw - math.radians(b)            # bearing b is positive to the right
        p = self.uav_xy + r * np.array([math.cos(world), math.sin(world)])
        return np.clip(p, self.lo, self.hi)

    def run(self, t: np.ndarray, camera_yaw: np.ndarray) -> np.ndarray:
        """Walk the times `t`: (N, 3) x, y, heading (camera_yaw: the camera's, per time)."""
        dt = 1.0 / POSE_RATE_HZ
        n = len(t)
        rng = self.rng
        xy = self.waypoint(camera_yaw[0])
        phi = rng.uniform(-math.pi, math.pi)
        v, omega = 0.0, 0.0
        target, seg_speed, seg_end, pause_until = self.waypoint(camera_yaw[0]), 0.5, 30.0, -1.0
        turn_noise = _ou(rng, n, 1, 0.15, 1.0, dt)[:, 0]
        out = np.empty((n, 3))
        for i in range(n):
            out[i] = xy[0], xy[1], phi
            to_target = target - xy
            if (to_target @ to_target < 0.09) or t[i] > seg_end:
                if t[i] > seg_end or rng.random() >= self.pause_prob:
                    pause_until = -1.0
                else:
                    pause_until = t[i] + rng.uniform(1.0, 4.0)
                target = self.waypoint(camera_yaw[i])
                seg_speed = rng.uniform(*self.speed_range)
                seg_end = t[i] + 30.0
                to_target = target - xy
            err = float(_wrap_pi(math.atan2(to_target[1], to_target[0]) - phi))
            paused = t[i] < pause_until
            omega_cmd = 0.0 if paused else float(np.clip(1.5 * err, -1.0, 1.0)) + turn_noise[i]
            v_cmd = 0.0 if paused else seg_speed * max(0.2, math.cos(err))
            omega += (omega_cmd - omega) * dt / 0.35
            v += float(np.clip(v_cmd - v, -0.8 * dt, 0.8 * dt))   # |accel| <= 0.8 m/s^2
            phi += omega * dt
            xy = np.clip(xy + v * dt * np.array([math.cos(phi), math.sin(phi)]), self.lo, self.hi)
        return out


def interp_columns(t_query: np.ndarray, t: np.ndarray, values: ArrayLike) -> np.ndarray:
    """Linear interpolation of each column of `values` (unwrapped angles included)."""
    values = np.asarray(values, dtype=float)
    return np.column_stack([np.interp(t_query, t, values[:, j]) for j in range(values.shape[1])])


def _cuboid_corners(size):
    length, width, height = size
    sx, sy, sz = np.meshgrid([-0.5, 0.5], [-0.5, 0.5], [-0.5, 0.5], indexing='ij')
    return np.column_stack([sx.ravel() * length, sy.ravel() * width, sz.ravel() * height])


# How finely lens_field_radius walks the angle off the axis (degrees), and how close to 90 deg.
FIELD_STEP_DEG = 0.001
FIELD_MAX_DEG = 89.9


@functools.lru_cache(maxsize=32)
def lens_field_radius(model: str, distortion: tuple[float, ...]) -> float:
    """
    Return how far off the axis the lens images: its radial distortion's monotonic radius.

    Past the first angle at which the distorted radius stops growing, the polynomial folds
    back and would put a point far outside the field of view inside the image; a camera
    does not see there. The limit is tan(angle) for plumb_bob and rational_polynomial (the
    undistorted normalised radius; the tangential terms are left out) and the angle itself
    (radians) for equidistant; inf when the radius grows up to FIELD_MAX_DEG.
    """
    theta = np.radians(np.arange(0.0, FIELD_MAX_DEG, FIELD_STEP_DEG))
    d = tuple(float(v) for v in distortion) + (0.0,) * 8
    if model == 'equidistant':
        t2 = theta * theta
        x = theta
        grown = theta * (1 + t2 * (d[0] + t2 * (d[1] + t2 * (d[2] + t2 * d[3]))))
    else:   # k1 k2 p1 p2 k3 [k4 k5 k6]
        x = np.tan(theta)
        r2 = x * x
        den = 1 + r2 * (d[5] + r2 * (d[6] + r2 * d[7]))
        grown = np.where(den > 0, x * (1 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]))) / den,
                         -np.inf)
    stop = np.flatnonzero(np.diff(grown) <= 0)
    return float(x[stop[0]]) if stop.size else math.inf


def beyond_lens(cfg: SceneConfig, cam: np.ndarray) -> np.ndarray:
    """(N,) True where a point of (N, K, 3) optical-frame points is past lens_field_radius."""
    limit = lens_field_radius(cfg.distortion_model, tuple(cfg.distortion))
    if math.isinf(limit):
        return np.zeros(cam.shape[0], dtype=bool)
    z = np.maximum(cam[..., 2], 1e-12)
    off_axis = np.hypot(cam[..., 0], cam[..., 1]) / z
    if cfg.distortion_model == 'equidistant':
        off_axis = np.arctan(off_axis)
    return (off_axis >= limit).any(axis=1)


def camera_corners(cam_pos: np.ndarray, r_world_cam: np.ndarray, obj_pos: np.ndarray,
                   obj_yaw: np.ndarray, size: tuple[float, float, float]) -> np.ndarray:
    """(N, 8, 3) the cuboids' corners in the camera's optical frame (numpy extrinsics)."""
    corners = _cuboid_corners(size)                                   # (8, 3) object frame
    r_obj = rot_zyx(obj_yaw, 0.0 * obj_yaw, 0.0 * obj_yaw)            # (N, 3, 3)
    world = obj_pos[:, None, :] + np.einsum('nij,kj->nki', r_obj, corners)
    return np.einsum('nji,nkj->nki', r_world_cam, world - cam_pos[:, None, :])


def project_boxes(cfg: SceneConfig, cam_pos: np.ndarray, r_world_cam: np.ndarray,
                  obj_pos: np.ndarray, obj_yaw: np.ndarray,
                  size: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """
    Project cuboids with OpenCV; returns (raw (N,4) x1 y1 x2 y2, imaged (N,)).

    The corners are moved into the camera's optical frame with numpy (the
    per-frame extrinsics) and projected in one cv2.projectPoints call with the
    intrinsics and distortion (cv2.fisheye.projectPoints for an equidistant lens).
    A cuboid is imaged when every corner is in front of the camera and inside the
    lens's field (beyond_lens: not where its distortion folds back).
    """
    return project_corners(cfg, camera_corners(cam_pos, r_world_cam, obj_pos, obj_yaw, size))


NEAR_PLANE_M = 0.1    # a cuboid imaged only when every corner is this far in front of the lens


def ahead_of_lens(cam: np.ndarray) -> np.ndarray:
    """Whether each cuboid's (N, 8, 3) optical-frame corners are all past the near plane."""
    return cam[..., 2].min(axis=1) > NEAR_PLANE_M


def project_corners(cfg: SceneConfig, cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """project_boxes of the cuboids' (N, 8, 3) corners already in the optical frame."""
    import cv2

    in_front = ahead_of_lens(cam) & ~beyond_lens(cfg, cam)
    safe = np.where(in_front[:, None, None], cam, np.array([0.0, 0.0, 1.0]))
    dist = np.asarray(cfg.distortion, dtype=float)
    if cfg.distortion_model == 'equidistant':
        pix, _ = cv2.fisheye.projectPoints(safe.reshape(-1, 1, 3), np.zeros((3, 1)),
                                           np.zeros((3, 1)), cfg.camera_matrix, dist)
    else:   # plumb_bob (5) or rational_polynomial (8): OpenCV's own coefficient order
        pix, _ = cv2.projectPoints(safe.reshape(-1, 1, 3), np.zeros(3), np.zeros(3),
                                   cfg.camera_matrix, dist)
    pix = pix.reshape(len(cam), 8, 2)
    raw = np.column_stack([pix[..., 0].min(1), pix[..., 1].min(1),
                           pix[..., 0].max(1), pix[..., 1].max(1)])
    return raw, in_front


def visible_box(cfg: SceneConfig, raw: np.ndarray,
                in_front: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Clip to the image; (clipped boxes, visible fraction of the unclipped box)."""
    w, h = cfg.image_size
    clipped = np.column_stack([np.clip(raw[:, 0], 0, w), np.clip(raw[:, 1], 0, h),
                               np.clip(raw[:, 2], 0, w), np.clip(raw[:, 3], 0, h)])
    full = np.maximum((raw[:, 2] - raw[:, 0]) * (raw[:, 3] - raw[:, 1]), 1e-9)
    inside = (np.maximum(clipped[:, 2] - clipped[:, 0], 0)
              * np.maximum(clipped[:, 3] - clipped[:, 1], 0))
    return clipped, np.where(in_front, inside / full, 0.0)


def detect(cfg: SceneConfig, raw: np.ndarray, in_front: np.ndarray, noise: np.ndarray,
           miss_draw: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return the detector on noise-free boxes `raw`: (boxes, visible fraction, seen).

    Each edge gets `noise` (pixels); a box is seen when enough of it is in the
    image, it is at least 3 px each way and its uniform `miss_draw` clears the
    miss rate.
    """
    boxes, vis = visible_box(cfg, raw + noise, in_front)
    seen = ((vis >= cfg.min_visible_fraction)
            & (boxes[:, 2] - boxes[:, 0] >= 3.0) & (boxes[:, 3] - boxes[:, 1] >= 3.0)
            & (miss_draw >= cfg.miss_rate))
    return boxes, vis, seen


def ugv_scores(vis: np.ndarray, draw: np.ndarray) -> np.ndarray:
    """Detector scores of the UGV: 0.6-0.99, higher when fully visible (`draw` ~ Beta(6, 2))."""
    return 0.6 + 0.39 * draw * np.sqrt(np.clip(vis, 0, 1))


def person_walk(cfg: SceneConfig, rng: np.random.Generator, pose_t: np.ndarray,
                camera_yaw: np.ndarray) -> np.ndarray:
    """(P, 3) x, y, heading of the walking distractor, who has no VICON markers."""
    walker = Walker(rng, cfg, cfg.uav_position[:2], (0.3, 1.1), (1.5, 7.0),
                    cfg.hfov_deg / 2.0, 0.5, 0.3)
    return walker.run(pose_t, camera_yaw)


def person_at(pose_t: np.ndarray, path: np.ndarray,
              t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre (N, 3) and heading (N,) of the person at times `t`."""
    pos = np.column_stack([interp_columns(t, pose_t, path[:, :2]),
                           np.full(len(t), PERSON_SIZE[2] / 2.0)])
    return pos, np.interp(t, pose_t, path[:, 2])


def _add_person(cfg, rng, pose_t, frame_t, camera_yaw, cam_pos, r_wc, detections):
    """Return a walking person (class 'person'), sometimes in view."""
    pos, yaw = person_at(pose_t, person_walk(cfg, rng, pose_t, camera_yaw), frame_t)
    raw, in_front = project_boxes(cfg, cam_pos, r_wc, pos, yaw, PERSON_SIZE)
    boxes, vis, seen = detect(cfg, raw, in_front, rng.normal(0, cfg.pixel_noise_px, raw.shape),
                              rng.random(len(frame_t)))
    scores = rng.uniform(0.5, 0.95, len(frame_t))
    for k in np.flatnonzero(seen):
        detections[k].append((DISTRACTOR_CLASS, float(scores[k]), tuple(map(float, boxes[k]))))


def add_false_positives(cfg: SceneConfig, rng: np.random.Generator,
                        detections: FrameDetections) -> None:
    """Low-score 'ugv' boxes at random places (what a min-score threshold is for)."""
    w, h = cfg.image_size
    hits = np.flatnonzero(rng.random(len(detections)) < cfg.false_positive_rate)
    for k in hits:
        bw, bh = rng.uniform(12, 90), rng.uniform(10, 70)
        x1, y1 = rng.uniform(0, w - bw), rng.uniform(0, h - bh)
        detections[k].append((UGV_CLASS, float(rng.uniform(0.05, 0.35)),
                              (float(x1), float(y1), float(x1 + bw), float(y1 + bh))))
