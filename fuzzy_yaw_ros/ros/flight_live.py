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

eval.flight's loop in real time against yaw_node as a child process over loopback DDS;
outputs are matched to frames by stamp, and a lost output is named and fails the run
(docs/flight.md).
"""

import math
import os
import sys
import time
from typing import Any, Sequence

import numpy as np

from .replay_io import node_exited, spin_until, start_node, stop_node
from ..errors import LiveFlightError  # noqa: F401 (raised here; importable from here)
from ..eval.flight import fly, node_settings_for, scene_camera
from ..live import FLIGHT_NODE_SETTINGS, from_output, to_output
from ..msgtypes import DETECTION_ARRAY, HOW_TO_GET, message_class, quaternion_yaw

MATCH_TIMEOUT_S = 30.0
# An event published later than this behind its flight time: the flight fell behind real time
# (a starved machine), so what the live node saw was not the scenario's timing.
LATE_EVENT_S = 0.1
# The node's diagnostics a live flight keeps (its counters and, with prediction, the tracker's).
DIAGNOSTICS_KEPT = ('messages_in', 'accepted', 'published', 'prediction', 'gyro_source',
                    'gyro_age_s', 'tracker_innovation_rms_deg', 'tracker_restarts',
                    'prediction_horizon_s', 'prediction_horizon_clamped')


class LiveNode:
    """The node link of eval.flight.fly for a yaw_node child process, paced in real time."""

    def __init__(self, name, model_path, settings, start_epoch, ctx, det_cls):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import QuaternionStamped, TwistStamped
        from sensor_msgs.msg import CameraInfo, Imu, TimeReference

        self.name, self.settings = name, dict(settings)
        self._det_cls, self._info_cls = det_cls, CameraInfo
        self._epoch_ns = int(round(start_epoch * 1e9))
        self.ns = f'/fuzzy_yaw_fly_{os.getpid()}_{name}'
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.node = rclpy.create_node('fuzzy_yaw_fly', context=ctx)
        self.det_pub = self.node.create_publisher(det_cls, f'{self.ns}/detections', qos)
        self.info_pub = self.node.create_publisher(CameraInfo, f'{self.ns}/camera/camera_info',
                                                   qos)
        self.prediction = bool(self.settings.get('prediction'))
        self._received, self._refs, self._commands = [], {}, {}
        self.stamp_to_frame, self.frame_values, self.unmatched = {}, {}, 0
        self.node_published = None
        self.node_diagnostics = {}
        self.n_received = 0
        self.yaw_sub = self.node.create_subscription(
            QuaternionStamped, f'{self.ns}/yaw_correction_stamped', self._on_stamped, qos)
        self._other_subs = [self.node.create_subscription(
            DiagnosticArray, '/diagnostics', self._on_diagnostics, qos)]
        if self.prediction:
            self._imu_cls = Imu
            self.imu_pub = self.node.create_publisher(Imu, f'{self.ns}/imu', qos)
            self._other_subs += [
                self.node.create_subscription(
                    TimeReference, f'{self.ns}/yaw_correction_capture_stamp',
                    lambda m: self._refs.__setitem__(_ns(m.header.stamp), _ns(m.time_ref)), qos),
                self.node.create_subscription(
                    TwistStamped, f'{self.ns}/yaw_rate_command',
                    lambda m: self._commands.__setitem__(_ns(m.header.stamp),
                                                         m.twist.angular.z), qos)]
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.node)
        params = {k: self.settings[k] for k in FLIGHT_NODE_SETTINGS}
        params.update(detection_type='detection2d_array', input_qos='reliable',
                      publish_stamped=True)
        self.handle = start_node(self.ns, model_path, params, ctx)
        self.t0 = None
        self._shift_ns = 0
        self.n_sent = 0
        self.pacing = Pacing()

    def start(self, camera: Any, stamp_ns: int) -> None:
        """Wait for the node; give it the camera; start the flight clock."""
        ok = spin_until(self.executor, lambda: node_exited(self.handle) or (
            self.det_pub.get_subscription_count() > 0
            and self.info_pub.get_subscription_count() > 0
            and self.yaw_sub.get_publisher_count() > 0), MATCH_TIMEOUT_S)
        if not ok or node_exited(self.handle):
            err = self.stop().strip().splitlines()
            raise LiveFlightError(f'yaw_node did not start or match within '
                                  f'{MATCH_TIMEOUT_S:.0f} s' + (f': {err[-1]}' if err else ''))
        # Two topics are not ordered for us: the first frame must find the size known.
        self.info_pub.publish(self._info(camera, stamp_ns))
        self._spin_for(1.0)
        self.t0 = time.monotonic()
        # The node's clock is the wall clock: the flight's stamps (from its start epoch) move
        # to the wall time of their flight time, so that capture, gyro and now agree.
        self._shift_ns = time.time_ns() - self._epoch_ns

    def _spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.01, end - time.monotonic()))

    def _wait(self, t, paced=True):
        """Spin until the wall clock reaches flight time t (paced: count how late it is)."""
        due = self.t0 + t
        if paced:
            self.pacing.add(time.monotonic() - due)
        while True:
            left = due - time.monotonic()
            if left <= 0:
                self.executor.spin_once(timeout_sec=0)
                return
            self.executor.spin_once(timeout_sec=min(left, 0.005))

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

    def gyro(self, t: float, stamp_ns: int, rate: float) -> None:
        """Publish the UAV's yaw rate as sensor_msgs/Imu angular_velocity.z (prediction on)."""
        if not self.prediction:
            return
        self._wait(t)
        msg = self._imu_cls()
        stamp_ns += self._shift_ns
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        msg.header.frame_id = 'base_link'
        msg.angular_velocity.z = float(rate)
        self.imu_pub.publish(msg)

    def detections(self, t: float, k: int,
                   dets: Sequence[Any],
                   stamp_ns: int) -> None:
        """Publish frame k's Detection2DArray when it is due."""
        self._wait(t)
        stamp_ns += self._shift_ns
        self.det_pub.publish(detection_array(self._det_cls, dets, stamp_ns))
        self.stamp_to_frame[stamp_ns] = k
        self.n_sent += 1

    def _on_stamped(self, msg):
        # msgtypes.YAW_STAMPED (QuaternionStamped): REP-103 radians whatever the output
        # convention; back to the convention of yaw_correction.
        s = self.settings
        yaw_left = quaternion_yaw(msg.quaternion.z, msg.quaternion.w)
        value = to_output(-math.degrees(yaw_left), s['output_units'], s['output_sign'])
        self._received.append((time.monotonic(), _ns(msg.header.stamp), value))

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.startswith(self.ns + '/'):
                values = {kv.key: kv.value for kv in status.values}
                self.node_diagnostics = {k: values[k] for k in DIAGNOSTICS_KEPT if k in values}
                self.node_published = int(values['published'])

    def answers(self, t: float) -> list[Any]:
        """Return the outputs received by flight time t: (arrival time, value, command)."""
        self._wait(t, paced=False)
        return self._take()

    def _take(self):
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
            if k is None:
                self.unmatched += 1                 # a lost-target 0 or a stamp we never sent
            else:
                self.frame_values[k] = value
            out.append((w - self.t0, value, self._commands.pop(stamp, None)))
        self._received = keep
        return out

    def drain(self, quiet_s: float = 0.5, limit_s: float = 5.0) -> list[Any]:
        """Answers still on their way when the flight ended (too late to steer it)."""
        end = time.monotonic() + limit_s
        last = time.monotonic()
        out = []
        while time.monotonic() < end and time.monotonic() - last < quiet_s:
            self.executor.spin_once(timeout_sec=0.01)
            if self._received:
                out += self._take()
                last = time.monotonic()
        return [(t, v) for t, v, _ in out if v is not None]

    def node_count(self, timeout_s: float = 3.0) -> Any:
        """Wait for a diagnostics message after the flight; return the node's `published`."""
        self.node_published = None
        end = time.monotonic() + timeout_s
        while self.node_published is None and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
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
        err = stop_node(self.handle) if self.handle is not None else ''
        self.handle = None
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        return err


class Pacing:
    """How late the flight's events went out behind their flight time (wall clock)."""

    def __init__(self, late_s: float = LATE_EVENT_S) -> None:
        self.late_s, self.n, self.n_late, self.max_late_s = late_s, 0, 0, 0.0

    def add(self, lateness_s: float) -> None:
        """Count one event `lateness_s` behind its due time (<= 0: on time)."""
        self.n += 1
        self.max_late_s = max(self.max_late_s, lateness_s)
        self.n_late += lateness_s > self.late_s

    def record(self) -> dict:
        """Return {'events', 'late_events', 'late_threshold_s', 'max_late_s', 'real_time'}."""
        return {'events': self.n, 'late_events': self.n_late, 'late_threshold_s': self.late_s,
                'max_late_s': round(self.max_late_s, 4), 'real_time': self.n_late == 0}


def lost_outputs(link: LiveNode) -> dict[str, Any]:
    """
    Return {'count', 'frames'}: corrections the node published that never arrived.

    count: the node's own `published` (diagnostics) minus the corrections received (None when
    no diagnostics came); frames: the frames (index) whose answer is missing, up to 20 named,
    the frames with a UGV candidate sent and no answer.
    """
    if link.node_published is None:
        return {'count': None, 'frames': []}
    count = max(0, link.node_published - link.n_received)
    frames = []
    if count:
        answered = set(link.frame_values)
        frames = sorted(k for k in link.stamp_to_frame.values() if k not in answered)[:20]
    return {'count': count, 'frames': frames}


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def detection_array(cls: type[Any],
                    dets: Sequence[Any],
                    stamp_ns: int) -> Any:
    """Return a vision_msgs Detection2DArray of (class_id, score, (x1, y1, x2, y2)) detections."""
    from vision_msgs.msg import Detection2D, ObjectHypothesisWithPose
    msg = cls()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.header.frame_id = 'camera_optical_frame'
    for class_id, score, (x1, y1, x2, y2) in dets:
        det = Detection2D()
        det.header = msg.header
        det.bbox.center.position.x = (x1 + x2) / 2.0
        det.bbox.center.position.y = (y1 + y2) / 2.0
        det.bbox.size_x = x2 - x1
        det.bbox.size_y = y2 - y1
        hyp = ObjectHypothesisWithPose()
        hyp.hypothesis.class_id = class_id
        hyp.hypothesis.score = float(score)
        det.results.append(hyp)
        msg.detections.append(det)
    return msg


def fly_live(scn: Any, controller: Any, settings: dict[str, Any] | None,
             progress: Any = None) -> Any:
    """Fly `scn` with `controller`'s model in a yaw_node child process; return the Flight."""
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
        link = LiveNode(controller.name, controller.model_path,
                        node_settings_for(scn.sim, settings), scn.sim.start_epoch, ctx, det_cls)
        link.start(scene_camera(scn.sim), int(round(scn.sim.start_epoch * 1e9)))
        flight = fly(scn, link, progress)
        flight.outputs.extend(link.drain())
        link.node_count()
        flight.node_counters = link.counters()
        flight.node_counters['outputs_lost'] = lost_outputs(link)
        pacing = flight.node_counters['pacing']
        if not pacing['real_time']:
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
