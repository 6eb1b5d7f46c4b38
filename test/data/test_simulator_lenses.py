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
`fuzzy-yaw simulate` lenses and platforms, and the lens carried by extract into the CSV.

Fisheye and rational-polynomial lenses, the camera lever arm, the attitude wander.

The lens checks read the boxes back from the recording and undistort them with the lens the
CameraInfo declares: the box centre then points at the target (a wrong lens model would not).
"""

import math

from fuzzy_yaw_ros.cli import main
from fuzzy_yaw_ros.core.camera import CameraModel, pinhole_bearing_deg
from fuzzy_yaw_ros.data.cameras import camera_columns, camera_row_fields
from fuzzy_yaw_ros.data.csv_io import read_samples_csv, write_samples_csv
from fuzzy_yaw_ros.data.simulator import lens_field_radius, project_boxes, SimConfig
import numpy as np
import pytest
from test_simulator import read_bag, run


def _extract(bag, out):
    assert main(['extract', str(bag), '--out', str(out)]) == 0
    return read_samples_csv(out)


@pytest.mark.parametrize('lens, d, hfov', [
    ('equidistant', (0.03, -0.01, 0.002, 0.0), 140),
    ('rational_polynomial', (-0.3, 0.1, 0.001, -0.001, 0.0, 0.05, 0.0, 0.01), 100),
])
def test_lens_round_trip_bag_csv_and_bearing(tmp_path, lens, d, hfov):
    bag = tmp_path / 'bag'
    assert run(bag, '--seed', 2, '--lens', lens, '--distortion', *d, '--hfov', hfov,
               seconds=20) == 0
    msgs, _ = read_bag(bag)
    info = msgs['/camera/camera_info'][0][1]
    assert info.distortion_model == lens and np.allclose(info.d, d)
    s = _extract(bag, tmp_path / 's.csv')
    cam, = s.cameras
    assert (cam.distortion_model, cam.d) == (lens, pytest.approx(d))
    inner = (s.boxes[:, 0] > 5) & (s.boxes[:, 2] < 635)      # whole boxes: centre ~ target
    err = np.abs(pinhole_bearing_deg(s.boxes[inner], cam) - s.yaw_deg[inner])
    assert np.median(err) < 1.0
    # The same pixels read as an undistorted pinhole miss by degrees off the axis.
    flat = CameraModel(cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy, (), 'plumb_bob',
                       cam.pitch_deg)
    wide = inner & (np.abs(s.yaw_deg) > 25)
    assert np.median(np.abs(pinhole_bearing_deg(s.boxes[wide], flat) - s.yaw_deg[wide])) > 3


def test_equidistant_hfov_sets_the_fisheye_focal_length(tmp_path):
    assert run(tmp_path / 'bag', '--lens', 'equidistant', '--hfov', 180, seconds=1) == 0
    msgs, _ = read_bag(tmp_path / 'bag')
    fx = msgs['/camera/camera_info'][0][1].k[0]
    assert fx == pytest.approx(320.0 / (math.pi / 2.0))        # r = f theta at 90 deg


def test_csv_keeps_plumb_bob_columns_and_adds_lens_columns_only_when_needed(tmp_path):
    fisheye = CameraModel(640, 480, 250, 250, 320, 240, (0.1, 0.2, 0.3, 0.4), 'equidistant', 30)
    pinhole = CameraModel(640, 480, 500, 500, 320, 240, (0.1, 0, 0, 0, 0), 'plumb_bob', 20)
    assert 'distortion_model' not in camera_columns([pinhole])
    assert camera_columns([pinhole, fisheye])[-4:] == ('distortion_model', 'k4', 'k5', 'k6')
    row = camera_row_fields(fisheye)
    assert [row[c] for c in ('k1', 'k2', 'p1', 'p2', 'k3', 'k4')] == \
        ['0.1', '0.2', '0.0', '0.0', '0.3', '0.4']
    path = tmp_path / 'a.csv'
    path.write_text('x1,y1,x2,y2,image_width,image_height,yaw_deg,fx,fy,cx,cy,k1,k2,p1,p2,k3,'
                    'camera_pitch_deg,distortion_model,k4,k5,k6\n'
                    '300,200,340,230,640,480,1.0,250,250,320,240,0.1,0.2,0,0,0.3,30,'
                    'equidistant,0.4,,\n'
                    '300,200,340,230,640,480,1.0,500,500,320,240,0.1,0,0,0,0,20,,,,\n')
    s = read_samples_csv(path)
    assert s.cameras == [fisheye, pinhole]
    write_samples_csv(tmp_path / 'b.csv', s)
    assert read_samples_csv(tmp_path / 'b.csv').cameras == [fisheye, pinhole]
    path.write_text(path.read_text().replace('equidistant', 'kannala'))
    with pytest.raises(Exception, match=r"line 2, column distortion_model: 'kannala'"):
        read_samples_csv(path)


# A strong barrel lens: its radial polynomial stops growing 64.2 deg off the axis.
BARREL = (-0.25, 0.06, 0.0, 0.0, -0.006)


def _barrel(**kw):
    return SimConfig(image_size=(1280, 800), focal_px=640 / math.tan(math.radians(60)),
                     distortion=BARREL, **kw)


def test_the_lens_field_ends_where_the_distorted_radius_stops_growing():
    r = lens_field_radius('plumb_bob', BARREL)
    assert math.degrees(math.atan(r)) == pytest.approx(64.16, abs=0.01)

    def grown(x):
        return x * (1 + BARREL[0] * x ** 2 + BARREL[1] * x ** 4 + BARREL[4] * x ** 6)
    assert grown(r) > grown(0.99 * r) and grown(r) > grown(1.01 * r)
    assert math.isinf(lens_field_radius('plumb_bob', (0.0,) * 5))
    assert math.isinf(lens_field_radius('equidistant', (0.02, -0.01, 0.003, 0.0)))


def test_a_target_past_the_lens_field_is_not_imaged_where_the_lens_folds_it_back():
    cfg = _barrel()
    sizes = (0.45, 0.35, 0.25)

    def at(deg):      # a UGV 3 m away, `deg` right of the optical axis (optical = world frame)
        p = 3.0 * np.array([[math.sin(math.radians(deg)), 0.0, math.cos(math.radians(deg))]])
        return project_boxes(cfg, np.zeros((1, 3)), np.eye(3)[None], p, np.zeros(1), sizes)
    raw, imaged = at(60.0)
    assert imaged[0] and 1000 < raw[0, 0] < raw[0, 2] < 1080     # inside the field
    # 2 deg past it the polynomial folded the box back over x 659-1057 px, all in the image.
    assert not at(66.0)[1][0]


def test_a_session_through_the_barrel_lens_has_no_folded_boxes(tmp_path, capsys):
    bag = tmp_path / 'bag'
    assert run(bag, '--seed', 5, '--image-size', 1280, 800, '--hfov', 120, '--distortion',
               *BARREL, seconds=20) == 0
    frames = int(capsys.readouterr().out.split(' frames with the UGV partly past')[0].split()[-1])
    assert frames > 0                            # counted, and not imaged
    s = _extract(bag, tmp_path / 's.csv')
    assert len(s) > 400
    err = np.abs(pinhole_bearing_deg(s.boxes, s.cameras[0]) - s.yaw_deg)
    assert err.max() < 5.0                       # folded back, boxes were off by 86-91 deg


def test_camera_offset_and_attitude_wander_reach_the_mount_and_the_poses(tmp_path):
    bag = tmp_path / 'bag'
    assert run(bag, '--camera-offset', 0.25, 0.03, -0.1, '--attitude-wander-deg', 5,
               seconds=30) == 0
    msgs, _ = read_bag(bag)
    (_, tf), = msgs['/tf_static']
    t = tf.transforms[0].transform.translation
    assert (t.x, t.y, t.z) == (0.25, 0.03, -0.1)
    q = np.array([[p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z,
                   p.pose.orientation.w] for _, p in msgs['/vicon/uav/uav']])
    x, y, z, w = q.T
    roll = np.degrees(np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)))
    pitch = np.degrees(np.arcsin(np.clip(2 * (w * y - z * x), -1, 1)))
    assert 3.0 < roll.std() < 7.0 and 3.0 < pitch.std() < 7.0      # std 5 deg (30 s of OU)


@pytest.mark.parametrize('extra, message', [
    (('--lens', 'equidistant', '--distortion', 0.1, 0, 0, 0, 0), 'equidistant takes 4'),
    (('--distortion', 0.1, 0.2), 'plumb_bob takes 5'),
    (('--hfov', 200), 'must be in [1, 179) for plumb_bob'),
    (('--attitude-wander-deg', 20), 'attitude_jitter_deg must be in [0, 15]'),
])
def test_bad_lens_and_platform_options_exit_2(tmp_path, capsys, extra, message):
    assert run(tmp_path / 'bag', *extra, seconds=2) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / 'bag').exists()
