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

"""core.cuboid: the cuboid target's tabulated bias in the features, on the simulator's cuboids."""

import math

from fuzzy_yaw_ros.core import cuboid
from fuzzy_yaw_ros.core.airframe import level_rays, lever_arm_bearing_deg
from fuzzy_yaw_ros.core.box_centre import target_rays
from fuzzy_yaw_ros.core.camera import (camera_features, camera_features_checked, CameraModel,
                                       TARGET_BEARING, undistort_points)
from fuzzy_yaw_ros.core.camera_one import attitude_features_one, camera_features_one
from fuzzy_yaw_ros.data.sim_scene import body_to_optical, project_boxes
from fuzzy_yaw_ros.data.simulator import SimConfig
import numpy as np
import pytest

UGV = (0.45, 0.35, 0.25)
LENSES = {
    'pinhole': CameraModel(640, 480, 554.26, 554.26, 320, 240, pitch_deg=25.0),
    'fisheye': CameraModel(640, 480, 244.5, 244.5, 320, 240, (0.02, -0.01, 0.003, 0.0),
                           'equidistant', 35.0),
    'barrel': CameraModel(1280, 800, 369.5, 369.5, 640, 400, (-0.25, 0.06, 0.0, 0.0, -0.006),
                          pitch_deg=40.0),
    'rational': CameraModel(800, 600, 400.0, 400.0, 398.0, 303.0,
                            (-0.3, 0.08, 0.0005, -0.0005, 0.0, 0.05, 0.0, 0.01),
                            'rational_polynomial', 30.0),
    'rolled_yawed': CameraModel(640, 480, 300.0, 300.0, 330.0, 236.0,
                                (-0.25, 0.06, 0.001, -0.001, 0.0), 'plumb_bob', 25.0, 7.0, -35.0),
}


def _rational():
    return SimConfig(image_size=(800, 600), focal_px=400.0 / math.tan(math.radians(45)),
                     distortion_model='rational_polynomial',
                     distortion=(-0.3, 0.08, 0.0005, -0.0005, 0.0, 0.05, 0.0, 0.01),
                     camera_pitch_deg=30.0, uav_position=(0.0, 0.0, 2.6), range_m=(2.0, 6.5))


def _scene(cfg, size, offset, n=400, seed=0):
    """Noise-free interior boxes of cuboids at random headings on the floor, their truth."""
    rng = np.random.default_rng(seed)
    height = cfg.uav_position[2]
    rng_m, az = rng.uniform(*cfg.range_m, n), np.radians(rng.uniform(-30.0, 30.0, n))
    centre = np.column_stack([rng_m * np.cos(az), rng_m * np.sin(az), np.full(n, size[2] / 2)])
    cam_pos = np.tile([offset[0], offset[1], height + offset[2]], (n, 1))
    r_wc = np.tile(body_to_optical(cfg.camera_pitch_deg, 0.0), (n, 1, 1))
    raw, in_front = project_boxes(cfg, cam_pos, r_wc, centre, rng.uniform(0, 2 * math.pi, n),
                                  size)
    w, h = cfg.image_size
    inner = (in_front & (raw[:, 0] > 0.005 * w) & (raw[:, 2] < 0.995 * w)
             & (raw[:, 1] > 0.005 * h) & (raw[:, 3] < 0.995 * h))
    truth = np.degrees(np.arctan2(-centre[inner, 1], centre[inner, 0]))   # body origin, right +
    optical = np.einsum('nji,nj->ni', r_wc, centre - cam_pos)[inner]
    return raw[inner], truth, optical[:, :2] / optical[:, 2:]


@pytest.mark.parametrize('size', [0.6, 1.0, 1.8])
def test_the_target_bearing_finds_a_cuboids_centre_better_than_the_flat_cross(size):
    """A rational lens, a lever arm, UGVs of three sizes: the flat cross's bias, 0.125 m."""
    cfg = _rational()
    cam = cfg.camera
    offset = (0.30, 0.0, 0.0)
    boxes, truth, _ = _scene(cfg, tuple(size * v for v in UGV), offset, seed=1)
    assert len(boxes) > 300
    platform = np.tile([0.0, 0.0, *offset, cfg.uav_position[2]], (len(boxes), 1))
    f = camera_features(boxes, cam, platform)
    x1, y1, x2, y2 = boxes.T
    xc, yc = (x1 + x2) / 2, (y1 + y2) / 2
    pts = np.stack([np.column_stack(p) for p in ((xc, yc), (x1, yc), (x2, yc), (xc, y1),
                                                 (xc, y2))], axis=1).reshape(-1, 2)
    flat_ray = target_rays(undistort_points(pts, cam).reshape(-1, 5, 2),
                           np.column_stack([xc, yc]), cam)
    flat = lever_arm_bearing_deg(*level_rays(flat_ray, cam.pitch_deg, platform), platform)
    mae = {k: np.abs(b - truth).mean() for k, b in (('box', f[:, 0]), ('flat', flat),
                                                    ('cuboid', f[:, TARGET_BEARING]))}
    assert mae['cuboid'] < 0.95 * min(mae['flat'], mae['box']), mae


def _lens(name, seed):
    """Return the named lens of LENSES, a random generator of that seed, its image size."""
    camera = LENSES[name]
    return camera, np.random.default_rng(seed), camera.width, camera.height


# The table's median error against the exact cuboid, relative to the shift (docs/camera.md)
TABLE_ERROR = {'pinhole': 0.01, 'fisheye': 0.08, 'barrel': 0.35, 'rational': 0.1,
               'rolled_yawed': 0.08}


@pytest.mark.parametrize('name', list(LENSES))
def test_the_table_is_the_exact_cuboid_within_a_part_of_its_shift(name):
    camera, rng, w, h = _lens(name, 5)
    u, v = rng.uniform(0.1 * w, 0.9 * w, 300), rng.uniform(0.1 * h, 0.9 * h, 300)
    width = np.exp(rng.uniform(math.log(0.02 * w), math.log(0.2 * w), 300))
    shift, scale = cuboid.cuboid_shift(u, v, width, camera)
    sx, sy, s = cuboid.cuboid_table(camera).batch(u, v, width)
    ok = np.isfinite(shift).all(axis=1) & np.isfinite(sx)
    assert ok.mean() > 0.6          # (a strong barrel lens's outer corners: no cuboid fits)
    err = np.hypot(sx - shift[:, 0], sy - shift[:, 1])[ok]
    size = np.hypot(*shift[ok].T)
    assert np.median(err / size) < TABLE_ERROR[name]
    assert np.median(np.abs(s - scale)[ok] / scale[ok]) < 0.02
    assert np.median(size) > 1e-4                  # a bias worth taking off (normalised units)


@pytest.mark.parametrize('name', list(LENSES))
def test_one_box_and_batch_share_the_table_to_the_bit(name):
    camera, rng, w, h = _lens(name, 9)
    table = cuboid.cuboid_table(camera)
    u = np.r_[rng.uniform(-0.1 * w, 1.1 * w, 500), 0.0, w, np.nan]
    v = np.r_[rng.uniform(-0.1 * h, 1.1 * h, 500), 0.0, h, 1.0]
    width = np.r_[rng.uniform(0.5, 1.2 * w, 500), 1.0, w, 10.0]
    batch = np.column_stack(table.batch(u, v, width))
    one = np.array([table.one(*a) for a in zip(u.tolist(), v.tolist(), width.tolist())])
    assert np.array_equal(np.isnan(batch), np.isnan(one)) and np.isnan(one[-1]).all()
    np.testing.assert_allclose(one, batch, rtol=0, atol=1e-12)


@pytest.mark.parametrize('name', list(LENSES))
def test_the_live_one_box_paths_give_the_batch_target_bearing(name):
    camera, rng, w, h = _lens(name, 3)
    x1, y1 = rng.uniform(0.15 * w, 0.7 * w, 40), rng.uniform(0.15 * h, 0.6 * h, 40)
    boxes = np.column_stack([x1, y1, x1 + rng.uniform(10, 0.15 * w, 40),
                             y1 + rng.uniform(10, 0.2 * h, 40)])
    boxes = boxes[camera_features_checked(boxes, camera)[1] == '']   # (a lens's fold: dropped)
    batch = camera_features(boxes, camera)
    platform = np.column_stack([rng.normal(0, 4, (len(boxes), 2)),
                                np.tile([0.2, 0.05, -0.05], (len(boxes), 1)),
                                rng.uniform(1.0, 2.5, len(boxes))])
    levelled = camera_features(boxes, camera, platform)
    for k, box in enumerate(boxes.tolist()):
        assert camera_features_one(*box, camera)[TARGET_BEARING] == pytest.approx(
            batch[k, TARGET_BEARING], abs=1e-10)
        p = platform[k]
        assert attitude_features_one(*box, camera, p[0], p[1], tuple(p[2:5]), p[5])[
            TARGET_BEARING] == pytest.approx(levelled[k, TARGET_BEARING], abs=1e-10)
    assert np.abs(levelled[:, TARGET_BEARING] - batch[:, TARGET_BEARING]).max() > 0.1
    assert np.abs(batch[:, TARGET_BEARING] - batch[:, 0]).max() > 0.01


def test_the_scale_gives_the_targets_centre_height_for_the_lever_arm():
    """A UGV x0.6 (centre 0.075 m up) behind a 0.30 m arm: its own height, not 0.125 m."""
    cfg = _rational()
    cam = cfg.camera
    boxes, truth, true_ray = _scene(cfg, tuple(0.6 * v for v in UGV), (0.30, 0.0, 0.0), seed=2)
    platform = np.tile([0.0, 0.0, 0.30, 0.0, 0.0, cfg.uav_position[2]], (len(boxes), 1))
    x1, y1, x2, y2 = boxes.T
    _, _, scale = cuboid.cuboid_table(cam).batch((x1 + x2) / 2, (y1 + y2) / 2, x2 - x1)
    rays = level_rays(true_ray, cam.pitch_deg, platform)     # only the range differs
    own = lever_arm_bearing_deg(*rays, platform, 0.0, cuboid.half_height(scale))
    fixed = lever_arm_bearing_deg(*rays, platform)
    np.testing.assert_allclose(lever_arm_bearing_deg(*rays, platform, 0.0,
                                                     np.full(len(boxes), np.nan)), fixed)
    assert np.abs(fixed - truth).mean() > 0.02
    assert np.abs(own - truth).mean() < 0.2 * np.abs(fixed - truth).mean()


def test_a_camera_gets_its_table_once_and_another_mount_another():
    a = CameraModel(640, 480, 500.0, 500.0, 320.0, 240.0, pitch_deg=20.0)
    b = CameraModel(640, 480, 500.0, 500.0, 320.0, 240.0, pitch_deg=20.0)
    assert cuboid.cuboid_table(a) is cuboid.cuboid_table(b)
    assert cuboid.cuboid_table(a.with_pitch(30.0)) is not cuboid.cuboid_table(a)
    box = (300.0, 200.0, 380.0, 250.0)
    assert camera_features_one(*box, a)[TARGET_BEARING] != camera_features_one(
        *box, a.with_pitch(30.0))[TARGET_BEARING]


def test_the_node_builds_its_cameras_table_when_the_camera_info_comes_not_at_a_box():
    from fuzzy_yaw_ros.core import load_model
    from fuzzy_yaw_ros.live.pipeline import LivePipeline
    from fuzzy_yaw_ros.live.settings import default_model_path, default_settings
    pipe = LivePipeline(load_model(default_model_path()), default_settings(), now_ns=lambda: 0)
    cam = CameraModel(648, 486, 512.0, 512.0, 324.0, 243.0, (-0.1, 0.01, 0.0, 0.0, 0.0))
    pipe.camera_info(cam.width, cam.height, [cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1],
                     cam.d, 'plumb_bob')
    assert pipe.camera is not None and pipe.camera._cuboid is not None
    same = pipe.camera.with_pitch(pipe.camera.pitch_deg)      # another object, the same camera
    assert pipe.camera._cuboid is cuboid.cuboid_table(same)
