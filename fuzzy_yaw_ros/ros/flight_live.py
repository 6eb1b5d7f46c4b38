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
`fuzzy-yaw fly --live`: the closed loop with the real yaw_node process.

eval.flight's loop against yaw_node as a child process over loopback DDS, on a simulated
clock (the default: /clock at each event's flight time, the flight waits for the node) or in
real time; outputs are matched to frames by stamp, and a lost output is named and fails the
run (docs/flight.md).
"""

import collections
import math
import os
import sys
import time
from typing import Any, Sequence

import numpy as np

from .flight_pacing import ANSWER_TIMEOUT_S, detection_array, lost_outputs, Pacing, Waits
from .replay_io import (CLOCK_LEAD_S, CLOCK_TOPIC, COUNTS_TIMEOUT_S, MATCH_TIMEOUT_S,
                        node_exited, private_topic, spin_until, start_node, stop_node)
from ..core import load_model
from ..errors import LiveFlightError  # noqa: F401 (raised here; importable from here)
from ..eval.flight import fly, in_process_node, node_settings_for, scene_camera
from ..live import FLIGHT_NODE_SETTINGS, from_output, to_output
from ..msgtypes import DETECTION_ARRAY, HOW_TO_GET, message_class, quaternion_yaw

CLOCKS = ('sim', 'wall')   # --live-clock: the node on the flight's /clock, or in real time
# On the simulated clock the flight waits at most ANSWER_TIMEOUT_S (wall) for an answer the
# node owes it, and meanwhile sends its clock again this often (wall): the node's /clock reader
# is best effort, and a sample sent while the node was stalled can be lost for good.
CLOCK_RESEND_S = 0.1
# The node's diagnostics a live flight keeps (its counters and, with prediction, the tracker's).
DIAGNOSTICS_KEPT = ('messages_in', 'accepted', 'published', 'prediction', 'gyro_source',
                    'gyro_age_s', 'tracker_innovation_rms_deg', 'tracker_restarts',
                    'prediction_horizon_s', 'prediction_horizon_clamped')


class LiveNode:
    """
    The node link of eval.flight.fly for a yaw_node child process.

    clock 'wall': paced in real time. clock 'sim': the node runs with use_sim_time, the flight
    publishes its /clock at every event's flight time, and `shadow` (the flight's own
    InProcessNode) says what the node owes by then: the flight waits for it, so every answer
    belongs to its flight time whatever the load (answer time = flight time + `delay_s`).
    """

    def __init__(self, name, model_path, settings, start_epoch, ctx, det_cls, clock='wall',
                 shadow=None, delay_s=0.0):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import QuaternionStamped

        self.name, self.settings = name, dict(settings)
        self.sim, self.shadow, self.delay_s = clock == 'sim', shadow, delay_s
        self._det_cls = det_cls
        self._epoch_ns = int(round(start_epoch * 1e9))
        self.ns = f'/fuzzy_yaw_fly_{os.getpid()}_{name}'
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.node = rclpy.create_node('fuzzy_yaw_fly', context=ctx)
        self.prediction = bool(self.settings.get('prediction'))
        self._received, self._refs, self._commands = [], {}, {}
        self._answer_stamps, self._sent_t = set(), {}
        self.heard = collections.Counter()     # corrections, refs, commands received
        self.owed = collections.Counter()      # the same, owed by the node (sim clock)
        self._losses_taken = collections.Counter()   # loss outputs taken: corrections, commands
        self._losses_held = set()       # the kinds of a loss output held (it came early)
        self.stamp_to_frame, self.frame_values, self.unmatched = {}, {}, 0
        # On the simulated clock, as InProcessNode's: (publish time, frame, model degrees).
        self.published = [] if self.sim else None
        self.node_published = None
        self.node_diagnostics = {}
        self._diagnostics = None      # the newest diagnostics values of the node
        self.n_received = 0
        self.yaw_sub = self.node.create_subscription(
            QuaternionStamped, f'{self.ns}/yaw_correction_stamped', self._on_stamped, qos)
        self._other_subs = [self.node.create_subscription(
            DiagnosticArray, '/diagnostics', self._on_diagnostics, qos)]
        self._endpoints(qos)
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.node)
        params = {k: self.settings[k] for k in FLIGHT_NODE_SETTINGS}
        params.update(detection_type='detection2d_array', input_qos='reliable',
                      publish_stamped=True)
        if 'yaw_rate_gain' in self.settings:   # the flight's gain (node_settings_for)
            params['yaw_rate_gain'] = self.settings['yaw_rate_gain']
        if self.sim:     # the node's clock and its target timeout: the flight's time
            params.update(use_sim_time=True, target_timeout_clock='node')
        self.handle = start_node(self.ns, model_path, params, ctx)
        self.t0 = None
        self._shift_ns = 0
        self._clock_t = None
        self.n_sent = 0
        self.pacing = Waits() if self.sim else Pacing()

    def _endpoints(self, qos):
        """Create the inputs (detections, CameraInfo, imu, /clock) and prediction's outputs."""
        from geometry_msgs.msg import TwistStamped
        from sensor_msgs.msg import CameraInfo, Imu, TimeReference

        node, ns = self.node, self.ns
        self._info_cls = CameraInfo
        if self.sim:    # the first writer: what the middleware has to send goes out in order
            from rosgraph_msgs.msg import Clock
            self._clock_msg = Clock()
            self.clock_pub = node.create_publisher(Clock, private_topic(ns, CLOCK_TOPIC), qos)
        self.det_pub = node.create_publisher(self._det_cls, f'{ns}/detections', qos)
        self.info_pub = node.create_publisher(CameraInfo, f'{ns}/camera/camera_info', qos)
        if self.prediction:
            self._imu_cls = Imu
            self.imu_pub = node.create_publisher(Imu, f'{ns}/imu', qos)
            self._other_subs += [
                node.create_subscription(TimeReference, f'{ns}/yaw_correction_capture_stamp',
                                         self._on_ref, qos),
                node.create_subscription(TwistStamped, f'{ns}/yaw_rate_command',
                                         self._on_command, qos)]

    def start(self, camera: Any, stamp_ns: int) -> None:
        """Wait for the node; give it the camera; start the flight clock."""
        ok = spin_until(self.executor, lambda: node_exited(self.handle) or (
            self.det_pub.get_subscription_count() > 0
            and self.info_pub.get_subscription_count() > 0
            and self.yaw_sub.get_publisher_count() > 0
            and (not self.sim or self.clock_pub.get_subscription_count() > 0)),
            MATCH_TIMEOUT_S)
        if not ok or node_exited(self.handle):
            err = self.stop().strip().splitlines()
            raise LiveFlightError(f'yaw_node did not start or match within '
                                  f'{MATCH_TIMEOUT_S:.0f} s' + (f': {err[-1]}' if err else ''))
        # Two topics are not ordered for us: the first frame must find the size known.
        self.info_pub.publish(self._info(camera, stamp_ns))
        self._spin_for(1.0)
        if self.shadow is not None:
            self.shadow.camera_info(0.0, camera)
        self.t0 = time.monotonic()
        # On the wall clock the flight's stamps (from its start epoch) move to the wall time
        # of their flight time, so that capture, gyro and now agree; on /clock they stay.
        self._shift_ns = 0 if self.sim else time.time_ns() - self._epoch_ns

    def _spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if self.sim:     # the node's /clock reader is best effort: tell it more than once
                self._tick(0.0, again=True)
            self.executor.spin_once(timeout_sec=min(0.01, end - time.monotonic()))

    def _tick(self, t, again=False):
        """Set the node's clock (use_sim_time) to flight time t; it never goes back."""
        if self._clock_t is not None and (t < self._clock_t or t == self._clock_t and not again):
            return
        self._clock_t = t
        c = self._clock_msg.clock
        c.sec, c.nanosec = divmod(self._epoch_ns + int(round(t * 1e9)), 1_000_000_000)
        self.clock_pub.publish(self._clock_msg)

    def _wait(self, t, paced=True):
        """Wall clock: spin until it reaches flight time t (paced: count how late it is)."""
        self._check_alive(t)
        if self.sim:
            self._tick(t)
            self.executor.spin_once(timeout_sec=0)
            return
        due = self.t0 + t
        if paced:
            self.pacing.add(time.monotonic() - due)
        while True:
            left = due - time.monotonic()
            if left <= 0:
                self.executor.spin_once(timeout_sec=0)
                return
            self.executor.spin_once(timeout_sec=min(left, 0.005))

    def _settle(self, frame_ns=None):
        """
        Wait (simulated clock) until the node has published what the shadow says it owes.

        frame_ns: the detection stamp of a frame just sent that the shadow answered: its own
        answer must be among them.
        """
        owed = self.owed
        for _, value, command in self.shadow.answers(self._clock_t):
            owed['corrections'] += value is not None
            owed['refs'] += value is not None and self.prediction
            owed['commands'] += command is not None and self.prediction

        def done():
            return (all(self.heard[k] >= owed[k] for k in owed)
                    and (frame_ns is None or self._answered(frame_ns)))

        if done():
            return
        t0 = time.monotonic()
        ok = self._spin_sending_clock(done)
        self.pacing.add(time.monotonic() - t0, ok)
        if not ok:      # named at the end (outputs_lost); wait for nothing more of them
            for k in owed:
                owed[k] = min(owed[k], self.heard[k])

    def _spin_sending_clock(self, done):
        """
        Spin until done() (True) or ANSWER_TIMEOUT_S (False), re-sending the clock.

        A node stopped for a while (a loaded machine) can lose the /clock samples sent
        meanwhile (its reader is best effort), and a loss the node owes at that time would
        never come: the flight sends nothing else while it waits. Every CLOCK_RESEND_S the
        sample goes out again (the same time: the node's clock does not move).
        """
        resend = time.monotonic() + CLOCK_RESEND_S

        def between():
            nonlocal resend
            self._check_alive(self._clock_t)
            if time.monotonic() >= resend:
                self._tick(self._clock_t, again=True)
                self.pacing.clock_resent += 1
                resend = time.monotonic() + CLOCK_RESEND_S
        return spin_until(self.executor, done, ANSWER_TIMEOUT_S, between)

    def _check_alive(self, t):
        """Raise LiveFlightError (the node stopped, its last stderr line) if the node exited."""
        if self.handle is None or not node_exited(self.handle):
            return
        import signal
        code = self.handle[1].returncode
        err = self.stop().strip().splitlines()
        when = 'after the flight' if t is None else f'at flight time {t:.2f} s'
        if code >= 0:
            how = f'exited ({code})'
        else:       # a real-time signal has no name in signal.Signals
            names = {int(s): s.name for s in signal.Signals}
            how = f'was killed ({names.get(-code, f"signal {-code}")})'
        raise LiveFlightError(f'{self.name}: yaw_node {how} {when}; the flight stopped'
                              + (f': {err[-1]}' if err and code > 0 else ''))

    def _answered(self, frame_ns):
        """Whether the node's answer to the frame stamped frame_ns is here (whole)."""
        if not self.prediction:
            return frame_ns in self._answer_stamps
        return any(capture == frame_ns and stamp in self._answer_stamps
                   and stamp in self._commands for stamp, capture in self._refs.items())

    def _info(self, camera, stamp_ns):
        """Return the CameraInfo of a core.camera CameraModel (K, D, P = [K | 0], R = I)."""
        k = camera.K
        msg = self._info_cls(width=int(camera.width), height=int(camera.height),
                             distortion_model=camera.distortion_model, d=list(camera.d),
                             k=k.ravel().tolist(), r=np.eye(3).ravel().tolist(),
                             p=np.hstack([k, np.zeros((3, 1))]).ravel().tolist())
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        msg.header.frame_id = 'camera_optical_frame'
        return msg

    def captured(self, k: int, bearing_deg: float, ugv_box: tuple[float, ...] | None,
                 rate_deg_s: float = 0.0) -> None:
        """Return the live node knows nothing of the truth."""

    def camera_info(self, t: float, camera: Any) -> None:
        """Publish the CameraInfo when it is due."""
        self._wait(t)
        self.info_pub.publish(self._info(camera, self._epoch_ns + int(round(t * 1e9))))
        if self.shadow is not None:
            self.shadow.camera_info(t, camera)
            self._settle()

    def gyro(self, t: float, stamp_ns: int, rate: float) -> None:
        """Publish the UAV's yaw rate as sensor_msgs/Imu angular_velocity.z (prediction on)."""
        if self.prediction or self.sim:   # on /clock every pose sample ticks the node's clock
            self._wait(t)
        if self.prediction:
            msg = self._imu_cls()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns + self._shift_ns,
                                                                    1_000_000_000)
            msg.header.frame_id = 'base_link'
            msg.angular_velocity.z = float(rate)
            self.imu_pub.publish(msg)
        if self.shadow is not None:
            self.shadow.gyro(t, stamp_ns, rate)
            self._settle()

    def detections(self, t: float, k: int,
                   dets: Sequence[Any],
                   stamp_ns: int) -> None:
        """Publish frame k's Detection2DArray when it is due."""
        self._wait(t)
        if self.sim:     # its /clock sample and the gyro's before it reach the node first
            spin_until(self.executor, lambda: False, CLOCK_LEAD_S)
        sent_ns = stamp_ns + self._shift_ns
        self.det_pub.publish(detection_array(self._det_cls, dets, sent_ns))
        self.stamp_to_frame[sent_ns] = k
        self._sent_t[sent_ns] = t
        self.n_sent += 1
        if self.shadow is not None:
            n = len(self.shadow.published)
            self.shadow.detections(t, k, dets, stamp_ns)
            self._settle(sent_ns if len(self.shadow.published) > n else None)

    def _on_stamped(self, msg):
        # msgtypes.YAW_STAMPED (QuaternionStamped): REP-103 radians whatever the output
        # convention; back to the convention of yaw_correction.
        s = self.settings
        yaw_left = quaternion_yaw(msg.quaternion.z, msg.quaternion.w)
        value = to_output(-math.degrees(yaw_left), s['output_units'], s['output_sign'])
        stamp = _ns(msg.header.stamp)
        self._received.append((time.monotonic(), stamp, value))
        self._answer_stamps.add(stamp)
        self.heard['corrections'] += 1

    def _on_ref(self, msg):
        self._refs[_ns(msg.header.stamp)] = _ns(msg.time_ref)
        self.heard['refs'] += 1

    def _on_command(self, msg):
        self._commands[_ns(msg.header.stamp)] = msg.twist.angular.z
        self.heard['commands'] += 1

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.startswith(self.ns + '/'):
                self._diagnostics = {kv.key: kv.value for kv in status.values}
                if int(self._diagnostics.get('messages_in', -1)) >= self.n_sent:
                    self._take_diagnostics()   # else: before the node took the last frames

    def _take_diagnostics(self):
        values = self._diagnostics
        self.node_diagnostics = {k: values[k] for k in DIAGNOSTICS_KEPT if k in values}
        self.node_published = int(values['published'])

    def answers(self, t: float) -> list[Any]:
        """Return the outputs received by flight time t: (arrival time, value, command)."""
        self._wait(t, paced=False)
        return self._take()

    def _take(self, hold=True):
        out = []
        keep = []
        for w, stamp, value in self._received:
            self.n_received += 1
            capture = self._refs.pop(stamp, None) if self.prediction else stamp
            if self.prediction and capture is None and time.monotonic() - w < 0.5:
                keep.append((w, stamp, value))      # its capture stamp is still on the way
                self.n_received -= 1
                continue
            k = self.stamp_to_frame.get(capture)
            if k is None and hold and self._early('corrections'):
                keep.append((w, stamp, value))      # a loss before the flight's node says it
                self.n_received -= 1
                if self.prediction:
                    self._refs[stamp] = capture
                continue
            t_out = self._answer_time(w, stamp, capture, k)
            if k is None:
                self.unmatched += 1                 # a lost-target 0 or a stamp we never sent
            else:
                self.frame_values[k] = value
                if self.published is not None:    # as InProcessNode's: (publish time, k, deg)
                    self.published.append((t_out - self.delay_s, k,
                                           -math.degrees(self.yaw_left_rad(value))))
            out.append((t_out, value, self._commands.pop(stamp, None)))
        self._received = keep
        if self.sim:    # a command without a correction: the yaw-rate command at a loss
            for stamp in [s for s in self._commands if s not in self._answer_stamps]:
                if hold and self._early('commands'):
                    break
                out.append(((stamp - self._epoch_ns) * 1e-9 + self.delay_s, None,
                            self._commands.pop(stamp)))
        return out

    def _early(self, kind):
        """
        Whether a loss's output (`kind`) came before the flight's own node owes it (sim clock).

        Such an output waits until it does: the flight takes what the node owes by the time
        of each event (it waits for what is missing, and holds what came early), so a node
        that ran ahead of the flight (its timer on a /clock sample the flight had not yet
        handled) steers it at the same event as in process. Counted once per loss held.
        """
        if self.shadow is None:
            return False
        if self._losses_taken[kind] < self.shadow.pipeline.counters.lost_events:
            self._losses_taken[kind] += 1
            self._losses_held.discard(kind)
            return False
        if kind not in self._losses_held:
            self._losses_held.add(kind)
            self.pacing.early_losses += 1
        return True

    def _answer_time(self, wall, stamp, capture, k):
        """Return the flight time an output reaches the autopilot."""
        if not self.sim:
            return wall - self.t0
        if self.prediction or k is None:     # stamped with the node's (simulated) time
            if k is not None and stamp != self._epoch_ns + int(round(self._sent_t[capture] * 1e9)):
                self.pacing.off_clock += 1       # the node's clock was not the frame's time
            return (stamp - self._epoch_ns) * 1e-9 + self.delay_s
        return self._sent_t[capture] + self.delay_s   # the capture stamp: answered when sent

    def drain(self, quiet_s: float = 0.5, limit_s: float = 5.0) -> list[Any]:
        """Answers still on their way when the flight ended (too late to steer it)."""
        end = time.monotonic() + limit_s
        last = time.monotonic()
        out = []
        while time.monotonic() < end and time.monotonic() - last < quiet_s:
            self.executor.spin_once(timeout_sec=0.01)
            if self._received:
                out += self._take(hold=False)
                last = time.monotonic()
        return [(t, v) for t, v, _ in out if v is not None]

    def node_count(self) -> Any:
        """
        Return the node's `published` from a diagnostics message after the flight (or None).

        The first message that counts every detection sent (_on_diagnostics), waited for up
        to COUNTS_TIMEOUT_S; after that, the newest one (a node that lost detections on the
        way never counts them all).
        """
        self.node_published, self._diagnostics = None, None
        spin_until(self.executor, lambda: self.node_published is not None, COUNTS_TIMEOUT_S,
                   lambda: self._check_alive(None))
        if self.node_published is None and self._diagnostics is not None:
            self._take_diagnostics()
        return self.node_published

    def yaw_left_rad(self, value: float) -> float:
        """Return a published value as a turn in radians, positive = left (CCW)."""
        s = self.settings
        return -math.radians(from_output(value, s['output_units'], s['output_sign']))

    def estimates(self, n_frames: int) -> Any:
        """(n_frames,) the node's answer per frame (model degrees), matched by stamp."""
        out = np.full(n_frames, np.nan)
        for k, value in self.frame_values.items():
            out[k] = -math.degrees(self.yaw_left_rad(value))
        return out

    def counters(self) -> dict[str, Any]:
        """Return what this side saw and the node's own count of published corrections."""
        return {'detections_sent': self.n_sent, 'outputs_received': self.n_received,
                'outputs_unmatched': self.unmatched, 'node_published': self.node_published,
                'node_diagnostics': self.node_diagnostics, 'pacing': self.pacing.record()}

    def stop(self) -> str:
        """Stop the node and this peer; return the node's stderr."""
        if self.node is None:       # stopped already
            return ''
        err = stop_node(self.handle) if self.handle is not None else ''
        self.handle = None
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        self.node = None
        return err


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def fly_live(scn: Any, controller: Any, settings: dict[str, Any] | None,
             progress: Any = None, clock: str = 'sim') -> Any:
    """
    Fly `scn` with `controller`'s model in a yaw_node child process; return the Flight.

    clock: 'sim' (the node on the flight's /clock, the flight waiting for its answers) or
    'wall' (in real time).
    """
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')  # a local tool
    import rclpy

    det_cls = message_class(DETECTION_ARRAY)
    if det_cls is None:
        raise LiveFlightError('--live publishes vision_msgs/msg/Detection2DArray: the '
                              'vision_msgs package is not importable here; to get it: '
                              + HOW_TO_GET['vision_msgs'])
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[])
    link = None
    try:
        shadow = None
        if clock == 'sim':   # the flight's own node says what the real one owes, and when
            shadow = in_process_node(controller, load_model(controller.model_path), scn,
                                     settings or {})
        link = LiveNode(controller.name, controller.model_path,
                        node_settings_for(scn.sim, settings, scn.flight), scn.sim.start_epoch,
                        ctx, det_cls, clock, shadow, scn.flight.node_delay_ms / 1e3)
        link.start(scene_camera(scn.sim), int(round(scn.sim.start_epoch * 1e9)))
        flight = fly(scn, link, progress)
        link.node_count()      # first: the node has then taken every frame, and drain()
        flight.outputs.extend(link.drain())    # gets the answers of a node stalled at the end
        flight.node_counters = link.counters()
        flight.node_counters['outputs_lost'] = lost_outputs(link)
        pacing = flight.node_counters['pacing']
        if clock == 'wall' and not pacing['real_time']:
            late_ms = pacing['late_threshold_s'] * 1e3
            sys.stderr.write(
                f'fly --live: {controller.name}: the flight fell behind real time '
                f"({pacing['late_events']} of {pacing['events']} events more than "
                f"{late_ms:.0f} ms late, up to {pacing['max_late_s']:.3f} s): the machine "
                'is loaded, the live numbers carry that delay\n')
        flight.estimate_deg = link.estimates(len(scn.frame_t))
    finally:
        if link is not None:
            link.stop()
        ctx.try_shutdown()
    flight.controller = f'{controller.name} (live)'
    return flight
