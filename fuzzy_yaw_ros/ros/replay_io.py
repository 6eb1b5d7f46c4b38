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
What replay and `fly --live` share: the node under test and its answers.

A yaw_node as a child process (or thread), spinning until a condition holds, and the matching
of stamped outputs to frames by stamp, so a lost output is named, not shifted onto the next.
"""

import bisect
import collections
import os
import subprocess
import sys
import threading
import time
from typing import Any, Callable, Optional, Sequence

from ..live.mount import TF_STATIC_TOPIC
from ..msgtypes import message_class, quaternion_yaw, YAW_STAMPED
from ..node_interface import CAPTURE_STAMP_TOPIC

NS = 1_000_000_000


def stamp_ns(header: Any) -> int:
    """Return a std_msgs Header's stamp in integer nanoseconds."""
    return header.stamp.sec * NS + header.stamp.nanosec


# The yaw (radians, REP-103: positive left) of the node's stamped type (msgtypes.YAW_STAMPED).
STAMPED_VALUE = {
    'geometry_msgs/msg/QuaternionStamped': lambda m: quaternion_yaw(m.quaternion.z,
                                                                    m.quaternion.w),
}


def stamped_output() -> tuple[type, Callable[[Any], float]]:
    """Return (class, yaw of a message) of the node's stamped output."""
    return message_class(YAW_STAMPED), STAMPED_VALUE[YAW_STAMPED]


class OutputMatcher:
    """
    The node's stamped outputs matched to the planned frames by header stamp.

    `keys` are the frames' detection stamps (ns), in sending order; equal
    stamps are matched in order (the sender keeps at most one of them in
    flight). `add` files an output; `missing()` names the frames that got none;
    `unexpected` holds the stamps of outputs that belong to no planned frame.
    """

    def __init__(self, keys: Sequence[int]) -> None:
        self._waiting: collections.defaultdict[int, collections.deque[int]] = \
            collections.defaultdict(collections.deque)
        for k, key in enumerate(keys):
            self._waiting[key].append(k)
        self.n_frames = len(keys)
        self.values: dict[int, float] = {}      # frame index -> published value
        self.unexpected: list[int] = []  # output stamps without a frame

    def frame_of(self, stamp: int, value: float) -> int | None:
        """Return the frame index an output with this stamp answers (None: no frame)."""
        queue = self._waiting.get(stamp)
        return queue.popleft() if queue else None

    def add(self, stamp: int, value: float) -> int | None:
        """File one output; return its frame index, or None if it answers no planned frame."""
        k = self.frame_of(stamp, value)
        if k is None:
            self.unexpected.append(stamp)
        else:
            self.values[k] = value
        return k

    def missing(self) -> list[int]:
        """Return the indices of the frames without an output, in order."""
        return [k for k in range(self.n_frames) if k not in self.values]


class ArrivalMatcher(OutputMatcher):
    """
    Outputs of RegionOfInterest frames, which carry no header of their own.

    The node stamps their twin with its clock at arrival, so an output belongs
    to the last RegionOfInterest published at or before its stamp; exact when
    the sender waits for each answer before the next frame (one in flight).
    `sent(k, t_ns)` records when frame k (None: a message that expects no
    answer) went out, on the system clock the node stamps with.
    """

    def __init__(self, n_frames: int) -> None:
        super().__init__([])
        self.n_frames = n_frames
        self._times: list[int] = []
        self._frames: list[int | None] = []

    def sent(self, k: int | None, t_ns: int) -> None:
        """Record that frame k (or an unanswered message, None) was published at t_ns."""
        self._times.append(t_ns)
        self._frames.append(k)

    def frame_of(self, stamp: int, value: float) -> int | None:
        """Return the frame sent last at or before `stamp`, unless it is answered already."""
        i = bisect.bisect_right(self._times, stamp) - 1
        k = self._frames[i] if i >= 0 else None
        return None if k is None or k in self.values else k


class CaptureStampJoin:
    """
    The outputs of a predicting node (`prediction`) matched to frames by capture stamp.

    With prediction the stamped output carries the node's publish time; beside each
    the node publishes a TimeReference on yaw_correction_capture_stamp (header.stamp =
    that publish time, time_ref = the capture stamp of the detection it came from).
    The two topics arrive in either order: whichever comes first waits for the other,
    then `matcher` files the value under the capture stamp.
    """

    def __init__(self, matcher: OutputMatcher) -> None:
        self.matcher = matcher
        self._captures: dict = {}   # publish stamp -> capture stamp (reference first)
        self._values: dict = {}     # publish stamp -> value (output first)
        self.publish_ns: dict[int, int] = {}   # frame index -> its answer's publish stamp

    def output(self, stamp: int, value: float) -> Optional[int]:
        """File an output stamped `stamp` (publish time); its frame index once joined."""
        capture = self._captures.pop(stamp, None)
        if capture is None:
            self._values[stamp] = value
            return None
        return self._joined(stamp, capture, value)

    def reference(self, stamp: int, capture: int) -> Optional[int]:
        """File a TimeReference (publish stamp, capture stamp); a frame index once joined."""
        if stamp not in self._values:
            self._captures[stamp] = capture
            return None
        return self._joined(stamp, capture, self._values.pop(stamp))

    def _joined(self, stamp, capture, value):
        k = self.matcher.add(capture, value)
        if k is not None:
            self.publish_ns[k] = stamp
        return k

    def subscribe(self, node: Any, ns: str, qos: Any,
                  answered: Callable[[Optional[int]], Any]) -> None:
        """Subscribe `node` to ns's capture stamps; `answered(k)` gets each joined frame."""
        from sensor_msgs.msg import TimeReference
        self.sub = node.create_subscription(
            TimeReference, f'{ns}/{CAPTURE_STAMP_TOPIC}', lambda m: answered(
                self.reference(stamp_ns(m.header), time_ns(m.time_ref))), qos)

    def matched(self) -> bool:
        """Return whether the node's capture-stamp publisher has matched the subscription."""
        return self.sub.get_publisher_count() > 0

    def finish(self) -> None:
        """File the outputs whose capture stamp never came as answering no frame (unexpected)."""
        self.matcher.unexpected.extend(sorted(self._values))
        self._values.clear()


def time_ns(t: Any) -> int:
    """Return a builtin_interfaces Time as integer nanoseconds."""
    return t.sec * NS + t.nanosec


def spin_until(executor: Any, condition: Callable[[], bool], timeout: float,
               between: Callable[[], None] | None = None) -> bool:
    """
    Spin `executor` until condition() holds (True) or `timeout` seconds pass (False).

    between(), when given, runs before each spin while the condition does not hold (a check
    of the node process, a message sent again).
    """
    deadline = time.monotonic() + timeout
    while not condition():
        left = deadline - time.monotonic()
        if left <= 0:
            return False
        if between is not None:
            between()
        executor.spin_once(timeout_sec=min(0.01, left))
    return True


# prctl(2): the signal a process gets when its parent dies.
PR_SET_PDEATHSIG = 1


CLOCK_TOPIC = '/clock'     # what a use_sim_time node reads its time from
# The waits a peer of a child node shares (replay and fly --live; wall clock):
MATCH_TIMEOUT_S = 30.0     # for the child node to match the peer's topics
# after the last message, for the node's 1 Hz diagnostics to count every message sent (a node
# stalled at the end answers late, and its first message then can be stale)
COUNTS_TIMEOUT_S = 10.0
# on a simulated clock (the recording's or the flight's): a detection goes out this long after
# its /clock sample, so the node's clock has reached the frame when the frame arrives
CLOCK_LEAD_S = 0.002


def private_topic(ns: str, topic: str) -> str:
    """Return the name start_node gives the global `topic` of its node in `ns`."""
    return f'{ns}{topic}'


def start_node(ns: str, model_path: Any, node_params: dict[str, Any], ctx: Any,
               in_process: bool = False) -> tuple[Any, ...]:
    """
    Start yaw_node in namespace `ns`: a child process, or a thread in `ctx`; a handle.

    Its global inputs are remapped into `ns` (/tf_static to `ns`/tf_static, and with
    use_sim_time /clock to `ns`/clock), so that only this sender feeds them: a robot's or
    another replay's latched mount on the same domain never reaches the node.
    """
    params = {'model_path': str(model_path), **node_params}
    topics = (TF_STATIC_TOPIC, CLOCK_TOPIC) if params.get('use_sim_time') else (TF_STATIC_TOPIC,)
    remap = [arg for t in topics for arg in ('-r', f'{t}:={private_topic(ns, t)}')]
    if in_process:
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter

        from .yaw_node import YawNode
        node = YawNode(context=ctx, namespace=ns, cli_args=['--ros-args', *remap],
                       parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        thread = threading.Thread(target=_spin_quietly, args=(executor,), daemon=True)
        thread.start()
        return ('thread', node, executor, thread)
    cmd = [sys.executable, '-m', 'fuzzy_yaw_ros.ros.yaw_node', '--ros-args', '-r',
           f'__ns:={ns}', *remap, '--log-level', 'warn']
    for k, v in params.items():
        cmd += ['-p', f'{k}:={_param_text(v)}']
    proc = subprocess.Popen(cmd, env=dict(os.environ), start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_ends_with(os.getpid()))
    return ('process', proc)


def _ends_with(parent_pid):
    """
    Return a preexec_fn: the child gets SIGTERM when its parent dies (Linux prctl).

    A replay or fly --live killed (SIGTERM, SIGKILL) never reaches stop_node: without it the
    node (its own session) would live on, orphaned. Where prctl is missing, nothing changes.
    (Linux sends it when the thread that started the child ends: replay and fly start it
    from their main thread.)
    """
    def set_death_signal():
        import ctypes
        import signal
        try:
            ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM))
        except (OSError, AttributeError):
            return
        if os.getppid() != parent_pid:     # the parent died before prctl took effect
            os._exit(1)
    return set_death_signal


def _spin_quietly(executor):
    try:
        executor.spin()
    except Exception:  # the context went down at the end of the replay
        pass


def _param_text(v):
    if isinstance(v, str):
        return v if v else "''"
    return repr(v)


def node_exited(handle: tuple[Any, ...]) -> bool:
    """Return whether a child-process node has exited."""
    return handle[0] == 'process' and handle[1].poll() is not None


def stop_node(handle: tuple[Any, ...]) -> str:
    """Stop the node of start_node; return a child process's stderr ('' for a thread)."""
    if handle[0] == 'thread':
        _, node, executor, thread = handle
        executor.shutdown(timeout_sec=1.0)
        thread.join(timeout=2.0)
        node.destroy_node()
        return ''
    import signal
    proc = handle[1]
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        _, err = proc.communicate()
    return err or ''
