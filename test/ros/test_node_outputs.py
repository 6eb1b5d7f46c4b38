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

"""ros.outputs: the node's outputs as serialized bytes are the messages the middleware makes."""

import copy
import math

from fuzzy_yaw_ros.msgtypes import message_class, yaw_quaternion, YAW_STAMPED
from fuzzy_yaw_ros.ros import outputs
from geometry_msgs.msg import QuaternionStamped
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64


@pytest.mark.parametrize('value', [0.0, -0.0, 1.5, -12.345678901234567, 1e-300, 359.99, math.pi])
def test_a_float64_is_the_middlewares_bytes(value):
    data = outputs.float64_bytes(value)
    assert data == serialize_message(Float64(data=value))
    assert deserialize_message(data, Float64).data == value


def _stamped(sec, nanosec, frame_id, yaw):
    msg = QuaternionStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id = frame_id
    msg.quaternion.z, msg.quaternion.w = yaw_quaternion(yaw)
    return msg


@pytest.mark.parametrize('frame_id', ['', 'a', 'base_link', 'uav1/base_link', 'ab' * 9,
                                      'kamera_vorne_\u00fc'])
def test_a_stamped_yaw_is_the_middlewares_message_for_every_frame_id_length(frame_id):
    assert message_class(YAW_STAMPED) is QuaternionStamped
    for sec, nanosec, yaw in ((0, 0, 0.0), (1_700_000_000, 999_999_999, -0.7),
                              (-5, 123, math.radians(179.9))):
        z, w = yaw_quaternion(yaw)
        layout = outputs.yaw_stamped_layout(frame_id)
        data = outputs.yaw_stamped_bytes(layout, sec, nanosec, frame_id.encode(), z, w)
        expected = _stamped(sec, nanosec, frame_id, yaw)
        assert deserialize_message(data, QuaternionStamped) == expected
        reference = serialize_message(expected)
        assert len(data) == len(reference)
        # Byte for byte but the alignment padding before the quaternion (not set by the
        # middleware: whatever its buffer held).
        text_end = 16 + len(frame_id.encode()) + 1       # header, stamp, length, text
        pad = layout.size - 4 * 8 - text_end
        assert data[:text_end] == reference[:text_end]
        assert data[text_end + pad:] == reference[text_end + pad:]


class _Publisher:
    def __init__(self, msg_type, subscribers=1):
        self.msg_type, self.sent, self.subscribers = msg_type, [], subscribers

    def publish(self, msg):   # as rclpy: the message is serialized at once (then reused)
        self.sent.append(msg if isinstance(msg, bytes) else copy.deepcopy(msg))

    def get_subscription_count(self):
        return self.subscribers


def _read(sent, msg_type):
    return [m if isinstance(m, msg_type) else deserialize_message(m, msg_type) for m in sent]


@pytest.mark.parametrize('raw', [True, False])
def test_node_outputs_publish_bytes_or_messages_alike(raw):
    yaw, std, stamped = (_Publisher(Float64), _Publisher(Float64, subscribers=0),
                         _Publisher(QuaternionStamped))
    out = outputs.NodeOutputs(yaw, std, stamped)
    assert out.raw                                  # the check passed with this middleware
    out.raw = raw
    out.yaw(2.5)
    out.std(0.4)                                    # nobody subscribes: not published
    std.subscribers = 1
    out.std(0.3)
    assert out.stamped_wanted()
    out.stamped(-0.2, 12, 34, 'base_link')
    out.stamped(0.1, 13, 0, 'uav2/base_link')       # a new frame id: a new layout
    stamped.subscribers = 0
    assert not out.stamped_wanted()                 # nobody subscribes: not built
    assert not outputs.NodeOutputs(yaw, std).stamped_wanted()   # no stamped output
    assert all(isinstance(m, bytes) == raw for p in (yaw, std, stamped) for m in p.sent)
    assert [m.data for m in _read(yaw.sent, Float64)] == [2.5]
    assert [m.data for m in _read(std.sent, Float64)] == [0.3]
    assert _read(stamped.sent, QuaternionStamped) == [_stamped(12, 34, 'base_link', -0.2),
                                                      _stamped(13, 0, 'uav2/base_link', 0.1)]


def test_bytes_the_middleware_reads_otherwise_are_not_used(monkeypatch):
    monkeypatch.setattr(outputs, 'yaw_stamped_layout',
                        lambda frame_id: outputs.struct.Struct(f'<HHiII{len(frame_id) + 1}s4d'))
    out = outputs.NodeOutputs(_Publisher(Float64), _Publisher(Float64),
                              _Publisher(QuaternionStamped))
    assert not out.raw                   # (no padding: the quaternion would be misread)
    assert outputs.NodeOutputs(_Publisher(Float64), _Publisher(Float64)).raw   # no stamped
