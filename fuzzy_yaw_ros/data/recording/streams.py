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

"""Per-topic bookkeeping of one extraction: stamps, counts, the pose fast path."""

from collections.abc import Callable
from typing import NamedTuple

from ..summary import StreamSummary
from ..sync import PoseTrack

NS = 1_000_000_000


def format_stamp_ns(ns: int | None) -> str:
    """'1717243200.100' (seconds) for a stamp in ns, '-' when there is none."""
    return '-' if ns is None else f'{ns / NS:.3f}'


class Stream:
    """First/last header stamps and receive times of one topic."""

    __slots__ = ('topic', 'msgtype', 'n', 'first', 'last', 'first_log', 'last_log', 'track')

    def __init__(self, topic, msgtype, track=None):
        self.topic, self.msgtype, self.track = topic, msgtype, track
        self.n = 0
        self.first = self.last = self.first_log = self.last_log = None

    def see(self, stamp: int | None, log: int) -> None:
        """Count one message: its header stamp (None without a header) and receive time."""
        self.n += 1
        if self.first_log is None:
            self.first_log = log
        self.last_log = log
        if stamp is not None:
            if self.first is None or stamp < self.first:
                self.first = stamp
            if self.last is None or stamp > self.last:
                self.last = stamp

    def summary(self) -> StreamSummary:
        """Return what the stream saw (a pose stream's stamps: its track's)."""
        if self.track is not None:  # pose streams keep their stamps in the track
            self.first, self.last = self.track.first, self.track.last_ever
        return StreamSummary(self.topic, self.msgtype, self.n, _seconds(self.first),
                             _seconds(self.last), _seconds(self.first_log),
                             _seconds(self.last_log))


def _seconds(ns):
    return None if ns is None else ns / NS


class PoseTopic(NamedTuple):
    """
    What the per-message loop needs of one pose topic, unpacked in one step.

    The loop holds it as a plain tuple in this field order (see Extraction.run).

    unpack, k, lengths: a fixed layout (bag.pose_layout) learnt from the
    stream's own messages, which reads a pose in one call; until it is learnt
    (unpack None), and for messages that do not fit it, the decoder reads
    (Extraction._decode_pose). PoseTrack deletes from the front of its lists
    in place, so the bound appends stay valid.
    """

    track: PoseTrack
    stream: Stream
    unpack: Callable[[bytes], tuple] | None  # -> (endianness, sec, nsec, *lengths, pose)
    k: int                                   # where the pose values start in that tuple
    lengths: tuple | None                    # the string lengths the layout holds for
    stamps: list                             # track.stamps
    add_stamp: Callable[[int], None]         # track.stamps.append
    add_value: Callable[[tuple], None]       # track.values.append
