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
yaw_node under faults.

Each case's behaviour is the one the module docstrings of fuzzy_yaw_ros/live/ and ros/yaw_node.py
define (and the README's Reliability section documents).
"""

import math
import time

from diagnostic_msgs.msg import DiagnosticStatus
import pytest
from rclpy.parameter import Parameter
from ros_fixtures import (detection_array, diag_values, H, offline_yaw_deg, offline_yaws_deg,
                          reliable_qos, W)
from test_yaw_node import BOXES, started


def deg_of(values):
    """Node output (default REP-103 radians, positive left) back to model degrees."""
    return [-math.degrees(v) for v in values]


@pytest.fixture
def det_cls(vision_msgs_install):
    from vision_msgs.msg import Detection2DArray
    return Detection2DArray


# ---------------------------------------------------------------- the model file

def test_model_file_deleted_garbled_or_swapped_while_running(ros, model_files, tmp_path):
    """
    Replacing the file changes nothing until a reload.

    A failed reload keeps the model in service and says which; a valid file of the other kind
    switches.
    """
    live = tmp_path / 'live.json'
    live.write_bytes(model_files['sugeno'].read_bytes())
    node, probe = started(ros, live)
    reload = probe.reload_model

    def yaw_of(box):
        probe.roi(*box)
        return deg_of(probe.expect(len(probe.yaws) + 1))[-1]

    sugeno_yaw = offline_yaw_deg(model_files['sugeno'], BOXES[1])
    mamdani_yaw = offline_yaw_deg(model_files['mamdani'], BOXES[1])
    valid_sugeno = model_files['sugeno'].read_text()
    faults = {
        'deleted': lambda: live.unlink(),
        'garbage': lambda: live.write_bytes(bytes(range(256)) * 4),
        'truncated': lambda: live.write_text(valid_sugeno[:len(valid_sugeno) // 2]),
        'empty': lambda: live.write_text(''),
        'wrong version': lambda: live.write_text(valid_sugeno.replace('"version": 1',
                                                                      '"version": 99')),
    }
    for name, damage in faults.items():
        damage()
        assert yaw_of(BOXES[1]) == pytest.approx(sugeno_yaw, abs=1e-9), name
        res = reload()
        assert not res.success, name
        assert res.message.startswith(f'reload failed, keeping {live}'), (name, res.message)
        assert node.pipeline.model.kind == 'sugeno'
        d = diag_values(node)
        assert d['last_reload_error'] and d['model_kind'] == 'sugeno', name
        assert node.diagnostics_status().message == 'model reload failed (old model in service)'
        assert yaw_of(BOXES[1]) == pytest.approx(sugeno_yaw, abs=1e-9), name

    live.write_bytes(model_files['mamdani'].read_bytes())
    res = reload()
    assert res.success and res.message == f'loaded mamdani model {live}'
    assert diag_values(node)['last_reload_error'] == ''
    assert yaw_of(BOXES[1]) == pytest.approx(mamdani_yaw, abs=1e-9)
    live.unlink()
    (res,) = node.set_parameters([Parameter('model_path', value=str(tmp_path / 'gone.json'))])
    assert not res.successful and 'gone.json' in res.reason
    assert node.get_parameter('model_path').value == str(live)
    assert yaw_of(BOXES[1]) == pytest.approx(mamdani_yaw, abs=1e-9)


def test_reloads_during_a_stream_lose_nothing_and_mix_no_models(ros, model_files, tmp_path):
    """
    Check that every frame of a stream with good and bad reloads gets one model's answer.

    Exactly one of the two models answers each frame: the one in service when the frame
    arrived.
    """
    live = tmp_path / 'live.json'
    live.write_bytes(model_files['sugeno'].read_bytes())
    node, probe = started(ros, live)
    boxes = [(40 + 5 * i, 200, 100 + 5 * i, 260) for i in range(100)]
    expected = {kind: offline_yaws_deg(model_files[kind], boxes) for kind in ('sugeno', 'mamdani')}
    contents = [model_files['mamdani'].read_bytes(), b'{"format": ', b'',
                model_files['sugeno'].read_bytes()]
    kinds_in_service = []
    for i, box in enumerate(boxes):
        probe.roi(*box)
        probe.expect(i + 1)
        kinds_in_service.append(node.pipeline.model.kind)
        if i % 10 == 9:
            live.write_bytes(contents[(i // 10) % len(contents)])
            probe.reload_model()
    got = deg_of(probe.yaws)
    assert len(got) == len(boxes) and all(math.isfinite(v) for v in got)
    for i, kind in enumerate(kinds_in_service):
        assert got[i] == pytest.approx(expected[kind][i], abs=1e-9), i
    assert set(kinds_in_service) == {'sugeno', 'mamdani'}
    assert diag_values(node)['accepted'] == str(len(boxes))


# ---------------------------------------------------------------- image size

def test_camera_info_size_change_applies_from_the_next_frame(ros, model_files):
    node, probe = started(ros, model_files['sugeno'], output_units='deg',
                          output_sign='positive_right')
    box = (700, 500, 760, 560)                      # outside 640x480, inside 1280x960
    probe.roi(*BOXES[1])
    probe.roi(*box)
    assert ros.spin_until(lambda: node.pipeline.counters.messages_in == 2)
    probe.camera_info(1280, 960)
    assert ros.spin_until(lambda: node.pipeline.image_size() == (1280, 960))
    probe.roi(*BOXES[1])
    probe.roi(*box)
    probe.camera_info(0, 960)                       # invalid: ignored, the size stays
    probe.camera_info(1280, 0)
    assert ros.spin_until(lambda: node.pipeline.counters.camera_info_in == 4)
    probe.roi(*box)
    yaws = probe.expect(4)
    assert yaws == pytest.approx([offline_yaw_deg(model_files['sugeno'], BOXES[1]),
                                  offline_yaw_deg(model_files['sugeno'], BOXES[1], 1280, 960),
                                  offline_yaw_deg(model_files['sugeno'], box, 1280, 960),
                                  offline_yaw_deg(model_files['sugeno'], box, 1280, 960)],
                                 abs=1e-9)
    d = diag_values(node)
    assert d['image_size'] == '1280x960' and d['image_size_changes'] == '1'
    assert d['camera_info_in'] == '4' and d['camera_info_rejected'] == '2'
    assert d['rejected_box.outside_image'] == '1'


# ---------------------------------------------------------------- stamps and clocks

def test_out_of_order_frames_are_dropped_and_a_big_step_back_is_a_clock_jump(
        ros, model_files, det_cls):
    node, probe = started(ros, model_files['sugeno'], det_cls, output_units='deg',
                          output_sign='positive_right', max_yaw_rate_deg_s=1.0)
    left, right = BOXES[0], BOXES[2]
    a = offline_yaw_deg(model_files['sugeno'], left)
    b = offline_yaw_deg(model_files['sugeno'], right)
    frames = [
        (left, (100, 0)),               # a
        (right, (100, 500_000_000)),    # rate limited: a + 0.5 deg
        (right, (100, 200_000_000)),    # 0.3 s back: out of order, dropped
        (right, (100, 500_000_000)),    # the same stamp again: accepted, no time passed
        (right, (40, 0)),               # 60.5 s back: the source's clock jumped; filters restart
        (left, (40, 100_000_000)),      # rate limited from b
        (left, (0, 0)),                 # unset stamp: no ordering check
    ]
    for box, stamp in frames:
        probe.det_pub.publish(detection_array([box], stamp=stamp))
    assert ros.spin_until(lambda: node.pipeline.counters.messages_in == len(frames))
    yaws = probe.expect(6)
    assert yaws == pytest.approx([a, a + 0.5, a + 0.5, b, b - 0.1, a], abs=1e-9)
    d = diag_values(node)
    assert d['no_output.out_of_order'] == '1' and d['stamp_jumps'] == '1'
    assert d['accepted'] == '6' and d['published'] == '6'


def test_max_detection_age_drops_frames_from_the_past(ros, model_files, det_cls):
    node, probe = started(ros, model_files['sugeno'], det_cls, max_detection_age=1.0)
    now_ns = node.get_clock().now().nanoseconds
    for age_s in (30.0, 5.0, 0.0):
        t = now_ns - int(age_s * 1e9)
        probe.det_pub.publish(detection_array([BOXES[1]], stamp=divmod(t, 1_000_000_000)))
    assert ros.spin_until(lambda: node.pipeline.counters.messages_in == 3)
    ros.spin_for_idle()
    assert len(probe.yaws) == 1
    d = diag_values(node)
    assert d['no_output.too_old'] == '2' and d['accepted'] == '1'


def test_node_clock_jumps_are_counted_and_do_not_move_the_target_timeout(ros, model_files):
    """
    Sim time jumping 1000 s forward must not declare a loss.

    Nor may sim time stopping prevent one: the timeout runs on the steady clock.
    """
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock
    node, probe = started(ros, model_files['sugeno'], use_sim_time=True, target_timeout=0.5)
    clock_pub = probe.peer.create_publisher(Clock, '/clock', reliable_qos(10))
    assert ros.spin_until(lambda: clock_pub.get_subscription_count() > 0)

    def set_sim_time(sec):
        jumps = node.pipeline.counters.clock_jumps
        clock_pub.publish(Clock(clock=Time(sec=sec)))
        assert ros.spin_until(lambda: node.pipeline.counters.clock_jumps == jumps + 1), sec

    set_sim_time(1000)
    probe.roi(*BOXES[1])
    probe.expect(1)
    set_sim_time(5000)                               # forward 4000 s
    set_sim_time(10)                                 # back 4990 s
    assert not node.pipeline.lost
    assert node.get_clock().now().nanoseconds == 10 * 10**9
    probe.roi(*BOXES[1])                             # still answered after the jumps
    probe.expect(2)
    t0 = time.monotonic()
    assert ros.spin_until(lambda: node.pipeline.lost, timeout=5.0)
    assert time.monotonic() - t0 >= 0.4              # lost by the steady clock, not earlier
    d = diag_values(node)
    assert d['clock_jumps'] == '3' and d['target_lost_events'] == '1'


# ---------------------------------------------------------------- publishers and bursts

def test_publisher_disappears_and_comes_back(ros, model_files):
    from sensor_msgs.msg import RegionOfInterest
    node, probe = started(ros, model_files['sugeno'], target_timeout=0.2)
    probe.roi(*BOXES[1])
    probe.expect(1)
    assert diag_values(node)['detection_publishers'] == '1'
    probe.peer.destroy_publisher(probe.roi_pub)
    assert ros.spin_until(lambda: diag_values(node)['detection_publishers'] == '0')
    assert ros.spin_until(lambda: node.pipeline.lost)
    assert node.diagnostics_status().message == 'target lost'
    camera = ros.node('camera_restarted')
    pub = camera.create_publisher(RegionOfInterest, 'detections/roi', reliable_qos())
    assert ros.spin_until(lambda: pub.get_subscription_count() > 0)
    pub.publish(RegionOfInterest(x_offset=300, y_offset=180, width=80, height=120))
    (_, yaw) = probe.expect(2)
    assert deg_of([yaw])[0] == pytest.approx(offline_yaw_deg(model_files['sugeno'], BOXES[1]),
                                             abs=1e-9)
    assert not node.pipeline.lost and diag_values(node)['detection_publishers'] == '1'
    assert diag_values(node)['target_lost_events'] == '1'


BURST_BOXES = [(10 + 3 * i, 200, 70 + 3 * i, 260) for i in range(180)]


def burst_publisher(ros, depth):
    from sensor_msgs.msg import RegionOfInterest
    pub = ros.node('burst_camera').create_publisher(RegionOfInterest, 'detections/roi',
                                                    reliable_qos(depth))
    assert ros.spin_until(lambda: pub.get_subscription_count() > 0)

    def send(box):
        x1, y1, x2, y2 = box
        pub.publish(RegionOfInterest(x_offset=x1, y_offset=y1, width=x2 - x1, height=y2 - y1))
    return send


def test_a_10x_burst_with_reliable_input_loses_nothing(ros, model_files):
    """30 Hz, then 300 Hz for 2 s, then everything in one go: every frame answered, in order."""
    node, probe = started(ros, model_files['sugeno'])
    send = burst_publisher(ros, depth=1000)
    boxes = BURST_BOXES * 5                           # 900 frames
    expected = list(offline_yaws_deg(model_files['sugeno'], boxes))
    for box in boxes[:30]:                            # 1 s at 30 Hz
        send(box)
        ros.spin_until(lambda: False, timeout=1 / 30)
    for box in boxes[30:630]:                         # 2 s at 300 Hz
        send(box)
        ros.spin_until(lambda: False, timeout=1 / 300)
    for box in boxes[630:]:                           # 270 frames with no pause at all
        send(box)
    got = deg_of(probe.expect(len(boxes), timeout=20.0))
    assert got == pytest.approx(expected, abs=1e-9)
    assert diag_values(node)['accepted'] == str(len(boxes))


def test_a_burst_on_sensor_data_qos_keeps_the_newest_frames_in_order(ros, model_files):
    """
    Best effort, depth 5: frames the node cannot take are dropped by the middleware, oldest first.

    What it answers is in order and the newest is answered.
    """
    from fuzzy_yaw_ros.ros import yaw_node as yn
    node, probe = started(ros, model_files['sugeno'])
    node_be = ros.add(yn.YawNode('yaw_node_be', context=ros.context, parameter_overrides=[
        Parameter('model_path', value=str(model_files['sugeno'])),
        Parameter('detection_type', value='roi'), Parameter('image_width', value=W),
        Parameter('image_height', value=H)],
        cli_args=['--ros-args', '-r', 'yaw_correction:=yaw_be']))
    from std_msgs.msg import Float64
    got = []
    probe.peer.create_subscription(Float64, 'yaw_be', lambda m: got.append(m.data), 100)
    send = burst_publisher(ros, depth=1000)
    assert ros.spin_until(lambda: node_be._sub.get_publisher_count() > 0)
    expected = list(offline_yaws_deg(model_files['sugeno'], BURST_BOXES))
    for box in BURST_BOXES:
        send(box)
    assert ros.spin_until(lambda: got and deg_of(got)[-1] == pytest.approx(expected[-1],
                                                                           abs=1e-9),
                          timeout=10.0)
    ros.spin_for_idle()
    answered = [min(range(len(expected)), key=lambda i: abs(expected[i] - v))
                for v in deg_of(got)]
    assert all(abs(expected[i] - v) <= 1e-9 for i, v in zip(answered, deg_of(got)))
    assert answered == sorted(set(answered))          # in order, none twice
    assert node_be.pipeline.counters.messages_in == len(got) <= len(BURST_BOXES)


# ---------------------------------------------------------------- callbacks that fail

def test_an_exception_in_any_callback_is_counted_logged_once_per_cause_and_the_node_lives(
        ros, model_files):
    """A frame or CameraInfo that raises does not end the spin: counted, one line per cause."""
    node, probe = started(ros, model_files['sugeno'], output_units='deg',
                          output_sign='positive_right')
    logged = []
    node._guard.log = logged.append
    frame = node.pipeline.frame

    def broken_frame(*args):
        raise RuntimeError('frame fault')

    def broken_camera_info(*args):
        raise ValueError('camera fault')

    node.pipeline.frame = broken_frame
    for box in BOXES[:3]:
        probe.roi(*box)
    assert ros.spin_until(lambda: node._guard.failures == 3)  # spin_once did not raise
    camera_info = node.pipeline.camera_info
    node.pipeline.camera_info = broken_camera_info
    probe.camera_info()
    probe.camera_info()
    assert ros.spin_until(lambda: node._guard.failures == 5)
    assert len(logged) == 2, logged                  # once per cause, not once per message
    assert logged[0].startswith('callback on_roi: RuntimeError at test_node_faults.py:')
    assert 'frame fault' in logged[0] and 'camera fault' in logged[1]
    d = diag_values(node)
    assert d['callback_errors'] == '5'
    assert 'on_roi: RuntimeError' in d['callback_error_causes'] and ' x3' in \
        d['callback_error_causes']
    assert node.diagnostics_status().level == DiagnosticStatus.WARN
    node.pipeline.frame, node.pipeline.camera_info = frame, camera_info
    probe.roi(*BOXES[1])                             # the node lives and answers again
    (yaw,) = probe.expect(1)
    assert yaw == pytest.approx(offline_yaw_deg(model_files['sugeno'], BOXES[1]), abs=1e-9)


def test_a_failing_timer_service_or_parameter_callback_is_answered_not_fatal(ros, model_files):
    node, probe = started(ros, model_files['sugeno'])
    node._guard.log = lambda text: None

    def broken(*args):
        raise KeyError('boom')

    node.pipeline.check_lost = broken                # the 20 Hz target-loss timer
    assert ros.spin_until(lambda: node._guard.failures >= 2)
    node.pipeline.use_model = broken                 # reload service: a reply, not a crash
    res = probe.reload_model()
    assert not res.success and 'boom' in res.message
    node.pipeline.apply = broken                     # post-set callback
    node.set_parameters([Parameter('min_score', value=0.5)])
    causes = diag_values(node)['callback_error_causes']
    for name in ('check_lost: KeyError', 'on_reload: KeyError', 'apply_parameters: KeyError'):
        assert name in causes, causes
