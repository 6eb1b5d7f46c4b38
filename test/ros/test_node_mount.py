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
The node's camera mount and the airframe's attitude.

The mount: /tf_static (tf2_msgs/TFMessage, transient local), camera_mount; the attitude:
imu / odom orientation, attitude_source.

Live on an in-process executor with the test-only tf2_msgs build (test/tf2_msgs_compat);
live.mount's MountState and the settings' ranges without ROS.
"""

import math

from fuzzy_yaw_ros.core import load_model
from fuzzy_yaw_ros.core.camera import camera_features
from fuzzy_yaw_ros.data.mount import StaticTransform
from fuzzy_yaw_ros.live import (AttitudeState, check_setting, default_settings, LivePipeline,
                                MountState, roll_pitch_deg, SETTINGS)
from fuzzy_yaw_ros.ros import mount_io
import numpy as np
import pytest
from rclpy.parameter import Parameter
from ros_fixtures import diag_values
from test_node_camera import _expected, _info, _node, BOXES, camera_model_file, REPO_CAMERA

assert camera_model_file  # the module fixture, used by name below

OPTICAL = (-0.5, 0.5, -0.5, 0.5)   # camera_link (FLU) -> optical (x right, y down, z fwd)


def _pitched(pitch_deg):
    """Return the quaternion of a rotation by pitch_deg about y (FLU: positive = nose down)."""
    h = math.radians(pitch_deg) / 2.0
    return (0.0, math.sin(h), 0.0, math.cos(h))


def mount_transforms(pitch_deg, optical='camera_optical', offset=(0.08, 0.0, -0.05)):
    """base_link <- camera_link (pitched, at `offset`) <- `optical`."""
    return [StaticTransform('base_link', 'camera_link', offset, _pitched(pitch_deg)),
            StaticTransform('camera_link', optical, (0.0, 0.0, 0.0), OPTICAL)]


def _tf_message(transforms):
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage
    msg = TFMessage()
    for t in transforms:
        ts = TransformStamped()
        ts.header.frame_id, ts.child_frame_id = t.parent, t.child
        tr, r = ts.transform.translation, ts.transform.rotation
        tr.x, tr.y, tr.z = t.translation
        r.x, r.y, r.z, r.w = t.rotation
        msg.transforms.append(ts)
    return msg


def _latch(ros, transforms):
    """Publish a /tf_static message as tf2's static broadcaster does (transient local)."""
    from tf2_msgs.msg import TFMessage
    pub = ros.node('static_broadcaster').create_publisher(
        TFMessage, '/tf_static', mount_io.TF_STATIC_QOS)
    pub.publish(_tf_message(transforms))
    return pub


def _info_in(probe, frame, camera=REPO_CAMERA):
    from sensor_msgs.msg import CameraInfo
    msg = CameraInfo(width=int(camera.width), height=int(camera.height))
    msg.header.frame_id = frame
    msg.k = [float(v) for v in (camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0, 0, 1)]
    msg.d = [float(v) for v in camera.d]
    msg.distortion_model = camera.distortion_model
    probe.info_pub.publish(msg)


class _Logger:
    def __init__(self):
        self.lines = []

    def __getattr__(self, level):
        return lambda text, **kwargs: self.lines.append((level, text))


# -- MountState and the settings, without ROS

def test_mount_state_resolves_the_camera_frame_and_its_offset():
    state = MountState()
    assert state.set_frame('camera_optical') is False       # nothing received yet
    assert state.add(mount_transforms(35.0)) is True
    assert state.mount.pitch_deg == pytest.approx(35.0, abs=1e-9)
    assert state.mount.chain == ('base_link', 'camera_link', 'camera_optical')
    assert state.offset == pytest.approx((0.08, 0.0, -0.05), abs=1e-12)
    assert state.add(mount_transforms(35.0)) is False        # the same again: no change
    assert state.set_frame('other_optical') is True and state.mount is None
    assert "'other_optical'" in state.problem


def test_a_bad_transform_is_counted_and_never_replaces_a_good_one():
    state = MountState()
    state.set_frame('camera_optical')
    state.add(mount_transforms(30.0))
    bad = [StaticTransform('base_link', 'camera_link', (0.0, 0.0, 0.0), (0.0, 0.5, 0.0, 0.5)),
           StaticTransform('base_link', 'camera_link', (math.nan, 0.0, 0.0), _pitched(10.0))]
    assert state.add(bad) is False
    assert state.rejected == 2 and state.mount.pitch_deg == pytest.approx(30.0)


def test_every_declared_range_is_the_accepted_range():
    """check_setting accepts each range's ends and refuses beyond them (90 is not special)."""
    for name, s in SETTINGS.items():
        bounds = s.float_range or s.int_range
        if not bounds:
            continue
        lo, hi = bounds
        step = 0.5 if s.float_range else 1
        assert check_setting(name, lo) is None and check_setting(name, hi) is None, name
        assert check_setting(name, hi + step) is not None, name
        assert check_setting(name, lo - step) is not None, name
    assert SETTINGS['camera_pitch_deg'].float_range == (-85.0, 85.0)
    assert check_setting('camera_pitch_deg', 90.0) is not None


# -- the node

def test_the_node_takes_the_pitch_from_a_latched_tf_static(ros, camera_model_file,
                                                           tf2_msgs_install):
    """Published before the node starts, as a static broadcaster does: the mount arrives."""
    _latch(ros, mount_transforms(35.0))
    node, probe = _node(ros, camera_model_file)
    _info_in(probe, 'camera_optical')
    assert ros.spin_until(lambda: node.pipeline.camera is not None
                          and node.pipeline.mounts.mount is not None)
    probe.roi(*BOXES[1])
    (yaw,) = probe.expect(1)
    assert yaw == pytest.approx(_expected(camera_model_file, BOXES[1],
                                          REPO_CAMERA.with_pitch(35.0)), abs=1e-9)
    diag = diag_values(node)
    assert diag['camera_pitch_deg'].startswith(
        '35 (/tf_static base_link <- camera_link <- camera_optical')
    assert diag['camera_mount'].startswith('auto; /tf_static base_link <- camera_link')
    assert 'offset (0.080, 0.000, -0.050) m' in diag['camera_mount']
    assert diag['tf_static_in'] == '1' and diag['tf_static_rejected'] == '0'


def test_the_node_takes_the_roll_and_yaw_from_a_latched_tf_static(ros, camera_model_file,
                                                                  tf2_msgs_install):
    """
    Over DDS: a mount Rz(-40) Ry(35) Rx(20) on /tf_static is the camera the node levels with.

    (Without an attitude the yaw only sets the bearing's reference; with one it is the
    frame the airframe's roll and pitch are levelled in: the pipeline test below.)
    """
    mount = [StaticTransform('base_link', 'camera_link', (0.1, 0.0, -0.05),
                             _quat(-40.0, 35.0, 20.0)),
             StaticTransform('camera_link', 'camera_optical', (0.0, 0.0, 0.0), OPTICAL)]
    _latch(ros, mount)
    node, probe = _node(ros, camera_model_file)
    _info_in(probe, 'camera_optical')
    assert ros.spin_until(lambda: node.pipeline.camera is not None
                          and node.pipeline.mounts.mount is not None)
    cam = node.pipeline.camera
    assert (cam.pitch_deg, cam.roll_deg, cam.yaw_deg) == pytest.approx((35.0, 20.0, -40.0),
                                                                       abs=1e-9)
    mounted = REPO_CAMERA.with_mount(35.0, 20.0, -40.0)
    for box in BOXES[:2]:
        probe.roi(*box)
    yaws = probe.expect(2)
    for box, yaw in zip(BOXES[:2], yaws):
        assert yaw == pytest.approx(_expected(camera_model_file, box, mounted), abs=1e-9)
        assert abs(yaw - _expected(camera_model_file, box, REPO_CAMERA.with_pitch(35.0))) > 1e-3
    assert diag_values(node)['tf_static_rejected'] == '0'


def test_without_a_mount_the_default_pitch_is_warned_once(ros, camera_model_file,
                                                          tf2_msgs_install):
    node, probe = _node(ros, camera_model_file)
    logger = _Logger()
    node.get_logger = lambda: logger
    _info_in(probe, 'camera_optical')
    assert ros.spin_until(lambda: node.pipeline.camera is not None)
    probe.roi(*BOXES[0])
    (yaw,) = probe.expect(1)
    assert yaw == pytest.approx(_expected(camera_model_file, BOXES[0], REPO_CAMERA), abs=1e-9)
    for _ in range(3):
        node._publish_diagnostics()
    warnings = [t for level, t in logger.lines if level == 'warning']
    assert len(warnings) == 1
    assert warnings[0].startswith('camera pitch: running on a default, 20 deg')
    assert 'camera_mount:=parameter' in warnings[0]
    assert diag_values(node)['camera_pitch_deg'].startswith("20 (the model file's")


def test_camera_mount_parameter_uses_camera_pitch_deg_and_warns_when_tf_disagrees(
        ros, camera_model_file, tf2_msgs_install):
    _latch(ros, mount_transforms(35.0))
    node, probe = _node(ros, camera_model_file, camera_mount='parameter', camera_pitch_deg=10.0)
    logger = _Logger()
    node.get_logger = lambda: logger
    _info_in(probe, 'camera_optical')
    assert ros.spin_until(lambda: node.pipeline.mounts.mount is not None
                          and node.pipeline.camera is not None)
    probe.roi(*BOXES[2])
    (yaw,) = probe.expect(1)
    assert yaw == pytest.approx(_expected(camera_model_file, BOXES[2],
                                          REPO_CAMERA.with_pitch(10.0)), abs=1e-9)
    node._publish_diagnostics()
    (text,) = [t for level, t in logger.lines if level == 'warning']
    assert 'camera pitch 10 deg (parameter camera_pitch_deg)' in text and '35.00' in text
    # switching to auto at run time takes the published mount from the next frame
    assert node.set_parameters([Parameter('camera_mount', value='auto')])[0].successful
    probe.roi(*BOXES[2])
    (_, yaw) = probe.expect(2)
    assert yaw == pytest.approx(_expected(camera_model_file, BOXES[2],
                                          REPO_CAMERA.with_pitch(35.0)), abs=1e-9)


def test_the_node_refuses_a_pitch_outside_its_declared_range(ros, camera_model_file):
    node, _ = _node(ros, camera_model_file, camera_mount='parameter')
    desc = node.describe_parameter('camera_pitch_deg')
    (rng,) = desc.floating_point_range
    assert (rng.from_value, rng.to_value) == (-85.0, 85.0)
    for ok in (-85.0, 85.0, 0.0):
        assert node.set_parameters([Parameter('camera_pitch_deg', value=ok)])[0].successful
    for bad in (90.0, -90.0, 85.5):
        assert not node.set_parameters([Parameter('camera_pitch_deg', value=bad)])[0].successful
    assert node.pipeline.settings['camera_pitch_deg'] == 0.0


def test_a_bad_tf_static_message_is_counted_and_the_node_goes_on(ros, camera_model_file,
                                                                 tf2_msgs_install):
    node, probe = _node(ros, camera_model_file)
    bad = [StaticTransform('base_link', 'camera_link', (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0)),
           StaticTransform('camera_link', 'camera_optical', (0.0, 0.0, 0.0), OPTICAL)]
    _latch(ros, bad)
    _info_in(probe, 'camera_optical')
    assert ros.spin_until(lambda: node.pipeline.mounts.rejected == 1)
    probe.roi(*BOXES[0])
    (yaw,) = probe.expect(1)                # the model file's pitch: the chain is broken
    assert yaw == pytest.approx(_expected(camera_model_file, BOXES[0], REPO_CAMERA), abs=1e-9)
    diag = diag_values(node)
    assert diag['callback_errors'] == '0' and diag['tf_static_rejected'] == '1'
    assert "'base_link' -> 'camera_link' rejected" in diag['camera_mount']


def test_without_tf2_msgs_the_node_says_so_and_uses_the_parameters(ros, camera_model_file,
                                                                   monkeypatch):
    monkeypatch.setattr(mount_io, 'tf_message_class', lambda: None)
    node, probe = _node(ros, camera_model_file)
    assert node._tf_sub is None
    assert 'tf2_msgs is not installed' in diag_values(node)['camera_mount']
    _info(probe, REPO_CAMERA)
    assert ros.spin_until(lambda: node.pipeline.camera is not None)
    probe.roi(*BOXES[0])
    (yaw,) = probe.expect(1)
    assert math.isfinite(yaw)


def test_the_lifecycle_node_reads_tf_static_from_configure_to_cleanup(
        ros, camera_model_file, tf2_msgs_install):
    from fuzzy_yaw_ros.ros.yaw_lifecycle_node import YawLifecycleNode
    assert issubclass(YawLifecycleNode, mount_io.MountWiring)
    from rclpy.lifecycle import TransitionCallbackReturn
    _latch(ros, mount_transforms(35.0))
    node = ros.add(YawLifecycleNode(context=ros.context, parameter_overrides=[
        Parameter('model_path', value=str(camera_model_file)),
        Parameter('detection_type', value='roi')]))
    assert node._tf_sub is None
    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    assert ros.spin_until(lambda: node.pipeline.mounts.messages == 1)
    assert node.pipeline.mounts.transforms.keys() == {'camera_link', 'camera_optical'}
    assert node.trigger_cleanup() == TransitionCallbackReturn.SUCCESS
    assert node._tf_sub is None


# -- the attitude (imu / odom orientation)

def _quat(yaw_deg, pitch_deg, roll_deg):
    from fuzzy_yaw_ros.data.sim_scene import quat_zyx
    return tuple(float(v) for v in quat_zyx(*np.radians([yaw_deg, pitch_deg, roll_deg])))


def _expected_with_attitude(model_path, box, camera, roll_deg, pitch_deg):
    model = load_model(model_path)
    platform = np.array([[roll_deg, pitch_deg, np.nan, np.nan, np.nan, np.nan]])
    f = camera_features(np.array([box], float), camera, platform)
    return -math.radians(float(model.predict(f, own_camera=True)[0]))


def test_roll_pitch_of_an_orientation_are_its_zyx_euler_angles():
    for yaw, pitch, roll in ((0, 5, 0), (40, -7, 3), (-120, 12.5, -8)):
        assert roll_pitch_deg(*_quat(yaw, pitch, roll)) == pytest.approx((roll, pitch), abs=1e-9)


def test_the_pipeline_levels_with_a_fresh_attitude_and_counts_a_stale_one(camera_model_file):
    model = load_model(camera_model_file)
    pipe = LivePipeline(model, default_settings(attitude_source='imu', attitude_max_age=0.05),
                        now_ns=lambda: 0)
    cam = REPO_CAMERA
    pipe.camera_info(cam.width, cam.height,
                     [cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1], cam.d, 'plumb_bob')
    t = 10_000_000_000
    assert pipe.attitude.take(t, *_quat(30.0, 5.0, -3.0))
    box = BOXES[1]
    fresh = pipe.frame([('ugv', 1.0, box)], t + 40_000_000).value
    assert fresh == pytest.approx(_expected_with_attitude(camera_model_file, box, cam, -3.0,
                                                          5.0), abs=1e-9)
    assert fresh != pytest.approx(_expected(camera_model_file, box, cam), abs=1e-4)
    stale = pipe.frame([('ugv', 1.0, box)], t + 60_000_000).value    # 60 ms > 50 ms
    assert stale == pytest.approx(_expected(camera_model_file, box, cam), abs=1e-9)
    assert (pipe.attitude.used, pipe.attitude.stale) == (1, 1)
    assert not pipe.attitude.take(t, 0.0, 0.0, 0.0, 0.5)              # not a unit quaternion
    assert pipe.attitude.rejected == 1
    values = pipe.status(0)[2]
    assert values['attitude'] == 'imu: roll -3.00 pitch 5.00 deg'
    assert (values['attitude_used'], values['attitude_stale']) == ('1', '1')


def test_the_attitude_at_a_stamp_is_interpolated_as_extract_labels_motion_capture():
    """The slerp of the two orientations around the stamp, the height linearly; then latest."""
    from fuzzy_yaw_ros.core.airframe import roll_pitch_deg as euler
    from fuzzy_yaw_ros.data.sync import slerp
    att = AttitudeState('odom')
    t0, t1 = 1_000_000_000, 1_010_000_000
    q0, q1 = _quat(10.0, 4.0, -2.0), _quat(12.0, -3.0, 5.0)
    assert att.take(t0, *q0, 1.25) and att.take(t1, *q1, 1.35)
    mid = t0 + 2_500_000
    assert att.at(mid, 0.1) == euler(*slerp(q0, q1, 0.25)) + (1.25 + 0.25 * (1.35 - 1.25),)
    assert att.at(t0, 0.1) == euler(*q0) + (1.25,)              # its own sample: no slerp
    assert att.at(t1, 0.1) == euler(*q1) + (1.35,)              # the newest's own too
    assert att.at(t1 + 50_000_000, 0.1) == euler(*q1) + (1.35,)  # the next not there yet
    assert att.at(t1 + 200_000_000, 0.1) is None and att.stale == 1
    assert att.at(mid, 0.005) == euler(*q0) + (1.25,)           # t1 too far: the nearer one
    assert not att.take(t1, *q0) and att.rejected == 1          # not after the last stamp
    assert att.used == 5


def test_an_orientation_is_turned_into_angles_only_when_asked(monkeypatch):
    """An imu faster than the detections: most samples are never asked for, none converted."""
    from fuzzy_yaw_ros.core.airframe import roll_pitch_deg as euler
    from fuzzy_yaw_ros.live import mount
    calls = []
    monkeypatch.setattr(mount, 'roll_pitch_deg', lambda *q: calls.append(q) or euler(*q))
    att = AttitudeState('imu')
    assert att.roll_pitch is None
    qs = [_quat(0.0, 0.5 * k, -0.25 * k) for k in range(7)]
    for k, q in enumerate(qs):
        assert att.take(1_000_000_000 + k * 5_000_000, *q)
    assert calls == []                                           # seven taken, none converted
    roll, pitch, height = att.at(1_030_000_000, 0.1)            # the newest: its own
    assert (roll, pitch) == euler(*qs[-1]) and math.isnan(height)
    assert att.roll_pitch == euler(*qs[-1]) and calls == [tuple(qs[-1])]   # once, then kept
    assert att.describe() == 'imu: roll %.2f pitch %.2f deg' % euler(*qs[-1]) and len(calls) == 1


def test_with_odom_and_the_mount_the_pipeline_gives_extracts_features(camera_model_file):
    """
    Mount offset (/tf_static) + odom's attitude and height = the full platform row.

    The node's yaw for a frame is the core batch prediction on the camera features with the
    platform columns extract writes (attitude, camera offset, height): bearing from the body.
    """
    model = load_model(camera_model_file)
    pipe = LivePipeline(model, default_settings(attitude_source='odom'), now_ns=lambda: 0)
    cam = REPO_CAMERA
    offset = (0.25, 0.04, -0.06)
    pipe.tf_static(mount_transforms(cam.pitch_deg, offset=offset))
    pipe.camera_info(cam.width, cam.height, [cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1],
                     cam.d, 'plumb_bob', 'camera_optical')
    assert pipe.lever_arm == pytest.approx(offset, abs=1e-12)
    t = 5_000_000_000
    rng = np.random.default_rng(3)
    for k, box in enumerate(BOXES):
        roll, pitch, z = rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(1.0, 2.5)
        assert pipe.attitude.take(t + k * 10**8, *_quat(30.0, pitch, roll), z)
        value = pipe.frame([('ugv', 1.0, box)], t + k * 10**8).value
        row = np.array([[roll, pitch, *pipe.lever_arm, z]])
        f = camera_features(np.array([box], float), cam.with_pitch(pipe.camera.pitch_deg), row)
        offline = -math.radians(float(model.predict(f, own_camera=True)[0]))
        assert value == pytest.approx(offline, abs=1e-13)
        no_arm = _expected_with_attitude(camera_model_file, box, pipe.camera, roll, pitch)
        assert abs(value - no_arm) > 1e-4          # the lever arm is used, not ignored
    assert pipe.attitude.used == len(BOXES)


@pytest.mark.parametrize('source', ['imu', 'odom'])
def test_the_node_takes_the_attitude_from_imu_or_odom(ros, camera_model_file, source):
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu
    from ros_fixtures import reliable_qos
    node, probe = _node(ros, camera_model_file, attitude_source=source, attitude_max_age=10.0)
    msg_type = Imu if source == 'imu' else Odometry
    pub = probe.peer.create_publisher(msg_type, source, reliable_qos())
    assert ros.spin_until(lambda: pub.get_subscription_count() > 0)
    _info(probe, REPO_CAMERA)
    assert ros.spin_until(lambda: node.pipeline.camera is not None)
    if source == 'imu':
        none = Imu()
        none.orientation_covariance[0] = -1.0                     # REP-145: no orientation
        pub.publish(none)
        assert ros.spin_until(lambda: node.pipeline.attitude.rejected == 1)
    msg = msg_type()
    msg.header.stamp = node.get_clock().now().to_msg()
    q = msg.orientation if source == 'imu' else msg.pose.pose.orientation
    q.x, q.y, q.z, q.w = _quat(10.0, 6.0, 2.0)
    pub.publish(msg)
    assert ros.spin_until(lambda: node.pipeline.attitude.roll_pitch is not None)
    probe.roi(*BOXES[0])
    (yaw,) = probe.expect(1)
    assert yaw == pytest.approx(_expected_with_attitude(camera_model_file, BOXES[0],
                                                        REPO_CAMERA, 2.0, 6.0), abs=1e-9)
    assert diag_values(node)['attitude'] == f'{source}: roll 2.00 pitch 6.00 deg' + (
        ', height 0.000 m' if source == 'odom' else '')


def _odom_attitude_node(ros, model_file, max_age):
    """Start a camera-model node on odom attitude; return it, its probe and send(sec, ns, q)."""
    from nav_msgs.msg import Odometry
    from ros_fixtures import reliable_qos, YawProbe
    from vision_msgs.msg import Detection2DArray
    from fuzzy_yaw_ros.ros import yaw_node as yn
    node = ros.add(yn.YawNode(context=ros.context, parameter_overrides=[
        Parameter('model_path', value=str(model_file)),
        Parameter('detection_type', value='detection2d_array'),
        Parameter('input_qos', value='reliable'), Parameter('attitude_source', value='odom'),
        Parameter('attitude_max_age', value=max_age)]))
    probe = YawProbe(ros, Detection2DArray)
    probe.wait_matched(probe.det_pub)
    odom = probe.peer.create_publisher(Odometry, 'odom', reliable_qos())
    assert ros.spin_until(lambda: odom.get_subscription_count() > 0)
    _info(probe, REPO_CAMERA)
    assert ros.spin_until(lambda: node.pipeline.camera is not None)

    def send(sec, nanosec, q):
        msg = Odometry()
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        o = msg.pose.pose.orientation
        o.x, o.y, o.z, o.w = q
        odom.publish(msg)
    return node, probe, send


def test_a_frame_newer_than_the_newest_orientation_waits_for_the_next_one(
        ros, camera_model_file, vision_msgs_install):
    """As tf2's message filter: the frame is answered once odom passes its stamp, interpolated."""
    from ros_fixtures import detection_array
    from fuzzy_yaw_ros.core.airframe import roll_pitch_deg as euler
    from fuzzy_yaw_ros.data.sync import slerp
    node, probe, send = _odom_attitude_node(ros, camera_model_file, max_age=5.0)
    q0, q1 = _quat(0.0, 2.0, -1.0), _quat(0.0, 8.0, 3.0)
    send(100, 0, q0)
    assert ros.spin_until(lambda: node.pipeline.attitude.received == 1)
    probe.det_pub.publish(detection_array([BOXES[0]], stamp=(100, 25_000_000)))
    assert ros.spin_until(lambda: node.pipeline.counters.messages_in == 0 and len(node._held))
    ros.spin_for_idle()
    assert probe.yaws == []                          # held: no orientation after it yet
    send(100, 100_000_000, q1)
    (yaw,) = probe.expect(1)
    roll, pitch = euler(*slerp(q0, q1, 0.25))
    assert yaw == pytest.approx(_expected_with_attitude(camera_model_file, BOXES[0],
                                                        node.pipeline.camera, roll, pitch),
                                abs=1e-12)
    probe.det_pub.publish(detection_array([BOXES[1]], stamp=(100, 50_000_000)))
    assert len(probe.expect(2)) == 2                 # older than the newest: at once


def test_a_held_frame_goes_on_with_the_nearest_orientation_after_attitude_max_age(
        ros, camera_model_file, vision_msgs_install):
    """No newer orientation within attitude_max_age (steady time): answered with the last."""
    import time
    from ros_fixtures import detection_array
    node, probe, send = _odom_attitude_node(ros, camera_model_file, max_age=0.3)
    send(100, 0, _quat(0.0, 4.0, -2.0))
    assert ros.spin_until(lambda: node.pipeline.attitude.received == 1)
    probe.det_pub.publish(detection_array([BOXES[0]], stamp=(100, 100_000_000)))
    assert ros.spin_until(lambda: len(node._held) == 1)
    held_at = time.monotonic()
    (yaw,) = probe.expect(1, timeout=5.0)
    assert time.monotonic() - held_at >= 0.25               # it waited about attitude_max_age
    assert yaw == pytest.approx(_expected_with_attitude(camera_model_file, BOXES[0],
                                                        node.pipeline.camera, -2.0, 4.0),
                                abs=1e-9)
    assert not node._held and node.pipeline.attitude.used == 1


def test_the_pipeline_levels_in_a_rolled_and_yawed_mounts_frame(camera_model_file):
    """
    /tf_static's roll and yaw, or the parameters', are the camera's in the features.

    A mount Rz(yaw) Ry(pitch) Rx(roll): the node's yaw is the batch prediction with that
    camera and odom's attitude, not the pitch-only camera's; camera_mount parameter takes
    camera_roll_deg and camera_yaw_deg, and a /tf_static that disagrees is warned about.
    """
    model = load_model(camera_model_file)
    pipe = LivePipeline(model, default_settings(attitude_source='odom'), now_ns=lambda: 0)
    cam = REPO_CAMERA
    pipe.tf_static([StaticTransform('base_link', 'camera_link', (0.1, 0.0, -0.05),
                                    _quat(-40.0, cam.pitch_deg, 6.0)),
                    StaticTransform('camera_link', 'camera_optical', (0, 0, 0), OPTICAL)])
    pipe.camera_info(cam.width, cam.height, [cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1],
                     cam.d, 'plumb_bob', 'camera_optical')
    assert pipe.camera.roll_deg == pytest.approx(6.0, abs=1e-9)
    assert pipe.camera.yaw_deg == pytest.approx(-40.0, abs=1e-9)
    mounted = cam.with_mount(cam.pitch_deg, pipe.camera.roll_deg, pipe.camera.yaw_deg)
    t = 5_000_000_000

    def offline(box, camera, roll, pitch, z):
        row = np.array([[roll, pitch, *pipe.lever_arm, z]])
        f = camera_features(np.array([box], float), camera, row)
        return -math.radians(float(model.predict(f, own_camera=True)[0]))

    for k, box in enumerate(BOXES):
        assert pipe.attitude.take(t + k * 10**8, *_quat(15.0, 4.0, -5.0), 1.8)
        value = pipe.frame([('ugv', 1.0, box)], t + k * 10**8).value
        assert value == pytest.approx(offline(box, mounted, -5.0, 4.0, 1.8), abs=1e-12)
        assert abs(value - offline(box, cam, -5.0, 4.0, 1.8)) > 1e-3   # not the pitch-only
    settings = dict(pipe.settings, camera_mount='parameter', camera_pitch_deg=cam.pitch_deg,
                    camera_roll_deg=6.0, camera_yaw_deg=-40.0)
    pipe.apply(settings)
    assert pipe.camera == mounted.with_mount(cam.pitch_deg, 6.0, -40.0)
    assert pipe.mount_warning() is None                     # the parameters agree with it
    pipe.apply(dict(settings, camera_yaw_deg=0.0))
    assert pipe.camera.yaw_deg == 0.0 and pipe.camera.roll_deg == 6.0
    text = pipe.mount_warning()
    assert text.startswith('camera roll 6 yaw 0 deg (parameter camera_pitch_deg), but '
                           '/tf_static says roll 6.00 yaw -40.00 deg')
