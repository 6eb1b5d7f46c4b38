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
The arena simulator: a seeded indoor-arena recording written as a real rosbag2 bag.

Library code: it takes a SimConfig; `fuzzy-yaw simulate` (data/commands.py) builds
one from its flags.

A UAV hovers in a motion-capture arena (world frame z-up, REP-103: x forward,
y left, z up, yaw CCW-positive) with a forward camera pitched down; a UGV
cuboid drives smooth random paths in front of it. The bag holds what a real
session records (docs/conventions.md): VICON poses at 100 Hz, detector output
at 30 Hz (vision_msgs Detection2DArray, optionally RegionOfInterest) and
CameraInfo, each with a capture stamp and a later bag receive time; on request
(write_bag's tf_static) also the camera mount as a latched /tf_static.

Detections are the box around the 8 cuboid corners projected with OpenCV's
pinhole model (the true, noise-free state at capture time), with pixel noise,
misses and optional distractors; the pose topics carry the same truth plus
millimetre noise. Labels computed from the poses (docs/conventions.md) are
therefore exact up to that noise. docs/simulator.md describes the physics.

Determinism: one numpy SeedSequence per component (UAV, UGV, camera,
detector, distractors), a fixed start epoch and receive-time ordering make
the same settings give byte-identical bags.
"""

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
import json
import math
import os
from pathlib import Path
import shutil
import tempfile
from typing import Any

import numpy as np

from .sync import relative_bearing_deg
from ..atomic import replace_directory
from ..errors import SettingsError

POSE_RATE_HZ = 100.0
FRAME_RATE_HZ = 30.0
WORLD_FRAME = 'world'
CAMERA_FRAME = 'camera_optical_frame'
BODY_FRAME = 'base_link'             # the UAV body, root of the /tf_static camera mount
CAMERA_LINK_FRAME = 'camera_link'    # the camera body: x forward, y left, z up
# camera_link -> optical frame (x right, y down, z forward): the REP-103 '_optical'
# rotation, rpy (-90, 0, -90) deg, as (x, y, z, w).
OPTICAL_QUATERNION = (-0.5, 0.5, -0.5, 0.5)
UGV_CLASS = 'ugv'
DISTRACTOR_CLASS = 'person'
PERSON_SIZE = (0.35, 0.5, 1.7)                  # m: the distractor cuboid
# 2024-06-01T12:00:00Z: a fixed epoch so that the same seed gives the same bytes.
DEFAULT_START_EPOCH = 1717243200.0
CUSTOM_DATA_KEY = 'fuzzy_yaw_ros.simulator'


@dataclass(frozen=True)
class SimConfig:
    """Everything that defines a simulated session (recorded in the bag's custom_data)."""

    seconds: float = 60.0
    seed: int = 0
    start_epoch: float = DEFAULT_START_EPOCH
    arena_size: tuple = (12.0, 12.0)                  # m, centred on the world origin
    uav_position: tuple = (0.0, 0.0, 1.35)            # m, hover set point
    uav_heading_deg: float = 0.0                      # CCW from world +x
    uav_heading_drift_deg_s: float = 0.0
    hover_jitter_mm: float = 4.0                      # std of the hover wander per axis
    attitude_jitter_deg: float = 0.4                  # std of roll/pitch wander
    camera_pitch_deg: float = 25.0                    # down from the body x axis
    camera_yaw_offset_deg: float = 0.0                # mounting yaw, CCW-positive
    camera_offset_m: tuple = (0.08, 0.0, -0.04)       # camera centre in the body frame
    image_size: tuple = (640, 480)
    focal_px: float = 320.0 / math.tan(math.radians(30.0))   # 60 deg horizontal FOV
    distortion: tuple = (0.0, 0.0, 0.0, 0.0, 0.0)     # plumb_bob k1 k2 p1 p2 k3
    ugv_size: tuple = (0.45, 0.35, 0.25)              # length, width, height (m)
    range_m: tuple = (1.0, 6.0)                       # UGV waypoint range from the UAV
    out_of_view_fraction: float = 0.10                # waypoints placed outside the FOV
    ugv_speed_m_s: tuple = (0.15, 0.9)
    pose_noise_mm: float = 0.5
    pose_noise_deg: float = 0.05
    pixel_noise_px: float = 1.5
    miss_rate: float = 0.03
    min_visible_fraction: float = 0.4                 # of the box inside the image
    latency_ms: tuple = (25.0, 60.0)                  # detector: capture -> bag receive
    pose_latency_ms: tuple = (1.5, 5.0)               # VICON bridge: stamp -> bag receive
    camera_clock_offset_ms: float = 0.0               # added to detection/camera stamps
    distractors: bool = False
    false_positive_rate: float = 0.0
    pose_type: str = 'pose'                           # 'pose' or 'transform'
    empty_frames: bool = True                         # publish empty Detection2DArray
    detection_array: bool = True
    roi: bool = False
    camera_info_every: int = 1                        # frames; 0 = no CameraInfo
    topics: dict = field(default_factory=lambda: {
        'detections': '/detections', 'roi': '/detections/roi',
        'camera_info': '/camera/camera_info', 'uav_pose': '/vicon/uav/uav',
        'ugv_pose': '/vicon/ugv/ugv'})

    def validate(self):
        """Raise SettingsError naming the first bad setting."""
        w, h = self.image_size
        checks = (
            (self.seconds >= 1.0, 'seconds must be at least 1'),
            (self.start_epoch >= 1.0, 'start_epoch must be a positive UNIX time'),
            (w >= 16 and h >= 16, 'image_size must be at least 16 x 16 pixels'),
            (self.focal_px > 0, 'focal_px must be a positive focal length'),
            (0.0 <= self.camera_pitch_deg < 80.0, 'camera_pitch_deg must be in [0, 80)'),
            (0.3 <= self.range_m[0] < self.range_m[1], 'range_m needs 0.3 <= min < max'),
            (all(s > 0 for s in self.ugv_size), 'ugv_size must be positive'),
            (0.0 <= self.miss_rate < 1.0, 'miss_rate must be in [0, 1)'),
            (0.0 <= self.false_positive_rate < 1.0, 'false_positive_rate must be in [0, 1)'),
            (self.pixel_noise_px >= 0 and self.pose_noise_mm >= 0 and self.hover_jitter_mm >= 0,
             'noise levels must be non-negative'),
            (0.0 <= self.latency_ms[0] <= self.latency_ms[1], 'latency_ms needs 0 <= min <= max'),
            (self.uav_position[2] > self.ugv_size[2], 'the UAV must hover above the UGV'),
            (all(abs(p) < a / 2.0 - 0.5 for p, a in zip(self.uav_position, self.arena_size)),
             'uav_position must lie inside arena_size (0.5 m from the walls)'),
            (self.camera_info_every >= 0, 'camera_info_every must be >= 0'),
            (self.detection_array or self.roi, 'detection_array and roi are both off'),
            (self.pose_type in ('pose', 'transform'), 'pose_type must be pose or transform'),
        )
        for ok, message in checks:
            if not ok:
                raise SettingsError(message)
        return self

    @property
    def camera(self):
        """Return the calibrated core.camera.CameraModel that the CameraInfo describes."""
        from ..core.camera import CameraModel
        w, h = self.image_size
        return CameraModel(w, h, self.focal_px, self.focal_px, w / 2.0, h / 2.0,
                           tuple(self.distortion), 'plumb_bob', self.camera_pitch_deg)

    @property
    def camera_matrix(self):
        w, h = self.image_size
        return np.array([[self.focal_px, 0.0, w / 2.0],
                         [0.0, self.focal_px, h / 2.0],
                         [0.0, 0.0, 1.0]])

    @property
    def hfov_deg(self):
        return math.degrees(2.0 * math.atan(self.image_size[0] / 2.0 / self.focal_px))


# --- rotations -------------------------------------------------------------------------

def rot_zyx(yaw, pitch, roll):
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


def quat_zyx(yaw, pitch, roll):
    """(N, 4) quaternions (x, y, z, w) of rot_zyx(yaw, pitch, roll)."""
    hy, hp, hr = (np.asarray(a, dtype=float) / 2.0 for a in (yaw, pitch, roll))
    cy, sy, cp, sp, cr, sr = np.cos(hy), np.sin(hy), np.cos(hp), np.sin(hp), np.cos(hr), np.sin(hr)
    return np.stack([sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy,
                     cr * cp * cy + sr * sp * sy], axis=-1)


def body_to_optical(pitch_deg, yaw_offset_deg):
    """Camera optical axes (x right, y down, z forward) expressed in the UAV body frame."""
    optical_in_level_camera = np.array([[0.0, 0.0, 1.0],     # optical x = -body y
                                        [-1.0, 0.0, 0.0],    # optical y = -body z
                                        [0.0, -1.0, 0.0]])   # optical z = body x
    mount = rot_zyx(math.radians(yaw_offset_deg), math.radians(pitch_deg), 0.0)[0]
    return mount @ optical_in_level_camera


def _wrap_pi(a):
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def true_bearing_deg(p_uav, yaw_uav, p_ugv, camera_yaw_offset_deg=0.0):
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


def uav_hover(cfg, rng, t):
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

    def waypoint(self, camera_yaw):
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

    def run(self, t, camera_yaw):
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


def interp_columns(t_query, t, values):
    """Linear interpolation of each column of `values` (unwrapped angles included)."""
    values = np.asarray(values, dtype=float)
    return np.column_stack([np.interp(t_query, t, values[:, j]) for j in range(values.shape[1])])


def _cuboid_corners(size):
    length, width, height = size
    sx, sy, sz = np.meshgrid([-0.5, 0.5], [-0.5, 0.5], [-0.5, 0.5], indexing='ij')
    return np.column_stack([sx.ravel() * length, sy.ravel() * width, sz.ravel() * height])


def project_boxes(cfg, cam_pos, r_world_cam, obj_pos, obj_yaw, size):
    """
    Project cuboids with OpenCV; returns (raw (N,4) x1 y1 x2 y2, in_front (N,)).

    The corners are moved into the camera's optical frame with numpy (the
    per-frame extrinsics) and projected in one cv2.projectPoints call with the
    intrinsics and distortion.
    """
    import cv2

    corners = _cuboid_corners(size)                                   # (8, 3) object frame
    r_obj = rot_zyx(obj_yaw, 0.0 * obj_yaw, 0.0 * obj_yaw)            # (N, 3, 3)
    world = obj_pos[:, None, :] + np.einsum('nij,kj->nki', r_obj, corners)
    cam = np.einsum('nji,nkj->nki', r_world_cam, world - cam_pos[:, None, :])
    in_front = cam[..., 2].min(axis=1) > 0.1
    safe = np.where(in_front[:, None, None], cam, np.array([0.0, 0.0, 1.0]))
    pix, _ = cv2.projectPoints(safe.reshape(-1, 1, 3), np.zeros(3), np.zeros(3),
                               cfg.camera_matrix, np.asarray(cfg.distortion, dtype=float))
    pix = pix.reshape(len(obj_pos), 8, 2)
    raw = np.column_stack([pix[..., 0].min(1), pix[..., 1].min(1),
                           pix[..., 0].max(1), pix[..., 1].max(1)])
    return raw, in_front


def visible_box(cfg, raw, in_front):
    """Clip to the image; (clipped boxes, visible fraction of the unclipped box)."""
    w, h = cfg.image_size
    clipped = np.column_stack([np.clip(raw[:, 0], 0, w), np.clip(raw[:, 1], 0, h),
                               np.clip(raw[:, 2], 0, w), np.clip(raw[:, 3], 0, h)])
    full = np.maximum((raw[:, 2] - raw[:, 0]) * (raw[:, 3] - raw[:, 1]), 1e-9)
    inside = (np.maximum(clipped[:, 2] - clipped[:, 0], 0)
              * np.maximum(clipped[:, 3] - clipped[:, 1], 0))
    return clipped, np.where(in_front, inside / full, 0.0)


def detect(cfg, raw, in_front, noise, miss_draw):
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


def ugv_scores(vis, draw):
    """Detector scores of the UGV: 0.6-0.99, higher when fully visible (`draw` ~ Beta(6, 2))."""
    return 0.6 + 0.39 * draw * np.sqrt(np.clip(vis, 0, 1))


@dataclass
class Simulation:
    """Truth and measurements of a session (times in seconds from the start)."""

    config: SimConfig
    pose_t: np.ndarray            # (P,) VICON sample times
    uav_truth: tuple              # (pos (P,3), ypr (P,3)) noise-free
    ugv_truth: tuple
    uav_meas: tuple               # what the pose topics carry
    ugv_meas: tuple
    uav_recv: np.ndarray          # (P,) bag receive times
    ugv_recv: np.ndarray
    frame_t: np.ndarray           # (F,) true capture times
    frame_stamp: np.ndarray       # (F,) header.stamp (capture + clock offset)
    frame_recv: np.ndarray        # (F,) detector output receive times
    info_recv: np.ndarray         # (F,) CameraInfo receive times
    detections: list              # per frame: [(class_id, score, (x1, y1, x2, y2))]
    ugv_box: np.ndarray           # (F, 4) published UGV box, NaN when not detected
    truth_bearing_deg: np.ndarray  # (F,) from the true poses at capture time
    visible_fraction: np.ndarray  # (F,)


def simulate(cfg: SimConfig) -> 'Simulation':
    """Run the session in memory (no I/O)."""
    cfg.validate()
    seeds = np.random.SeedSequence(cfg.seed).spawn(6)
    rng_uav, rng_ugv, rng_cam, rng_det, rng_dis, rng_meas = (np.random.default_rng(s)
                                                             for s in seeds)
    dt = 1.0 / POSE_RATE_HZ
    pose_t = np.arange(int(round(cfg.seconds * POSE_RATE_HZ)) + 1) * dt
    uav_pos, uav_ypr = uav_hover(cfg, rng_uav, pose_t)
    camera_yaw = uav_ypr[:, 0] + math.radians(cfg.camera_yaw_offset_deg)
    hfov_half = cfg.hfov_deg / 2.0
    uav_xy = np.asarray(cfg.uav_position[:2])
    ugv = Walker(rng_ugv, cfg, uav_xy, cfg.ugv_speed_m_s, cfg.range_m, hfov_half,
                 cfg.out_of_view_fraction, 0.15).run(pose_t, camera_yaw)
    ugv_pos = np.column_stack([ugv[:, :2], np.full(len(pose_t), cfg.ugv_size[2] / 2.0)])
    ugv_ypr = np.column_stack([ugv[:, 2], np.zeros((len(pose_t), 2))])

    # Camera frames: 30 Hz with ~0.3 ms capture jitter, inside the pose stream.
    n_frames = int(math.floor((cfg.seconds - 0.2) * FRAME_RATE_HZ))
    frame_t = 0.1 + np.arange(n_frames) / FRAME_RATE_HZ + rng_cam.normal(0, 3e-4, n_frames)
    u_pos, u_ypr = (interp_columns(frame_t, pose_t, v) for v in (uav_pos, uav_ypr))
    g_pos, g_ypr = (interp_columns(frame_t, pose_t, v) for v in (ugv_pos, ugv_ypr))
    r_wb = rot_zyx(u_ypr[:, 0], u_ypr[:, 1], u_ypr[:, 2])
    r_bc = body_to_optical(cfg.camera_pitch_deg, cfg.camera_yaw_offset_deg)
    r_wc = r_wb @ r_bc
    cam_pos = u_pos + r_wb @ np.asarray(cfg.camera_offset_m)
    raw, in_front = project_boxes(cfg, cam_pos, r_wc, g_pos, g_ypr[:, 0], cfg.ugv_size)

    boxes, vis, detected = detect(cfg, raw, in_front,
                                  rng_det.normal(0.0, cfg.pixel_noise_px, raw.shape),
                                  rng_det.random(n_frames))
    scores = ugv_scores(vis, rng_det.beta(6.0, 2.0, n_frames))
    ugv_box = np.where(detected[:, None], boxes, np.nan)
    detections = [[(UGV_CLASS, float(scores[k]), tuple(map(float, boxes[k])))] if detected[k]
                  else [] for k in range(n_frames)]

    if cfg.distractors:
        _add_person(cfg, rng_dis, pose_t, frame_t, camera_yaw, cam_pos, r_wc, detections)
    if cfg.false_positive_rate > 0:
        add_false_positives(cfg, rng_dis, detections)
    for dets in detections:                      # detector output order is not by score
        if len(dets) > 1:
            order = rng_det.permutation(len(dets))
            dets[:] = [dets[i] for i in order]

    # Timing: VICON stamps are exact 100 Hz frames, received a few ms later; the
    # detector's output arrives 25-60 ms after capture, in frame order.
    lat_lo, lat_hi = (x / 1e3 for x in cfg.pose_latency_ms)
    uav_recv = pose_t + rng_meas.uniform(lat_lo, lat_hi, len(pose_t))
    ugv_recv = uav_recv + rng_meas.uniform(5e-5, 3e-4, len(pose_t))
    lo, hi = (x / 1e3 for x in cfg.latency_ms)
    frame_recv = frame_t + lo + (hi - lo) * rng_meas.beta(2.0, 5.0, n_frames)
    frame_recv = np.maximum.accumulate(frame_recv + np.arange(n_frames) * 1e-9)
    info_recv = frame_t + rng_meas.uniform(1e-3, 3e-3, n_frames)
    stamp = frame_t + cfg.camera_clock_offset_ms / 1e3

    def measured(pos, ypr):
        return (pos + rng_meas.normal(0.0, cfg.pose_noise_mm / 1e3, pos.shape),
                ypr + rng_meas.normal(0.0, math.radians(cfg.pose_noise_deg), ypr.shape))

    uav_meas, ugv_meas = measured(uav_pos, uav_ypr), measured(ugv_pos, ugv_ypr)
    truth = true_bearing_deg(u_pos[:, :2], u_ypr[:, 0], g_pos[:, :2], cfg.camera_yaw_offset_deg)
    return Simulation(cfg, pose_t, (uav_pos, uav_ypr), (ugv_pos, ugv_ypr), uav_meas, ugv_meas,
                      uav_recv, ugv_recv, frame_t, stamp, frame_recv, info_recv, detections,
                      ugv_box, truth, vis)


def person_walk(cfg, rng, pose_t, camera_yaw):
    """(P, 3) x, y, heading of the walking distractor, who has no VICON markers."""
    walker = Walker(rng, cfg, cfg.uav_position[:2], (0.3, 1.1), (1.5, 7.0),
                    cfg.hfov_deg / 2.0, 0.5, 0.3)
    return walker.run(pose_t, camera_yaw)


def person_at(pose_t, path, t):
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


def add_false_positives(cfg, rng, detections):
    """Low-score 'ugv' boxes at random places (what a min-score threshold is for)."""
    w, h = cfg.image_size
    hits = np.flatnonzero(rng.random(len(detections)) < cfg.false_positive_rate)
    for k in hits:
        bw, bh = rng.uniform(12, 90), rng.uniform(10, 70)
        x1, y1 = rng.uniform(0, w - bw), rng.uniform(0, h - bh)
        detections[k].append((UGV_CLASS, float(rng.uniform(0.05, 0.35)),
                              (float(x1), float(y1), float(x1 + bw), float(y1 + bh))))


# --- bag writing ---------------------------------------------------------------------

def _epoch_ns(epoch):
    whole = math.floor(epoch)
    return int(whole) * 10**9 + int(round((epoch - whole) * 1e9))


def _ns(seconds, epoch):
    """Absolute nanoseconds of `seconds` since the session start (an exact integer)."""
    return _epoch_ns(epoch) + int(round(float(seconds) * 1e9))


def _stamp_text(ns):
    return f'{ns // 10**9}.{ns % 10**9:09d}'


class _Messages:
    """Builds the ROS messages of a Simulation with rosbags' typestore types."""

    def __init__(self, store, cfg):
        self.t = store.types
        self.cfg = cfg

    def header(self, ns, frame_id):
        return self.t['std_msgs/msg/Header'](
            stamp=self.t['builtin_interfaces/msg/Time'](sec=ns // 10**9, nanosec=ns % 10**9),
            frame_id=frame_id)

    def transform(self, ns, parent, child, xyz, q):
        """Return a TransformStamped: child's pose in parent, q = (x, y, z, w)."""
        t = self.t
        return t['geometry_msgs/msg/TransformStamped'](
            header=self.header(ns, parent), child_frame_id=child,
            transform=t['geometry_msgs/msg/Transform'](
                translation=t['geometry_msgs/msg/Vector3'](x=xyz[0], y=xyz[1], z=xyz[2]),
                rotation=t['geometry_msgs/msg/Quaternion'](x=q[0], y=q[1], z=q[2], w=q[3])))

    def pose(self, ns, pos, ypr, child):
        q = quat_zyx(*ypr)
        t = self.t
        if self.cfg.pose_type == 'transform':
            return self.transform(ns, WORLD_FRAME, child, pos, q)
        return t['geometry_msgs/msg/PoseStamped'](
            header=self.header(ns, WORLD_FRAME),
            pose=t['geometry_msgs/msg/Pose'](
                position=t['geometry_msgs/msg/Point'](x=pos[0], y=pos[1], z=pos[2]),
                orientation=t['geometry_msgs/msg/Quaternion'](x=q[0], y=q[1], z=q[2], w=q[3])))

    def detections(self, ns, dets):
        t = self.t
        header = self.header(ns, CAMERA_FRAME)
        zero_pose = t['geometry_msgs/msg/PoseWithCovariance'](
            pose=t['geometry_msgs/msg/Pose'](
                position=t['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=0.0),
                orientation=t['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0)),
            covariance=np.zeros(36))
        out = []
        for class_id, score, (x1, y1, x2, y2) in dets:
            hyp = t['vision_msgs/msg/ObjectHypothesisWithPose'](
                hypothesis=t['vision_msgs/msg/ObjectHypothesis'](class_id=class_id, score=score),
                pose=zero_pose)
            bbox = t['vision_msgs/msg/BoundingBox2D'](
                center=t['vision_msgs/msg/Pose2D'](
                    position=t['vision_msgs/msg/Point2D'](x=(x1 + x2) / 2.0, y=(y1 + y2) / 2.0),
                    theta=0.0),
                size_x=x2 - x1, size_y=y2 - y1)
            out.append(t['vision_msgs/msg/Detection2D'](header=header, results=[hyp], bbox=bbox,
                                                        id=''))
        return t['vision_msgs/msg/Detection2DArray'](header=header, detections=out)

    def roi(self, box):
        x1, y1, x2, y2 = box
        xo, yo = int(math.floor(x1)), int(math.floor(y1))
        return self.t['sensor_msgs/msg/RegionOfInterest'](
            x_offset=xo, y_offset=yo, width=int(math.ceil(x2)) - xo,
            height=int(math.ceil(y2)) - yo, do_rectify=False)

    def tf_static(self, ns):
        """Return the camera mount: base_link <- camera_link <- camera_optical_frame."""
        from ..msgtypes import TF_MESSAGE
        cfg = self.cfg
        mount = quat_zyx(math.radians(cfg.camera_yaw_offset_deg),
                         math.radians(cfg.camera_pitch_deg), 0.0)
        return self.t[TF_MESSAGE](transforms=[
            self.transform(ns, BODY_FRAME, CAMERA_LINK_FRAME, cfg.camera_offset_m, mount),
            self.transform(ns, CAMERA_LINK_FRAME, CAMERA_FRAME, (0.0, 0.0, 0.0),
                           OPTICAL_QUATERNION)])

    def camera_info(self, ns):
        cfg = self.cfg
        k = cfg.camera_matrix
        p = np.hstack([k, np.zeros((3, 1))])
        return self.t['sensor_msgs/msg/CameraInfo'](
            header=self.header(ns, CAMERA_FRAME), height=int(cfg.image_size[1]),
            width=int(cfg.image_size[0]), distortion_model='plumb_bob',
            d=np.asarray(cfg.distortion, dtype=float), k=k.ravel(), r=np.eye(3).ravel(),
            p=p.ravel(), binning_x=0, binning_y=0,
            roi=self.t['sensor_msgs/msg/RegionOfInterest'](x_offset=0, y_offset=0, height=0,
                                                           width=0, do_rectify=False))


TOPIC_KEYS = ('uav_pose', 'ugv_pose', 'camera_info', 'detections', 'roi')


def _epoch_ns_array(seconds, epoch):
    return _epoch_ns(epoch) + np.round(np.asarray(seconds, dtype=float) * 1e9).astype(np.int64)


def _events(sim):
    """
    (receive ns, topic index into TOPIC_KEYS, item index) arrays, in receive order.

    Kept as integer arrays (messages are built while writing) so that long
    sessions need little memory.
    """
    cfg, e0 = sim.config, sim.config.start_epoch
    n_pose, n_frames = len(sim.pose_t), len(sim.frame_t)
    frames = np.arange(n_frames)
    has_ugv = np.isfinite(sim.ugv_box[:, 0])
    recv, kind, index = [], [], []

    def add(times_ns, key, idx):
        recv.append(np.asarray(times_ns, dtype=np.int64))
        kind.append(np.full(len(idx), TOPIC_KEYS.index(key), dtype=np.int8))
        index.append(np.asarray(idx, dtype=np.int64))

    add(_epoch_ns_array(sim.uav_recv, e0), 'uav_pose', np.arange(n_pose))
    add(_epoch_ns_array(sim.ugv_recv, e0), 'ugv_pose', np.arange(n_pose))
    det_recv = _epoch_ns_array(sim.frame_recv, e0)
    if cfg.detection_array:
        keep = frames if cfg.empty_frames else frames[[bool(d) for d in sim.detections]]
        add(det_recv[keep], 'detections', keep)
    if cfg.roi:
        add(det_recv[has_ugv] + 100_000, 'roi', frames[has_ugv])
    if cfg.camera_info_every:
        keep = frames[frames % cfg.camera_info_every == 0]
        add(_epoch_ns_array(sim.info_recv, e0)[keep], 'camera_info', keep)
    recv, kind, index = (np.concatenate(a) for a in (recv, kind, index))
    order = np.lexsort((index, kind, recv))
    return recv[order], kind[order], index[order]


def _message(sim, build, key, i):
    """Return the message of `key` number `i` (a pose sample or a camera frame)."""
    e0 = sim.config.start_epoch
    if key in ('uav_pose', 'ugv_pose'):
        pos, ypr = sim.uav_meas if key == 'uav_pose' else sim.ugv_meas
        child = 'vicon/uav/uav' if key == 'uav_pose' else 'vicon/ugv/ugv'
        return build.pose(_ns(sim.pose_t[i], e0), pos[i], ypr[i], child)
    stamp = _ns(sim.frame_stamp[i], e0)
    if key == 'detections':
        return build.detections(stamp, sim.detections[i])
    if key == 'roi':
        return build.roi(sim.ugv_box[i])
    return build.camera_info(stamp)


def _compression(storage, compression):
    from rosbags.rosbag2 import CompressionMode

    if compression == 'auto':
        compression = 'storage' if storage == 'mcap' else 'none'
    if compression == 'storage' and storage != 'mcap':
        raise SettingsError("compression 'storage' (zstd chunks) needs storage 'mcap'; "
                            "use 'message' or 'file' for sqlite3")
    return compression, {'none': CompressionMode.NONE, 'storage': CompressionMode.STORAGE,
                         'message': CompressionMode.MESSAGE, 'file': CompressionMode.FILE}[
                             compression]


def write_bag(sim: 'Simulation', out: str | os.PathLike, storage: str = 'mcap',
              compression: str = 'auto', force: bool = False,
              progress: Callable[..., Any] | None = None,
              tf_static: str | None = None) -> dict[str, int]:
    """
    Write `sim` as a rosbag2 directory at `out`, atomically; returns {topic: count}.

    progress: a bar factory (fuzzy_yaw_ros.progress) or None. tf_static: a topic
    on which to record the camera mount first (one TFMessage, transient-local
    as tf2's static broadcaster offers it); None writes none.
    """
    from rosbags.rosbag2 import CompressionFormat, StoragePlugin, Writer

    from .typestore import default_typestore
    from ..msgtypes import (CAMERA_INFO, DETECTION_ARRAY, POSE_STAMPED, ROI, TF_MESSAGE,
                            TRANSFORM_STAMPED)

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SettingsError(f'{out}: exists and is not a directory')
    if out.is_dir() and any(out.iterdir()) and not force:
        raise SettingsError(f'{out}: directory exists and is not empty (--force replaces it)')
    compression, mode = _compression(storage, compression)
    cfg = sim.config
    store = default_typestore()
    build = _Messages(store, cfg)
    pose_type = TRANSFORM_STAMPED if cfg.pose_type == 'transform' else POSE_STAMPED
    types = {'detections': DETECTION_ARRAY, 'roi': ROI, 'camera_info': CAMERA_INFO,
             'uav_pose': pose_type, 'ugv_pose': pose_type}
    recv, kind, index = _events(sim)

    parent = out.absolute().parent
    parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f'.{out.name}.', suffix='.tmp', dir=parent))
    try:
        bag = staging / out.name
        writer = Writer(bag, version=Writer.VERSION_LATEST,
                        storage_plugin=StoragePlugin[storage.upper()])
        if compression != 'none':
            writer.set_compression(mode, CompressionFormat.ZSTD)
        writer.set_custom_data(CUSTOM_DATA_KEY, json.dumps(config_record(cfg), sort_keys=True))
        counts: dict[str, int] = {}
        with writer:
            connections = {}
            present = set(kind.tolist())
            for code, key in enumerate(TOPIC_KEYS):
                if code in present:
                    connections[key] = writer.add_connection(cfg.topics[key], types[key],
                                                             typestore=store)
            if tf_static:
                con = writer.add_connection(tf_static, TF_MESSAGE,
                                            typestore=store, offered_qos_profiles=[latched_qos()])
                start = _epoch_ns(cfg.start_epoch)
                writer.write(con, min([start] + recv[:1].tolist()), store.serialize_cdr(
                    build.tf_static(start), TF_MESSAGE))
                counts[tf_static] = 1
            bar = progress(total=len(recv), desc='writing', unit='msg') if progress else None
            for recv_ns, code, i in zip(recv.tolist(), kind.tolist(), index.tolist()):
                key = TOPIC_KEYS[code]
                writer.write(connections[key], recv_ns,
                             store.serialize_cdr(_message(sim, build, key, i), types[key]))
                counts[cfg.topics[key]] = counts.get(cfg.topics[key], 0) + 1
                if bar is not None:
                    bar.update(1)
            if bar is not None:
                bar.close()
        if storage == 'mcap':  # rosbags writes CRCs of 0: a flipped byte would go unseen
            from .bag.mcap_crc import add_crcs
            for f in bag.glob('*.mcap'):
                add_crcs(f)
        replace_directory(bag, out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return counts


def latched_qos():
    """Return the QoS of tf2's static broadcaster: reliable, transient local, depth 1."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)
    never = QosTime(sec=0, nsec=0)
    return Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
               never, never, QosLiveliness.AUTOMATIC, never, False)


def config_record(cfg: SimConfig) -> dict:
    """JSON-ready settings, with what a user needs to label the bag spelled out."""
    record = asdict(cfg)
    record['hfov_deg'] = cfg.hfov_deg
    record['label_hint'] = (f'relative labels: --camera-yaw-offset {cfg.camera_yaw_offset_deg:g}'
                            f' (camera mounting yaw, CCW-positive)')
    record['clock_note'] = ('detection and CameraInfo stamps = capture time on the VICON clock'
                            + (f' + {cfg.camera_clock_offset_ms:g} ms offset'
                               if cfg.camera_clock_offset_ms else ' (no offset)'))
    return record


def write_truth_csv(sim: 'Simulation', path: str | os.PathLike) -> int:
    """Per published UGV detection: the box and the bearing from the noise-free state."""
    from .csv_io import write_rows_csv

    w, h = sim.config.image_size
    rows = []
    for k in np.flatnonzero(np.isfinite(sim.ugv_box[:, 0])):
        x1, y1, x2, y2 = sim.ugv_box[k]
        rows.append({'stamp': _stamp_text(_ns(sim.frame_stamp[k], sim.config.start_epoch)),
                     'x1': repr(float(x1)), 'y1': repr(float(y1)), 'x2': repr(float(x2)),
                     'y2': repr(float(y2)), 'image_width': str(w), 'image_height': str(h),
                     'yaw_deg': repr(float(sim.truth_bearing_deg[k])),
                     'visible_fraction': repr(float(sim.visible_fraction[k]))})
    write_rows_csv(path, ['stamp', 'x1', 'y1', 'x2', 'y2', 'image_width', 'image_height',
                          'yaw_deg', 'visible_fraction'], rows)
    return len(rows)
