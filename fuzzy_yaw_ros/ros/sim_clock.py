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

"""A node on a simulated clock: its /clock, gyro and detection inputs in sent order."""

from typing import Any

from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

# This node's own /clock reader keeps this many samples (the time source's keeps one).
CLOCK_DEPTH = 1000
# Messages one merge hands on at most (the rest at the next message the executor takes).
MAX_MERGED = 5000


def _ignore(msg):
    """Drop a message (the time source's own /clock reader: this one sets the clock)."""


def _take(sub):
    with sub.handle:
        return sub.handle.take_message(sub.msg_type, sub.raw)


class SimClockInputs:
    """
    The /clock, gyro and detection inputs of a node on a simulated clock, in sent order.

    rclpy's time source reads /clock at depth 1, and an executor takes each subscription's
    messages in its own order (the clock first): a loaded node answered a frame on a clock
    sent after it, or ran the timeout check it made due before the frame. This one reads
    every /clock sample itself (the time source's reader silenced) and hands the samples and
    the other inputs on merged by source timestamp (one sender, one clock); each sample runs
    the target-timeout timer if it made it due, as an executor would (its 50 ms grid).
    """

    def __init__(self, node: Any) -> None:
        self.node, self._clock = node, node.get_clock()
        self._time_source_sub = None   # rclpy's time source's /clock reader, silenced
        self._set_clock = None         # its callback: sets the node's clock to a sample
        self._clock_sub = None         # this node's /clock reader
        self._streams: list = []       # [(subscription, handler(message))], ties in this order

    @property
    def active(self) -> bool:
        """Return whether the inputs go through the merge (use_sim_time, /clock read here)."""
        return self._clock_sub is not None

    def attach(self, inputs: list) -> None:
        """
        Merge /clock with `inputs` (subscriptions, in the order a tie is taken), if sim time.

        Each subscription's callback becomes the merge; its own handles its messages.
        """
        ts_sub = next((s for s in self.node.subscriptions if s.msg_type is Clock), None)
        if not self._clock.ros_time_is_active or ts_sub is None:   # use_sim_time false
            return
        self._time_source_sub, self._set_clock = ts_sub, ts_sub.callback
        ts_sub.callback = _ignore
        qos = QoSProfile(depth=CLOCK_DEPTH, reliability=ReliabilityPolicy.BEST_EFFORT)
        self._clock_sub = self.node.create_subscription(Clock, ts_sub.topic_name,
                                                        self._merger(0), qos)
        guard = getattr(self.node, '_guard', None)     # the node's callback guard, if any
        self._streams = [(self._clock_sub, guard(self._tick) if guard else self._tick)]
        for sub in inputs:
            self._streams.append((sub, sub.callback))
            sub.callback = self._merger(len(self._streams) - 1)

    def detach(self) -> None:
        """Give the subscriptions their callbacks and the time source its reader back."""
        for sub, handler in self._streams[1:]:
            sub.callback = handler
        if self._clock_sub is not None:
            self.node.destroy_subscription(self._clock_sub)
            if self._time_source_sub in self.node.subscriptions:
                self._time_source_sub.callback = self._set_clock
        self._clock_sub, self._time_source_sub, self._streams = None, None, []

    def _tick(self, msg):
        """Set the node's clock to a /clock sample; run the target-timeout timer if due."""
        self._set_clock(msg)
        timer = self.node._lost_timer
        if timer.is_ready():
            with timer.handle:
                timer.handle.call_timer()    # its next call, as an executor's run sets it
            timer.callback()

    def _merger(self, index):
        """Return the callback of stream `index`: the merge, from its message."""
        return lambda msg, info: self._merge(index, msg, info)

    def _merge(self, index: int, msg: Any, info: Any) -> None:
        """
        Handle stream `index`'s message an executor took and every one waiting, in sent order.

        A message is handled when no other stream holds one sent earlier; on a tie, the
        earlier stream first (the clock).
        """
        streams = self._streams
        heads = [(msg, info) if i == index else _take(sub) for i, (sub, _) in enumerate(streams)]
        for _ in range(MAX_MERGED):
            ready = [i for i, h in enumerate(heads) if h is not None]
            if not ready:
                return
            i = min(ready, key=lambda j: heads[j][1]['source_timestamp'])
            streams[i][1](heads[i][0])
            heads[i] = _take(streams[i][0])
        for i, h in enumerate(heads):      # a flood: those in hand now, the rest later
            if h is not None:
                streams[i][1](h[0])
