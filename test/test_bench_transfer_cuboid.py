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

"""bench/transfer_cuboid.py's cuboid target on the simulator's own cuboids (its projection)."""

from bench_scripts import load_bench
from fuzzy_yaw_ros.core.box_centre import target_rays
from fuzzy_yaw_ros.core.camera import undistort_points
import numpy as np
import pytest
from test_cuboid import _rational, _scene   # the simulator's cuboids (test/core)

UGV = (0.45, 0.35, 0.25)


@pytest.fixture(scope='module')
def cuboid():
    return load_bench('transfer_cuboid')


def test_the_cuboid_finds_a_cuboids_centre_better_than_the_flat_cross_on_a_rational_lens(cuboid):
    cfg = _rational()
    cam = cfg.camera
    boxes, _, true_ray = _scene(cfg, UGV, (0.0, 0.0, 0.0))
    assert len(boxes) > 300
    xy, scale = cuboid.cuboid_target(boxes, cam, None)
    x1, y1, x2, y2 = boxes.T
    xc, yc = (x1 + x2) / 2, (y1 + y2) / 2
    pts = np.stack([np.column_stack(p) for p in ((xc, yc), (x1, yc), (x2, yc), (xc, y1),
                                                 (xc, y2))], axis=1).reshape(-1, 2)
    rays = undistort_points(pts, cam).reshape(-1, 5, 2)
    flat = target_rays(rays, np.column_stack([xc, yc]), cam)

    def err(r):
        return np.degrees(np.arctan(r[:, 0]) - np.arctan(true_ray[:, 0]))
    cases = (('box', rays[:, 0]), ('flat', flat), ('cuboid', xy))
    mae = {k: np.abs(err(r)).mean() for k, r in cases}
    rms = {k: np.sqrt((err(r) ** 2).mean()) for k, r in (('flat', flat), ('cuboid', xy))}
    # this lens: the flat cross is worse than the box centre; the cuboid better than both
    assert mae['flat'] > mae['box']
    assert mae['cuboid'] < 0.95 * mae['flat'] and mae['cuboid'] < 0.97 * mae['box']
    assert rms['cuboid'] < 0.9 * rms['flat']
    assert np.isfinite(scale).all()


@pytest.mark.parametrize('size', [0.6, 1.8])
def test_the_cuboids_scale_gives_the_targets_centre_height_for_the_lever_arm(cuboid, size):
    cfg = _rational()
    cam = cfg.camera
    target = tuple(size * v for v in UGV)         # centre at 0.075 / 0.225 m, not 0.125 m
    offset = (0.30, 0.0, 0.0)
    boxes, truth, true_ray = _scene(cfg, target, offset, seed=1)
    platform = np.tile([0.0, 0.0, *offset, cfg.uav_position[2]], (len(boxes), 1))
    _, scale = cuboid.cuboid_target(boxes, cam, platform)
    # on the true centre ray, so only the range (the centre's height) differs
    own = cuboid.centre_height_bearing(true_ray, scale, cam, platform)
    fixed = cuboid.centre_height_bearing(true_ray, np.full(len(boxes), np.nan), cam, platform)
    forward, right, down = cuboid.level_rays(true_ray, cam.pitch_deg, platform)
    plain = cuboid.lever_arm_bearing_deg(forward, right, down, platform)
    np.testing.assert_allclose(fixed, plain, atol=1e-12)      # no scale: the fixed height
    assert np.abs(plain - truth).mean() > 0.02
    assert np.abs(own - truth).mean() < 0.2 * np.abs(plain - truth).mean()
