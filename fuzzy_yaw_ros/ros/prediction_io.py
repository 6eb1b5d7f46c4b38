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
The ROS side of `prediction` (live.prediction): made only when the parameter is true.

PredictionWiring, a mixin before yaw_node's YawWiring, adds the imu/odom subscriptions and the
yaw_rate_command and yaw_correction_capture_stamp publishers (docs/prediction.md) around the
node's life cycle and its two output paths (a frame's correction, the target loss); on a
simulated clock with the timeout on it, the inputs in the order sent (ros.sim_clock).
"""

from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.qos import qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, TimeReference
from std_msgs.msg import Header

from .executors import take_waiting
from .sim_clock import SimClockInputs
from ..live import RELIABLE_INPUT_DEPTH
from ..node_interface import CAPTURE_STAMP_TOPIC, COMMAND_TOPIC, IMU_TOPIC, ODOM_TOPIC

COMMAND_FRAME = 'base_link'


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _set(stamp, ns):
    stamp.sec, stamp.nanosec = divmod(ns, 1_000_000_000)


class PredictionIO:
    """Gyro inputs, the yaw-rate command and the capture stamps of one yaw node."""

    def __init__(self, node, pipeline, guard):
        self.node, self.pipeline, self.guard = node, pipeline, guard
        self._cmd_pub = node.create_publisher(TwistStamped, COMMAND_TOPIC, 10)
        self._ref_pub = node.create_publisher(TimeReference, CAPTURE_STAMP_TOPIC, 10)
        self._cmd, self._ref, self._header = TwistStamped(), TimeReference(), Header()
        self._cmd.header.frame_id = COMMAND_FRAME
        self._ref.source = 'detections'
        self._subs = []

    def activate(self, qos: QoSProfile = qos_profile_sensor_data) -> None:
        """Subscribe to the gyro sources."""
        node, guard, p = self.node, self.guard, self.pipeline.predictor
        self._subs = [
            node.create_subscription(Imu, IMU_TOPIC, guard(
                lambda m: p.gyro('imu', _ns(m.header.stamp), m.angular_velocity.z)), qos),
            node.create_subscription(Odometry, ODOM_TOPIC, guard(
                lambda m: p.gyro('odom', _ns(m.header.stamp), m.twist.twist.angular.z)), qos),
        ]

    @property
    def inputs(self) -> list:
        """Return the gyro subscriptions (imu, odom; none before activate)."""
        return list(self._subs)

    def catch_up(self) -> None:
        """
        Take the gyro samples already waiting, before a frame.

        An executor takes one message per subscription per turn: a node behind its inputs
        would otherwise predict a frame without the samples that came before it.
        """
        for sub in self._subs:
            take_waiting(sub)

    def deactivate(self) -> None:
        """Unsubscribe from the gyro sources."""
        for sub in self._subs:
            self.node.destroy_subscription(sub)
        self._subs = []

    def destroy(self) -> None:
        """Destroy every endpoint."""
        self.deactivate()
        for pub in (self._cmd_pub, self._ref_pub):
            self.node.destroy_publisher(pub)

    def published(self) -> Header:
        """
        Return the header of a correction about to be published: stamp = the publish time.

        Publishes its capture stamp and, when there is one, the yaw-rate command.
        """
        out = self.pipeline.last_output
        h = self._header
        stamp_ns = out.stamp_ns if out is not None else self.pipeline.now_ns()
        _set(h.stamp, stamp_ns)
        ref = self._ref
        ref.header.stamp = h.stamp
        _set(ref.time_ref, out.capture_stamp_ns if out is not None else 0)
        self._ref_pub.publish(ref)
        self.command()
        return h

    def command(self) -> None:
        """Publish the yaw-rate command of the last output, if it has one."""
        out = self.pipeline.last_output
        if out is None or out.command is None:
            return
        cmd = self._cmd
        _set(cmd.header.stamp, out.stamp_ns)
        cmd.twist.angular.z = out.command
        self._cmd_pub.publish(cmd)


class PredictionWiring:
    """Prediction's endpoints around yaw_node's wiring (a mixin before YawWiring)."""

    _prediction = None   # PredictionIO, with the parameter prediction true
    _sim_clock = None    # SimClockInputs, with the timeout on the node's clock

    def _configure(self):
        super()._configure()
        if self.pipeline.settings['prediction']:
            self._prediction = PredictionIO(self, self.pipeline, self._guard)
        if self._node_timeout:
            self._sim_clock = SimClockInputs(self)

    def _activate(self):
        # The gyro subscriptions come before the detections': an executor takes the ready
        # ones in that order, so a gyro sample that arrived with a frame is used for it.
        if self._prediction is not None:
            qos = qos_profile_sensor_data
            if self.pipeline.settings['input_qos'] == 'reliable':
                qos = QoSProfile(depth=RELIABLE_INPUT_DEPTH,
                                 reliability=ReliabilityPolicy.RELIABLE)
            self._prediction.activate(qos)
        super()._activate()
        if self._sim_clock is not None:    # (on use_sim_time: the clock, gyro, detections)
            gyro = self._prediction.inputs if self._prediction is not None else []
            self._sim_clock.attach([*gyro, self._sub])

    def _deactivate(self):
        if self._sim_clock is not None:
            self._sim_clock.detach()
        if self._prediction is not None:
            self._prediction.deactivate()
        super()._deactivate()

    def _cleanup(self):
        super()._cleanup()
        self._sim_clock = None
        if self._prediction is not None:
            self._prediction.destroy()
            self._prediction = None

    def _process(self, candidates, stamp_ns, header, t0):
        # The gyro samples that came before the frame first (on a simulated clock the
        # inputs come merged in the order sent: those sent before the frame are in).
        if self._prediction is not None and not (self._sim_clock and self._sim_clock.active):
            self._prediction.catch_up()
        super()._process(candidates, stamp_ns, header, t0)

    def _publish(self, value, header):
        if self._prediction is not None:   # stamped with the publish time, capture stamp aside
            header = self._prediction.published()
        super()._publish(value, header)

    def _check_lost(self):
        was_lost = self.pipeline.lost
        super()._check_lost()
        if (self._prediction is not None and self.pipeline.lost and not was_lost
                and self.pipeline.settings['lost_target_behavior'] != 'zero'):
            self._prediction.command()     # no correction published: the command alone
