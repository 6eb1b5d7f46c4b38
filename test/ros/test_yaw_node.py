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

"""yaw_node on real rclpy, in-process: a private Context and executor per test."""

import math
from pathlib import Path
import signal
import subprocess
import sys
import threading

from fuzzy_yaw_ros import live
from fuzzy_yaw_ros.core import load_model
from fuzzy_yaw_ros.ros import yaw_node as yn
import pytest
from rclpy.parameter import Parameter
from ros_fixtures import (child_env, detection_array, diag_values, H, offline_yaw_deg, REPO,
                          RosHarness, W, YawProbe)
import yaml

BOXES = [(100, 200, 160, 260), (300, 180, 380, 300), (500, 220, 560, 250), (290, 100, 350, 180)]


def make_node(ros, model_path, detection_type='roi', **params):
    overrides = [Parameter('model_path', value=str(model_path)),
                 Parameter('detection_type', value=detection_type),
                 Parameter('input_qos', value='reliable')]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(yn.YawNode(context=ros.context, parameter_overrides=overrides))


def started(ros, model_path, detection_cls=None, camera_info=True, **params):
    node = make_node(ros, model_path, 'detection2d_array' if detection_cls else 'roi', **params)
    probe = YawProbe(ros, detection_cls)
    probe.wait_matched(probe.det_pub or probe.roi_pub)
    if camera_info:
        assert ros.spin_until(lambda: probe.info_pub.get_subscription_count() > 0)
        probe.camera_info()
        assert ros.spin_until(lambda: node.pipeline.image_size() is not None)
    return node, probe


# ---------------------------------------------------------------- model lookup

def test_default_model_found_in_the_ament_share_dir(tmp_path, monkeypatch):
    prefix = tmp_path / 'prefix'
    marker = prefix / 'share/ament_index/resource_index/packages/fuzzy_yaw_ros'
    marker.parent.mkdir(parents=True)
    marker.write_text('')
    params = prefix / 'share/fuzzy_yaw_ros/params'
    params.mkdir(parents=True)
    (params / 'sugeno_camera.json').write_text('{}')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(prefix))
    assert live.default_model_path() == params / 'sugeno_camera.json'


def test_default_model_falls_back_to_prefix_then_checkout(tmp_path, monkeypatch):
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))  # no fuzzy_yaw_ros there
    dirs = live.param_dirs()
    assert dirs == [Path(sys.prefix) / 'share/fuzzy_yaw_ros/params', REPO / 'params']
    found = live.default_model_path('no-such-model.json')
    assert found == dirs[0] / 'no-such-model.json'  # the first place, for the error message


# ---------------------------------------------------------------- RegionOfInterest path

def test_roi_yaw_equals_offline_prediction(ros, model_files):
    node, probe = started(ros, model_files['sugeno'])
    for box in BOXES:
        probe.roi(*box)
    yaws = probe.expect(len(BOXES))
    for box, yaw in zip(BOXES, yaws):
        expected = -math.radians(offline_yaw_deg(model_files['sugeno'], box))
        assert yaw == pytest.approx(expected, abs=1e-9)
    assert diag_values(node)['accepted'] == str(len(BOXES))


def test_mamdani_model_and_model_space_output(ros, model_files):
    node, probe = started(ros, model_files['mamdani'], output_units='deg',
                          output_sign='positive_right')
    probe.roi(*BOXES[0])
    (yaw,) = probe.expect(1)
    assert yaw == pytest.approx(offline_yaw_deg(model_files['mamdani'], BOXES[0]), abs=1e-9)
    assert node.diagnostics_status().values[0].value == 'mamdani'


def test_no_output_until_the_image_size_is_known(ros, model_files):
    node, probe = started(ros, model_files['sugeno'], camera_info=False)
    probe.roi(*BOXES[0])
    probe.roi(*BOXES[1])
    assert ros.spin_until(lambda: node.pipeline.counters.messages_in == 2)
    ros.spin_for_idle()
    assert probe.yaws == []
    d = diag_values(node)
    assert d['no_output.no_image_size'] == '2' and d['image_size'] == 'unknown'
    assert node.diagnostics_status().message == 'waiting for the image size'
    assert ros.spin_until(lambda: probe.info_pub.get_subscription_count() > 0)
    probe.camera_info()
    assert ros.spin_until(lambda: node.pipeline.image_size() == (W, H))
    probe.roi(*BOXES[0])
    assert len(probe.expect(1)) == 1


def test_image_size_parameters_replace_camera_info(ros, model_files):
    node, probe = started(ros, model_files['sugeno'], camera_info=False,
                          image_width=1280, image_height=960)
    probe.roi(*BOXES[1])
    (yaw,) = probe.expect(1)
    expected = -math.radians(offline_yaw_deg(model_files['sugeno'], BOXES[1], 1280, 960))
    assert yaw == pytest.approx(expected, abs=1e-9)


def test_roi_guards_reject_and_count(ros, model_files):
    node, probe = started(ros, model_files['sugeno'])
    probe.roi(10, 10, 10, 50)            # zero width
    probe.roi(600, 400, 700, 470)        # beyond the right edge
    probe.roi(*BOXES[0])
    yaws = probe.expect(1)
    ros.spin_for_idle()
    assert len(yaws) == 1 and all(math.isfinite(v) for v in probe.yaws)
    d = diag_values(node)
    assert d['rejected_box.degenerate'] == '1'
    assert d['rejected_box.outside_image'] == '1'
    assert d['no_output.all_boxes_invalid'] == '2'
    assert d['accepted'] == '1' and d['messages_in'] == '3'


def test_features_outside_the_training_box_are_flagged_and_published(ros, model_files):
    node, probe = started(ros, model_files['sugeno'])
    probe.roi(0, 0, 600, 30)             # c_x inside, area and aspect ratio far outside
    probe.roi(300, 200, 360, 260)        # well inside
    yaws = probe.expect(2)
    assert all(math.isfinite(v) for v in yaws)
    d = diag_values(node)
    assert d['out_of_training_range'] == '1'
    assert d['out_of_training_range_fraction'] == '0.5000'
    # Beside it, what is normal: the training set's own share outside the same box.
    fraction = load_model(model_files['sugeno']).train_out_of_range_fraction_
    assert d['out_of_training_range_fraction_train'] == f'{fraction:.4f}' != '0.0000'


def test_clamp_limits_the_output(ros, model_files):
    node, probe = started(ros, model_files['sugeno'], max_abs_yaw_deg=1.0,
                          output_units='deg', output_sign='positive_right')
    probe.roi(*BOXES[0])                 # far left: about -20 deg unclamped
    probe.roi(*BOXES[2])                 # far right
    assert probe.expect(2) == [-1.0, 1.0]


def test_ema_and_rate_limit(ros, model_files):
    node, probe = started(ros, model_files['sugeno'], smoothing='ema', ema_alpha=0.25,
                          output_units='deg', output_sign='positive_right')
    probe.roi(*BOXES[0])
    probe.roi(*BOXES[2])
    first, second = probe.expect(2)
    a = offline_yaw_deg(model_files['sugeno'], BOXES[0])
    b = offline_yaw_deg(model_files['sugeno'], BOXES[2])
    assert first == pytest.approx(a, abs=1e-9)
    assert second == pytest.approx(0.25 * b + 0.75 * a, abs=1e-9)


def test_lost_target_publishes_zero_when_asked(ros, model_files):
    node, probe = started(ros, model_files['sugeno'], target_timeout=0.1,
                          lost_target_behavior='zero')
    probe.roi(*BOXES[1])
    yaws = probe.expect(2, timeout=5.0)  # the yaw, then the 0.0 at the loss
    assert yaws[1] == 0.0 and yaws[0] != 0.0
    assert diag_values(node)['target_lost'] == 'true'
    assert node.diagnostics_status().message == 'target lost'
    probe.roi(600, 400, 700, 470)        # while lost, a frame without a target gives 0.0 too
    assert probe.expect(3)[2] == 0.0
    assert diag_values(node)['target_lost_events'] == '1'


def test_lost_target_silent_by_default(ros, model_files):
    node, probe = started(ros, model_files['sugeno'], target_timeout=0.05)
    probe.roi(*BOXES[1])
    probe.expect(1)
    assert ros.spin_until(lambda: node.pipeline.lost)
    probe.roi(10, 10, 10, 50)
    assert ros.spin_until(lambda: node.pipeline.counters.messages_in == 2)
    ros.spin_for_idle()
    assert len(probe.yaws) == 1


# ---------------------------------------------------------------- parameters and reload

def test_parameter_changes_apply_and_bad_values_are_refused(ros, model_files):
    node, probe = started(ros, model_files['sugeno'])
    ok = node.set_parameters([Parameter('output_units', value='deg')])
    assert ok[0].successful
    probe.roi(*BOXES[0])
    (yaw,) = probe.expect(1)
    assert yaw == pytest.approx(-offline_yaw_deg(model_files['sugeno'], BOXES[0]), abs=1e-9)
    refused = {
        'selection': 'closest',                 # not a policy
        'output_sign': 'up',
        'min_score': 1.5,                       # outside [0, 1]
        'ema_alpha': 0.0,                       # outside [0.01, 1]
        'detection_type': 'detection2d_array',  # set at startup only (it is roi)
        'input_qos': 'sensor_data',             # set at startup only (it is reliable)
        'publish_stamped': False,               # set at startup only
    }
    for name, value in refused.items():
        (res,) = node.set_parameters([Parameter(name, value=value)])
        assert not res.successful, name
        assert res.reason
    assert node.get_parameter('selection').value == 'highest_score'
    assert 'read-only' in node.set_parameters(
        [Parameter('detection_type', value='detection2d_array')])[0].reason


def test_startup_only_parameters_are_read_only(ros, model_files):
    """What `ros2 param describe` shows: the endpoint-shaping settings are read-only."""
    node, _ = started(ros, model_files['sugeno'])
    for name, setting in live.SETTINGS.items():
        descriptor = node.describe_parameter(name)
        assert descriptor.read_only == setting.startup_only, name
    assert {n for n, s in live.SETTINGS.items() if s.startup_only} >= {
        'detection_type', 'input_qos', 'publish_stamped', 'executor'}


def test_a_parameter_dump_loads_back_without_failures(ros, model_files):
    """`ros2 param dump` then `ros2 param load`: every writable parameter set to its value."""
    from rcl_interfaces.srv import SetParameters
    node, probe = started(ros, model_files['sugeno'], selection='largest_area')
    # ros2 param load refuses read-only parameters (a dump serves them as a params file).
    names = [n for n in node._parameters if not node.describe_parameter(n).read_only]
    client = probe.peer.create_client(SetParameters, '/yaw_node/set_parameters')
    assert ros.spin_until(client.service_is_ready)
    request = SetParameters.Request(
        parameters=[node.get_parameter(name).to_parameter_msg() for name in names])
    future = client.call_async(request)
    assert ros.spin_until(future.done)
    results = future.result().results
    startup_only = sum(s.startup_only for s in live.SETTINGS.values())
    assert len(results) == len(names) > len(live.SETTINGS) - startup_only
    assert [name for name, r in zip(names, results) if not r.successful] == []
    assert node.get_parameter('selection').value == 'largest_area'


def test_model_path_change_reloads_and_a_bad_file_keeps_the_old_model(ros, model_files, tmp_path):
    node, probe = started(ros, model_files['sugeno'])
    (res,) = node.set_parameters([Parameter('model_path', value=str(model_files['sugeno_b']))])
    assert res.successful
    probe.roi(*BOXES[0])
    (yaw,) = probe.expect(1)
    assert yaw == pytest.approx(-math.radians(offline_yaw_deg(model_files['sugeno_b'], BOXES[0])),
                                abs=1e-9)
    bad = tmp_path / 'bad.json'
    bad.write_text('{"format": "fuzzy_yaw_ros/model"}')
    (res,) = node.set_parameters([Parameter('model_path', value=str(bad))])
    assert not res.successful and 'bad.json' in res.reason
    assert node.get_parameter('model_path').value == str(model_files['sugeno_b'])
    # Refused: the parameter and the model in service agree, so no warning stands.
    assert diag_values(node)['last_reload_error'] == ''
    assert node.diagnostics_status().message != 'model reload failed (old model in service)'
    probe.roi(*BOXES[0])
    assert probe.expect(2)[1] == yaw


def test_reload_service_success_and_failure(ros, model_files, tmp_path):
    path = tmp_path / 'live.json'
    path.write_bytes(model_files['sugeno'].read_bytes())
    node, probe = started(ros, path)
    call = probe.reload_model
    path.write_bytes(model_files['mamdani'].read_bytes())
    res = call()
    assert res.success and 'mamdani' in res.message
    assert node.pipeline.model.kind == 'mamdani'
    path.write_text('not json')
    res = call()
    assert not res.success and 'live.json' in res.message and 'not valid JSON' in res.message
    assert node.pipeline.model.kind == 'mamdani'
    assert node.diagnostics_status().message.startswith('model reload failed')
    probe.roi(*BOXES[1])
    (yaw,) = probe.expect(1)
    assert yaw == pytest.approx(-math.radians(offline_yaw_deg(model_files['mamdani'], BOXES[1])),
                                abs=1e-9)


def test_params_file_documents_every_parameter_and_is_applied(model_files, tmp_path):
    shipped = yaml.safe_load((REPO / 'params/yaw_node.yaml').read_text())
    documented = shipped['/**']['ros__parameters']
    assert documented == {name: s.default for name, s in live.SETTINGS.items()}
    override = tmp_path / 'override.yaml'
    override.write_text(yaml.safe_dump({'yaw_node': {'ros__parameters': {
        'model_path': str(model_files['mamdani']), 'detection_type': 'roi',
        'output_units': 'deg', 'image_width': 640, 'image_height': 480}}}))
    harness = RosHarness(args=['--ros-args', '--params-file', str(REPO / 'params/yaw_node.yaml'),
                               '--params-file', str(override)])
    try:
        node = harness.add(yn.YawNode(context=harness.context))
        assert node.get_parameter('output_units').value == 'deg'
        assert node.get_parameter('selection').value == 'highest_score'
        assert node.pipeline.model.kind == 'mamdani'
        assert node.pipeline.image_size() == (640, 480)
    finally:
        harness.close()


def test_the_shipped_params_file_applies_to_a_namespaced_node(model_files, tmp_path):
    """One UAV per namespace: the shipped file's /** key matches /uav1/yaw_node."""
    text = (REPO / 'params/yaw_node.yaml').read_text()
    assert text.count('\n    min_score: 0.0\n') == 1 and text.count("model_path: ''") == 1
    params = tmp_path / 'uav1.yaml'
    params.write_text(text.replace('min_score: 0.0', 'min_score: 0.25').replace(
        "model_path: ''", f"model_path: '{model_files['mamdani']}'"))
    harness = RosHarness(args=['--ros-args', '-r', '__ns:=/uav1', '--params-file', str(params),
                               '-p', 'detection_type:=roi'])
    try:
        node = harness.add(yn.YawNode(context=harness.context))
        assert node.get_fully_qualified_name() == '/uav1/yaw_node'
        assert node.get_parameter('min_score').value == 0.25
        assert node.pipeline.model.kind == 'mamdani'
        assert node.diagnostics_status().name == '/uav1/yaw_node: fuzzy yaw'
    finally:
        harness.close()


def test_bad_parameter_value_at_startup_is_a_startup_error(ros, model_files):
    with pytest.raises(yn.StartupError, match="parameter 'smoothing'"):
        make_node(ros, model_files['sugeno'], smoothing='kalman')
    with pytest.raises(yn.StartupError, match='min_score'):
        make_node(ros, model_files['sugeno'], min_score=2.0)


@pytest.mark.parametrize('content', [None, '{"format": "something else"}'])
def test_startup_with_a_bad_model_exits_with_one_line(tmp_path, content):
    path = tmp_path / 'model.json'
    if content is not None:
        path.write_text(content)
    proc = subprocess.run(
        [sys.executable, '-m', 'fuzzy_yaw_ros.ros.yaw_node', '--ros-args',
         '-p', f'model_path:={path}', '-p', 'detection_type:=roi'],
        env=child_env(), capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('yaw_node: error: ')
    assert 'model.json' in lines[0]
    assert 'Traceback' not in proc.stderr + proc.stdout


def test_diagnostics_are_published(ros, model_files):
    from diagnostic_msgs.msg import DiagnosticArray
    node, probe = started(ros, model_files['sugeno'])
    got = []
    probe.peer.create_subscription(DiagnosticArray, '/diagnostics', got.append, 10)
    assert ros.spin_until(lambda: got, timeout=5.0)
    keys = {kv.key for kv in got[0].status[0].values}
    assert {'model_kind', 'model_path', 'model_provenance', 'input_rate_hz', 'accepted',
            'out_of_training_range_fraction', 'out_of_training_range_fraction_train',
            'latency_p50_us', 'latency_p99_us',
            'target_lost'} <= keys


# ---------------------------------------------------------------- Detection2DArray (default) path

@pytest.fixture
def det_cls(vision_msgs_install):
    from vision_msgs.msg import Detection2DArray
    return Detection2DArray


def test_detection_array_yaw_equals_offline_prediction(ros, model_files, det_cls):
    node, probe = started(ros, model_files['sugeno'], det_cls)
    for box in BOXES:
        probe.det_pub.publish(detection_array([box]))
    for box, yaw in zip(BOXES, probe.expect(len(BOXES))):
        assert yaw == pytest.approx(-math.radians(offline_yaw_deg(model_files['sugeno'], box)),
                                    abs=1e-9)


def test_several_detections_per_frame_follow_the_selection_policy(ros, model_files, det_cls):
    node, probe = started(ros, model_files['sugeno'], det_cls, output_units='deg',
                          output_sign='positive_right')
    boxes = [BOXES[0], BOXES[1], BOXES[2]]
    frame = detection_array(boxes, classes=['ugv', 'ugv', 'person'], scores=[0.6, 0.7, 0.99])
    probe.det_pub.publish(frame)           # highest score of class ugv: box 1
    assert ros.spin_until(lambda: len(probe.yaws) == 1)
    node.set_parameters([Parameter('selection', value='largest_area')])
    probe.det_pub.publish(detection_array([BOXES[0], BOXES[3]], scores=[0.9, 0.5]))  # box 3 larger
    node_boxes = [BOXES[1], BOXES[3]]
    yaws = probe.expect(2)
    for box, yaw in zip(node_boxes, yaws):
        assert yaw == pytest.approx(offline_yaw_deg(model_files['sugeno'], box), abs=1e-9)
    node.set_parameters([Parameter('selection', value='nearest_previous')])
    probe.det_pub.publish(detection_array([BOXES[2], (280, 110, 340, 190)], scores=[0.9, 0.1]))
    yaw = probe.expect(3)[2]                # nearest to box 3's centre despite the lower score
    assert yaw == pytest.approx(offline_yaw_deg(model_files['sugeno'], (280, 110, 340, 190)),
                                abs=1e-9)


def test_detection_frames_without_a_target_are_counted(ros, model_files, det_cls):
    node, probe = started(ros, model_files['sugeno'], det_cls, min_score=0.5)
    probe.det_pub.publish(detection_array([]))
    probe.det_pub.publish(detection_array([BOXES[0]], classes=['person']))
    probe.det_pub.publish(detection_array([BOXES[0]], scores=[0.2]))
    probe.det_pub.publish(detection_array([(float('nan'), 1, 20, 20), (5, 5, 5.0, 30),
                                           (float('inf'), 0, 10, 10)]))
    probe.det_pub.publish(detection_array([(float('nan'), 1, 20, 20), BOXES[2]]))
    yaws = probe.expect(1)
    assert ros.spin_until(lambda: node.pipeline.counters.messages_in == 5)
    ros.spin_for_idle()
    assert len(probe.yaws) == 1 and math.isfinite(yaws[0])
    d = diag_values(node)
    assert d['no_output.no_detections'] == '1'
    assert d['no_output.wrong_class'] == '1'
    assert d['no_output.low_score'] == '1'
    assert d['no_output.all_boxes_invalid'] == '1'
    assert d['rejected_box.non_finite'] == '3'
    assert d['rejected_box.degenerate'] == '1'


# ---------------------------------------------------------------- a fresh pip venv

def test_param_dirs_without_ament_prefix_path(monkeypatch):
    """A pip venv without ROS's setup scripts has no AMENT_PREFIX_PATH at all."""
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    assert live.param_dirs() == [Path(sys.prefix) / 'share/fuzzy_yaw_ros/params', REPO / 'params']
    assert live.default_model_path() == REPO / 'params' / 'sugeno_camera.json'


# The node's executable, as setup.py's entry point and scripts/yaw_node run it.
NODE_EXECUTABLE = [sys.executable, '-c',
                   'import sys; from fuzzy_yaw_ros.entry import yaw_node; sys.exit(yaw_node())']


def run_node_until(args, env, needle, timeout=30.0, then=signal.SIGINT, cmd=NODE_EXECUTABLE):
    """
    Start yaw_node as a child, wait for `needle` in its output, send `then`.

    Return (exit status, whole output).
    """
    proc = subprocess.Popen([*cmd, *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    lines, seen = [], threading.Event()

    def read():
        for line in proc.stdout:
            lines.append(line)
            if needle in line:
                seen.set()
        seen.set()
    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        seen.wait(timeout)
        proc.send_signal(then)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    reader.join(5)
    return proc.returncode, ''.join(lines)


def test_node_starts_with_its_default_model_without_ament_prefix_path():
    env = child_env()
    env.pop('AMENT_PREFIX_PATH', None)
    model = REPO / 'params' / 'sugeno_camera.json'
    status, text = run_node_until(['--ros-args', '-p', 'detection_type:=roi'], env,
                                  f'sugeno model {model}')
    assert f'sugeno model {model}' in text, text
    assert 'Traceback' not in text and status == 0, text


# ---------------------------------------------------------------- the stamped twin

def _quat_mul(a, b):
    """Hamilton product of (x, y, z, w) quaternions: what tf2 does to a QuaternionStamped."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def _subscribe_stamped(ros, probe):
    from geometry_msgs.msg import QuaternionStamped
    stamped = []
    sub = probe.peer.create_subscription(QuaternionStamped, 'yaw_correction_stamped',
                                         stamped.append, 10)
    assert ros.spin_until(lambda: sub.get_publisher_count() > 0)
    return stamped, sub


def test_stamped_twin_is_built_only_while_someone_subscribes(ros, model_files):
    node, probe = started(ros, model_files['sugeno'])
    sent = []
    publish = node._stamped_pub.publish
    node._stamped_pub.publish = lambda msg: sent.append(msg) or publish(msg)
    probe.roi(*BOXES[0])
    assert ros.spin_until(lambda: len(probe.yaws) == 1)
    assert sent == []  # nobody takes yaw_correction_stamped: not built, not published
    stamped, _ = _subscribe_stamped(ros, probe)
    assert ros.spin_until(lambda: node._stamped_pub.get_subscription_count() == 1)
    probe.roi(*BOXES[0])
    assert ros.spin_until(lambda: stamped and len(probe.yaws) == 2)
    assert len(sent) == 1


def test_stamped_twin_is_a_yaw_about_z_of_the_body_frame_with_the_capture_stamp(
        ros, model_files, det_cls):
    """
    The stamp is the detection's; the frame is one whose z is up (stamped_frame_id).

    tf2's transform of a QuaternionStamped (q_out = q_frame * q_in) into odom gives the
    heading to turn to: the body's yaw plus the correction. The old Vector3Stamped, whose
    vector.z sat in the camera's optical frame (z forward), gave a roll there instead.
    """
    from fuzzy_yaw_ros.msgtypes import quaternion_yaw, YAW_STAMPED
    node, probe = started(ros, model_files['sugeno'], det_cls)
    stamped, sub = _subscribe_stamped(ros, probe)
    assert [i.topic_type for i in node.get_publishers_info_by_topic(
        '/yaw_correction_stamped')] == [YAW_STAMPED]
    frame = detection_array([BOXES[1]], stamp=(1234, 5678))
    frame.header.frame_id = 'uav1/camera_optical'
    probe.det_pub.publish(frame)
    (yaw,) = probe.expect(1)
    assert ros.spin_until(lambda: stamped)
    (msg,) = stamped
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1234, 5678)
    assert msg.header.frame_id == 'base_link'
    q = msg.quaternion
    assert (q.x, q.y) == (0.0, 0.0) and q.z ** 2 + q.w ** 2 == pytest.approx(1.0, abs=1e-15)
    assert quaternion_yaw(q.z, q.w) == pytest.approx(yaw, abs=1e-15)
    body_yaw = 2.0                                   # the body's heading in odom
    body = (0.0, 0.0, math.sin(body_yaw / 2), math.cos(body_yaw / 2))
    x, y, z, w = _quat_mul(body, (q.x, q.y, q.z, q.w))
    assert (x, y) == (0.0, 0.0)
    assert quaternion_yaw(z, w) == pytest.approx(body_yaw + yaw, abs=1e-12)


def test_stamped_twin_is_rep103_whatever_the_output_convention(ros, model_files, det_cls):
    node, probe = started(ros, model_files['sugeno'], det_cls, output_units='deg',
                          output_sign='positive_right', stamped_frame_id='uav1/base_link')
    stamped, _ = _subscribe_stamped(ros, probe)
    probe.det_pub.publish(detection_array([BOXES[0]], stamp=(5, 6)))
    (deg_right,) = probe.expect(1)
    assert ros.spin_until(lambda: stamped)
    from fuzzy_yaw_ros.msgtypes import quaternion_yaw
    q = stamped[0].quaternion
    assert quaternion_yaw(q.z, q.w) == pytest.approx(-math.radians(deg_right), abs=1e-12)
    assert stamped[0].header.frame_id == 'uav1/base_link'


def test_stamped_twin_of_a_region_of_interest_and_switching_it_off(ros, model_files):
    from fuzzy_yaw_ros.msgtypes import quaternion_yaw
    node, probe = started(ros, model_files['sugeno'], camera_info=False)
    off = ros.add(yn.YawNode('yaw_node_off', context=ros.context, parameter_overrides=[
        Parameter('model_path', value=str(model_files['sugeno'])),
        Parameter('detection_type', value='roi'), Parameter('publish_stamped', value=False)]))
    assert off.count_publishers('/yaw_correction') == 2  # both nodes publish yaw_correction
    stamped, sub = _subscribe_stamped(ros, probe)
    assert ros.spin_until(lambda: probe.info_pub.get_subscription_count() == 2)
    probe.camera_info()
    assert ros.spin_until(lambda: node.pipeline.image_size() == (W, H))
    assert sub.get_publisher_count() == 1                # only the node with publish_stamped
    before = node.get_clock().now().nanoseconds
    probe.roi(*BOXES[0])
    assert ros.spin_until(lambda: stamped and len(probe.yaws) == 2)
    (msg,) = stamped
    assert msg.header.frame_id == 'base_link'
    q = msg.quaternion
    assert quaternion_yaw(q.z, q.w) == pytest.approx(probe.yaws[0], abs=1e-15)
    assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec >= before


def test_the_std_of_each_yaw_is_published_beside_it_when_the_model_has_an_interval(
        ros, model_files):
    """yaw_correction_std: one per tracked frame, the model's interval / 1.645, output units."""
    from fuzzy_yaw_ros.core.uncertainty import std_from_half_width
    from std_msgs.msg import Float64
    shipped = REPO / 'params' / 'sugeno.json'
    node, probe = started(ros, shipped)
    stds = []
    sub = probe.peer.create_subscription(Float64, 'yaw_correction_std',
                                         lambda m: stds.append(m.data), 10)
    assert ros.spin_until(lambda: sub.get_publisher_count() > 0)
    interval = load_model(shipped).interval_
    for box in BOXES[:3]:
        probe.roi(*box)
    probe.expect(3)
    assert ros.spin_until(lambda: len(stds) == 3)
    for (x1, y1, x2, y2), std in zip(BOXES, stds):
        w, h = x2 - x1, y2 - y1
        half = interval.half_width_one((x1 + x2) / 2 / W, w * h / (W * H), h / w)
        assert std == pytest.approx(math.radians(std_from_half_width(half)), rel=1e-12)
    assert len(set(stds)) == 3 and min(stds) > 0
    assert diag_values(node)['yaw_std'] == f'{stds[-1]:.6g}'
    result = node.set_parameters([Parameter('model_path', value=str(model_files['sugeno']))])
    assert result[0].successful                  # no interval in this file: no std
    probe.roi(*BOXES[0])
    probe.expect(4)
    ros.spin_for_idle()
    assert len(stds) == 3 and node.pipeline.last_std is None


def test_diagnostics_carry_provenance_as_compact_json(ros, model_files):
    import json
    node, probe = started(ros, model_files['sugeno'])
    text = diag_values(node)['model_provenance']
    assert ' ' not in text.replace('synthetic test set', '')
    assert json.loads(text) == json.loads(json.dumps(node.pipeline.model.provenance))
    assert json.loads(text)['source'] == 'synthetic test set'


@pytest.mark.parametrize('needle', ['| rclpy', ' fuzzy_yaw_ros.live', 'model /'])
def test_ctrl_c_while_starting_is_no_traceback(needle):
    """
    Ctrl-C inside rclpy's import, inside ours, or just after the model is loaded.

    In each case (the last while rclpy makes its executor) the node ends quietly. `-X
    importtime` reports each import as it completes, which tells the test where the start-up has
    got to.
    """
    env = child_env()
    status, text = run_node_until(['--ros-args', '-p', 'detection_type:=roi'], env, needle,
                                  cmd=[sys.executable, '-X', 'importtime', *NODE_EXECUTABLE[1:]])
    assert needle in text, text
    assert 'Traceback' not in text and 'KeyboardInterrupt' not in text, text
    assert status == 0, text


def test_detection2d_array_without_vision_msgs_says_how_to_get_it(ros, model_files,
                                                                  monkeypatch):
    monkeypatch.setitem(sys.modules, 'vision_msgs.msg', None)  # as in a bare pip venv
    with pytest.raises(yn.StartupError) as exc:
        make_node(ros, model_files['sugeno'], detection_type='detection2d_array')
    text = str(exc.value)
    for words in ('needs the vision_msgs package', 'ros-jazzy-vision-msgs', 'colcon workspace',
                  'source .cache/vision_msgs/env.sh', 'detection_type:=roi'):
        assert words in text


class _Logger:
    """Stands in for the node's logger: records (level, text)."""

    def __init__(self):
        self.lines = []

    def __getattr__(self, level):
        return lambda text, **kwargs: self.lines.append((level, text))


def test_a_camera_model_without_camera_info_asks_for_k_not_an_image_size(ros, model_files):
    node, probe = started(ros, REPO / 'params/sugeno_camera.json', camera_info=False)
    logger = _Logger()
    node.get_logger = lambda: logger
    probe.roi(*BOXES[0])
    assert ros.spin_until(lambda: node.pipeline.counters.messages_in == 1)
    (text,) = [t for level, t in logger.lines if level == 'warning']
    assert 'calibrated' in text and '(K, D)' in text and 'image_width' not in text


def test_a_detection_publisher_leaving_is_info_not_a_warning(ros, model_files):
    from types import SimpleNamespace
    node, _ = started(ros, model_files['sugeno'])
    logger = _Logger()
    node.get_logger = lambda: logger
    node._on_publishers_changed(SimpleNamespace(current_count_change=-1, current_count=0))
    assert [level for level, _ in logger.lines] == ['info']
    assert 'no detection publisher left' in logger.lines[0][1]


def test_a_coco_detectors_car_is_a_target_by_default_and_other_classes_are_said_once(
        ros, model_files, det_cls):
    """target_class_id defaults to ugv,car,truck; frames of only other classes warn per class."""
    node, probe = started(ros, model_files['sugeno'], det_cls)
    logger = _Logger()
    node.get_logger = lambda: logger
    probe.det_pub.publish(detection_array([BOXES[1]], classes=['car']))
    (yaw,) = probe.expect(1)
    assert yaw == pytest.approx(-math.radians(offline_yaw_deg(model_files['sugeno'], BOXES[1])),
                                abs=1e-9)
    for _ in range(3):
        probe.det_pub.publish(detection_array([BOXES[0]], classes=['person']))
    assert ros.spin_until(lambda: node.pipeline.counters.messages_in == 4)
    warned = [t for level, t in logger.lines if level == 'warning']
    assert len(warned) == 1 and "class 'person' are not the target" in warned[0]
    assert "target_class_id:='ugv,car,truck,person'" in warned[0]
    assert diag_values(node)['no_output.wrong_class'] == '3'


def test_several_target_classes_and_any_class():
    from fuzzy_yaw_ros.core.selection import select_target
    cands = [('person', 0.9, (0, 0, 1, 1)), ('truck', 0.5, (0, 0, 2, 2)),
             ('car', 0.7, (0, 0, 3, 3))]
    assert select_target(cands, 'ugv,car,truck') == (2, None)
    assert select_target(cands, 'truck , ugv', policy='largest_area') == (1, None)
    assert select_target(cands, '') == (0, None)
    assert select_target(cands, 'ugv') == (None, 'wrong_class')


def test_a_box_partly_outside_the_image_is_clipped_and_counted_one_mostly_outside_dropped(
        ros, model_files):
    """At the image edge, where a turn is most needed, output goes on (clipped_boxes)."""
    from fuzzy_yaw_ros.live.candidates import clip_box
    assert clip_box((600, 100, 680, 160), W, H) == (600, 100, W, 160)     # half inside
    assert clip_box((620, 100, 700, 160), W, H) is None                 # a quarter inside
    assert clip_box((-30, -10, 70, 90), W, H) == (0, 0, 70, 90)
    node, probe = started(ros, model_files['sugeno'])
    probe.roi(580, 200, 660, 260)        # 20 of 80 px beyond the right edge: clipped
    probe.roi(620, 200, 700, 260)        # 60 of 80 px beyond: dropped
    (yaw,) = probe.expect(1)
    assert yaw == pytest.approx(-math.radians(offline_yaw_deg(model_files['sugeno'],
                                                              (580, 200, W, 260))), abs=1e-9)
    assert ros.spin_until(lambda: node.pipeline.counters.messages_in == 2)
    d = diag_values(node)
    assert d['clipped_boxes'] == '1' and d['rejected_box.outside_image'] == '1'
