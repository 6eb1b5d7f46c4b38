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
yaw_node's camera mode, live on an in-process executor.

K/D from CameraInfo, no_output.no_intrinsics, camera_pitch_deg (the mount from /tf_static:
test_node_mount.py), and a paper model's camera mismatch WARN.
"""

import math
from pathlib import Path
import sys

from fuzzy_yaw_ros.core import load_model, save_model
from fuzzy_yaw_ros.core.camera import camera_features, CameraModel
from fuzzy_yaw_ros.core.camera_sugeno import CameraSugenoYaw
from fuzzy_yaw_ros.ros import yaw_node as yn
import numpy as np
import pytest
from rclpy.parameter import Parameter
from ros_fixtures import diag_values, YawProbe

REPO_CAMERA = CameraModel(640, 480, 400.0, 400.0, 320.0, 240.0, (-0.2, 0.04, 0.0, 0.0, 0.0),
                          'plumb_bob', 20.0)
BOXES = [(100, 200, 160, 260), (300, 180, 380, 300), (500, 220, 560, 250)]


@pytest.fixture(scope='module')
def camera_model_file(tmp_path_factory):
    """Return a camera-feature model fitted on boxes of REPO_CAMERA with a smooth bearing law."""
    rng = np.random.default_rng(2)
    cx, cy = rng.uniform(40, 600, 600), rng.uniform(120, 400, 600)
    bw = rng.uniform(20, 90, 600)
    boxes = np.column_stack([cx - bw / 2, cy - bw / 3, cx + bw / 2, cy + bw / 3])
    f = camera_features(boxes, REPO_CAMERA)
    y = f[:, 0] * 1.02 + 0.3 * f[:, 2] + rng.normal(0, 0.05, len(f))
    model = CameraSugenoYaw().fit(f, y)
    model.cameras_ = [(REPO_CAMERA, len(f))]
    path = tmp_path_factory.mktemp('camera_model') / 'camera.json'
    save_model(model, path, {'source': 'synthetic camera set'})
    return path


def _node(ros, model_path, **params):
    overrides = [Parameter('model_path', value=str(model_path)),
                 Parameter('detection_type', value='roi'),
                 Parameter('input_qos', value='reliable')]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    node = ros.add(yn.YawNode(context=ros.context, parameter_overrides=overrides))
    probe = YawProbe(ros)
    probe.wait_matched(probe.roi_pub)
    assert ros.spin_until(lambda: probe.info_pub.get_subscription_count() > 0)
    return node, probe


def _info(probe, camera=None, width=640, height=480):
    from sensor_msgs.msg import CameraInfo
    msg = CameraInfo(width=width, height=height)
    if camera is not None:
        msg.k = [camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0]
        msg.d = list(camera.d)
        msg.distortion_model = camera.distortion_model
    probe.info_pub.publish(msg)


def _expected(model_path, box, camera):
    model = load_model(model_path)
    f = camera_features(np.array([box], float), camera)
    return -math.radians(float(model.predict(f, own_camera=True)[0]))


def test_camera_mode_takes_k_and_d_from_camera_info(ros, camera_model_file):
    node, probe = _node(ros, camera_model_file)
    _info(probe)                                   # a size but no calibration
    assert ros.spin_until(lambda: node.pipeline.image_size() is not None)
    probe.roi(*BOXES[0])
    probe.roi(*BOXES[1])
    assert ros.spin_until(lambda: node.pipeline.counters.no_output['no_intrinsics'] == 2)
    ros.spin_for_idle(0.1)
    assert probe.yaws == []
    diag = diag_values(node)
    assert diag['no_output.no_intrinsics'] == '2' and diag['feature_set'] == 'camera'
    assert 'calibrated CameraInfo' in node.diagnostics_status().message
    _info(probe, REPO_CAMERA)
    assert ros.spin_until(lambda: node.pipeline.camera is not None)
    for box in BOXES:
        probe.roi(*box)
    yaws = probe.expect(3)
    for box, yaw in zip(BOXES, yaws):
        assert yaw == pytest.approx(_expected(camera_model_file, box, REPO_CAMERA), abs=1e-9)
    diag = diag_values(node)
    assert diag['camera_pitch_deg'].startswith('20 (the model file')
    assert 'D=[-0.2, 0.04' in diag['camera']


def test_camera_mount_parameter_overrides_the_model_pitch(ros, camera_model_file):
    node, probe = _node(ros, camera_model_file, camera_mount='parameter', camera_pitch_deg=35.0)
    _info(probe, REPO_CAMERA)
    assert ros.spin_until(lambda: node.pipeline.camera is not None)
    probe.roi(*BOXES[1])
    (yaw,) = probe.expect(1)
    assert yaw == pytest.approx(_expected(camera_model_file, BOXES[1],
                                          REPO_CAMERA.with_pitch(35.0)), abs=1e-9)
    assert yaw != pytest.approx(_expected(camera_model_file, BOXES[1], REPO_CAMERA), abs=1e-6)
    assert diag_values(node)['camera_pitch_deg'] == '35 (parameter camera_pitch_deg)'
    bad = node.set_parameters([Parameter('camera_pitch_deg', value=87.0)])[0]
    assert not bad.successful


def test_paper_model_on_another_camera_warns_counts_and_still_publishes(
        ros, model_files, tmp_path):
    model = load_model(model_files['sugeno'])
    model.cameras_ = [(CameraModel(640, 480, 554.0, 554.0, 320.0, 240.0), 400)]
    path = tmp_path / 'paper.json'
    save_model(model, path)
    node, probe = _node(ros, path)
    _info(probe, CameraModel(640, 480, 554.0, 554.0, 320.0, 240.0))    # its own camera
    assert ros.spin_until(lambda: node.pipeline.counters.camera_info_in == 1)
    assert node.pipeline.mismatch is None and diag_values(node)['camera_mismatch'] == '0'
    wide = CameraModel(640, 480, 260.0, 260.0, 320.0, 240.0, (-0.25, 0.06, 0.0, 0.0, 0.0))
    _info(probe, wide)
    _info(probe, wide)
    assert ros.spin_until(lambda: node.pipeline.counters.camera_info_in == 3)
    status = node.diagnostics_status()
    assert status.level == status.WARN
    assert 'fx=554.0' in status.message and 'fx=260.0' in status.message
    assert diag_values(node)['camera_mismatch'] == '2'
    probe.roi(*BOXES[0])
    (yaw,) = probe.expect(1)                      # a warning, not a refusal
    assert math.isfinite(yaw)


def test_a_distorted_camera_without_opencv_gives_the_same_output(ros, camera_model_file,
                                                                 monkeypatch):
    """No OpenCV installed: core.undistort does it, and the yaws are OpenCV's (1e-9)."""
    expected = [_expected(camera_model_file, box, REPO_CAMERA) for box in BOXES]  # with cv2
    from fuzzy_yaw_ros.core import camera as cam_mod
    monkeypatch.setitem(sys.modules, 'cv2', None)      # `import cv2` fails, as without it
    monkeypatch.setattr(cam_mod, '_cv2', None)         # looked for again: not found
    node, probe = _node(ros, camera_model_file)
    _info(probe, REPO_CAMERA)
    assert ros.spin_until(lambda: node.pipeline.camera is not None)
    for box in BOXES:
        probe.roi(*box)
    yaws = probe.expect(3)
    assert cam_mod.opencv() is None
    assert yaws == pytest.approx(expected, abs=1e-9)
    assert diag_values(node)['callback_errors'] == '0'


def test_on_a_camera_the_model_was_not_fitted_on_the_std_is_that_cameras_interval(ros):
    """
    yaw_correction_std on another camera: the other-camera interval of the box on it.

    The shipped camera model's other_cameras_interval (core.camera_interval) at each box's
    angular width and degrees per pixel through the node's camera, as evaluate --json has
    it offline; on the model's own camera its own interval, as before.
    """
    from fuzzy_yaw_ros.core.camera_interval import box_scales
    from fuzzy_yaw_ros.core.uncertainty import std_from_half_width, Z90
    from fuzzy_yaw_ros.data.cameras import training_mount
    from std_msgs.msg import Float64
    shipped = Path(__file__).resolve().parents[2] / 'params' / 'sugeno_camera.json'
    model = load_model(shipped)
    node, probe = _node(ros, shipped)
    stds = []
    sub = probe.peer.create_subscription(Float64, 'yaw_correction_std',
                                         lambda m: stds.append(m.data), 10)
    assert ros.spin_until(lambda: sub.get_publisher_count() > 0)
    boxes = [*BOXES, (1.0, 200.0, 60.0, 250.0)]              # the last at the image's edge
    _info(probe, REPO_CAMERA)                                   # not the model's camera
    assert ros.spin_until(lambda: node.pipeline.camera is not None)
    for box in boxes:
        probe.roi(*box)
    probe.expect(4)
    assert ros.spin_until(lambda: len(stds) == 4)
    camera = REPO_CAMERA.with_mount(*training_mount(model)[:3])  # the model file's mount
    assert node.pipeline.camera == camera and not node.pipeline._own
    b = np.array(boxes, float)
    theta, dpp = box_scales(b, camera)
    half = model.camera_interval_.half_width(theta, dpp, camera_features(b, camera)[:, 4] > 0)
    assert stds == pytest.approx(np.radians([std_from_half_width(h) for h in half]), rel=1e-9)
    own = model.interval_.half_width(camera_features(b, camera)[:, [0, 2, 3]])
    assert np.abs(np.array(stds) / np.radians(own / Z90) - 1).min() > 0.03   # not its own
    _info(probe, model.cameras_[0][0])                           # its own camera
    assert ros.spin_until(lambda: node.pipeline._own)
    probe.roi(*boxes[1])
    probe.expect(1)
    assert ros.spin_until(lambda: len(stds) == 5)
    f = camera_features(b[1:2], model.cameras_[0][0])
    assert stds[4] == pytest.approx(
        math.radians(std_from_half_width(model.interval_.half_width(f[:, [0, 2, 3]])[0])),
        rel=1e-9)
