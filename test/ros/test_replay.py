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

"""`fuzzy-yaw replay` on a small simulated recording: live node vs offline model."""

import os
import re
import shutil
import subprocess
import sys

from fuzzy_yaw_ros import cli
from fuzzy_yaw_ros.core import load_model
import pytest
from ros_fixtures import child_env, REPO, resume_first, stall


@pytest.fixture(scope='module')
def small_bag(tmp_path_factory):
    """Return a 4 s simulated arena recording and a Sugeno model fitted on it."""
    base = tmp_path_factory.mktemp('replay')
    bag = base / 'sim'
    assert cli.main(['simulate', '--out', str(bag), '--seconds', '4', '--seed', '3']) == 0
    model = base / 'sugeno.json'
    assert cli.main(['fit', str(bag), '--model', 'sugeno', '--out', str(model)]) == 0
    return bag, model


def _numbers(text):
    out = re.search(r'messages out: (\d+) yaw_correction_stamped \(expected (\d+)', text)
    diff = re.search(r'live vs offline: max \|difference\| (\S+) deg over (\d+)', text)
    assert out and diff, text
    return int(out[1]), int(out[2]), float(diff[1]), int(diff[2])


def test_replay_child_node_with_recorded_detection_arrays(small_bag, vision_msgs_install,
                                                          tmp_path):
    bag, model = small_bag
    yaws = tmp_path / 'yaws.csv'
    proc = subprocess.run([sys.executable, '-m', 'fuzzy_yaw_ros.cli', 'replay', str(bag),
                           '--model', str(model), '--yaws', str(yaws)],
                          env=child_env(vision_msgs=vision_msgs_install), capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    assert 'Detection2DArray (raw, as recorded)' in text and 'RegionOfInterest' not in text
    got, expected, diff, n = _numbers(text)
    assert got == expected == n > 50
    assert diff <= 1e-9
    assert 'metrics vs motion capture, live' in text
    rows = yaws.read_text().splitlines()
    assert rows[0].startswith('stamp,') and len(rows) == n + 1


def test_replay_in_process_as_region_of_interest(small_bag, capsys):
    bag, model = small_bag
    assert cli.main(['replay', str(bag), '--model', str(model), '--roi', '--in-process']) == 0
    text = capsys.readouterr().out
    assert text.splitlines()[0] == (
        "note: sending each frame's target box as sensor_msgs/msg/RegionOfInterest "
        '(integer pixels) because --roi was given')
    # The node's out-of-range share beside the training set's own (what is normal).
    share = re.search(r'out of training range (\d+) \((\d+\.\d)% of accepted; the training '
                      r'set itself: (\d+\.\d)%\)', text)
    accepted = re.search(r'accepted (\d+),', text)
    assert share and accepted, text
    assert share[2] == f'{int(share[1]) / int(accepted[1]):.1%}'[:-1]
    assert share[3] == f'{load_model(model).train_out_of_range_fraction_:.1%}'[:-1]
    got, expected, diff, n = _numbers(text)
    assert got == expected == n > 50
    assert diff <= 1e-9


def test_replay_of_a_node_stalled_at_the_end_reports_its_final_counts(small_bag, capsys,
                                                                      monkeypatch):
    # The node process is stopped for 5 s once every answer has come (a loaded machine): the
    # replay waits for the diagnostics that count every frame it sent (before: 3 s, and the
    # report then gave an older message's counts or none).
    from fuzzy_yaw_ros.ros import replay
    handles, stalls, send_all, start_node = [], [], replay._send_all, replay.start_node

    def started(*args, **kwargs):
        handles.append(start_node(*args, **kwargs))
        return handles[-1]

    def stalled(*args, **kwargs):
        sent = send_all(*args, **kwargs)
        stall(handles[0][1].pid, 5.0, stalls)
        return sent
    monkeypatch.setattr(replay, 'start_node', started)
    monkeypatch.setattr(replay, '_send_all', stalled)
    monkeypatch.setattr(replay, 'stop_node', resume_first(replay.stop_node, stalls))
    bag, model = small_bag
    assert cli.main(['replay', str(bag), '--model', str(model), '--roi']) == 0
    text = capsys.readouterr().out
    got, expected, diff, n = _numbers(text)
    assert got == expected == n > 50
    assert f'node: received {n},' in text


def test_replay_without_vision_msgs_says_so_first_and_how_to_get_it(small_bag):
    """The pip venv has no vision_msgs: the first line says what goes out instead, and why."""
    bag, model = small_bag
    code = ("import sys; sys.modules['vision_msgs'] = sys.modules['vision_msgs.msg'] = None; "
            'from fuzzy_yaw_ros import cli; sys.exit(cli.main(sys.argv[1:]))')
    proc = subprocess.run([sys.executable, '-u', '-c', code, 'replay', str(bag),
                           '--model', str(model), '--in-process'],
                          env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout
    lines = proc.stdout.splitlines()
    assert lines[0].startswith('note: vision_msgs is not importable here, so replay sends each '
                               "frame's target box as sensor_msgs/msg/RegionOfInterest"), lines
    for words in ('instead of the recorded vision_msgs/msg/Detection2DArray',
                  'to send Detection2DArray:', 'ros-jazzy-vision-msgs', 'ROS apt repository',
                  'build vision_msgs in a colcon workspace', 'source its setup.bash',
                  'not on the Python package index', 'source .cache/vision_msgs/env.sh'):
        assert words in lines[0]
    assert sum('RegionOfInterest' in line for line in lines if line.startswith('note:')) == 1
    got, expected, diff, n = _numbers(proc.stdout)
    assert 'RegionOfInterest (target box)' in proc.stdout and got == expected == n > 50
    assert diff <= 1e-9


def test_replay_salvage_sends_the_readable_part_of_a_truncated_recording(small_bag, tmp_path,
                                                                         capsys):
    """--salvage means what it means for extract: the frames before the damage go out."""
    bag, model = small_bag
    cut = tmp_path / 'cut'
    shutil.copytree(bag, cut)
    (storage,) = cut.glob('*.mcap')
    storage.write_bytes(storage.read_bytes()[:int(storage.stat().st_size * 0.6)])
    args = ['--model', str(model), '--roi', '--in-process']
    assert cli.main(['replay', str(cut), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'damaged recording (corrupt or truncated)' in err[0], err
    assert cli.main(['replay', str(bag), *args]) == 0
    whole = _numbers(capsys.readouterr().out)[3]
    assert cli.main(['replay', str(cut), *args, '--salvage']) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[1].startswith(f'note: --salvage: {cut}: damaged recording'), lines[:3]
    got, expected, diff, n = _numbers(out)
    assert got == expected == n and 10 < n < whole and diff <= 1e-9
    assert f'metrics vs motion capture, live ({n} labelled outputs)' in out


def test_replay_skips_an_undecodable_detection_only_with_salvage(model_files, tmp_path, capsys):
    import bagkit
    msgs = bagkit.scene(seconds=1.0)
    msgs.append(('/detections', bagkit.T0 + 500_000_001, b'\x00\x01\x00\x00\x05',
                 bagkit.DETECTIONS))
    msgs.sort(key=lambda m: m[1])
    bag = bagkit.write_bag(tmp_path / 'undecodable', msgs)
    args = ['replay', str(bag), '--model', str(model_files['sugeno']), '--roi', '--in-process']
    assert cli.main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('fuzzy-yaw replay: error: /detections: the '
                                               'message at log time 1700000000500000001 ns '
                                               'cannot be decoded'), err
    assert err[0].endswith('(use --salvage to skip it)')
    assert cli.main(args + ['--salvage']) == 0
    out = capsys.readouterr().out
    assert ('note: --salvage: 1 message(s) on /detections could not be decoded and were not '
            'sent') in out.splitlines()
    got, expected, _, n = _numbers(out)
    assert got == expected == n == 29          # the scene's 29 frames, the bad one not sent


def test_replay_bad_model_is_one_line(small_bag, tmp_path, capsys):
    bag, _ = small_bag
    assert cli.main(['replay', str(bag), '--model', str(tmp_path / 'none.json')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('fuzzy-yaw replay: error:')
    assert 'none.json' in err[0]


def test_replay_predicts_the_node_on_out_of_order_stamps_and_a_zero_camera_info(
        small_bag, vision_msgs_install, tmp_path):
    """
    A recording with one detection stamped before its predecessor and a CameraInfo of size 0.

    The node drops the first and ignores the second, and replay expects exactly that.
    """
    from bagkit import camera_info, detection_array, NS, T0, write_bag
    _, model = small_bag
    period = NS // 30
    msgs = [('/camera/camera_info', T0, camera_info(T0))]
    for i in range(1, 41):
        stamp = T0 + (i - 1 if i == 12 else i) * period - (period // 2 if i == 12 else 0)
        box = ('ugv', 0.9, 100.0 + 10 * i, 240.0, 80.0, 60.0)
        msgs.append(('/detections', T0 + i * period + 1, detection_array(stamp, [box])))
        if i == 20:
            msgs.append(('/camera/camera_info', T0 + i * period + 2,
                         camera_info(T0, width=0, height=0)))
    bag = write_bag(tmp_path / 'faulty', msgs)
    proc = subprocess.run([sys.executable, '-m', 'fuzzy_yaw_ros.cli', 'replay', str(bag),
                           '--model', str(model)],
                          env=child_env(vision_msgs=vision_msgs_install), capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    got, expected, diff, n = _numbers(proc.stdout)
    assert got == expected == n == 39
    assert diff <= 1e-9


def test_replay_without_model_uses_the_shipped_one_without_ament_prefix_path(
        small_bag, monkeypatch, capsys):
    bag, _ = small_bag
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    assert cli.main(['replay', str(bag), '--roi', '--in-process']) == 0
    text = capsys.readouterr().out
    assert 'sugeno model ' in text and str(REPO / 'params' / 'sugeno_camera.json') in text
    got, expected, _, n = _numbers(text)
    assert got == expected == n > 50


def yolo_bag(path, frames=40):
    """
    Return an MCAP recording of yolo_ros output.

    Yolo_msgs DetectionArray (its definition stored in the bag, from test/yolo_msgs_compat) and
    CameraInfo, one ugv and one person a frame.
    """
    from bagkit import camera_info, header, NS, quat_yaw, T0
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import StoragePlugin
    from rosbags.typesys import get_types_from_msg, get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    for msg in sorted((REPO / 'test/yolo_msgs_compat/msg').glob('*.msg')):
        store.register(get_types_from_msg(msg.read_text(), f'yolo_msgs/msg/{msg.stem}'))
    T = store.types
    point = T['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=0.0)

    def detection(name, score, cx, cy, sx, sy):
        empty3d = T['yolo_msgs/msg/KeyPoint3DArray'](data=[], frame_id='')
        return T['yolo_msgs/msg/Detection'](
            class_id=0, class_name=name, score=score, id='',
            bbox=T['yolo_msgs/msg/BoundingBox2D'](
                center=T['yolo_msgs/msg/Pose2D'](
                    position=T['yolo_msgs/msg/Point2D'](x=cx, y=cy), theta=0.0),
                size=T['yolo_msgs/msg/Vector2'](x=sx, y=sy)),
            bbox3d=T['yolo_msgs/msg/BoundingBox3D'](
                center=T['geometry_msgs/msg/Pose'](position=point, orientation=quat_yaw(0.0)),
                size=T['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=0.0), frame_id=''),
            mask=T['yolo_msgs/msg/Mask'](height=0, width=0, data=[]),
            keypoints=T['yolo_msgs/msg/KeyPoint2DArray'](data=[]), keypoints3d=empty3d)

    period = NS // 30
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        info = writer.add_connection('/camera/camera_info', 'sensor_msgs/msg/CameraInfo',
                                     typestore=store)
        dets = writer.add_connection('/detections', 'yolo_msgs/msg/DetectionArray',
                                     typestore=store)
        writer.write(info, T0, store.serialize_cdr(camera_info(T0), 'sensor_msgs/msg/CameraInfo'))
        for i in range(1, frames + 1):
            msg = T['yolo_msgs/msg/DetectionArray'](
                header=header(T0 + i * period, 'camera'),
                detections=[detection('person', 0.95, 500.0, 200.0, 40.0, 90.0),
                            detection('ugv', 0.8, 120.0 + 9 * i, 260.0, 70.0, 50.0)])
            writer.write(dets, T0 + i * period + 1,
                         store.serialize_cdr(msg, 'yolo_msgs/msg/DetectionArray'))
    return path


def test_replay_of_a_yolo_ros_recording_runs_the_node_in_yolo_mode(
        model_files, yolo_msgs_install, tmp_path, capsys):
    bag = yolo_bag(tmp_path / 'yolo')
    assert cli.main(['replay', str(bag), '--model', str(model_files['sugeno']),
                     '--in-process']) == 0
    text = capsys.readouterr().out
    assert '40 DetectionArray (raw, as recorded)' in text and 'note: sending' not in text
    got, expected, diff, n = _numbers(text)
    assert got == expected == n == 40      # the ugv of every frame, never the person
    assert diff <= 1e-9


def test_replay_of_another_camera_warns_once_for_a_paper_model(small_bag, tmp_path, capsys):
    _, model = small_bag                   # fitted on the simulator's default 60 deg lens
    wide = tmp_path / 'wide'
    assert cli.main(['simulate', '--out', str(wide), '--seconds', '3', '--seed', '4',
                     '--hfov-deg', '100', '--distortion', '-0.2', '0.04', '0', '0', '0']) == 0
    capsys.readouterr()
    assert cli.main(['replay', str(wide), '--model', str(model), '--roi', '--in-process']) == 0
    err = capsys.readouterr().err
    assert err.count('warning: this paper-feature model') == 1 and 'D=[-0.2, 0.04' in err


def test_replay_of_a_paper_label_model_honours_its_sign(small_bag, tmp_path, capsys):
    """
    Check that replay and the node honour a positive-left model.

    The node turns it around, replay compares it with the offline model and with
    labels made as the model's were: all in model space, all agreeing.
    """
    bag, _ = small_bag
    paper = tmp_path / 'paper.json'
    assert cli.main(['fit', str(bag), '--model', 'sugeno', '--label-mode', 'paper',
                     '--out', str(paper)]) == 0
    capsys.readouterr()
    assert cli.main(['replay', str(bag), '--model', str(paper), '--roi', '--in-process']) == 0
    text = capsys.readouterr().out
    got, expected, diff, n = _numbers(text)
    assert got == expected == n > 50 and diff <= 1e-9
    mae = re.search(r'metrics vs motion capture, live \(\d+ labelled outputs\): n=\d+\s+MAE (\S+)',
                    text)
    assert mae and float(mae[1]) < 1.0, text  # the wrong sign would be tens of degrees off


def test_replay_with_prediction_joins_the_outputs_to_frames_by_capture_stamp(
        small_bag, vision_msgs_install, capsys):
    # The predicting node stamps its outputs with the publish time: only the join through
    # yaw_correction_capture_stamp finds their frames (by header stamp alone: none matches).
    bag, model = small_bag
    assert cli.main(['replay', str(bag), '--model', str(model), '--in-process',
                     '--prediction']) == 0
    text = capsys.readouterr().out
    assert 'joined through yaw_correction_capture_stamp)' in text
    assert 'note: --prediction: live values are for their publish time' in text
    got, expected, diff, n = _numbers(text)
    assert got == expected == n > 50
    assert diff > 1e-6                      # predicted for the publish time, not the capture


def test_capture_stamp_join_takes_either_topic_first():
    from fuzzy_yaw_ros.ros.replay_io import CaptureStampJoin, OutputMatcher
    m = OutputMatcher([10, 20, 30])
    join = CaptureStampJoin(m)
    assert join.output(1010, 1.0) is None and join.reference(1010, 10) == 0   # output first
    assert join.reference(1020, 20) is None and join.output(1020, 2.0) == 1   # reference first
    assert join.reference(1099, 99) is None and join.output(1099, 9.0) is None  # no such frame
    assert join.output(1030, 3.0) is None                # its capture stamp never comes
    join.finish()
    assert m.values == {0: 1.0, 1: 2.0} and m.missing() == [2]
    assert m.unexpected == [99, 1030]


def test_outputs_are_matched_to_frames_by_stamp_not_by_order():
    from fuzzy_yaw_ros.ros.replay_io import OutputMatcher
    m = OutputMatcher([10, 20, 20, 30, 40])
    assert m.add(30, 3.0) == 3 and m.add(10, 1.0) == 0   # out of order: still its own frame
    assert m.add(20, 2.0) == 1 and m.add(20, 2.5) == 2   # equal stamps: in sending order
    assert m.add(20, 9.0) is None and m.add(99, 9.0) is None
    assert m.values == {3: 3.0, 0: 1.0, 1: 2.0, 2: 2.5}
    assert m.missing() == [4] and m.unexpected == [20, 99]


def test_region_of_interest_outputs_are_matched_by_time_of_arrival():
    from fuzzy_yaw_ros.ros.replay_io import ArrivalMatcher
    m = ArrivalMatcher(3)
    for k, t in ((0, 100), (None, 200), (1, 300), (2, 400)):
        m.sent(k, t)
    assert m.add(50, 0.0) is None               # before anything was sent
    assert m.add(150, 1.0) == 0 and m.add(160, 1.0) is None   # one answer per frame
    assert m.add(250, 2.0) is None              # after a message that expects no answer
    assert m.add(450, 3.0) == 2
    assert m.missing() == [1] and m.unexpected == [50, 160, 250]


def test_stamped_output_value_is_read_from_the_node_type():
    from fuzzy_yaw_ros.msgtypes import yaw_quaternion
    from fuzzy_yaw_ros.ros import replay_io
    cls, value = replay_io.stamped_output()
    msg = cls()
    for yaw in (-0.25, 0.0, 1e-9, 3.0):
        msg.quaternion.z, msg.quaternion.w = yaw_quaternion(yaw)
        assert value(msg) == pytest.approx(yaw, abs=1e-15)


def _faulty_node(monkeypatch, hold=5, drop=9):
    """Make the in-process node send frame `hold`'s output after the next one, drop `drop`'s."""
    from fuzzy_yaw_ros.ros import yaw_node
    publish = yaw_node.YawWiring._publish
    state = {'n': 0, 'held': None}

    def faulty(self, value, header):
        n = state['n']
        state['n'] += 1
        if n == hold:
            state['held'] = (value, None if header is None else _copy_header(header))
            return
        if n != drop:
            publish(self, value, header)
        if state['held'] is not None:
            publish(self, *state['held'])
            state['held'] = None
    monkeypatch.setattr(yaw_node.YawWiring, '_publish', faulty)
    monkeypatch.setattr('fuzzy_yaw_ros.ros.replay.LOST_S', 0.3)
    monkeypatch.setattr('fuzzy_yaw_ros.ros.replay.DRAIN_TIMEOUT_S', 0.5)


def _copy_header(header):
    from std_msgs.msg import Header
    return Header(stamp=header.stamp, frame_id=header.frame_id)


def test_replay_names_a_lost_output_and_fails_and_matches_the_rest_by_stamp(
        small_bag, vision_msgs_install, tmp_path, capsys, monkeypatch):
    """An output late by one frame is still its own frame's; a lost one is named, exit 2."""
    bag, model = small_bag
    _faulty_node(monkeypatch)
    yaws = tmp_path / 'yaws.csv'
    code = cli.main(['replay', str(bag), '--model', str(model), '--in-process',
                     '--yaws', str(yaws)])
    out, err = capsys.readouterr()
    assert code == 2, out + err
    assert 'Detection2DArray (raw, as recorded)' in out
    got, expected, diff, n = _numbers(out)
    assert got == n == expected - 1 and diff <= 1e-9   # the late one matched its own frame
    lost = [line for line in out.splitlines() if 'never arrived' in line]
    rows = yaws.read_text().splitlines()[1:]
    missing = [r for r in rows if r.split(',')[5] == '']
    assert len(rows) == expected and len(missing) == 1
    assert lost == [f'warning: 1 of {expected} expected yaw outputs never arrived: the frames '
                    f'stamped {float(missing[0].split(",")[0]):.9f} s; compared and measured: '
                    'the matched frames only']
    assert f'metrics vs motion capture, live ({n} labelled outputs)' in out
    assert err.strip().splitlines() == [
        f'fuzzy-yaw replay: error: 1 of {expected} yaw outputs lost; the numbers above are of the '
        f'{n} matched frames']


def test_replay_of_region_of_interest_names_a_lost_output(small_bag, capsys, monkeypatch):
    bag, model = small_bag
    _faulty_node(monkeypatch, hold=None)   # (the node stamps these when it publishes)
    code = cli.main(['replay', str(bag), '--model', str(model), '--roi', '--in-process'])
    out, err = capsys.readouterr()
    assert code == 2, out + err
    got, expected, diff, n = _numbers(out)
    assert got == n == expected - 1 and diff <= 1e-9
    assert 'matched to them by time of arrival' in out
    assert f'1 of {expected} expected yaw outputs never arrived' in out
    assert err.count('\n') == 1 and f'1 of {expected} yaw outputs lost' in err


def _recorded_count(bag, topic):
    """Return how many messages of `topic` the recording's metadata.yaml counts."""
    import yaml
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    return next(t['message_count'] for t in info['topics_with_message_count']
                if t['topic_metadata']['name'] == topic)


def test_replay_of_a_camera_model_sends_the_mount_and_the_motion_capture_attitude(
        tmp_path, vision_msgs_install, tf2_msgs_install):
    """
    The recording's /tf_static and the UAV's poses (as odom) reach the node.

    Its yaws equal the core batch prediction on the platform features extract gives
    (attitude, lever arm), not the pitch-only one.
    """
    from ros_fixtures import vision_msgs_build
    bag, model = tmp_path / 'sim', tmp_path / 'camera.json'
    assert cli.main(['simulate', '--out', str(bag), '--seconds', '6', '--seed', '3',
                     '--attitude-wander-deg', '4', '--camera-offset', '0.25', '0', '-0.05']) == 0
    assert cli.main(['fit', str(bag), '--model', 'sugeno', '--features', 'camera',
                     '--out', str(model)]) == 0
    env = child_env(vision_msgs=vision_msgs_install)
    if tf2_msgs_install is not None:
        env.update(vision_msgs_build.runtime_env(tf2_msgs_install, base=env))
    yaws = tmp_path / 'yaws.csv'
    proc = subprocess.run([sys.executable, '-m', 'fuzzy_yaw_ros.cli', 'replay', str(bag),
                           '--model', str(model), '--yaws', str(yaws)], env=env,
                          capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    poses = re.search(r"(\d+) Odometry \(the UAV's motion capture\), 1 TFMessage\)", text)
    assert poses, text
    assert int(poses[1]) == _recorded_count(bag, '/vicon/uav/uav') > 100   # each sent once
    assert f'node: took {poses[1]} of {poses[1]} poses (Odometry)' in text, text
    got, expected, diff, n = _numbers(text)
    assert got == expected == n > 50 and diff <= 1e-9, text
    _assert_platform_yaws(yaws, bag, model)


def test_a_foreign_tf_static_on_the_domain_does_not_reach_the_replays_node(
        tmp_path, ros, vision_msgs_install, tf2_msgs_install):
    """
    Replay's node reads the mount its sender sends, whatever else is on the domain.

    A robot's static broadcaster, or a replay not yet collected in this process, latches
    another mount on /tf_static: the node would level frames with whichever came last.
    Here one is re-sent every 20 ms through the whole replay, at the recording's rate so
    that it arrives while the frames go out (pitch 45 deg, not the recording's 25): the
    answers still equal the plan's (without the remap, 6.5 deg off).
    """
    import threading
    from ros_fixtures import vision_msgs_build
    from test_node_mount import _tf_message, mount_transforms
    from fuzzy_yaw_ros.data.sim_bag import CAMERA_FRAME
    from fuzzy_yaw_ros.ros.mount_io import TF_STATIC_QOS
    from tf2_msgs.msg import TFMessage
    bag, model = tmp_path / 'sim', tmp_path / 'camera.json'
    assert cli.main(['simulate', '--out', str(bag), '--seconds', '6', '--seed', '3',
                     '--attitude-wander-deg', '4']) == 0
    assert cli.main(['fit', str(bag), '--model', 'sugeno', '--features', 'camera',
                     '--out', str(model)]) == 0
    pub = ros.node('robot_static_broadcaster').create_publisher(TFMessage, '/tf_static',
                                                                TF_STATIC_QOS)
    foreign = _tf_message(mount_transforms(45.0, optical=CAMERA_FRAME))
    done = threading.Event()

    def broadcast():
        while not done.wait(0.02):
            pub.publish(foreign)
    sender = threading.Thread(target=broadcast, daemon=True)
    env = child_env(vision_msgs=vision_msgs_install)
    if tf2_msgs_install is not None:
        env.update(vision_msgs_build.runtime_env(tf2_msgs_install, base=env))
    sender.start()
    try:
        proc = subprocess.run([sys.executable, '-m', 'fuzzy_yaw_ros.cli', 'replay', str(bag),
                               '--model', str(model), '--rate', '1'], env=env,
                              capture_output=True, text=True, timeout=180)
    finally:
        done.set()
        sender.join()
    assert proc.returncode == 0, proc.stdout + proc.stderr
    got, expected, diff, n = _numbers(proc.stdout)
    assert '1 TFMessage' in proc.stdout and got == expected == n > 50, proc.stdout
    assert diff <= 1e-9, proc.stdout


def test_an_in_process_replay_leaves_no_node_on_the_domain(small_bag, ros, capsys):
    """
    When replay returns, its sender is gone from the graph: not left to the garbage collector.

    (Collection is off while the graph is read: the sender's callbacks hold it in a cycle,
    which lived on, latched /tf_static and all, until a collection happened to run.)
    """
    import gc
    import time
    bag, model = small_bag
    probe = ros.node('graph_probe')
    gc.disable()
    try:
        assert cli.main(['replay', str(bag), '--model', str(model), '--roi',
                         '--in-process']) == 0
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline:
            ros.executor.spin_once(timeout_sec=0.1)
        names = [name for name, _ in probe.get_node_names_and_namespaces()]
    finally:
        gc.enable()
    assert 'fuzzy_yaw_replay' not in names, names
    capsys.readouterr()


def _assert_platform_yaws(yaws, bag, model):
    """Assert that the node's yaws are the platform prediction (attitude, lever arm)."""
    import csv
    import numpy as np
    rows = list(csv.DictReader(yaws.open()))
    live = np.array([float(r['yaw_live_deg']) for r in rows])
    from fuzzy_yaw_ros.data.recording import extract_samples
    samples, _ = extract_samples([bag], progress=False)
    m = load_model(model)
    idx = [int(np.argmin(np.abs(samples.stamp - float(r['stamp'])))) for r in rows]
    cam = samples.cameras[0]
    from fuzzy_yaw_ros.core.camera import camera_features
    from fuzzy_yaw_ros.core.conventions import TO_RIGHT
    sign = TO_RIGHT[m.label_mode]

    def predicted(platform):
        return sign * m.predict(camera_features(samples.boxes[idx], cam, platform),
                                own_camera=True)
    no_lever_arm = samples.platform[idx].copy()
    no_lever_arm[:, 2:5] = np.nan     # the attitude without the mount's offset
    assert np.abs(live - predicted(samples.platform[idx])).max() < 1e-9
    assert np.abs(live - predicted(None)).max() > 0.05
    assert np.abs(live - predicted(no_lever_arm)).max() > 0.05


def test_replay_of_a_camera_model_as_region_of_interest_says_the_poses_are_not_sent(
        tmp_path, capsys):
    """A box without a stamp cannot be matched to the UAV's poses: a note says what it costs."""
    bag, model = tmp_path / 'sim', tmp_path / 'camera.json'
    assert cli.main(['simulate', '--out', str(bag), '--seconds', '3', '--seed', '3',
                     '--attitude-wander-deg', '4']) == 0
    assert cli.main(['fit', str(bag), '--model', 'sugeno', '--features', 'camera',
                     '--out', str(model)]) == 0
    capsys.readouterr()
    assert cli.main(['replay', str(bag), '--model', str(model), '--roi', '--in-process']) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1] == ("note: a RegionOfInterest has no stamp to find the UAV's motion capture "
                        'at: its poses are not sent, and the camera model answers without the '
                        "airframe's attitude and height (live and offline alike; evaluate, on "
                        'the recording, has them)'), lines[:3]
    assert not any('Odometry' in line for line in lines)
    got, expected, diff, n = _numbers('\n'.join(lines))
    assert got == expected == n > 50 and diff <= 1e-9


def test_replay_of_a_camera_model_without_tf2_msgs_gives_the_mount_as_parameters(
        tmp_path, vision_msgs_install):
    """
    Without tf2_msgs /tf_static is not sent: the node gets the mount as its parameters.

    A note says so; the odom attitude still goes, and the node's yaws are the platform
    prediction with the mount's offset (the lever arm), as with /tf_static.
    """
    bag, model = tmp_path / 'sim', tmp_path / 'camera.json'
    assert cli.main(['simulate', '--out', str(bag), '--seconds', '4', '--seed', '3',
                     '--attitude-wander-deg', '4', '--camera-offset', '0.25', '0', '-0.05']) == 0
    assert cli.main(['fit', str(bag), '--model', 'sugeno', '--features', 'camera',
                     '--out', str(model)]) == 0
    env = child_env(vision_msgs=vision_msgs_install)
    for var in ('PYTHONPATH', 'AMENT_PREFIX_PATH', 'LD_LIBRARY_PATH'):  # the stand-in, if on
        env[var] = os.pathsep.join(p for p in env.get(var, '').split(os.pathsep)
                                   if 'tf2_msgs' not in p)
    probe = subprocess.run([sys.executable, '-c', 'import tf2_msgs'], env=env,
                           capture_output=True)
    if probe.returncode == 0:
        pytest.skip('tf2_msgs is importable in this environment (a real ROS install)')
    yaws = tmp_path / 'yaws.csv'
    proc = subprocess.run([sys.executable, '-m', 'fuzzy_yaw_ros.cli', 'replay', str(bag),
                           '--model', str(model), '--yaws', str(yaws)], env=env,
                          capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr
    assert ('tf2_msgs is not importable here: /tf_static is not sent to the node; its camera '
            'mount goes as parameters: camera_mount parameter, camera_pitch_deg 25, '
            'camera_roll_deg 0, camera_yaw_deg 0, camera_offset_x_m 0.25, camera_offset_y_m 0, '
            'camera_offset_z_m -0.05') in proc.stdout, proc.stdout
    assert re.search(r"\d+ Odometry \(the UAV's motion capture\)", proc.stdout), proc.stdout
    got, expected, diff, n = _numbers(proc.stdout)
    assert got == expected == n > 50 and diff <= 1e-9
    _assert_platform_yaws(yaws, bag, model)


def test_the_mount_as_parameters_plans_the_answers_of_the_mount_on_tf_static(tmp_path):
    """replay_plan.mount_parameters: the node's pipeline answers as with the /tf_static mount."""
    from fuzzy_yaw_ros.data.recording import recording_config
    from fuzzy_yaw_ros.ros import replay_plan as rp
    bag, model_path = tmp_path / 'sim', tmp_path / 'camera.json'
    assert cli.main(['simulate', '--out', str(bag), '--seconds', '3', '--seed', '4',
                     '--camera-pitch-deg', '31', '--camera-yaw-offset-deg', '12',
                     '--attitude-wander-deg', '4', '--camera-offset', '0.2', '0.1', '-0.05']) == 0
    assert cli.main(['fit', str(bag), '--model', 'sugeno', '--features', 'camera',
                     '--out', str(model_path)]) == 0
    model, config, bags = load_model(model_path), recording_config({}), [bag]
    det_topic, det_type, cam = rp.recorded_topics(bags, config)
    tf, pose = rp.platform_topics(bags, config, model, False)
    settings = {'class_id': config.class_id, 'min_score': config.min_score}
    mount = rp.mount_parameters(bags, tf, cam)
    assert mount['camera_mount'] == 'parameter'
    assert abs(mount['camera_pitch_deg'] - 31) < 1e-9 and abs(mount['camera_yaw_deg'] - 12) < 1e-9
    assert [mount[f'camera_offset_{a}_m'] for a in 'xyz'] == pytest.approx([0.2, 0.1, -0.05])

    def plan(tf_topic, overrides):
        params = rp.node_settings(settings, None, False, det_type, True, overrides)
        return rp.plan_messages(bags, det_topic, det_type, cam, None, False, settings, model,
                                platform=(tf_topic, pose), node_params=params)
    plans = plan(tf, {}), plan(None, mount), plan(None, {})
    # Whether the frames were levelled with /tf_static's mount (replay then waits for the
    # node to report it): not when the mount goes as parameters, nor with camera_mount
    # parameter given (the node never reports /tf_static's mount then: no wait for it).
    assert [p.tf_mount for p in plans] == [True, False, False]
    assert not plan(tf, {'camera_mount': 'parameter'}).tf_mount
    by_tf, by_params, without = (p.frames for p in plans)
    assert len(by_tf) == len(by_params) > 50
    assert [f.value for f in by_params] == [f.value for f in by_tf]
    assert [f.platform for f in by_params] == [f.platform for f in by_tf]
    assert max(abs(a.value - b.value) for a, b in zip(by_tf, without)) > 0.05
