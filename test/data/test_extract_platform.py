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
extract writes the platform columns and drops the boxes without a level-frame bearing.

Attitude and height come from motion capture, the camera's offset from /tf_static.
"""

import math

from fuzzy_yaw_ros.cli import main
from fuzzy_yaw_ros.core.airframe import PLATFORM_COLUMNS
from fuzzy_yaw_ros.core.camera import BEYOND_NADIR, camera_features, camera_features_checked
from fuzzy_yaw_ros.data.csv_io import read_samples_csv
from fuzzy_yaw_ros.data.recording import extract_samples
from fuzzy_yaw_ros.data.sim_bag import write_bag
from fuzzy_yaw_ros.data.simulator import SimConfig, simulate
import numpy as np

OFFSET = (0.2, 0.05, -0.06)


def _recording(tmp_path, tf_static='/tf_static', **settings):
    sim = simulate(SimConfig(**settings))
    write_bag(sim, tmp_path / 'bag', tf_static=tf_static)
    return sim, tmp_path / 'bag'


def test_the_platform_columns_come_from_motion_capture_and_the_mount(tmp_path):
    sim, bag = _recording(tmp_path, seconds=12, seed=6, attitude_jitter_deg=5.0,
                          camera_offset_m=OFFSET)
    samples, _ = extract_samples([bag], progress=False)
    p = samples.platform
    assert p.shape == (len(samples), 6) and np.isfinite(p).all()
    assert np.abs(p[:, 2:5] - OFFSET).max() < 1e-12          # the mount's translation
    t = samples.stamp - sim.config.start_epoch
    pos, ypr = sim.uav_meas                                  # what motion capture measured
    assert np.abs(p[:, 5] - np.interp(t, sim.pose_t, pos[:, 2])).max() < 1e-6
    for col, k in ((0, 2), (1, 1)):                          # roll, pitch (Z-Y-X)
        assert np.abs(p[:, col] - np.degrees(np.interp(t, sim.pose_t, ypr[:, k]))).max() < 0.05
    assert p[:, 0].std() > 2.0 and p[:, 1].std() > 2.0       # 5 deg of wander is seen
    # The columns are what the geometry needs: the bearing lands on the labels.
    cam = samples.cameras[0]
    level = np.abs(camera_features(samples.boxes, cam)[:, 0] - samples.yaw_deg).mean()
    aware = np.abs(camera_features(samples.boxes, cam, p)[:, 0] - samples.yaw_deg).mean()
    assert aware < level / 2
    out = tmp_path / 's.csv'
    assert main(['extract', str(bag), '--out', str(out)]) == 0
    assert out.read_text().split('\n')[0].endswith(','.join(PLATFORM_COLUMNS))
    assert np.array_equal(read_samples_csv(out).platform, p)


def test_without_a_mount_the_offset_is_unknown_and_the_attitude_still_known(tmp_path):
    _, bag = _recording(tmp_path, None, seconds=6, seed=7, attitude_jitter_deg=3.0)
    samples, _ = extract_samples([bag], progress=False)
    p = samples.platform
    assert np.isnan(p[:, 2:5]).all() and np.isfinite(p[:, [0, 1, 5]]).all()


def test_rays_beyond_nadir_are_dropped_and_counted(tmp_path):
    f = 640 / math.tan(math.radians(60))                     # 120 deg, pitched 45, jittery
    _, bag = _recording(tmp_path, seconds=20, seed=2, image_size=(1280, 800), focal_px=f,
                        camera_pitch_deg=45, attitude_jitter_deg=10, range_m=(0.3, 1.2),
                        uav_position=(0, 0, 1.0), distortion=(-0.1, 0.01, 0, 0, 0))
    samples, summary = extract_samples([bag], progress=False)
    dropped = summary.dropped[BEYOND_NADIR]
    assert dropped > 10
    assert summary.used + sum(summary.dropped.values()) == summary.detection_frames
    _, reasons = camera_features_checked(samples.boxes, samples.cameras[0], samples.platform)
    assert (reasons == '').all()                              # every row kept has a bearing
    counts = summary.bags[0].dropped
    assert counts[BEYOND_NADIR] == dropped


def test_a_yawed_mount_on_a_wandering_airframe_is_levelled_in_the_cameras_heading(tmp_path):
    """
    A camera looking 70 deg left of the nose: the airframe's roll tilts it like a pitch.

    extract gives the camera the mount's yaw (/tf_static), the features level the attitude
    in the camera heading's frame, so the bearing lands on the labels (relative to that
    heading, --camera-yaw-offset 70); with the yaw left out it does not.
    """
    from fuzzy_yaw_ros.data.recording import RecordingConfig
    _, bag = _recording(tmp_path, seconds=12, seed=3, camera_yaw_offset_deg=70.0,
                        attitude_jitter_deg=5.0, pixel_noise_px=0.0, camera_offset_m=OFFSET)
    samples, _ = extract_samples([bag], RecordingConfig(camera_yaw_offset_deg=70.0),
                                 progress=False)
    cam, = samples.cameras
    assert abs(cam.yaw_deg - 70.0) < 1e-9 and cam.roll_deg == 0.0
    err = np.abs(camera_features(samples.boxes, cam, samples.platform)[:, 0] - samples.yaw_deg)
    ahead = cam.with_mount(cam.pitch_deg)
    unyawed = np.abs(camera_features(samples.boxes, ahead, samples.platform)[:, 0]
                     - samples.yaw_deg)
    assert len(samples) > 200 and err.mean() < 0.2 and unyawed.mean() > 4 * err.mean()
    out = tmp_path / 's.csv'
    assert main(['extract', str(bag), '--out', str(out), '--camera-yaw-offset', '70']) == 0
    header = out.read_text().splitlines()[0].split(',')
    assert 'camera_yaw_deg' in header and 'camera_roll_deg' in header
    assert read_samples_csv(out).cameras == [cam]           # the CSV keeps the mount's yaw
