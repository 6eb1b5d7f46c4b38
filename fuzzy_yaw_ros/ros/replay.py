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
`fuzzy-yaw replay BAG`: a recording through a live yaw_node over DDS.

Starts yaw_node (a child process by default), publishes what replay_plan
planned in recording order with reliable QoS and a bounded number in flight,
matches every answer to its frame by stamp (never by order), and compares the
answers with the offline model and the motion-capture labels. A missing answer
is named and counted, and the run then fails with one line. Details: docs/replay.md.
"""

import collections
import csv
import os
import time
from typing import Any

import numpy as np

from .replay_io import (ArrivalMatcher, CaptureStampJoin, CLOCK_LEAD_S, CLOCK_TOPIC,
                        COUNTS_TIMEOUT_S, MATCH_TIMEOUT_S, node_exited, NS, OutputMatcher,
                        private_topic, spin_until, stamp_ns, stamped_output, start_node,
                        stop_node)
from .replay_plan import (CAMERA_INFO_IN, DETECTIONS_IN, IMU_IN, mount_parameters,
                          node_settings, ODOM_IN, offline_predictions, pipeline_settings,
                          plan_messages, platform_topics, recorded_imu_topic, recorded_labels,
                          recorded_topics, ROI_IN, roi_notice, ROI_WITHOUT_POSES,
                          TF_STATIC_IN)
from ..atomic import atomic_open
from ..core import compute_metrics, load_model
from ..core.metrics import format_metrics
from ..data.bag import package_and_name, ROI
from ..data.sources import config_from_args, max_message_bytes
from ..errors import ReplayError
from ..live import default_model_path, from_output, RELIABLE_INPUT_DEPTH, TF_STATIC_TOPIC
from ..msgtypes import message_class, OUTPUT_DEPTH, TF_MESSAGE
from ..node_interface import CAPTURE_STAMP_TOPIC, ODOM_TOPIC, YAW_STAMPED_TOPIC

OUTPUT_WINDOW = 8     # answers in flight: below the node's output depth (OUTPUT_DEPTH)
INPUT_WINDOW = 200    # messages in flight beyond the newest answered one (< RELIABLE_INPUT_DEPTH)
STALL_S = 0.05        # a run of frames without targets: assume consumed after this long
# Messages sent beyond the newest the node is known to have taken (an answer, or its
# diagnostics' messages_in): below its reliable input depth (RELIABLE_INPUT_DEPTH) per topic,
# so a starved node's queues cannot overflow.
AHEAD_MESSAGES = 900
LOST_S = 2.0          # no answer for this long: stop waiting for the oldest frame in flight
# The same with one frame in flight (RegionOfInterest, matched by arrival; or the recording's
# clock, which moves on once the frame is given up): a late answer would pass for the next
# frame's, so a stalled node is waited for longer (2.5 s stalls lost answers at 2 s).
LOST_ONE_S = 10.0
DRAIN_TIMEOUT_S = 10.0
CLOCK_START_TICKS = 25   # /clock samples (20 ms apart) before the first message
PLAN_TOLERANCE_DEG = 1e-6   # a live answer equal to the plan's (the stamped quaternion's rounding)


class _Peer:
    """Publishers into the node, its stamped answers matched to frames, and flow control."""

    def __init__(self, ctx, ns, det_cls, send_roi, frames, prediction=False, mount=False,
                 poses=False, sim_clock=False):
        from diagnostic_msgs.msg import DiagnosticArray
        import rclpy
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import CameraInfo, RegionOfInterest
        # Deep enough for everything the flow control lets be in flight (AHEAD_MESSAGES): a
        # reliable writer's KEEP_LAST history that overwrites a sample before the node acked
        # it loses the sample if its first delivery failed (a pose lost: a frame levelled
        # with the wrong attitude).
        qos = QoSProfile(depth=max(RELIABLE_INPUT_DEPTH, OUTPUT_DEPTH),
                         reliability=ReliabilityPolicy.RELIABLE)
        self.node = rclpy.create_node('fuzzy_yaw_replay', context=ctx)
        self.frames, self.send_roi = frames, send_roi
        self.matcher = (ArrivalMatcher(len(frames)) if send_roi
                        else OutputMatcher([f.stamp_ns for f in frames]))
        self.n_out = 0
        self.in_flight = collections.OrderedDict()   # frame index -> its stamp
        self.answered_upto = -1   # message index of the newest answered frame
        self.known_upto = -1      # message index of the newest detection the node has taken
        self.detection_at = []    # message index of each detection, in order
        self.last_answer = time.monotonic()
        self.diag = None
        if send_roi:
            self.det_pub = self.node.create_publisher(RegionOfInterest, f'{ns}/detections/roi',
                                                      qos)
        else:
            self.det_pub = self.node.create_publisher(det_cls, f'{ns}/detections', qos)
        self.info_pub = self.node.create_publisher(CameraInfo, f'{ns}/camera/camera_info', qos)
        self.tf_pub = self.odom_pub = None
        self.mount_planned = False   # whether the plan's pipeline had a /tf_static mount
        if mount and message_class(TF_MESSAGE) is not None:  # else run_replay plans none
            from .mount_io import TF_STATIC_QOS   # transient local, as tf2's static broadcaster
            self.tf_pub = self.node.create_publisher(
                message_class(TF_MESSAGE), private_topic(ns, TF_STATIC_TOPIC), TF_STATIC_QOS)
        if poses:     # the UAV's motion capture, as the node's odom
            from nav_msgs.msg import Odometry
            self.odom_pub = self.node.create_publisher(Odometry, f'{ns}/{ODOM_TOPIC}', qos)
            self.odom = Odometry()
        out_cls, self._value = stamped_output()
        self.yaw_sub = self.node.create_subscription(out_cls, f'{ns}/{YAW_STAMPED_TOPIC}',
                                                     self._on_yaw, qos)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)
        self.node_fqn = f'{ns}/yaw_node'
        # With prediction the outputs carry the publish time: joined to frames by capture stamp.
        self.join = CaptureStampJoin(self.matcher) if prediction else None
        self.imu_pub = self.clock_pub = None
        if self.join is not None:     # the recording's gyro
            from sensor_msgs.msg import Imu
            self.join.subscribe(self.node, ns, qos, self._answered)
            self.imu_pub = self.node.create_publisher(Imu, f'{ns}/imu', qos)
        if sim_clock:     # the node's clock (use_sim_time) on the recording's log times
            from rosgraph_msgs.msg import Clock
            self.clock_pub = self.node.create_publisher(
                Clock, private_topic(ns, CLOCK_TOPIC), qos)
            self._clock = Clock()

    def matched(self) -> bool:
        """Return whether the node has matched every endpoint replay uses."""
        return (self.det_pub.get_subscription_count() > 0
                and self.info_pub.get_subscription_count() > 0
                and (self.odom_pub is None or self.odom_pub.get_subscription_count() > 0)
                and self.yaw_sub.get_publisher_count() > 0
                and (self.join is None or (self.join.matched()
                                           and self.imu_pub.get_subscription_count() > 0))
                and (self.clock_pub is None or self.clock_pub.get_subscription_count() > 0))

    def tick(self, log_ns):
        """Set the node's clock (use_sim_time) to a log time."""
        self._clock.clock.sec, self._clock.clock.nanosec = divmod(log_ns, NS)
        self.clock_pub.publish(self._clock)

    def send_odom(self, pose):
        """Publish a motion-capture pose (stamp_ns, x, y, z, qx, qy, qz, qw) as Odometry."""
        msg = self.odom
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(pose[0], NS)
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        p.x, p.y, p.z = pose[1:4]
        q.x, q.y, q.z, q.w = pose[4:8]
        self.odom_pub.publish(msg)

    def _on_yaw(self, msg):
        self.n_out += 1
        stamp, value = stamp_ns(msg.header), self._value(msg)
        self._answered(self.join.output(stamp, value) if self.join is not None
                       else self.matcher.add(stamp, value))

    def _answered(self, k):
        if k is not None:
            self.in_flight.pop(k, None)
            self.answered_upto = max(self.answered_upto, self.frames[k].message_index)
            self.known_upto = max(self.known_upto, self.frames[k].message_index)
            self.last_answer = time.monotonic()

    def _on_diag(self, msg):
        for status in msg.status:
            if status.hardware_id == self.node_fqn:
                self.diag = {kv.key: kv.value for kv in status.values}
                n = min(int(self.diag.get('messages_in', 0)), len(self.detection_at))
                if n > 0:    # the node has taken its first n detections
                    self.known_upto = max(self.known_upto, self.detection_at[n - 1])

    def wait_for_room(self, executor, i, k, node_input):
        """
        Spin until message i (answering frame k, or None) may go out.

        At most OUTPUT_WINDOW answers in flight (one for RegionOfInterest: their
        answers are matched by time of arrival), never two frames of one stamp,
        at most INPUT_WINDOW messages beyond the newest answered one, and never more
        than AHEAD_MESSAGES beyond the newest the node is known to have taken (a run of
        frames without a target is answered by nothing: its diagnostics count them), unless
        it takes nothing for MATCH_TIMEOUT_S (then what it loses is counted at the end).
        """
        # A frame in flight may be held for the pose after its stamp: the poses go on past
        # it (and past the bound then); on the recording's clock nothing else goes out while
        # a frame is in flight, so the node answers each frame at its own log time.
        pose = node_input == ODOM_IN
        if (pose and i - self.answered_upto <= INPUT_WINDOW
                and (self.in_flight or i - self.known_upto <= AHEAD_MESSAGES)):
            return     # ungated, and room: no spin per pose (a few per frame)
        window = 1 if self.send_roi or self.clock_pub is not None else OUTPUT_WINDOW
        gated = not pose and (k is not None or (self.send_roi and node_input == ROI_IN)
                              or self.clock_pub is not None)
        stamp = self.frames[k].stamp_ns if k is not None else None
        lost_s = LOST_ONE_S if window == 1 else LOST_S
        last_progress = start = time.monotonic()
        while True:
            executor.spin_once(timeout_sec=0)
            full = gated and (len(self.in_flight) >= window or stamp in self.in_flight.values())
            now = time.monotonic()
            ahead = (not (pose and self.in_flight) and i - self.known_upto > AHEAD_MESSAGES
                     and now - max(start, self.last_answer) < MATCH_TIMEOUT_S)
            if not full and not ahead and i - self.answered_upto <= INPUT_WINDOW:
                return
            if not self.in_flight and now - last_progress > STALL_S:
                self.answered_upto = i - 1  # a run of frames without target: consumed by now
            elif self.in_flight and now - max(self.last_answer, last_progress) > lost_s:
                self.in_flight.popitem(last=False)   # lost: named as missing at the end
                last_progress = now
            executor.spin_once(timeout_sec=0.001)


def _send_all(executor, peer, messages, frames, rate, roi_cls):
    """Publish everything, then wait for the answers; return (published, first-send time)."""
    frame_of_message = {f.message_index: k for k, f in enumerate(frames)}
    peer.detection_at = [i for i, m in enumerate(messages)
                         if m.node_input in (DETECTIONS_IN, ROI_IN)]
    start_wall = time.monotonic()
    start_log = messages[0].log_ns
    size_waited = False
    t_first = None
    clock_at = _clock_times(messages) if peer.clock_pub is not None else None
    if clock_at is not None:   # the node's /clock reader may match after its writer: start it
        for _ in range(CLOCK_START_TICKS):
            peer.tick(clock_at[0])
            spin_until(executor, lambda: False, 0.02)
    for i, (log_ns, node_input, payload) in enumerate(messages):
        if rate > 0:
            due = start_wall + (log_ns - start_log) / NS / rate
            spin_until(executor, lambda: time.monotonic() >= due,
                       max(0.0, due - time.monotonic()))
        k = frame_of_message.get(i)
        peer.wait_for_room(executor, i, k, node_input)
        # The clock stands still while a frame is in flight (only poses go out then: the
        # node may hold the frame for the pose after its stamp), so it answers at its log time.
        if peer.clock_pub is not None and not peer.in_flight:
            peer.tick(clock_at[i])
            if node_input == DETECTIONS_IN:   # the clock and gyro samples before it go first
                spin_until(executor, lambda: False, CLOCK_LEAD_S)
        if node_input == CAMERA_INFO_IN:
            peer.info_pub.publish(payload)
        elif node_input == ODOM_IN:
            peer.send_odom(payload)
        elif node_input == TF_STATIC_IN:
            peer.tf_pub.publish(payload)
        elif node_input == IMU_IN:
            peer.imu_pub.publish(payload)
        elif node_input == DETECTIONS_IN:
            t_first = t_first or time.monotonic()
            peer.det_pub.publish(payload)
        else:
            t_first = t_first or time.monotonic()
            x1, y1, x2, y2 = payload
            peer.matcher.sent(k, time.time_ns())
            peer.det_pub.publish(roi_cls(x_offset=x1, y_offset=y1, width=x2 - x1,
                                         height=y2 - y1))
        if k is not None:
            if not peer.in_flight:
                peer.last_answer = time.monotonic()  # LOST_S counts from the first in flight
            peer.in_flight[k] = frames[k].stamp_ns
        if node_input == CAMERA_INFO_IN and not size_waited:
            # Let the node learn the image size before the first detection goes out
            # (two topics: DDS does not order them for us). Diagnostics come at 1 Hz.
            size_waited = True
            # With /tf_static sent, the mount too (it comes on its own topic): as long as
            # the node takes to start when the plan levelled the frames with it.
            spin_until(executor, lambda: peer.diag is not None
                       and peer.diag.get('image_size') != 'unknown' and (
                           not peer.mount_planned
                           or TF_STATIC_TOPIC in peer.diag.get('camera_pitch_deg', '')),
                       MATCH_TIMEOUT_S if peer.mount_planned else 3.0)
    last_n, last_t = -1, time.monotonic()
    while (len(peer.matcher.values) < len(frames)
           and time.monotonic() - last_t < DRAIN_TIMEOUT_S):
        executor.spin_once(timeout_sec=0.01)
        if peer.n_out != last_n:
            last_n, last_t = peer.n_out, time.monotonic()
    return len(messages), t_first or time.monotonic()


def _clock_times(messages):
    """
    Return the node's clock while each message goes out: the next detection's log time.

    Only a detection reads the clock, so it is set as soon as the frame before is
    answered, well before the detection follows (the gyro and CameraInfo messages in
    between carry their own stamps): /clock has arrived when the detection does.
    """
    out, upcoming = [0] * len(messages), messages[-1].log_ns
    for i in range(len(messages) - 1, -1, -1):
        if messages[i].node_input in (DETECTIONS_IN, ROI_IN):
            upcoming = messages[i].log_ns
        out[i] = upcoming
    return out


def run_replay(args):
    """Run the `fuzzy-yaw replay` command (see the module docstring)."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')  # a local tool
    import rclpy
    from sensor_msgs.msg import RegionOfInterest

    model_path = args.model or default_model_path()
    model = load_model(model_path)  # fail here, with the CLI's one line, if it is bad
    config = config_from_args(args)   # (the parser has checked --rate: finite, >= 0)
    if not getattr(args, 'label_mode', None):  # label the recording as the model's labels were
        config.label_mode = model.label_mode
    max_bytes = max_message_bytes(args)
    det_topic, det_type, cam_topic = recorded_topics(args.bags, config, max_bytes)
    det_cls = message_class(det_type)
    send_roi = args.roi or det_type == ROI or det_cls is None
    if send_roi:  # the first line of the output: what the node gets is not what was recorded
        print(roi_notice(det_type, args.roi), flush=True)
    settings = {'class_id': config.class_id, 'min_score': config.min_score}
    losses = []
    tf_topic, pose = platform_topics(args.bags, config, model, False, max_bytes)
    if send_roi and pose:     # (a camera model's recording with the UAV's motion capture)
        print(ROI_WITHOUT_POSES, flush=True)
        pose = None
    overrides = replay_node_overrides(args)
    if tf_topic and message_class(TF_MESSAGE) is None:   # the mount goes as parameters
        overrides = _mount_as_parameters(args.bags, tf_topic, cam_topic, config, max_bytes,
                                         overrides)
        tf_topic = None
    # The node's parameters; the plan runs its pipeline with the same (replay_plan).
    node_params = node_settings(settings, config.image_size, send_roi, det_type, bool(pose),
                                overrides)
    prediction = pipeline_settings(node_params)['prediction']
    imu_topic = recorded_imu_topic(args.bags, config, max_bytes) if prediction else None
    messages, frames, tf_mount = plan_messages(
        args.bags, det_topic, det_type, cam_topic, config.image_size, send_roi, settings, model,
        config.salvage, max_bytes, losses, (tf_topic, pose), imu_topic, node_params)
    for loss in losses:   # what --salvage left out: the replay is of the rest
        print(f'note: --salvage: {loss}')
    count = collections.Counter(m.node_input for m in messages)   # what the node is sent
    n_det = count[DETECTIONS_IN] + count[ROI_IN]
    if not n_det:
        raise ReplayError('the recording has no detection frames to send')

    ns = f'/fuzzy_yaw_replay_{os.getpid()}'
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[])
    handle = peer = None
    try:
        from rclpy.executors import SingleThreadedExecutor
        peer = _Peer(ctx, ns, det_cls, send_roi, frames, prediction, mount=bool(tf_topic),
                     poses=bool(pose), sim_clock=bool(node_params.get('use_sim_time')))
        peer.mount_planned = bool(peer.tf_pub) and tf_mount
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(peer.node)
        handle = start_node(ns, model_path, node_params, ctx, args.in_process)
        matched = spin_until(executor, lambda: node_exited(handle) or peer.matched(),
                             MATCH_TIMEOUT_S)
        if not matched or node_exited(handle):
            err = stop_node(handle).strip().splitlines()
            handle = None
            raise ReplayError('yaw_node did not start or match within '
                              f'{MATCH_TIMEOUT_S:.0f} s' + (f': {err[-1]}' if err else ''))
        sent, t_first = _send_all(executor, peer, messages, frames, args.rate, RegionOfInterest)
        elapsed = time.monotonic() - t_first  # first detection to last answer
        spin_until(executor, lambda: node_exited(handle) or peer.diag is not None
                   and int(peer.diag.get('messages_in', -1)) >= n_det
                   and int(peer.diag.get('attitude_in', -1)) >= count[ODOM_IN],
                   COUNTS_TIMEOUT_S)
    finally:
        if handle is not None:
            stop_node(handle)
        if peer is not None:   # now: left to the garbage collector, its latched /tf_static
            peer.node.destroy_node()   # would outlive the replay (callbacks make a cycle)
        ctx.try_shutdown()
    _report(args, config, model, model_path, (count, n_det), frames, peer, sent, elapsed,
            det_type, send_roi, ns)
    if prediction:
        _prediction_notes(imu_topic, messages, frames, peer.join.publish_ns, peer.diag)


def _mount_as_parameters(bags, tf_topic, cam_topic, config, max_bytes, overrides):
    """Return the overrides with the recording's mount as node parameters (unless given)."""
    if 'camera_mount' in overrides:
        print(f'note: tf2_msgs is not importable here: {tf_topic} is not sent to the node '
              f"(camera_mount {overrides['camera_mount']} given)")
        return overrides
    params = mount_parameters(bags, tf_topic, cam_topic, config.salvage, max_bytes)
    print(f'note: tf2_msgs is not importable here: {tf_topic} is not sent to the node; '
          + (('its camera mount goes as parameters: ' + ', '.join(
              f'{k} {v:g}' if isinstance(v, float) else f'{k} {v}' for k, v in params.items()))
             if params else f'no camera mount resolves from {tf_topic} either'))
    return {**overrides, **params}


def replay_node_overrides(args: Any) -> dict[str, Any]:
    """Return the node settings replay's options set: --node-param (checked), --prediction."""
    overrides = dict(getattr(args, 'node_overrides', None) or {})
    if getattr(args, 'prediction', False):
        overrides['prediction'] = True
    return overrides


def _prediction_notes(imu_topic, messages, frames, publish_ns, diag):
    """Say where the gyro came from and on which clock the node answered."""
    on_time = sum(1 for k, t in publish_ns.items()
                  if t == messages[frames[k].message_index].log_ns)
    source = (diag or {}).get('gyro_source', 'unknown (no diagnostics received)')
    print((f"prediction: gyro from the recording's {imu_topic} on the node's imu"
           if imu_topic else 'prediction: the recording has no sensor_msgs/Imu')
          + f'; the node reports gyro_source {source}')
    print("prediction: node clock = the recording's log times (/clock, use_sim_time); "
          f"{on_time} of {len(publish_ns)} answers stamped at their detection's log time")


def _report(args, config, model, model_path, sent_counts, frames, peer, sent, elapsed,
            det_type, send_roi, ns):
    """Print what was sent (sent_counts: the messages per node input, the detections)."""
    count, n_det = sent_counts
    sent_as = ('RegionOfInterest (target box)' if send_roi else
               f'{package_and_name(det_type)[1]} (raw, as recorded)')
    extra = ''.join(f', {count[kind]} {what}' for kind, what in (
        (ODOM_IN, "Odometry (the UAV's motion capture)"), (TF_STATIC_IN, 'TFMessage'),
        (IMU_IN, 'Imu'))
        if count[kind])
    print(f'replay of {", ".join(map(str, args.bags))} through yaw_node '
          f'({"in-process" if args.in_process else "child process"}, namespace {ns}), '
          f'{model.kind} model {model_path}')
    print(f'messages in: {sent} published ({n_det} {sent_as}, {count[CAMERA_INFO_IN]} '
          f'CameraInfo{extra}) in '
          f'{elapsed:.2f} s ({n_det / max(elapsed, 1e-9):.0f} detections/s'
          + (f', {args.rate:g}x real time)' if args.rate else ', as fast as possible)'))
    diag = peer.diag
    if diag:
        print(f'node: received {diag.get("messages_in")}, accepted {diag.get("accepted")}, '
              f'out of training range {diag.get("out_of_training_range")} '
              f'({_percent(diag.get("out_of_training_range_fraction"))} of accepted; the '
              f'training set itself: {_percent(diag.get("out_of_training_range_fraction_train"))}'
              f'), processing latency p50 {diag.get("latency_p50_us")} us p99 '
              f'{diag.get("latency_p99_us")} us')
    if count[ODOM_IN]:
        _pose_lines(diag or {}, count[ODOM_IN])
    matcher = peer.matcher
    if peer.join is not None:
        peer.join.finish()
    print(f'messages out: {peer.n_out} {YAW_STAMPED_TOPIC} (expected {len(frames)}: frames '
          'with a target; matched to them by '
          + ('time of arrival' if send_roi else 'detection header stamp')
          + (f', joined through {CAPTURE_STAMP_TOPIC})' if peer.join is not None else ')'))
    missing = matcher.missing()
    lost = _loss_lines(frames, missing, matcher.unexpected)
    for line in lost:
        print(f'warning: {line}')
    matched = np.array(sorted(matcher.values), dtype=int)
    if not len(matched):
        raise ReplayError('the node published no yaw for the planned frames')
    live, offline, side = _compared(model, frames, matcher, matched, peer)
    labelled = recorded_labels(args.bags, config, frames, max_message_bytes(args))
    if labelled is not None:
        _print_metrics(model, labelled, live, offline, side)
    if args.yaws:
        _write_yaws(args.yaws, frames, live, offline, labelled,
                    peer.join.publish_ns if peer.join is not None else None)
    if lost:
        raise ReplayError(f'{len(missing)} of {len(frames)} yaw outputs lost'
                          + (f' and {len(matcher.unexpected)} unexpected'
                             if matcher.unexpected else '')
                          + f'; the numbers above are of the {len(matched)} matched frames')


def _pose_lines(diag, sent):
    """Say how many of the poses sent the node took (a lost one levels frames wrongly)."""
    took = diag.get('attitude_in', 'unknown (no diagnostics received)')
    print(f'node: took {took} of {sent} poses (Odometry), {diag.get("attitude_used")} used '
          f'for frames, {diag.get("attitude_stale")} stale')
    if took != str(sent):
        print(f'warning: the node took {took} of the {sent} poses sent: frames near a lost '
              "pose are levelled with a neighbour's attitude (live vs offline differ there)")


def _compared(model, frames, matcher, matched, peer):
    """
    Print the live answers against the offline model and the plan; (live, offline, side).

    Offline: the core batch model on the box each frame's answer came from (a coasted
    frame has none). The plan: the node's pipeline run on the same inputs and clock, printed
    when the node runs on the recording's clock (its tracker on: gated, prediction).
    """
    offline, side = offline_predictions(model, frames)
    planned = np.array([f.value for f in frames], dtype=float)
    live = np.full(len(frames), np.nan)
    live[matched] = _unwrapped([from_output(matcher.values[k]) for k in matched],
                               planned[matched])
    boxed = matched[np.isfinite(offline[matched])]
    diff = np.abs(live[boxed] - offline[boxed])
    print(f'live vs offline: max |difference| {diff.max() if len(diff) else 0.0:.3g} deg over '
          f'{len(boxed)} outputs ({YAW_STAMPED_TOPIC} is radians, positive left; compared in '
          'model degrees, positive right)' + (f'; {len(matched) - len(boxed)} coasted outputs '
                                              'have no box' if len(boxed) < len(matched) else ''))
    if peer.join is not None:
        print('note: --prediction: live values are for their publish time, offline ones for '
              'the capture time')
    if peer.clock_pub is not None:
        d = np.abs(live[matched] - planned[matched])
        coasted = sum(frames[k].coasted for k in matched)
        print(f'live vs plan: {int(np.sum(d < PLAN_TOLERANCE_DEG))} of {len(matched)} outputs '
              f'equal (|difference| < {PLAN_TOLERANCE_DEG:g} deg; {coasted} coasted), max '
              f"|difference| {d.max():.3g} deg; the plan: the node's pipeline with its "
              "parameters on the recording's clock")
    return live, offline, side


def _unwrapped(live, offline):
    """
    Return the live yaws (deg) in the turn of the offline ones.

    The stamped output is a rotation (a quaternion): it carries a yaw beyond
    +-180 deg (an unclamped model far outside its training range) modulo 360.
    """
    live = np.asarray(live, dtype=float)
    turns = np.round((np.asarray(offline) - live) / 360.0)
    if turns.any():
        print(f'note: {int(np.count_nonzero(turns))} outputs beyond +-180 deg: the stamped '
              'rotation carries them modulo 360 deg, and so they are compared')
    return live + 360.0 * turns


def _loss_lines(frames, missing, unexpected, show=5):
    """Return the lines naming the frames without an answer and the answers without a frame."""
    def stamps(values):
        text = ', '.join(f'{v / NS:.9f}' for v in values[:show])
        return text + (f' and {len(values) - show} more' if len(values) > show else '')
    lines = []
    if missing:
        lines.append(f'{len(missing)} of {len(frames)} expected yaw outputs never arrived: '
                     'the frames stamped ' + stamps([frames[k].stamp_ns for k in missing])
                     + ' s; compared and measured: the matched frames only')
    if unexpected:
        lines.append(f'{len(unexpected)} yaw outputs answer no planned frame (stamped '
                     + stamps(unexpected) + ' s)')
    return lines


def _print_metrics(model, labelled, live, offline, side):
    """Print the paper's metrics of the live and offline yaws on the matched labelled frames."""
    idx, y_true = labelled
    # Labelled frames whose output arrived, with a box (a coasted one has none: left out).
    keep = np.isfinite(live[idx]) & np.isfinite(offline[idx])
    idx, y_true = idx[keep], y_true[keep]
    if not len(idx):
        return
    m_live = compute_metrics(y_true, live[idx], side[idx], model.train_cx_median_)
    m_off = compute_metrics(y_true, offline[idx], side[idx], model.train_cx_median_)
    print(f'metrics vs motion capture, live ({len(idx)} labelled outputs): '
          + format_metrics(m_live))
    print('metrics vs motion capture, offline (same samples): ' + format_metrics(m_off))


def _percent(fraction_text):
    """Return a diagnostics fraction ('0.2590') as a percentage; other text as it is."""
    try:
        return f'{float(fraction_text):.1%}'
    except (TypeError, ValueError):
        return fraction_text or 'unknown'


def _write_yaws(path, frames, live, offline, labelled, publish_ns=None):
    """Write the per-frame CSV; with prediction (publish_ns) also each answer's publish stamp."""
    labels = {}
    if labelled is not None:
        labels = dict(zip(labelled[0].tolist(), labelled[1].tolist()))
    with atomic_open(path, 'w') as handle:
        w = csv.writer(handle)
        w.writerow(['stamp', 'x1', 'y1', 'x2', 'y2', 'yaw_live_deg', 'yaw_offline_deg',
                    'yaw_deg'] + (['publish_stamp'] if publish_ns is not None else []))
        for k, frame in enumerate(frames):   # a coasted frame: no box, no offline value
            box = [''] * 4 if frame.box is None else [repr(float(v)) for v in frame.box]
            w.writerow([repr(frame.stamp_ns / NS)] + box
                       + [repr(float(live[k])) if np.isfinite(live[k]) else '',
                          repr(float(offline[k])) if np.isfinite(offline[k]) else '',
                          repr(labels[k]) if k in labels else '']
                       + ([] if publish_ns is None else
                          [f'{publish_ns[k] // NS}.{publish_ns[k] % NS:09d}'
                           if k in publish_ns else '']))
