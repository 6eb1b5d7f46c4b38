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
The ROS side of the camera mount and the attitude (live.mount).

MountWiring, a mixin before yaw_node's YawWiring, subscribes at configure (the mount is static,
so also while a managed node is inactive) to /tf_static with tf2's static QoS when tf2_msgs
imports, and to imu or odom; it warns once per cause, at the 1 Hz diagnostics tick, when a
camera model runs on a default or contradicted pitch (docs/node.md, the camera mount).
"""

import collections
import importlib
import math
import time
from typing import Any, Optional

from nav_msgs.msg import Odometry
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, qos_profile_sensor_data, QoSProfile,
                       ReliabilityPolicy)
from sensor_msgs.msg import Imu

from .executors import take_waiting
from ..data.mount import StaticTransform
from ..live import RELIABLE_INPUT_DEPTH, TF_STATIC_TOPIC
from ..live.mount import MAX_HELD_FRAMES
from ..node_interface import IMU_TOPIC, ODOM_TOPIC

TF_STATIC_QOS = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
NO_TF2_MSGS = f'tf2_msgs is not installed: {TF_STATIC_TOPIC} is not read'


def tf_message_class() -> Optional[type]:
    """Return tf2_msgs.msg.TFMessage, or None when tf2_msgs does not import."""
    try:
        return importlib.import_module('tf2_msgs.msg').TFMessage
    except (ImportError, AttributeError):
        return None


def static_transforms(msg: Any) -> list:
    """Return the StaticTransform records of one tf2_msgs/TFMessage."""
    out = []
    for t in msg.transforms:
        tr, r = t.transform.translation, t.transform.rotation
        out.append(StaticTransform(t.header.frame_id, t.child_frame_id, (tr.x, tr.y, tr.z),
                                   (r.x, r.y, r.z, r.w)))
    return out


class MountWiring:
    """/tf_static around yaw_node's wiring (a mixin before YawWiring)."""

    _tf_sub = None
    _attitude_sub = None
    _held: Any = ()   # frames waiting for their attitude: (frame args, held since)

    def _configure(self):
        super()._configure()
        tf_message = tf_message_class()
        if tf_message is None:
            self.pipeline.mounts.problem = NO_TF2_MSGS
            self.get_logger().info(f'{NO_TF2_MSGS}; the camera pitch comes from camera_mount '
                                   f"({self.pipeline.settings['camera_mount']})")
            return
        self._tf_sub = self.create_subscription(
            tf_message, TF_STATIC_TOPIC, self._guard(self._on_tf_static), TF_STATIC_QOS)

    def _cleanup(self):
        if self._tf_sub is not None:
            self.destroy_subscription(self._tf_sub)
            self._tf_sub = None
        super()._cleanup()

    def _activate(self):
        # Subscribed before the detections: an orientation and a frame ready together are
        # taken in that order (the executor serves entities in creation order).
        source = self.pipeline.settings['attitude_source']
        self._held = collections.deque()
        if source == 'none':
            super()._activate()
            return
        qos = qos_profile_sensor_data
        if self.pipeline.settings['input_qos'] == 'reliable':
            qos = QoSProfile(depth=RELIABLE_INPUT_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        msg_type, topic, callback = ((Imu, IMU_TOPIC, self._on_imu) if source == 'imu'
                                     else (Odometry, ODOM_TOPIC, self._on_odom))
        self._attitude_sub = self.create_subscription(msg_type, topic, self._guard(callback),
                                                      qos)
        super()._activate()

    def _deactivate(self):
        self._held = collections.deque()
        if self._attitude_sub is not None:
            self.destroy_subscription(self._attitude_sub)
            self._attitude_sub = None
        super()._deactivate()

    def _process(self, candidates, stamp_ns, header, t0):
        # The orientations that came before this frame first: an executor serving the
        # detections' backlog would otherwise level it with an older one.
        sub = self._attitude_sub
        if sub is not None:     # (bounded: a flood of them does not hold the frame back)
            take_waiting(sub)
        pipeline = self.pipeline
        if (sub is not None and stamp_ns and pipeline.camera_mode and pipeline.attitude.waits_for(
                stamp_ns, pipeline.settings['attitude_max_age'])):
            # Newer than the newest orientation: wait for the one after it (as tf2's message
            # filter waits for a transform), so the attitude is interpolated at the stamp.
            self._held.append((candidates, stamp_ns, header, t0, time.monotonic()))
            if len(self._held) > MAX_HELD_FRAMES:
                super()._process(*self._held.popleft()[:4])
            return
        self._release(math.inf)
        super()._process(candidates, stamp_ns, header, t0)

    def _release(self, upto_ns, older_than=-math.inf):
        """Process the held frames stamped up to `upto_ns` or held since before `older_than`."""
        held = self._held
        while held and (held[0][1] <= upto_ns or held[0][4] < older_than):
            super()._process(*held.popleft()[:4])

    def _check_lost(self):
        if self._held:    # held longer than attitude_max_age: go on without the next one
            self._release(-math.inf, time.monotonic() - self.pipeline.settings['attitude_max_age'])
        super()._check_lost()

    def _on_imu(self, msg):
        if msg.orientation_covariance[0] == -1.0:     # REP-145: no orientation estimate
            self.pipeline.attitude.reject()
            return
        self._attitude(msg.header.stamp, msg.orientation)

    def _on_odom(self, msg):
        pose = msg.pose.pose
        self._attitude(msg.header.stamp, pose.orientation, pose.position.z)

    def _attitude(self, stamp, q, height=math.nan):
        stamp_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        if self.pipeline.attitude.take(stamp_ns, q.x, q.y, q.z, q.w, height) and self._held:
            self._release(stamp_ns)

    def _on_tf_static(self, msg):
        if self.pipeline is not None:
            self.pipeline.tf_static(static_transforms(msg))

    def _publish_diagnostics(self):
        super()._publish_diagnostics()
        text = self.pipeline.mount_warning() if self.pipeline is not None else None
        if text:
            self.get_logger().warning(text)
