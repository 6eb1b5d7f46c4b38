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
"""The node and fly --live on a simulated clock (use_sim_time, /clock)."""

from fuzzy_yaw_ros.live import default_model_path
from optional import need
import pytest
from ros_fixtures import live_flight, reliable_qos, resume_first, stall
from test_yaw_node import started

CAMERA = str(default_model_path('sugeno_camera.json'))


def test_target_timeout_clock_node_loses_the_target_after_the_timeout_of_the_nodes_clock(
        ros, model_files):
    # fly --live and replay --prediction drive the node's clock (use_sim_time) and ask for
    # target_timeout_clock node: a target is lost when that clock, not the wall clock, has
    # gone target_timeout without an accepted detection.
    from rosgraph_msgs.msg import Clock
    node, probe = started(ros, model_files['sugeno'], use_sim_time=True, target_timeout=0.2,
                          lost_target_behavior='zero', target_timeout_clock='node')
    clock_pub = probe.peer.create_publisher(Clock, '/clock', reliable_qos(10))

    def tick(seconds):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = int(seconds), round(seconds % 1 * 1e9)
        want = round(seconds * 1e9)
        assert ros.spin_until(lambda: clock_pub.publish(msg) or
                              node.get_clock().now().nanoseconds == want)

    tick(100.0)
    probe.roi(300, 180, 380, 300)
    assert probe.expect(1)[0] != 0.0
    ros.spin_for_idle(0.6)            # 0.6 s of wall time, the node's clock standing still
    tick(100.15)
    ros.spin_for_idle(0.2)
    assert len(probe.yaws) == 1 and not node.pipeline.lost
    tick(100.3)                       # 0.3 s of the node's clock: lost, 0.0 published
    assert probe.expect(2)[1] == 0.0 and node.pipeline.lost


def _answered_at_100_s(ros, model_path):
    """Return (node, probe, /clock publisher, Clock message): a frame answered at 100.0 s."""
    from rosgraph_msgs.msg import Clock
    node, probe = started(ros, model_path, use_sim_time=True, target_timeout=0.2,
                          lost_target_behavior='zero', target_timeout_clock='node')
    clock_pub = probe.peer.create_publisher(Clock, '/clock', reliable_qos(10))
    msg = Clock()
    msg.clock.sec = 100
    assert ros.spin_until(lambda: clock_pub.publish(msg) or
                          node.get_clock().now().nanoseconds == 100_000_000_000)
    probe.roi(300, 180, 380, 300)
    probe.expect(1)
    return node, probe, clock_pub, msg


def _lost_on_a_clock_sample_that_came_with_a_frame(ros, model_path, frame_first,
                                                   clock_after=False):
    # The node, its target timeout 0.2 s on a simulated clock, answers a frame at 100.0 s;
    # then the clock goes to 100.3 s and the next frame comes, both delivered before the
    # node's executor runs. Returns the node's outputs (lost_target_behavior zero: 0.0 at
    # the loss). frame_first: the executor takes the frame before the /clock sample (sent
    # before the frame, or after it: clock_after).
    import time
    from sensor_msgs.msg import RegionOfInterest
    node, probe, clock_pub, msg = _answered_at_100_s(ros, model_path)
    msg.clock.nanosec = 300_000_000
    sent_ns = time.time_ns()          # the frame's source timestamp: before the clock's
    clock_pub.publish(msg)
    if frame_first:
        time.sleep(0.5)      # delivered to the node's /clock reader; nothing spins meanwhile
        info = {'source_timestamp': sent_ns if clock_after else time.time_ns()}
        node._sub.callback(RegionOfInterest(x_offset=300, y_offset=180, width=80, height=120),
                           info)     # as an executor that took the frame first calls it
    else:
        probe.roi(300, 180, 380, 300)
        time.sleep(0.5)      # both delivered: the executor wakes with the two ready
    ros.spin_for_idle(0.5)
    return probe.yaws, node


def test_a_frame_that_comes_with_a_clock_sample_is_answered_after_the_timeout_it_made_due(
        ros, model_files):
    # replay and fly --live set the node's clock just before each detection: the timeout
    # check that clock made due runs before the frame (as the plan, and the flight in
    # process, check it), not after it, where the frame had already found the target.
    yaws, node = _lost_on_a_clock_sample_that_came_with_a_frame(
        ros, model_files['sugeno'], frame_first=False)
    assert len(yaws) == 3 and yaws[1] == 0.0 and yaws[2] == pytest.approx(yaws[0])
    assert node.pipeline.counters.lost_events == 1 and not node.pipeline.lost


def test_a_frame_taken_before_its_clock_sample_is_answered_on_that_clock(ros, model_files):
    # An executor takes only what was ready when it woke: a detection could be handled
    # before the /clock sample sent before it (the answer then on the clock before). The
    # frame takes the waiting sample first: the loss at 100.3 s, then the frame.
    yaws, node = _lost_on_a_clock_sample_that_came_with_a_frame(
        ros, model_files['sugeno'], frame_first=True)
    assert len(yaws) == 3 and yaws[1] == 0.0 and yaws[2] == pytest.approx(yaws[0])
    assert node.pipeline.counters.lost_events == 1 and not node.pipeline.lost


def test_a_clock_sample_sent_after_a_frame_is_taken_after_it(ros, model_files):
    # fly --live ticks the clock at every pose: a node behind its inputs may find samples
    # of later events waiting. One sent after the frame is taken after it: the frame is
    # answered on its own clock (100.0 s), the loss at 100.3 s follows.
    yaws, node = _lost_on_a_clock_sample_that_came_with_a_frame(
        ros, model_files['sugeno'], frame_first=True, clock_after=True)
    assert len(yaws) == 3 and yaws[1] == pytest.approx(yaws[0]) and yaws[2] == 0.0
    assert node.pipeline.counters.lost_events == 1 and node.pipeline.lost


def test_a_node_behind_its_inputs_takes_them_in_the_order_they_were_sent(ros, model_files):
    # A frame between two /clock samples, the three waiting when the node's executor wakes
    # (a loaded node): the frame is answered on the sample sent just before it, and the loss
    # the later sample makes due comes after it. (rclpy's time source keeps only the newest
    # sample and an executor took it first: the loss came before the frame, which then
    # started a new track.)
    import time
    node, probe, clock_pub, msg = _answered_at_100_s(ros, model_files['sugeno'])
    msg.clock.nanosec = 100_000_000
    clock_pub.publish(msg)                 # 100.1 s
    probe.roi(300, 180, 380, 300)          # a frame at 100.1 s: 0.1 s after the last
    msg.clock.nanosec = 350_000_000
    clock_pub.publish(msg)                 # 100.35 s: 0.25 s after it, lost
    time.sleep(0.5)                        # all delivered; nothing spins meanwhile
    ros.spin_for_idle(0.5)
    yaws = probe.yaws
    assert len(yaws) == 3 and yaws[1] == pytest.approx(yaws[0]) and yaws[2] == 0.0
    assert node.pipeline.counters.lost_events == 1 and node.pipeline.lost
    assert node.get_clock().now().nanoseconds == 100_350_000_000


def test_target_timeout_clock_node_without_sim_time_times_out_on_the_wall_clock(
        ros, model_files):
    node, probe = started(ros, model_files['sugeno'], target_timeout=0.2,
                          lost_target_behavior='zero', target_timeout_clock='node')
    probe.roi(300, 180, 380, 300)
    probe.expect(1)
    assert probe.expect(2, timeout=3.0)[1] == 0.0     # lost after 0.2 s of the node's clock


def test_a_live_flight_on_the_flights_clock_loses_and_finds_the_target_as_in_process(
        tmp_path, vision_msgs_install, monkeypatch):
    # fly --live (default --live-clock sim) with the realism options on: the UGV leaves the
    # view and the node, its target timeout on the flight's clock, says each loss (0.0) when
    # the in-process node does; the flight waits for every output the node owes it. The
    # flight dwells 50 ms (wall) at each step of the timeout's 50 ms grid, so a loss the
    # node declared there has arrived when the flight takes its answers (one of this flight's
    # losses the node says a pose before the in-process check, its grid added up in floating
    # point): the flight takes it only once its own node says it, and flies as in process.
    # The clock sample of the loss at 4.1 s is lost on its way (as a best-effort sample sent
    # to a stalled node can be): the flight, waiting for that loss, sends its clock again.
    need('matplotlib')
    from fuzzy_yaw_ros.ros import flight_live
    answers, tick = flight_live.LiveNode.answers, flight_live.LiveNode._tick
    dropped = []

    def dwelling(self, t):
        if round(t * 1000) % 50 == 0:
            flight_live.spin_until(self.executor, lambda: False, 0.05)
        return answers(self, t)

    def losing(self, t, again=False):
        if t == 4.1 and not again and not dropped:
            dropped.append(t)
            self._clock_t = t      # sent, as far as the flight knows; never heard
            return
        tick(self, t, again)
    monkeypatch.setattr(flight_live.LiveNode, 'answers', dwelling)
    monkeypatch.setattr(flight_live.LiveNode, '_tick', losing)
    res = live_flight(tmp_path, [
        '--seconds', '10', '--seed', '6', '--scenario', 'mixed', '--controllers', '',
        '--model', CAMERA, '--gains', '8', '--gain', '8', '--lost-target-behavior', 'zero'])
    live, inproc = res['live']['sugeno_camera'], res['fixed_gain']['sugeno_camera']
    assert inproc['in_view_fraction'] < 0.5            # a flight of losses
    assert live['in_view_difference_fraction'] == 0.0
    assert live['outputs'] == live['in_process_outputs']
    counters = live['node_counters']
    assert counters['outputs_unmatched'] >= 5          # the 0.0 of each loss, received
    assert counters['outputs_lost'] == {'count': 0, 'frames': []}
    assert counters['pacing']['waits_timed_out'] == 0
    assert live['metrics']['bearing_rms_all_deg'] == pytest.approx(
        inproc['bearing_rms_all_deg'], rel=1e-9)
    assert counters['pacing']['losses_early'] >= 1
    assert dropped == [4.1] and counters['pacing']['clock_resent'] >= 1


def test_live_clock_wall_flies_in_real_time_and_records_its_pacing(
        tmp_path, vision_msgs_install):
    # The real-time mode stays: a pacing check (how late the flight's own events went out).
    need('matplotlib')
    res = live_flight(tmp_path, [
        '--seconds', '3', '--seed', '1', '--scenario', 'crossing', '--controllers', '',
        '--model', CAMERA, '--gains', '8', '--live-clock', 'wall'])
    pacing = res['live']['sugeno_camera']['node_counters']['pacing']
    assert 'clock' not in pacing and pacing['events'] >= 80
    assert set(pacing) >= {'late_events', 'max_late_s', 'real_time'}


def test_a_live_flight_whose_node_exits_stops_with_a_one_line_error_and_writes_nothing(
        tmp_path, vision_msgs_install, monkeypatch, capsys):
    # The node process dies at frame 20 of the flight: fly --live stops at once (not one
    # ANSWER_TIMEOUT_S wait per answer it owes, 0.5 s here so that a flight that goes on ends
    # within the test), names it in one line, exits 2 and writes nothing.
    need('matplotlib')
    import os
    import signal
    from fuzzy_yaw_ros import cli
    from fuzzy_yaw_ros.ros import flight_live
    detections = flight_live.LiveNode.detections
    died = []

    def dying(self, t, k, dets, stamp_ns):
        if k == 20:
            died.append(t)
            os.killpg(self.handle[1].pid, signal.SIGKILL)
            self.handle[1].wait()
        return detections(self, t, k, dets, stamp_ns)
    monkeypatch.setattr(flight_live.LiveNode, 'detections', dying)
    monkeypatch.setattr(flight_live, 'ANSWER_TIMEOUT_S', 0.5)
    out = tmp_path / 'live'
    assert cli.main(['fly', '--out', str(out), '--live', '--seconds', '3', '--seed', '1',
                     '--scenario', 'crossing', '--controllers', '', '--model', CAMERA,
                     '--gains', '8']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0] == (f'fuzzy-yaw fly: error: sugeno_camera: yaw_node was killed (SIGKILL) '
                      f'at flight time {died[0]:.2f} s; the flight stopped')
    assert list(tmp_path.iterdir()) == []


def _fly_stalling_the_node(tmp_path, monkeypatch, method, seconds, flight_s, when=None,
                           extra=()):
    """
    Fly seed 1's crossing live; the node SIGSTOPped `seconds` as LiveNode.`method` is called.

    when(*args): at which call (default the first). extra: more fly arguments. Return the
    live flight's results.
    """
    from fuzzy_yaw_ros.ros import flight_live
    wrapped, stalls = getattr(flight_live.LiveNode, method), []

    def stalled(self, *args, **kwargs):
        if not stalls and (when is None or when(*args)):
            stall(self.handle[1].pid, seconds, stalls)
        return wrapped(self, *args, **kwargs)
    monkeypatch.setattr(flight_live.LiveNode, method, stalled)
    monkeypatch.setattr(flight_live.LiveNode, 'stop',
                        resume_first(flight_live.LiveNode.stop, stalls))
    res = live_flight(tmp_path, [
        '--seconds', str(flight_s), '--seed', '1', '--scenario', 'crossing', '--controllers',
        '', '--model', CAMERA, '--gains', '8', *extra])
    assert len(stalls) == 1
    return res['live']['sugeno_camera']


def test_a_live_flight_whose_node_stalls_at_the_end_still_gets_its_final_counts(
        tmp_path, vision_msgs_install, monkeypatch):
    # The node process is stopped for 5 s as the flight ends (a loaded machine): the flight
    # waits for a diagnostics message that counts every detection it sent, so the node's own
    # count of what it published is there and no output is lost (before: a 3 s wait, and
    # outputs_lost's count None).
    need('matplotlib')
    counters = _fly_stalling_the_node(tmp_path, monkeypatch, 'drain', 5.0, 3)['node_counters']
    assert counters['outputs_lost'] == {'count': 0, 'frames': []}
    assert int(counters['node_diagnostics']['messages_in']) == counters['detections_sent']
    assert counters['node_published'] == counters['outputs_received'] > 50


def test_a_wall_clock_flight_whose_node_stalls_at_the_end_loses_no_output(
        tmp_path, vision_msgs_install, monkeypatch):
    # On the wall clock the flight does not wait for the node: stopped 2 s for the last frames
    # of the flight, it answers them after the drain gave up (0.5 s without an output). The
    # final counts come first (the node then took every frame), the drain after them, so
    # those answers arrive and none is lost (before: exit 2, 'fly --live lost outputs').
    need('matplotlib')
    counters = _fly_stalling_the_node(
        tmp_path, monkeypatch, 'detections', 2.0, 2, when=lambda t, *rest: t >= 1.85,
        extra=('--live-clock', 'wall'))['node_counters']
    assert counters['outputs_lost'] == {'count': 0, 'frames': []}
    assert counters['node_published'] == counters['outputs_received'] > 40


def test_a_live_flight_whose_node_never_counts_every_frame_takes_its_newest_counts(
        tmp_path, vision_msgs_install, monkeypatch):
    # One more detection counted as sent than the node took (as if lost on its way): no
    # diagnostics message counts them all, so after COUNTS_TIMEOUT_S (1.5 s here) the flight
    # takes the node's newest counts (without that: outputs_lost's count None).
    need('matplotlib')
    from fuzzy_yaw_ros.ros import flight_live
    node_count = flight_live.LiveNode.node_count

    def one_lost(self):
        self.n_sent += 1
        return node_count(self)
    monkeypatch.setattr(flight_live.LiveNode, 'node_count', one_lost)
    monkeypatch.setattr(flight_live, 'COUNTS_TIMEOUT_S', 1.5)
    res = live_flight(tmp_path, [
        '--seconds', '2', '--seed', '1', '--scenario', 'crossing', '--controllers', '',
        '--model', CAMERA, '--gains', '8'])
    counters = res['live']['sugeno_camera']['node_counters']
    assert counters['outputs_lost'] == {'count': 0, 'frames': []}
    assert int(counters['node_diagnostics']['messages_in']) == counters['detections_sent'] - 1


def test_a_live_flight_waits_for_a_node_stopped_longer_than_5_s(
        tmp_path, vision_msgs_install, monkeypatch):
    # The node process is stopped for 5.5 s as frame 20 goes out (a loaded machine): the
    # flight waits for its answer (up to ANSWER_TIMEOUT_S, 15 s) and flies as in process
    # (before: a 5 s bound, the wait timed out and that answer was lost to the flight).
    need('matplotlib')
    live = _fly_stalling_the_node(tmp_path, monkeypatch, 'detections', 5.5, 2,
                                  when=lambda t, k, *rest: k == 20)
    assert live['node_counters']['pacing']['waits_timed_out'] == 0
    assert live['outputs'] == live['in_process_outputs'] > 40
    assert live['in_view_difference_fraction'] == 0.0


def test_a_node_killed_by_a_signal_without_a_name_is_named_by_its_number():
    # A real-time signal (34 and up) has no name in signal.Signals: still one line.
    from fuzzy_yaw_ros.errors import LiveFlightError
    from fuzzy_yaw_ros.ros.flight_live import LiveNode

    class Ended:
        returncode = -40

        def poll(self):
            return self.returncode
    link = LiveNode.__new__(LiveNode)
    link.name, link.handle, link.node = 'sugeno', ('process', Ended()), None
    with pytest.raises(LiveFlightError) as exc:
        link._check_alive(1.5)
    assert str(exc.value) == ('sugeno: yaw_node was killed (signal 40) at flight time 1.50 s; '
                              'the flight stopped')
