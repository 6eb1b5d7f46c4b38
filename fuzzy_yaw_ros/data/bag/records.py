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

"""Typed records the reader returns (NamedTuples: they unpack like the tuples they replace)."""

from dataclasses import dataclass
from typing import NamedTuple

from ..mount import StaticTransform  # noqa: F401 (defined beside the mount that reads it)

Record = tuple[str, int, bytes]  # (topic, log_time_ns, rawdata): what record batches hold
Box = tuple[float, float, float, float]  # x1, y1, x2, y2 in pixels
# (class_id, score, box): a core.selection.Candidate as the bag decoders build it (a plain tuple)
Hypothesis = tuple[str, float, Box]
# (stamp_ns, x, y, z, qx, qy, qz, qw) of a PoseStamped or TransformStamped
StampedPose = tuple[int, float, float, float, float, float, float, float]
# The chunk index of one MCAP file: [(chunk record offset, record length, {channel id: file
# offset of its message index} or None, length of the chunk's message index records)]
ChunkIndex = list[tuple[int, int, dict[int, int] | None, int]]


class RawMessage(NamedTuple):
    """
    One recorded message, still serialized: what Bag.messages and iter_raw_messages yield.

    Record batches (Bag.record_batches, the extraction's hot path) hold plain
    (topic, log_time_ns, rawdata) tuples instead: the same fields without the
    type, built without a constructor call per message.
    """

    topic: str
    msgtype: str
    log_time_ns: int  # when the recorder received it (the bag's log time)
    rawdata: bytes  # CDR, zstd message compression undone (bytes or memoryview)


class CameraInfoFields(NamedTuple):
    """
    The fields of a sensor_msgs/CameraInfo the package uses.

    Both the fast decoder (decoders.decode_camera_info) and the generic
    extractor (extractors.generic_camera_info) return this record: a new field
    is added here and in those two functions.
    """

    stamp_ns: int
    width: int
    height: int
    distortion_model: str = ''
    d: tuple = ()
    k: tuple = (0.0,) * 9   # row-major 3x3; all zeros = uncalibrated
    frame_id: str = ''      # the optical frame, as /tf_static names it


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag: name, type, message count, and how it is defined."""

    name: str
    msgtype: str
    count: int
    definition: str  # 'stored', 'none'

    def describe(self) -> str:
        """'name (type, n msgs)'."""
        return f'{self.name} ({self.msgtype}, {self.count} msgs)'


class TopicScan(NamedTuple):
    """What reading every record of one topic found (scan_topics)."""

    messages: int
    first_ns: int | None  # earliest receive (log) time; None when no message was read
    last_ns: int | None


@dataclass(frozen=True)
class BagScan:
    """A recording as `info` describes it: the bag, its topics, and what its records hold."""

    path: str
    storage: str       # 'mcap' or 'sqlite3'
    compression: str   # as Bag.compression names it
    files: int         # storage files
    notes: list        # what the reader did or found that the user should know
    topics: list       # TopicInfo per topic, by name (counts: the bag's own index)
    stats: dict        # topic name -> TopicScan (counts: the records read)
    loss: str | None = None    # what a salvage could not read, else None
    counts_indexed: bool = True  # topics' counts come from an index, not from the reading

    @property
    def messages_read(self) -> int:
        """Return how many records were read over all topics."""
        return sum(s.messages for s in self.stats.values())

    @property
    def messages_declared(self) -> int:
        """Return how many messages the recording's index declares."""
        return sum(t.count for t in self.topics)
