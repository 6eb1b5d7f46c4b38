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

"""The camera pitch from a recorded /tf_static camera mount (extract without --camera-pitch)."""

import json
import math

import bagkit
from bagkit import NS, T0
from fuzzy_yaw_ros import cli
from fuzzy_yaw_ros.data.bag import open_bag, StaticTransform
from fuzzy_yaw_ros.data.csv_io import read_samples_csv
from fuzzy_yaw_ros.data.mount import camera_mount, latest_transforms
from fuzzy_yaw_ros.errors import DataFileError
import numpy as np
import pytest
from rosbags.interfaces import QosDurability

K = (520.0, 518.0, 322.0, 241.0)
OPTICAL = (-0.5, 0.5, -0.5, 0.5)  # camera_link (x forward) -> optical (z forward)


def _axis_angle(axis, deg):
    h = math.radians(deg) / 2.0
    return tuple(math.sin(h) * a for a in axis) + (math.cos(h),)


def _mul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def _mount(pitch, yaw=0.0, roll=0.0):
    """Quaternion of Rz(yaw) Ry(pitch) Rx(roll): REP-103 pitch about +y is nose DOWN."""
    return _mul(_mul(_axis_angle((0, 0, 1), yaw), _axis_angle((0, 1, 0), pitch)),
                _axis_angle((1, 0, 0), roll))


def _bag(path, transforms, frame='cam_optical', late=None, topic='/tf_static',
         storage='mcap'):
    """Write a bagkit scene with a calibrated CameraInfo of `frame` and a latched TFMessage."""
    msgs = [m for m in bagkit.scene(seconds=1.0) if m[0] != '/camera/camera_info']
    msgs.append(('/camera/camera_info', T0, bagkit.camera_info(T0, frame=frame, k=K)))
    msgs.append((topic, T0 - 1000, bagkit.tf_message(T0, transforms)))
    if late is not None:  # a second broadcaster, after the first CameraInfo
        msgs.append((topic, T0 + NS // 2, bagkit.tf_message(T0, late)))
    msgs.sort(key=lambda m: m[1])
    return bagkit.write_bag(path, msgs, storage=storage, qos={topic: [bagkit.latched_qos()]})


def _extract(bag, tmp_path, *flags):
    out = tmp_path / 'samples.csv'
    summary = tmp_path / 'summary.json'
    code = cli.main(['extract', str(bag), '--out', str(out), '--summary-json', str(summary),
                     *flags])
    return code, out, summary


def test_pitch_comes_from_a_two_link_chain_with_the_optical_rotation(tmp_path, capsys):
    chain = [('base_link', 'camera_link', (0.1, 0.0, -0.05), _mount(17.3, yaw=-4.0, roll=2.5)),
             ('camera_link', 'cam_optical', (0.0, 0.0, 0.0), OPTICAL),
             ('base_link', 'lidar', (0.0, 0.0, 0.2), _mount(0.0))]
    bag = _bag(tmp_path / 'b', chain)
    code, out, summary = _extract(bag, tmp_path, '--camera-yaw-offset', '-4')
    assert code == 0
    s = read_samples_csv(out)
    cam, = s.cameras
    assert cam.pitch_deg == pytest.approx(17.3, abs=1e-9)
    assert cam.roll_deg == pytest.approx(2.5, abs=1e-9)       # the features turn it out
    assert cam.yaw_deg == pytest.approx(-4.0, abs=1e-9)
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == K
    rows = out.read_text().splitlines()
    col = rows[0].split(',').index('camera_pitch_deg')
    assert all(abs(float(r.split(',')[col]) - 17.3) < 1e-9 for r in rows[1:]) and len(rows) > 20
    pitch = json.loads(summary.read_text())['bags'][0]['camera_pitch']
    assert pitch['source'] == '/tf_static'
    mount, = pitch['mounts']
    assert mount['chain'] == ['base_link', 'camera_link', 'cam_optical']
    assert mount['roll_deg'] == pytest.approx(2.5, abs=1e-9)
    assert mount['yaw_deg'] == pytest.approx(-4.0, abs=1e-9)
    err = capsys.readouterr().err
    assert ('camera pitch: 17.3 deg from /tf_static (base_link <- camera_link <- cam_optical)'
            in err)
    assert "camera frame 'cam_optical' is rolled +2.50 deg" in err   # a roll beyond 1 deg
    assert 'the camera features turn it out' in err
    assert 'yawed' not in err                                        # matches the offset


def test_the_last_transform_of_a_frame_wins_and_the_topic_is_configurable(tmp_path):
    first = [('base_link', 'camera_link', (0, 0, 0), _mount(40.0)),
             ('camera_link', 'cam_optical', (0, 0, 0), OPTICAL)]
    late = [('base_link', 'camera_link', (0, 0, 0), _mount(-8.25))]   # looking up
    bag = _bag(tmp_path / 'b', first, late=late, topic='/uav/tf_static', storage='sqlite3')
    code, out, summary = _extract(bag, tmp_path)
    assert code == 0     # /tf_static absent: today's behaviour, pitch 0
    assert read_samples_csv(out).cameras[0].pitch_deg == 0.0
    assert json.loads(summary.read_text())['bags'][0]['camera_pitch']['source'].startswith(
        'default')
    code, out, _ = _extract(bag, tmp_path, '--tf-static-topic', '/uav/tf_static')
    assert code == 0
    assert read_samples_csv(out).cameras[0].pitch_deg == pytest.approx(-8.25, abs=1e-9)
    config = tmp_path / 'rec.yaml'     # a config file names it as the flag does
    config.write_text('tf-static-topic: /uav/tf_static\n')
    code, out, _ = _extract(bag, tmp_path, '--config', str(config))
    assert code == 0
    assert read_samples_csv(out).cameras[0].pitch_deg == pytest.approx(-8.25, abs=1e-9)


def test_an_explicit_camera_pitch_wins_and_says_the_mount_differs(tmp_path, capsys):
    chain = [('base_link', 'camera_link', (0, 0, 0), _mount(17.3)),
             ('camera_link', 'cam_optical', (0, 0, 0), OPTICAL)]
    bag = _bag(tmp_path / 'b', chain)
    code, out, summary = _extract(bag, tmp_path, '--camera-pitch', '25')
    assert code == 0
    assert read_samples_csv(out).cameras[0].pitch_deg == 25.0
    assert json.loads(summary.read_text())['bags'][0]['camera_pitch']['source'] == \
        '--camera-pitch'
    err = capsys.readouterr().err
    assert 'camera pitch: 25 deg from --camera-pitch' in err
    assert "camera frame 'cam_optical' is pitched 17.3 deg; --camera-pitch 25 wins" in err
    # Given, it wins even where the mount could not be found.
    bag = _bag(tmp_path / 'c', chain, frame='elsewhere')
    code, out, _ = _extract(bag, tmp_path, '--camera-pitch', '12.5')
    assert code == 0 and read_samples_csv(out).cameras[0].pitch_deg == 12.5


def _one_error(tmp_path, capsys, chain, **bag_options):
    """Extract a bag of `chain` that must fail: return (the one stderr line, the bag)."""
    bag = _bag(tmp_path / 'b', chain, **bag_options)
    capsys.readouterr()
    code, out, summary = _extract(bag, tmp_path)
    assert code == 2 and not out.exists() and not summary.exists()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0], bag


def test_a_camera_frame_missing_from_tf_static_is_one_clear_error(tmp_path, capsys):
    chain = [('base_link', 'camera_link', (0, 0, 0), _mount(17.3)),
             ('camera_link', 'cam_optical', (0, 0, 0), OPTICAL)]
    err, bag = _one_error(tmp_path, capsys, chain, frame='front_camera_optical')
    assert "camera frame 'front_camera_optical' (CameraInfo header.frame_id) is not in " \
        "/tf_static (its 2 child frames: 'cam_optical', 'camera_link')" in err
    assert err.endswith('give --camera-pitch DEG') and str(bag) in err


def test_a_mount_beyond_the_pitch_limit_is_one_clear_error(tmp_path, capsys):
    chain = [('base_link', 'camera_link', (0, 0, 0), _mount(89.0)),   # looking straight down
             ('camera_link', 'cam_optical', (0, 0, 0), OPTICAL)]
    err, _ = _one_error(tmp_path, capsys, chain)
    assert "/tf_static: camera frame 'cam_optical' (base_link <- camera_link <- " \
        'cam_optical): camera pitch must be within +-85 deg' in err


def test_a_cycle_in_the_chain_is_one_clear_error(tmp_path, capsys):
    chain = [('camera_link', 'cam_optical', (0, 0, 0), OPTICAL),
             ('mount', 'camera_link', (0, 0, 0), _mount(5.0)),
             ('camera_link', 'mount', (0, 0, 0), _mount(0.0))]
    err, _ = _one_error(tmp_path, capsys, chain)
    assert "the chain of camera frame 'cam_optical' has a cycle: " \
        'camera_link <- mount <- camera_link' in err


def test_camera_mount_geometry_and_its_checks():
    def tfs(*links):
        return latest_transforms(StaticTransform(p, c, (0.0, 0.0, 0.0), q) for p, c, q in links)

    # Optical frame straight under the root (no camera_link), tilted 30 down, yawed 90 left.
    m = camera_mount(tfs(('/body', '/opt', _mul(_mount(30.0, yaw=90.0), OPTICAL))), 'opt')
    assert m.chain == ('body', 'opt')
    assert (m.pitch_deg, m.yaw_deg, m.roll_deg) == pytest.approx((30.0, 90.0, 0.0), abs=1e-9)
    # The pitch is the optical axis' elevation whatever the roll about that axis.
    for roll in (-20.0, 7.0):
        m = camera_mount(tfs(('b', 'c', _mount(12.0, roll=roll)), ('c', 'o', OPTICAL)), 'o')
        assert (m.pitch_deg, m.roll_deg) == pytest.approx((12.0, roll), abs=1e-9)
    # Three links: the rotations compose in chain order.
    three = tfs(('b', 'plate', _mount(10.0)), ('plate', 'c', _mount(5.5, yaw=3.0)),
                ('c', 'o', OPTICAL))
    z = np.array([0.0, 0.0, 1.0])
    assert camera_mount(three, 'o').pitch_deg == pytest.approx(
        math.degrees(math.atan2(-_rotate(three, 'o', z)[2], math.hypot(
            *_rotate(three, 'o', z)[:2]))), abs=1e-9)
    with pytest.raises(DataFileError, match='header.frame_id is empty'):
        camera_mount(three, '')
    with pytest.raises(DataFileError, match="'b' -> 'c'.* is not a unit quaternion"):
        camera_mount(tfs(('b', 'c', (0.0, 0.0, 0.0, 0.5)), ('c', 'o', OPTICAL)), 'o')
    with pytest.raises(DataFileError, match='cycle: o <- o'):
        camera_mount(tfs(('o', 'o', OPTICAL)), 'o')


def _rotate(transforms, frame, v):
    """Apply the chain's quaternions to v one by one, q v q*, from the frame upwards."""
    q = (0.0, 0.0, 0.0, 1.0)
    while frame in transforms:
        tf = transforms[frame]
        q = _mul(tf.rotation, q)
        frame = tf.parent
    x, y, z, w = q
    r = _mul(_mul(q, (*v, 0.0)), (-x, -y, -z, w))
    return np.array(r[:3])


def test_simulated_mount_round_trip(tmp_path, capsys):
    bag = tmp_path / 'sim'
    assert cli.main(['simulate', '--out', str(bag), '--seconds', '2', '--seed', '3',
                     '--camera-pitch-deg', '31.7', '--camera-yaw-offset-deg', '5']) == 0
    code, out, summary = _extract(bag, tmp_path, '--camera-yaw-offset', '5')
    assert code == 0
    s = read_samples_csv(out)
    assert s.cameras[0].pitch_deg == pytest.approx(31.7, abs=1e-9)
    mount, = json.loads(summary.read_text())['bags'][0]['camera_pitch']['mounts']
    assert mount['chain'] == ['base_link', 'camera_link', 'camera_optical_frame']
    assert (mount['yaw_deg'], mount['roll_deg']) == pytest.approx((5.0, 0.0), abs=1e-9)
    # The same bag read with the pitch given gives the same samples.
    (tmp_path / 'given').mkdir()
    code, given, _ = _extract(bag, tmp_path / 'given', '--camera-yaw-offset', '5',
                              '--camera-pitch', '31.7')
    assert code == 0
    g = read_samples_csv(given)
    assert np.array_equal(g.yaw_deg, s.yaw_deg) and np.array_equal(g.boxes, s.boxes)
    with open_bag(bag) as b:     # one latched message, offered as tf2 does
        assert b.topic('/tf_static').count == 1
        con, = b.connections(['/tf_static'])
        assert con.ext.offered_qos_profiles[0].durability == QosDurability.TRANSIENT_LOCAL
