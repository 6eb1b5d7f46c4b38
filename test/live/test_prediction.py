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

"""Prediction (the `prediction` setting): the live pipeline's tracker, outputs and signs."""

import math

from fuzzy_yaw_ros import live
import numpy as np
import pytest

W, H = 640, 480
HFOV_DEG = 60.0
LATENCY_S = 0.06
EPOCH_NS = 1_700_000_000 * 10**9


class LinearModel:
    """A model stand-in: the bearing is linear in the box centre (deg, positive right)."""

    kind = 'linear'
    path = 'linear stand-in'
    provenance = {}
    label_mode = 'relative'
    train_out_of_range_fraction_ = None

    @staticmethod
    def training_box():
        return [(-math.inf, math.inf)] * 3

    @staticmethod
    def predict_one(c_x, area, aspect_ratio):
        return (c_x - 0.5) * HFOV_DEG


def box_at(theta_deg):
    cx = (0.5 + theta_deg / HFOV_DEG) * W
    return (cx - 30.0, 200.0, cx + 30.0, 260.0)


class Clock:
    def __init__(self):
        self.t = 0.0

    def ns(self):
        return EPOCH_NS + int(round(self.t * 1e9))


def pipeline(clock, **settings):
    return live.LivePipeline(LinearModel(), live.default_settings(
        image_width=W, image_height=H, **settings), now_ns=clock.ns, monotonic=lambda: clock.t)


def fly(p, clock, theta_true, uav_rate_deg_s=0.0, seconds=2.0, gyro=True, first=0):
    """
    Frames at 30 Hz, each reaching the pipeline LATENCY_S after capture, a 200 Hz gyro.

    first: the first frame's number (a flight flown on from frame `first`).
    """
    rows, t_gyro = [], first / 30.0
    for k in range(first, int(seconds * 30)):
        t_cap = k / 30.0
        clock.t = t_cap + LATENCY_S
        while gyro and t_gyro <= clock.t:
            p.predictor.gyro('imu', EPOCH_NS + int(round(t_gyro * 1e9)),
                             math.radians(uav_rate_deg_s))
            t_gyro += 0.005
        r = p.frame([live.Candidate('ugv', 0.9, box_at(theta_true(t_cap)))],
                    EPOCH_NS + int(round(t_cap * 1e9)))
        out = p.last_output
        value = -math.degrees(r.value) if r.value is not None else math.nan   # (gated)
        rows.append((t_cap, clock.t, value, theta_true(t_cap),
                     theta_true(clock.t), out.command if out else None,
                     out.capture_stamp_ns if out else None, out.stamp_ns if out else None))
    return rows


def test_prediction_off_is_the_capture_time_bearing_and_no_extra_output():
    clock = Clock()
    p = pipeline(clock)
    assert p.predictor is None
    rows = fly(p, clock, lambda t: -10.0 + 30.0 * t, gyro=False, seconds=1.0)
    assert all(r[5] is None for r in rows)              # no command, no prediction record
    assert np.allclose([r[2] for r in rows], [r[3] for r in rows], atol=1e-9)
    assert p.status(0)[2]['prediction'] == 'off'


def test_the_uavs_own_turn_is_compensated_the_correction_leads():
    """A static target, the UAV turning left at 45 deg/s: the target drifts right."""
    clock = Clock()
    p = pipeline(clock, prediction=True)
    fly(p, clock, lambda t: -20.0 + 45.0 * t, uav_rate_deg_s=45.0, seconds=8 / 30)
    # A new track starts as if the target stayed still in the camera (rate -45 deg/s): by the
    # eighth frame it has found the static target's rate; the innovations from there on.
    p.predictor.tracker.innovation_rms_deg()
    rows = np.array(fly(p, clock, lambda t: -20.0 + 45.0 * t, uav_rate_deg_s=45.0,
                        seconds=1.0, first=8), dtype=float)
    lag = rows[:, 3] - rows[:, 4]                        # what the capture value misses
    err = rows[:, 2] - rows[:, 4]                        # the predicted value, at publish time
    assert lag.mean() < -2.5
    assert abs(err.mean()) < 0.1 and np.abs(err).max() < 0.3
    # The stamped outputs: the publish time, the capture stamp reachable.
    assert (rows[:, 7] == EPOCH_NS + np.round(rows[:, 1] * 1e9)).all()
    assert (rows[:, 6] == EPOCH_NS + np.round(rows[:, 0] * 1e9)).all()
    values = p.status(clock.ns())[2]
    assert values['prediction'] == 'on' and values['gyro_source'] == 'imu'
    assert float(values['gyro_age_s']) < 0.01
    assert float(values['tracker_innovation_rms_deg']) < 0.1


@pytest.mark.parametrize('association', ['restart', 'gated'])
def test_a_new_track_of_a_target_the_uav_turns_with_leads_from_its_first_answer(association):
    """
    The UAV turning left at 60 deg/s with its target, which stays 5 deg right in the camera.

    Its azimuth moves at -60 deg/s; a new track starts with the rate that keeps the bearing
    still, so its first answers are the bearing at the publish time (with a zero start rate
    the first is off by the UAV's turn over the latency, 3.6 deg).
    """
    clock = Clock()
    p = pipeline(clock, prediction=True, prediction_association=association)
    rows = [r for r in fly(p, clock, lambda t: 5.0, uav_rate_deg_s=60.0, seconds=0.4)
            if r[5] is not None]
    err = np.array([r[2] - r[4] for r in rows[:3]])
    assert len(rows) >= 10 and np.abs(err).max() < 0.05
    assert p.predictor.tracker.a_dot == pytest.approx(-60.0, abs=0.5)


def test_without_a_gyro_the_detections_alone_predict_a_moving_target():
    clock = Clock()
    p = pipeline(clock, prediction=True)
    rows = np.array(fly(p, clock, lambda t: -10.0 + 30.0 * t, gyro=False, seconds=1.0)[15:],
                    dtype=float)
    assert np.abs(rows[:, 3] - rows[:, 4]).mean() > 1.7     # 30 deg/s x 60 ms
    assert np.abs(rows[:, 2] - rows[:, 4]).mean() < 0.2
    assert p.status(clock.ns())[2]['gyro_source'].startswith('none')


@pytest.mark.parametrize('sign,units', [('positive_left', 'rad'), ('positive_right', 'deg')])
def test_signs_of_the_correction_and_of_the_yaw_rate_command(sign, units):
    """A target right of the axis: turn right, the command negative (REP-103, rad/s)."""
    clock = Clock()
    p = pipeline(clock, prediction=True, output_sign=sign, output_units=units,
                 yaw_rate_gain=2.0, yaw_rate_feedforward=0.0)
    rows = fly(p, clock, lambda t: 10.0, gyro=False, seconds=0.5)
    value = p.frame([live.Candidate('ugv', 0.9, box_at(10.0))], 0).value
    assert (value < 0) == (sign == 'positive_left')
    assert live.from_output(value, units, sign) == pytest.approx(10.0, abs=0.05)
    command = rows[-1][5]
    assert command == pytest.approx(-math.radians(2.0 * 10.0), rel=0.02)
    # Feed-forward alone: a centred target moving right -> turn right at its rate.
    clock = Clock()
    p = pipeline(clock, prediction=True, yaw_rate_gain=0.0, yaw_rate_feedforward=1.0)
    rows = fly(p, clock, lambda t: -15.0 + 20.0 * t, gyro=False, seconds=1.5)
    assert rows[-1][5] == pytest.approx(-math.radians(20.0), rel=0.15)


def test_the_command_is_clamped_and_a_lost_target_stops_it_or_stays_silent():
    for behavior, expected in (('zero', 0.0), ('silent', None)):
        clock = Clock()
        p = pipeline(clock, prediction=True, yaw_rate_gain=50.0,
                     max_yaw_rate_command_deg_s=30.0, yaw_rate_lost_behavior=behavior)
        rows = fly(p, clock, lambda t: 20.0, gyro=False, seconds=0.3)
        assert rows[-1][5] == pytest.approx(-math.radians(30.0))
        clock.t += 1.0
        age, value = p.check_lost()
        assert value is None                       # lost_target_behavior: silent (default)
        out = p.last_output
        assert (out.command if out is not None else None) == expected


def test_gyro_samples_bad_or_old_are_not_used():
    clock = Clock()
    p = pipeline(clock, prediction=True)
    g = p.predictor
    assert not g.gyro('imu', EPOCH_NS, float('nan')) and not g.gyro('imu', 0, 0.1)
    assert g.gyro('odom', EPOCH_NS + 1, 0.1) and g.gyro('imu', EPOCH_NS + 2, 0.2)
    assert g.source == 'imu' and not g.gyro('odom', EPOCH_NS + 3, 0.1)  # the IMU preferred
    assert g.gyro_rejected == 2


# ---------------------------------------------------------------- the node, live

def _stamp(msg_stamp, ns):
    msg_stamp.sec, msg_stamp.nanosec = divmod(int(ns), 1_000_000_000)


def _ns(msg_stamp):
    return msg_stamp.sec * 1_000_000_000 + msg_stamp.nanosec


def test_live_node_compensates_the_uavs_turn_the_correction_leads(
        ros, model_files, vision_msgs_install):
    """
    The UAV turns left at 20 deg/s (its gyro on `imu`), the target stands still.

    Frames reach the node 60 ms after capture; the node's correction, stamped with the
    publish time, is the bearing then (it leads), not the one at capture (which lags).
    """
    import time

    from geometry_msgs.msg import QuaternionStamped, TwistStamped
    from fuzzy_yaw_ros.msgtypes import quaternion_yaw
    from fuzzy_yaw_ros.ros import yaw_node as yn
    from rclpy.parameter import Parameter
    from ros_fixtures import detection_array, offline_yaws_deg, reliable_qos
    from sensor_msgs.msg import Imu, TimeReference
    from vision_msgs.msg import Detection2DArray

    model = model_files['sugeno']
    cxs = np.arange(120.0, 520.0, 2.0)
    thetas = offline_yaws_deg(model, [(c - 30, 200, c + 30, 260) for c in cxs])
    assert np.all(np.diff(thetas) > 0) and thetas[-1] - thetas[0] > 30
    ros.add(yn.YawNode(context=ros.context, parameter_overrides=[
        Parameter('model_path', value=str(model)),
        Parameter('detection_type', value='detection2d_array'),
        Parameter('input_qos', value='reliable'), Parameter('prediction', value=True),
        Parameter('image_width', value=640), Parameter('image_height', value=480)]))
    peer, qos = ros.node(), reliable_qos()
    det_pub = peer.create_publisher(Detection2DArray, 'detections', qos)
    imu_pub = peer.create_publisher(Imu, 'imu', qos)
    stamped, refs, cmds = [], [], []
    subs = [peer.create_subscription(QuaternionStamped, 'yaw_correction_stamped',
                                     stamped.append, qos),
            peer.create_subscription(TimeReference, 'yaw_correction_capture_stamp',
                                     refs.append, qos),
            peer.create_subscription(TwistStamped, 'yaw_rate_command', cmds.append, qos)]
    assert ros.spin_until(lambda: det_pub.get_subscription_count() > 0
                          and imu_pub.get_subscription_count() > 0
                          and all(s.get_publisher_count() > 0 for s in subs))
    rate_deg_s, latency_ns = 20.0, 60_000_000
    t0 = time.time_ns()
    start = thetas[0] + 3.0

    def theta_true(ns):
        return start + rate_deg_s * (ns - t0) * 1e-9

    sent, next_frame = set(), t0 + latency_ns
    while time.time_ns() < t0 + 1_300_000_000:
        now = time.time_ns()
        imu = Imu()
        _stamp(imu.header.stamp, now)
        imu.angular_velocity.z = math.radians(rate_deg_s)
        imu_pub.publish(imu)
        if now >= next_frame:
            cap = now - latency_ns
            cx = float(np.interp(theta_true(cap), thetas, cxs))
            det_pub.publish(detection_array([(cx - 30, 200, cx + 30, 260)],
                                            stamp=divmod(cap, 1_000_000_000)))
            sent.add(cap)
            next_frame += 33_000_000
        ros.executor.spin_once(timeout_sec=0.004)
    assert ros.spin_until(lambda: len(refs) >= len(stamped) >= len(sent) - 2)
    capture_of = {_ns(r.header.stamp): _ns(r.time_ref) for r in refs}
    rows = []
    for m in stamped:
        pub = _ns(m.header.stamp)
        cap = capture_of[pub]                            # every output names its frame
        assert cap in sent
        assert pub - cap >= latency_ns                   # stamped with the publish time
        rows.append((theta_true(cap), theta_true(pub),
                     -math.degrees(quaternion_yaw(m.quaternion.z, m.quaternion.w))))
    rows = np.array(rows[12:])
    lag = rows[:, 0] - rows[:, 1]                        # the capture-time value's error
    err = rows[:, 2] - rows[:, 1]
    assert lag.mean() < -1.1                             # 20 deg/s x >= 60 ms
    assert abs(err.mean()) < abs(lag.mean()) / 4
    # REP-103: the command turns towards the target (left = positive).
    for c in cmds[12:]:
        assert c.header.frame_id == 'base_link'
    by_stamp = {_ns(c.header.stamp): c.twist.angular.z for c in cmds}
    for m in stamped[12:]:
        theta = -math.degrees(quaternion_yaw(m.quaternion.z, m.quaternion.w))
        if abs(theta) > 2.0:
            command = by_stamp[_ns(m.header.stamp)]        # same publish stamp
            assert math.copysign(1.0, command) == -math.copysign(1.0, theta)
