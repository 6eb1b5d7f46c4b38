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

"""A flood on one topic is taken a bounded share at a time: the detections are not starved."""

from fuzzy_yaw_ros.ros.executors import MAX_TAKEN, take_waiting
from fuzzy_yaw_ros.ros.mount_io import MountWiring


class _Flood:
    """A subscription stand-in holding `n` waiting messages."""

    msg_type, raw = object, False

    def __init__(self, n):
        self.left, self.got = n, []
        self.handle = self

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def take_message(self, msg_type, raw):
        if not self.left:
            return None
        self.left -= 1
        return (len(self.got), None)

    def callback(self, msg):
        self.got.append(msg)


def test_take_waiting_hands_over_at_most_its_bound_then_the_rest_next_time():
    flood = _Flood(2 * MAX_TAKEN + 5)
    assert take_waiting(flood) == MAX_TAKEN and len(flood.got) == MAX_TAKEN
    assert take_waiting(flood) == MAX_TAKEN
    assert take_waiting(flood) == 5 and flood.got == list(range(2 * MAX_TAKEN + 5))
    assert take_waiting(flood) == 0


class _Frames:
    def _process(self, candidates, stamp_ns, header, t0):
        self.processed.append((candidates, stamp_ns))


class _Node(MountWiring, _Frames):
    def __init__(self, sub):
        self._attitude_sub, self.processed, self.pipeline = sub, [], None


class _Pipeline:
    camera_mode = False


def test_a_flood_of_orientations_does_not_hold_the_frame_back():
    """The orientations waiting before a frame are taken: a bounded number of them."""
    flood = _Flood(5 * MAX_TAKEN)      # an imu publishing far faster than the node takes it
    node = _Node(flood)
    node.pipeline = _Pipeline()
    node._held = ()
    node._process('candidates', 0, None, 0.0)
    assert node.processed == [('candidates', 0)]
    assert len(flood.got) == MAX_TAKEN        # the rest comes before the next frames
