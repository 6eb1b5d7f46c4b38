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
yaw_node's outputs published as their serialized bytes (CDR), made without a message object.

rclpy publishes bytes as they are (Publisher.publish of bytes); filling a message and having
it converted and serialized costs several times that per frame (docs/performance.md, the
node at 1 kHz). The bytes are checked once against the middleware's own serialization;
should they differ, the messages are published as messages.
"""

import math
import struct
from typing import Any

from rclpy.serialization import deserialize_message

from ..msgtypes import yaw_quaternion

# CDR, little-endian (the encapsulation header), then std_msgs/Float64's one double.
_FLOAT64 = struct.Struct('<HHd')
_CDR_LE = 0x0100


def float64_bytes(value: float) -> bytes:
    """Return std_msgs/msg/Float64(data=value) serialized."""
    return _FLOAT64.pack(_CDR_LE, 0, value)


def yaw_stamped_layout(frame_id: str) -> struct.Struct:
    """
    Return the layout of geometry_msgs/msg/QuaternionStamped with this header frame_id.

    Header: stamp (int32 sec, uint32 nanosec), frame_id (uint32 length with its NUL,
    the UTF-8 bytes, NUL); then the quaternion's four doubles, aligned to 8 from the
    start of the data (after the 4-byte encapsulation header). Packed by yaw_stamped_bytes.
    """
    n = len(frame_id.encode()) + 1
    return struct.Struct(f'<HHiII{n}s{-(12 + n) % 8}x4d')


def yaw_stamped_bytes(layout: struct.Struct, sec: int, nanosec: int, frame_id: bytes,
                      z: float, w: float) -> bytes:
    """Return QuaternionStamped (x = y = 0) serialized; frame_id: its UTF-8 bytes, no NUL."""
    return layout.pack(_CDR_LE, 0, sec, nanosec, len(frame_id) + 1, frame_id + b'\0', 0.0,
                       0.0, z, w)


class NodeOutputs:
    """Publish the yaw, its standard deviation and the stamped yaw, as bytes where checked."""

    def __init__(self, yaw_pub: Any, std_pub: Any, stamped_pub: Any = None) -> None:
        from std_msgs.msg import Float64
        self._yaw_pub, self._std_pub, self._stamped_pub = yaw_pub, std_pub, stamped_pub
        self._frame_id: str | None = None
        self._layout, self._frame_bytes = yaw_stamped_layout(''), b''
        self._stamped_type: Any = stamped_pub.msg_type if stamped_pub is not None else None
        self._msg = Float64()
        self.raw = (deserialize_message(float64_bytes(-0.25), Float64) == Float64(data=-0.25)
                    and (stamped_pub is None or self._stamped_matches()))

    def yaw(self, value: float) -> None:
        """Publish one yaw: std_msgs/Float64, in the output's units and sign."""
        self._float64(self._yaw_pub, value)

    def std(self, value: float) -> None:
        """Publish the standard deviation while someone subscribes (volatile: else dropped)."""
        if _subscribed(self._std_pub):
            self._float64(self._std_pub, value)

    def stamped_wanted(self) -> bool:
        """
        Whether the stamped yaw has a subscriber: build and publish it only then.

        Volatile: a sample nobody has matched is dropped anyway.
        """
        return _subscribed(self._stamped_pub)

    def stamped(self, yaw_rad: float, sec: int, nanosec: int, frame_id: str) -> None:
        """Publish the stamped yaw (radians, positive left) of a frame (sec, nanosec)."""
        z, w = yaw_quaternion(yaw_rad)
        if self.raw:
            if frame_id != self._frame_id:
                self._layout = yaw_stamped_layout(frame_id)
                self._frame_id, self._frame_bytes = frame_id, frame_id.encode()
            self._stamped_pub.publish(yaw_stamped_bytes(self._layout, sec, nanosec,
                                                        self._frame_bytes, z, w))
            return
        msg = self._stamped_type()
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        msg.header.frame_id = frame_id
        msg.quaternion.z, msg.quaternion.w = z, w
        self._stamped_pub.publish(msg)

    def _float64(self, pub, value):
        if self.raw:
            pub.publish(float64_bytes(value))
        else:
            self._msg.data = value
            pub.publish(self._msg)

    def _stamped_matches(self):
        """Whether the bytes of a probe read back, through the middleware, as its message."""
        z, w = yaw_quaternion(math.radians(-12.5))
        try:
            data = yaw_stamped_bytes(yaw_stamped_layout('uav1/base_link'), -7, 999_999_999,
                                     b'uav1/base_link', z, w)
            msg = deserialize_message(data, self._stamped_type)
        except Exception:  # noqa: BLE001 (any failure: publish messages instead)
            return False
        return (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id,
                msg.quaternion.x, msg.quaternion.y, msg.quaternion.z,
                msg.quaternion.w) == (-7, 999_999_999, 'uav1/base_link', 0.0, 0.0, z, w)


def _subscribed(pub):
    """Whether `pub` exists and some subscriber is matched to it."""
    return pub is not None and pub.get_subscription_count() > 0
