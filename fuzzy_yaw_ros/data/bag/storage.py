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

"""The storage seam (``Storage``): one backend per format, picked by reader.STORAGES."""

from collections.abc import Callable, Collection, Iterable, Iterator
import os
from pathlib import Path
from typing import Any, Protocol, TypeVar

from rosbags.interfaces import Connection
from rosbags.rosbag2 import Reader

from . import rosbags_adapter as rosbags
from .inflate import InflateError, MessageInflater, ZSTD_MAGIC
from .records import Record, TopicInfo
from .sqlite_scan import BATCH

T = TypeVar('T')


class Storage(Protocol):
    """One recording's storage files, as the reader (reader.Bag) uses them."""

    storage_id: str    # 'mcap' or 'sqlite3' (rosbag2's storage_identifier)
    salvaged: bool     # read past damage (salvage.py), record by record
    indexed: bool      # topic counts come from an index (else: what could be read)
    notes: list[str]   # what the backend did that the user should know
    file_count: int
    compression: str   # as `info` names it

    def topics(self) -> list[TopicInfo]:
        """List a TopicInfo per topic, sorted by name."""

    def connections(self, topics: Collection[str]) -> list[Connection]:
        """Return the stored definitions of those topics (rosbags connections), or []."""

    def record_batches(self, topics: Collection[str]) -> Iterator[list[Record]]:
        """Yield lists of (topic, log_time_ns, rawdata) of those topics in storage order."""

    def loss(self) -> str | None:
        """Say what could not be read (one line), or None when nothing was lost."""

    def quirks(self) -> list[str]:
        """Describe rows the counts leave out (for `info`, which reads every record)."""

    def close(self) -> None:
        """Release the files (idempotent)."""


class RosbagsStorage:
    """A storage rosbags opened: its index gives topics, counts and definitions."""

    storage_id = 'mcap'
    salvaged = False
    indexed = True

    def __init__(self, path: str | os.PathLike[str], reader: Reader, max_message_bytes: int,
                 notes: list[str]) -> None:
        self.path = Path(path)
        self.reader: Any = reader  # the rosbags Reader; None once closed
        self.max_message_bytes = max_message_bytes
        self.notes = notes
        self.message_compression = reader.compression_mode == 'message' or \
            self._sniff_message_compression()

    def first_message(self) -> bytes | None:
        """Return the first stored message's bytes (to sniff MESSAGE compression), or None."""
        return None

    def _sniff_message_compression(self):
        """
        Tell whether a bare storage file (no metadata.yaml) holds zstd-compressed messages.

        rosbag2 MESSAGE compression is said only in metadata.yaml; without it
        the first message tells: CDR starts 00 01 00 00 or 00 00, zstd 28 b5 2f fd.
        """
        if not self.path.is_file():
            return False
        first = self.first_message()
        if first is None or not bytes(first[:4]) == ZSTD_MAGIC:
            return False
        self.notes.append('messages are zstd-compressed (MESSAGE mode) though no '
                          'metadata.yaml says so: decompressed')
        return True

    @property
    def file_count(self) -> int:
        """Return the number of storage files."""
        return rosbags.file_count(self.reader)

    @property
    def compression(self) -> str:
        """Name the compression: 'none' or '<format> <mode>'."""
        mode = self.reader.compression_mode
        if mode:
            return f'{self.reader.compression_format} {mode}'
        if self.message_compression:
            return 'zstd message (found in the messages: no metadata.yaml)'
        return 'none'

    def topics(self) -> list[TopicInfo]:
        """List a TopicInfo per topic, sorted by name (counts from the bag's own index)."""
        out: dict[str, TopicInfo] = {}
        for con in self.reader.connections:
            stored = rosbags.definition_is_stored(con)
            prev = out.get(con.topic)
            count = con.msgcount + (prev.count if prev else 0)
            out[con.topic] = TopicInfo(con.topic, con.msgtype, count,
                                       'stored' if stored or (prev and prev.definition ==
                                                              'stored') else 'none')
        return [out[k] for k in sorted(out)]

    def connections(self, topics: Collection[str]) -> list[Connection]:
        """Return the rosbags connections of those topics."""
        return [c for c in self.reader.connections if c.topic in set(topics)]

    def inflater(self) -> MessageInflater | None:
        """Return the MESSAGE-compression inflater, or None."""
        return MessageInflater(self.max_message_bytes) if self.message_compression else None

    def record_batches(self, topics: Collection[str]) -> Iterator[list[Record]]:
        """Yield the records through rosbags' own reader (the general path)."""
        unzip = self.inflater()
        records = rosbags.raw_messages(self.reader, self.connections(topics))
        yield from batched(inflated(records, unzip) if unzip else records)

    def loss(self) -> str | None:
        """Return None: an intact storage loses nothing."""
        return None

    def quirks(self) -> list[str]:
        """Return nothing: only sqlite3 has row quirks to tell."""
        return []

    def close(self) -> None:
        """Close rosbags' reader (idempotent)."""
        if self.reader is not None:
            try:
                self.reader.close()
            except Exception:  # pragma: no cover - closing a damaged file
                pass
            self.reader = None


def inflated(records: Iterable[Record], unzip: Callable[[bytes], bytes]) -> Iterator[Record]:
    """Yield (topic, t, raw) with each MESSAGE-compressed raw inflated; errors name the message."""
    for topic, t, raw in records:
        try:
            raw = unzip(raw)
        except InflateError as exc:
            raise InflateError(f'message on {topic} at receive time {t} ns: {exc}') from None
        yield topic, t, raw


def batched(records: Iterable[T], size: int = BATCH) -> Iterator[list[T]]:
    """
    Yield lists of up to `size` items of an iterator.

    When the iterator fails, what it gave before is yielded first, then the
    error raised: a salvage keeps every message read before the damage.
    """
    batch: list[T] = []
    append = batch.append
    try:
        for rec in records:
            append(rec)
            if len(batch) >= size:
                yield batch
                batch = []
                append = batch.append
    except Exception:
        if batch:
            yield batch
        raise
    if batch:
        yield batch
