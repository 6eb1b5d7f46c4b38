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

Takes a SimConfig (`fuzzy-yaw simulate`, cli/data.py, builds one) and runs a session; the
scene is in data/sim_scene.py, the bag writer in data/sim_bag.py, and every name is importable
from here. Frames, physics, topics and determinism: docs/simulator.md.
"""

from dataclasses import dataclass, field
import math
from typing import Optional

import numpy as np

from .sim_bag import (BODY_FRAME, CAMERA_FRAME, CAMERA_LINK_FRAME, config_record,
                      CUSTOM_DATA_KEY, latched_qos, OPTICAL_QUATERNION, WORLD_FRAME, write_bag,
                      write_truth_csv)
from .sim_scene import (_add_person, add_false_positives, ahead_of_lens, beyond_lens,
                        body_to_optical, camera_corners, detect, DISTRACTOR_CLASS, FRAME_RATE_HZ,
                        interp_columns, lens_field_radius, person_at, PERSON_SIZE, person_walk,
                        POSE_RATE_HZ, project_boxes, project_corners, quat_zyx, rot_zyx,
                        true_bearing_deg, uav_hover, UGV_CLASS, ugv_scores, visible_box, Walker)
from ..core.camera import CameraModel
from ..errors import SettingsError

# What the simulator's users import from here (the scene and the writer live beside it).
__all__ = ['beyond_lens', 'BODY_FRAME', 'body_to_optical', 'CAMERA_FRAME', 'camera_corners',
           'CAMERA_LINK_FRAME', 'config_record', 'CUSTOM_DATA_KEY', 'DEFAULT_START_EPOCH',
           'detect', 'DISTRACTOR_CLASS', 'FRAME_RATE_HZ', 'interp_columns', 'latched_qos',
           'lens_field_radius', 'LENS_MODELS', 'OPTICAL_QUATERNION', 'person_at', 'PERSON_SIZE',
           'person_walk', 'POSE_RATE_HZ', 'project_boxes', 'quat_zyx', 'rot_zyx', 'SimConfig',
           'simulate', 'Simulation', 'true_bearing_deg', 'uav_hover', 'UGV_CLASS', 'ugv_scores',
           'visible_box', 'Walker', 'WORLD_FRAME', 'write_bag', 'write_truth_csv',
           'add_false_positives']

# The lenses the simulator projects through, and how many coefficients each takes (ROS
# CameraInfo order: plumb_bob k1 k2 p1 p2 k3; rational_polynomial k1 k2 p1 p2 k3 k4 k5 k6;
# equidistant, OpenCV's fisheye, k1 k2 k3 k4).
LENS_MODELS = {'plumb_bob': 5, 'rational_polynomial': 8, 'equidistant': 4}
# 2024-06-01T12:00:00Z: a fixed epoch so that the same seed gives the same bytes.
DEFAULT_START_EPOCH = 1717243200.0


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
    distortion: tuple = (0.0, 0.0, 0.0, 0.0, 0.0)     # D of distortion_model (plumb_bob: 5)
    distortion_model: str = 'plumb_bob'               # or rational_polynomial (8), equidistant (4)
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

    def validate(self) -> 'SimConfig':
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
            (self.distortion_model in LENS_MODELS,
             f'distortion_model must be one of {", ".join(LENS_MODELS)}'),
            (len(self.distortion) == LENS_MODELS.get(self.distortion_model, -1),
             f'distortion needs {LENS_MODELS.get(self.distortion_model)} coefficients for '
             f'{self.distortion_model}, got {len(self.distortion)}'),
            (0.0 <= self.attitude_jitter_deg <= 15.0, 'attitude_jitter_deg must be in [0, 15]'),
            (all(math.isfinite(v) and abs(v) <= 2.0 for v in self.camera_offset_m),
             'camera_offset_m must be within 2 m of the body origin on each axis'),
        )
        for ok, message in checks:
            if not ok:
                raise SettingsError(message)
        return self

    @property
    def camera(self) -> 'CameraModel':
        """Return the calibrated core.camera.CameraModel that the CameraInfo describes."""
        w, h = self.image_size
        return CameraModel(w, h, self.focal_px, self.focal_px, w / 2.0, h / 2.0,
                           tuple(self.distortion), self.distortion_model, self.camera_pitch_deg)

    @property
    def camera_matrix(self) -> np.ndarray:
        """Return the 3x3 intrinsic matrix K (principal point at the image centre)."""
        w, h = self.image_size
        return np.array([[self.focal_px, 0.0, w / 2.0],
                         [0.0, self.focal_px, h / 2.0],
                         [0.0, 0.0, 1.0]])

    @property
    def hfov_deg(self) -> float:
        """Horizontal field of view of the undistorted lens (equidistant: r = f theta)."""
        half = self.image_size[0] / 2.0 / self.focal_px
        return math.degrees(2.0 * (half if self.distortion_model == 'equidistant'
                                   else math.atan(half)))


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
    # (P,) the UAV's yaw rate (rad/s, FLU: + = left) at pose_t: an Imu topic (fly --record)
    gyro_z: Optional[np.ndarray] = None
    # frames whose UGV is in front but partly past the lens's field (not imaged: beyond_lens)
    beyond_lens_frames: int = 0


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
    corners = camera_corners(cam_pos, r_wc, g_pos, g_ypr[:, 0], cfg.ugv_size)
    raw, in_front = project_corners(cfg, corners)
    # in front but not imaged: past the lens's field (project_corners' beyond_lens)
    beyond = int((ahead_of_lens(corners) & ~in_front).sum())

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
                      ugv_box, truth, vis, beyond_lens_frames=beyond)
