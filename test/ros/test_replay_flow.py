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
Replay against a node slowed on purpose: nothing it sends can overflow or come too early.

A long run of frames without a target expects no answer, so only the node's own count of
what it received (its diagnostics' messages_in) tells replay how far it may run ahead; and
a node that takes the /tf_static mount late gets no frame before it.
"""

import re
import time

from fuzzy_yaw_ros import cli

RUN = 1500     # frames without a target: more than the node's reliable input depth (1000)
STARVE_S = 2.5
MOUNT_LATE_S = 4.0


def _recording(path):
    from bagkit import camera_info, detection_array, NS, T0, write_bag
    period = NS // 30
    msgs = [('/camera/camera_info', T0, camera_info(T0))]
    for i in range(1, 30 + RUN + 30 + 1):
        stamp = T0 + i * period
        target = i <= 30 or i > 30 + RUN
        box = ('ugv' if target else 'person', 0.9, 200.0 + i % 50, 240.0, 80.0, 60.0)
        msgs.append(('/detections', stamp + 1, detection_array(stamp, [box])))
    return write_bag(path, msgs)


def test_replay_against_a_starved_node_sends_no_more_than_it_can_hold(
        tmp_path, vision_msgs_install, monkeypatch, capsys):
    from fuzzy_yaw_ros.ros import yaw_node
    bag, model = _recording(tmp_path / 'gap'), tmp_path / 'sugeno.json'
    assert cli.main(['simulate', '--out', str(tmp_path / 'sim'), '--seconds', '3',
                     '--seed', '3']) == 0
    assert cli.main(['fit', str(tmp_path / 'sim'), '--model', 'sugeno', '--out',
                     str(model)]) == 0
    capsys.readouterr()
    on_detections = yaw_node.YawNode._on_detections
    calls = {'n': 0}

    def starved(self, msg):    # the node's executor stops for STARVE_S at the first frame
        calls['n'] += 1        # without a target, as a loaded machine can stop it
        if calls['n'] == 31:
            time.sleep(STARVE_S)
        on_detections(self, msg)
    monkeypatch.setattr(yaw_node.YawNode, '_on_detections', starved)
    assert cli.main(['replay', str(bag), '--model', str(model), '--in-process']) == 0
    out = capsys.readouterr().out
    n = 30 + RUN + 30
    assert f'({n} Detection2DArray (raw, as recorded)' in out, out
    assert re.search(rf'node: received {n}, accepted 60\b', out), out
    assert 'messages out: 60 yaw_correction_stamped (expected 60' in out, out


def test_replay_waits_for_a_mount_the_node_takes_late(
        tmp_path, vision_msgs_install, tf2_msgs_install, monkeypatch, capsys):
    """The node applies /tf_static MOUNT_LATE_S late: replay sends no frame before."""
    from fuzzy_yaw_ros.ros import mount_io
    bag, model = tmp_path / 'sim', tmp_path / 'camera.json'
    assert cli.main(['simulate', '--out', str(bag), '--seconds', '3', '--seed', '3',
                     '--attitude-wander-deg', '4', '--camera-offset', '0.25', '0', '-0.05']) == 0
    assert cli.main(['fit', str(bag), '--model', 'sugeno', '--features', 'camera',
                     '--out', str(model)]) == 0
    capsys.readouterr()
    on_tf_static = mount_io.MountWiring._on_tf_static

    def late(self, msg):     # as a loaded machine may deliver it: after MOUNT_LATE_S
        def apply():
            timer.cancel()
            on_tf_static(self, msg)
        timer = self.create_timer(MOUNT_LATE_S, apply)
    monkeypatch.setattr(mount_io.MountWiring, '_on_tf_static', late)
    assert cli.main(['replay', str(bag), '--model', str(model), '--in-process']) == 0
    out = capsys.readouterr().out
    diff = re.search(r'live vs offline: max \|difference\| (\S+) deg over (\d+) outputs', out)
    assert diff and int(diff.group(2)) > 50 and float(diff.group(1)) <= 1e-9, out


def test_the_bound_never_holds_back_the_pose_a_held_frame_waits_for(monkeypatch):
    """
    A pose goes out past the frame in flight, also while the bound holds the rest back.

    On the recording's clock one frame is in flight at a time, and a camera model's node holds
    it for the pose after its stamp; holding that pose back until the frame is answered (or
    given up as lost, LOST_S) would have the node answer it without the pose, a second later.
    """
    import collections
    import types
    from fuzzy_yaw_ros.ros import replay
    monkeypatch.setattr(replay, 'LOST_ONE_S', 0.05)   # (one frame in flight: the clock's)
    monkeypatch.setattr(replay, 'MATCH_TIMEOUT_S', 0.3)
    frames = [types.SimpleNamespace(stamp_ns=7, message_index=1000)]
    peer = types.SimpleNamespace(
        send_roi=False, clock_pub=object(), frames=frames, answered_upto=999, known_upto=10,
        in_flight=collections.OrderedDict({0: 7}), last_answer=float('inf'))
    executor = types.SimpleNamespace(spin_once=lambda timeout_sec=None: None)
    # 991 messages beyond the newest the node is known to have: the bound holds the others
    replay._Peer.wait_for_room(peer, executor, 1001, None, replay.ODOM_IN)
    assert dict(peer.in_flight) == {0: 7}      # the pose went out, the frame still in flight
    peer.last_answer = 0.0
    replay._Peer.wait_for_room(peer, executor, 1001, None, replay.CAMERA_INFO_IN)
    assert not peer.in_flight                 # the rest waited: the frame was given up on


def test_a_node_stalled_past_lost_s_is_waited_for_with_one_frame_in_flight(monkeypatch):
    """
    On the recording's clock (and for RegionOfInterest) a stalled node's frame is not given up.

    One frame is in flight there: giving it up at LOST_S moved the clock on (or the arrival
    order), so the late answer passed for the next frame's. Measured: a replay --prediction
    whose node was stopped 2.5 s lost 1-2 of 280 answers in 4 of 5 runs (0 of 4 now).
    Here the node answers after 3 s on a fake clock; with eight in flight it is given up.
    """
    import collections
    import types
    from fuzzy_yaw_ros.ros import replay
    for clock_pub, send_roi, kept in ((object(), False, True), (None, True, True),
                                      (None, False, False)):
        now = [0.0]
        monkeypatch.setattr(replay.time, 'monotonic', lambda: now[0])
        frames = [types.SimpleNamespace(stamp_ns=7, message_index=10),
                  types.SimpleNamespace(stamp_ns=8, message_index=15)]
        peer = types.SimpleNamespace(
            send_roi=send_roi, clock_pub=clock_pub, frames=frames, answered_upto=9,
            known_upto=15, in_flight=collections.OrderedDict({0: 7}), last_answer=0.0)
        peer.in_flight.update({k: k for k in range(100, 100 + 7 * (not kept))})   # 8 in all
        answered = []

        def spin_once(timeout_sec=None, peer=peer, now=now, answered=answered):
            now[0] += 0.1
            if now[0] >= 3.0 and not answered:      # the stalled node answers frame 0
                answered.append(0 in peer.in_flight)
                replay._Peer._answered(peer, 0)
        replay._Peer.wait_for_room(peer, types.SimpleNamespace(spin_once=spin_once), 15, 1,
                                   replay.ROI_IN if send_roi else replay.DETECTIONS_IN)
        if kept:
            assert answered == [True] and now[0] >= 3.0    # still in flight when answered
        else:
            assert now[0] < 3.0 and 0 not in peer.in_flight   # given up at LOST_S
        monkeypatch.undo()


def test_replay_sends_nothing_before_the_node_subscribes_to_the_poses():
    """A camera model's node is matched only with its odom reader too (else poses are lost)."""
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import CameraInfo, RegionOfInterest
    from fuzzy_yaw_ros.node_interface import ODOM_TOPIC, YAW_STAMPED_TOPIC
    from fuzzy_yaw_ros.ros import replay
    from fuzzy_yaw_ros.ros.replay_io import spin_until, stamped_output
    ns = '/replay_match_probe'
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[])
    peer = node = None
    try:
        peer = replay._Peer(ctx, ns, None, True, [], poses=True)
        node = rclpy.create_node('yaw_node_stand_in', context=ctx)
        node.create_subscription(RegionOfInterest, f'{ns}/detections/roi', lambda m: None, 10)
        node.create_subscription(CameraInfo, f'{ns}/camera/camera_info', lambda m: None, 10)
        node.create_publisher(stamped_output()[0], f'{ns}/{YAW_STAMPED_TOPIC}', 10)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(peer.node)
        executor.add_node(node)
        rest = (lambda: peer.det_pub.get_subscription_count() > 0
                and peer.info_pub.get_subscription_count() > 0
                and peer.yaw_sub.get_publisher_count() > 0)
        assert spin_until(executor, rest, 10.0)
        spin_until(executor, lambda: False, 0.2)
        assert not peer.matched()          # every other endpoint matched, the odom reader not
        node.create_subscription(Odometry, f'{ns}/{ODOM_TOPIC}', lambda m: None, 10)
        assert spin_until(executor, peer.matched, 10.0)
    finally:   # both off the domain now, not when collected (a later test reads the graph)
        for n in (node, peer and peer.node):
            if n is not None:
                n.destroy_node()
        ctx.try_shutdown()


def _alive(pid):
    """Whether process pid runs (a zombie, not yet reaped, counts as ended)."""
    try:
        with open(f'/proc/{pid}/status') as f:
            return not any(line.startswith('State:') and 'Z' in line.split()[1] for line in f)
    except FileNotFoundError:
        return False


def test_a_node_started_for_replay_or_fly_ends_when_its_parent_is_killed():
    # replay and fly --live start yaw_node in its own session; killed (SIGKILL, or a SIGTERM
    # that never reaches stop_node), they would leave it running, orphaned.
    import os
    import signal
    import subprocess
    import sys
    from ros_fixtures import child_env
    parent = subprocess.Popen([sys.executable, '-c', (
        'import os, time, rclpy\n'
        'from fuzzy_yaw_ros.live import default_model_path\n'
        'from fuzzy_yaw_ros.ros.replay_io import start_node\n'
        'ctx = rclpy.Context(); rclpy.init(context=ctx, args=[])\n'
        "h = start_node(f'/fuzzy_yaw_orphan_{os.getpid()}', default_model_path(),\n"
        "               {'detection_type': 'roi'}, ctx)\n"
        'print(h[1].pid, flush=True)\n'
        'time.sleep(120)\n')], env=child_env(), stdout=subprocess.PIPE, text=True)
    node = int(parent.stdout.readline())
    try:
        time.sleep(2.0)
        assert _alive(node)                  # started, and running
        parent.kill()
        parent.wait(timeout=10)
        end = time.monotonic() + 20.0
        while _alive(node) and time.monotonic() < end:
            time.sleep(0.1)
        assert not _alive(node), 'the node outlived the process that started it'
    finally:
        if _alive(node):
            os.killpg(node, signal.SIGKILL)
