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

"""fly --live's records (waits, pacing, lost outputs) and its Detection2DArray."""

from typing import Any, Sequence

# (wall) The longest wait for an answer the node owes the flight. A node stopped for a while (a
# loaded machine) answers late, the more so as a frame sent meanwhile may wait for the
# middleware's repair (measured: answered 1.9-2.5 s after the stop ended): 5 s was too short for
# stops from about 2.5 s on; 15 s covers stops of 12 s.
ANSWER_TIMEOUT_S = 15.0
# An event published later than this behind its flight time: the flight fell behind real time
# (a starved machine), so what the live node saw was not the scenario's timing.
LATE_EVENT_S = 0.1


class Waits:
    """On the simulated clock: how long the flight waited for the outputs the node owed it."""

    def __init__(self) -> None:
        self.n, self.n_timed_out, self.max_wait_s = 0, 0, 0.0
        self.off_clock = 0     # answers (prediction) stamped at another time than their frame's
        self.early_losses = 0  # loss outputs that came before the flight's own node said them
        self.clock_resent = 0  # /clock samples sent again during the waits (flight_live)

    def add(self, waited_s: float, answered: bool) -> None:
        """Count one wait of `waited_s` (wall), which ended with the outputs or timed out."""
        self.n += 1
        self.n_timed_out += not answered
        self.max_wait_s = max(self.max_wait_s, waited_s)

    def record(self) -> dict:
        """Return {'clock': 'sim', 'waits', 'waits_timed_out', 'max_wait_s', ...}."""
        return {'clock': 'sim', 'waits': self.n, 'waits_timed_out': self.n_timed_out,
                'max_wait_s': round(self.max_wait_s, 4), 'timeout_s': ANSWER_TIMEOUT_S,
                'answers_off_clock': self.off_clock, 'losses_early': self.early_losses,
                'clock_resent': self.clock_resent}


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


def lost_outputs(link: Any) -> dict[str, Any]:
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
