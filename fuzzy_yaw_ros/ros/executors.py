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
A lighter executor for the node: one wait set, every ready message taken per wake-up.

DrainExecutor takes every message of each ready subscription (up to MAX_TAKEN) and calls its
callback directly;
timers, services and events stay with a stock executor run whenever a timer is due. The node's
`executor` parameter picks it (docs/performance.md, the node's executor).
"""

import contextlib
import time
from typing import Any, cast, ContextManager

from rclpy.context import Context
from rclpy.exceptions import InvalidHandle
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.guard_condition import GuardCondition
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.subscription import Subscription

from ..live.settings import EXECUTOR_CHOICES

MAX_WAIT_NS = 100_000_000  # ns: how long a wait may last with no timer due (Ctrl-C checks)
# Messages one subscription hands its callback at most in one go (a drain per wake-up, the
# catch-up before a frame): a flood on one topic (/tf_static, CameraInfo, the imu) that comes
# in faster than it is taken cannot keep the others waiting. A bound, not a budget.
MAX_TAKEN = 1000


class DrainExecutor:
    """Subscriptions drained per wake-up; everything else to a stock executor."""

    def __init__(self, context: Context | None = None) -> None:
        self._stock = SingleThreadedExecutor(context=context)
        self._context = self._stock.context
        self._nodes: list[Node] = []
        # In every wait: never an empty wait set, and shutdown() wakes the wait.
        self._wake = GuardCondition(None, None, context=self._context)

    @property
    def context(self) -> Context:
        """Return the rclpy context the executor runs in."""
        return self._context

    def add_node(self, node: Node) -> bool:
        """Serve `node` (its subscriptions here, the rest through the stock executor)."""
        self._stock.add_node(node)
        self._nodes.append(node)
        return True

    def remove_node(self, node: Node) -> None:
        """Stop serving `node`."""
        self._stock.remove_node(node)
        self._nodes.remove(node)

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        """Wake a wait in progress and stop the stock executor (idempotent)."""
        with contextlib.suppress(InvalidHandle):
            self._wake.trigger()
        return self._stock.shutdown(timeout_sec)

    def spin(self) -> None:
        """Serve the nodes until the context is shut down (Ctrl-C), then shut down."""
        try:
            while self._context.ok():
                self.spin_once()
        finally:
            # Now, while the context's handles live: the stock executor's own
            # finalizer would otherwise destroy its guard condition after them.
            self.shutdown(timeout_sec=0)

    def _timeout_ns(self):
        """Return how long the next wait may last: until the next timer is due."""
        due = [t.time_until_next_call() for n in self._nodes for t in n.timers]
        return max(0, min([d for d in due if d is not None] + [MAX_WAIT_NS]))  # None: canceled

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """Wait once; take and handle every ready message; run timers that are due."""
        subs = [s for n in self._nodes for s in n.subscriptions]
        start, due = time.monotonic_ns(), self._timeout_ns()
        timeout = due if timeout_sec is None else int(timeout_sec * 1e9)
        with contextlib.ExitStack() as stack:
            for s in subs:
                stack.enter_context(s.handle)
            stack.enter_context(self._wake.handle)
            stack.enter_context(cast(ContextManager[Any], self._context.handle))
            wait_set = _rclpy.WaitSet(len(subs), 1, 0, 0, 0, 0, self._context.handle)
            wait_set.clear_entities()
            for s in subs:
                wait_set.add_subscription(s.handle)
            wait_set.add_guard_condition(self._wake.handle)
            wait_set.wait(timeout)
            if not self._context.ok():
                raise ExternalShutdownException()
            ready = wait_set.get_ready_entities('subscription')
        try:
            for s in subs:
                if s.handle.pointer in ready:   # (what is left of a flood: at the next wake-up)
                    take_waiting(s, MAX_TAKEN)
        except RuntimeError:
            # A signal's handler (rclpy's, SIGINT/SIGTERM) shut the context down under a take
            # or a callback's publish: the end of the spin, as at the wait above.
            if self._context.ok():
                raise
            raise ExternalShutdownException() from None
        # A timer is due once the wait and the draining outlasted the time it had left: one
        # clock read here instead of asking every timer again (a timer on a simulated clock
        # that ran ahead is served at the next wake-up, at most a wait later).
        if not ready or time.monotonic_ns() - start >= due:
            self._stock.spin_once(timeout_sec=0)


def take_waiting(sub: Any, most: int = MAX_TAKEN) -> int:
    """Hand the messages `sub` holds (at most `most`) to its callback, oldest first: how many."""
    with_info = getattr(sub, '_callback_type', None) is Subscription.CallbackType.WithMessageInfo
    for n in range(most):
        with sub.handle:
            taken = sub.handle.take_message(sub.msg_type, sub.raw)
        if taken is None:
            return n
        if with_info:
            sub.callback(*taken)
        else:
            sub.callback(taken[0])
    return most


# The choices of the node's `executor` parameter (live.SETTINGS), lightest first.
EXECUTORS = {'drain': DrainExecutor, 'single': SingleThreadedExecutor}


def make_executor(node: Node) -> Any:
    """Return the executor `node`'s `executor` parameter names (the default without one)."""
    name = node.get_parameter('executor').value if node.has_parameter('executor') else None
    return EXECUTORS[name or EXECUTOR_CHOICES[0]](context=node.context)
