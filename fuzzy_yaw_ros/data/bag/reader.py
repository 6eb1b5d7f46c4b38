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
The reader facade: open a recording, list its topics, stream its raw messages.

rosbag2 directories and single .mcap / .db3 files through rosbags' lower-level reader; only
the requested topics' definitions are parsed, the default typestore filling in (docs/
trainer.md, reading recordings). Every failure is one DataFileError naming the recording.
"""

from collections.abc import Callable, Collection, Iterable, Iterator
import heapq
import os
from pathlib import Path
import sqlite3
from typing import Protocol

from rosbags.interfaces import Connection
from rosbags.typesys import get_typestore, Stores
from rosbags.typesys.store import Typestore
import yaml

from . import diagnose, rosbags_adapter as rosbags, sqlite_scan
from .mcap_storage import McapStorage
from .records import BagScan, RawMessage, Record, TopicInfo, TopicScan
from .salvage import SalvageSource
from .sqlite_storage import Sqlite3Storage
from .storage import Storage
from .text import one_line
from ..digest import RecordingFingerprint
from ..limits import DEFAULT_MAX_MESSAGE_BYTES
from ..typestore import default_typestore
from ...errors import BagReadError, DataFileError


# One backend per storage format (storage.Storage), by the storage_id rosbags opened.
STORAGES = {'mcap': McapStorage, 'sqlite3': Sqlite3Storage}


class ProgressBar(Protocol):
    """What scan_topics uses of a progress bar (tqdm's, progress.py's)."""

    def update(self, n: int = 1) -> object:
        """Advance by n."""

    def close(self) -> object:
        """End the bar."""


class Bag:
    """
    An open recording. Use as a context manager or call close().

    salvage=True: when rosbags cannot open a damaged file (a truncated MCAP
    has no footer, a truncated sqlite3 file is 'malformed'), read what can be
    read record by record instead (the backend is then salvage.SalvageSource;
    `.salvaged` says so).
    max_message_bytes: the most a compressed message may inflate to (an MCAP
    chunk: twice that, and never beyond the size it declares).
    """

    path: Path
    name: str
    backend: Storage  # __init__ sets it or raises (None only between its open attempts)
    max_message_bytes: int
    notes: list[str]

    def __init__(self, path, salvage=False, max_message_bytes=DEFAULT_MAX_MESSAGE_BYTES):
        self.path = Path(path)
        self.name = str(path)
        self.backend = None
        self.max_message_bytes = max_message_bytes
        self.notes = []  # what the reader did that the user should know
        self._typestores = {}
        self._wal_copy = None
        problem = diagnose.path_problem(self.path)
        if problem:
            raise DataFileError(f'{self.name}: {problem}')
        # Of what record_batches hands out (data/digest.py), as it is read.
        self.fingerprint = RecordingFingerprint(self.path)
        if self.path.is_dir() and not (self.path / 'metadata.yaml').exists():
            # A recording that was killed never wrote metadata.yaml.
            files = sorted(self.path.glob('*.mcap')) + sorted(self.path.glob('*.db3'))
            if len(files) == 1:
                self.path = files[0]
            else:
                raise DataFileError(f'{self.name}: not a rosbag2 directory (no metadata.yaml'
                                    f' and {len(files)} .mcap/.db3 files)')
        problem = self._before_open()
        if problem is None:
            problem = self._read_write_ahead_log()
        if problem is None:
            problem = self._open_backend()
        if problem is not None and 'Profile is not ros2' in problem and self.path.is_file():
            # A valid MCAP of another (or no) profile: rosbags reads only 'ros2'; the
            # sequential scanner reads any, and cdr channels with ros2msg schemas extract.
            self.backend = SalvageSource(self.path, self.name, None, max_message_bytes)
            self.notes.append('MCAP profile is not ros2: read with the sequential MCAP '
                              'scanner; only cdr channels can be extracted')
            return
        if problem is not None:
            if not salvage:
                raise DataFileError(f'{self.name}: {problem}') from None
            self.backend = SalvageSource(self.path, self.name, problem, max_message_bytes)

    def _open_backend(self):
        """Open the storage through rosbags and its backend; return the problem, or None."""
        reader = None
        try:
            reader = rosbags.open_reader(self.path)
            storage_id = rosbags.storage_id(reader)
            self.backend = STORAGES[storage_id](self.path, reader, self.max_message_bytes,
                                                self.notes)
        except Exception as exc:  # rosbags raises many kinds for damaged files
            if reader is not None:
                try:
                    reader.close()
                except Exception:  # pragma: no cover - closing a damaged file
                    pass
            self.backend = None
            return diagnose.open_problem(exc)
        return None

    def _read_write_ahead_log(self):
        """
        Fold sqlite3 write-ahead logs (*.db3-wal) into a private copy, and read that.

        rosbags opens databases immutable, which ignores the WAL: a bag of
        rosbag2's 'resilient' preset copied before a checkpoint has its
        messages there. The user's files are never written.
        """
        files = [self.path] if self.path.is_file() else sorted(self.path.glob('*.db3'))
        logs = [f for f in files if (wal := f.with_name(f.name + '-wal')).is_file()
                and wal.stat().st_size > 0]
        if not logs:
            return None
        try:
            self._wal_copy = sqlite_scan.checkpointed_copy(self.path, logs)
        except (OSError, sqlite3.Error) as exc:
            return diagnose.damaged(f'the write-ahead log of {logs[0].name} cannot be read: '
                                    f'{one_line(exc)}')
        self.notes.append('read the sqlite3 write-ahead log of ' + ', '.join(
            f.name for f in logs) + ' (on a private copy)')
        self.path = Path(self._wal_copy.name) / self.path.name
        return None

    def _before_open(self):
        """
        Find what is wrong with metadata.yaml (a salvage may read past it), or None.

        Raises DataFileError, salvage or not, for what no salvage can read:
        every file that would be opened must be a regular file (a FIFO would
        block open() forever) and a storage file must have a known format.
        """
        if self.path.is_file():
            problem = diagnose.storage_file_problem(self.path)
            if problem:
                raise DataFileError(f'{self.name}: {problem}')
            return None
        meta = self.path / 'metadata.yaml'
        for file in [meta] + sorted(self.path.iterdir()):
            if file == meta or file.suffix in ('.mcap', '.db3', '.zstd') or \
                    file.name.endswith('-wal'):
                problem = diagnose.path_problem(file)
                if problem:
                    raise DataFileError(f'{self.name}: {file.name}: {problem}')
        try:
            with open(meta, 'rb') as handle:
                info = yaml.safe_load(handle)
        except Exception as exc:
            return diagnose.damaged(f'metadata.yaml does not parse: {one_line(exc)}')
        info = info.get('rosbag2_bagfile_information') if isinstance(info, dict) else None
        return diagnose.metadata_problem(info)

    @property
    def salvaged(self) -> bool:
        """Tell whether the recording is read past damage (or past rosbags), record by record."""
        return self.backend is not None and self.backend.salvaged

    @property
    def counts_indexed(self) -> bool:
        """Tell whether topic counts come from an index (else only from what could be read)."""
        return self.backend.indexed

    def salvage_loss(self) -> str | None:
        """Return what a salvage could not read (one line), or None when it lost nothing."""
        return self.backend.loss()

    def close(self) -> None:
        """Release the files (idempotent)."""
        if self.backend is not None:
            self.backend.close()
        if self._wal_copy is not None:
            self._wal_copy.cleanup()
            self._wal_copy = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def storage(self) -> str:
        """'mcap' or 'sqlite3'."""
        return self.backend.storage_id

    @property
    def file_count(self) -> int:
        """Return number of storage files of the recording."""
        return self.backend.file_count

    @property
    def compression(self) -> str:
        """Name the compression: 'none', '<format> <mode>' or 'none (MCAP chunks: zstd)'."""
        return self.backend.compression

    def topics(self) -> list[TopicInfo]:
        """List a TopicInfo per topic, sorted by name (counts from the bag's own index)."""
        return self.backend.topics()

    def topic(self, name: str) -> TopicInfo | None:
        """Return the TopicInfo of `name`, or None."""
        return next((t for t in self.topics() if t.name == name), None)

    def describe_topics(self) -> str:
        """Describe the topics: '/a (type, n msgs), /b (...)' or 'no topics at all'."""
        topics = self.topics()
        return ', '.join(t.describe() for t in topics) if topics else 'no topics at all'

    def connections(self, topics: Collection[str]) -> list[Connection]:
        """Return the rosbags connections of those topics (none for a salvaged recording)."""
        return self.backend.connections(topics)

    def messages(self, topics: Collection[str]) -> Iterator[RawMessage]:
        """
        Yield a RawMessage per message of those topics, in storage order.

        Storage order is log-time order within each file of a rosbag2 bag and
        files follow one another in time. Read errors become DataFileError.
        """
        types = {t.name: t.msgtype for t in self.topics()}
        for topic, t, raw in self.records(topics):
            yield RawMessage(topic, types[topic], t, raw)

    def records(self, topics: Collection[str]) -> Iterator[Record]:
        """Yield (topic, log_time_ns, rawdata): messages() without the type, a little faster."""
        for batch in self.record_batches(topics):
            yield from batch

    def record_batches(self, topics: Collection[str]) -> Iterator[list[Record]]:
        """
        Yield lists of (topic, log_time_ns, rawdata) in storage order, for hot loops.

        These are records() in blocks (one MCAP chunk, a few thousand sqlite3
        rows), from the storage's backend: only what `topics` need is read.
        """
        if not self.backend.salvaged and not self.connections(topics):
            return
        update = self.fingerprint.update
        try:
            for batch in self.backend.record_batches(topics):
                update(batch)
                yield batch
        except DataFileError:
            raise
        except Exception as exc:
            raise BagReadError(f'{self.name}: {diagnose.damaged(one_line(exc))}') from None

    def typestore_for(self, topics: Collection[str]) -> tuple[Typestore, list[str]]:
        """
        Return a typestore that knows the types of `topics` as this bag defines them.

        Only those topics' stored definitions are parsed; a definition that is
        missing or does not parse falls back to the default store's type.
        Returns (typestore, notes) where notes list the fallbacks.
        """
        key = tuple(sorted(topics))
        if key in self._typestores:
            return self._typestores[key]
        default = default_typestore()
        parsed: dict = {}
        notes: list[str] = []
        for con in self.connections(topics):
            if not rosbags.definition_is_stored(con):
                continue
            try:
                parsed.update(rosbags.parse_definition(con.msgdef, con.msgtype))
            except Exception as exc:
                notes.append(f'{con.topic}: stored definition of {con.msgtype} does not parse '
                             f'({one_line(exc)[:80]}); using the default definition')
        if parsed and any(default.fielddefs.get(k) != v for k, v in parsed.items()):
            # The bag defines some type differently: its definitions win.
            types = dict(default.fielddefs)
            types.update(parsed)
            store = get_typestore(Stores.EMPTY)
            store.register(types)
        else:  # no stored definitions, or the same as ours (the common case)
            store = default
        for con in self.connections(topics):
            if con.msgtype not in store.fielddefs:
                notes.append(f'{con.topic}: no definition of {con.msgtype} in the bag or '
                             f'the default store')
        self._typestores[key] = (store, notes)
        return store, notes


def open_bag(path: str | os.PathLike[str], salvage: bool = False,
             max_message_bytes: int = DEFAULT_MAX_MESSAGE_BYTES) -> Bag:
    """Open one recording (rosbag2 directory, .mcap or .db3 file)."""
    return Bag(path, salvage=salvage, max_message_bytes=max_message_bytes)


def scan_topics(path: str | os.PathLike[str],
                progress: Callable[..., ProgressBar] | None = None,
                max_message_bytes: int = DEFAULT_MAX_MESSAGE_BYTES,
                salvage: bool = False) -> BagScan:
    """
    Read every record: per-topic counts and first/last log times (what `info` prints).

    Returns a BagScan. Its stats count the records themselves, not the
    metadata (rosbag2's metadata can be stale). salvage=True: as extract
    --salvage, a damaged recording is read up to the damage and the BagScan
    says what was lost.
    """
    with open_bag(path, salvage=salvage, max_message_bytes=max_message_bytes) as bag:
        infos = bag.topics()
        stats: dict[str, list] = {t.name: [0, None, None] for t in infos}
        total = sum(t.count for t in infos)
        bar = progress(total=total, desc=f'scan {Path(path).name}', unit='msg') if progress \
            else None
        loss = None
        try:
            for topic, t, _ in bag.records([t.name for t in infos]):
                s = stats[topic]
                s[0] += 1
                s[1] = t if s[1] is None or t < s[1] else s[1]
                s[2] = t if s[2] is None or t > s[2] else s[2]
                if bar is not None:
                    bar.update(1)
        except BagReadError as exc:
            if not salvage:
                raise
            loss = str(exc)
        finally:
            if bar is not None:
                bar.close()
        notes = list(bag.notes) + bag.backend.quirks()
        return BagScan(str(path), bag.storage, bag.compression, bag.file_count, notes, infos,
                       {name: TopicScan(*s) for name, s in stats.items()},
                       loss=bag.salvage_loss() or loss, counts_indexed=bag.counts_indexed)


def iter_raw_messages(bag_paths: Iterable[str | os.PathLike[str]], topics: Collection[str],
                      salvage: bool = False, max_message_bytes: int = DEFAULT_MAX_MESSAGE_BYTES,
                      losses: list[str] | None = None) -> Iterator[RawMessage]:
    """
    Yield a RawMessage per message of `topics` from all bags, in log-time order.

    Equal log times keep the order of the bags given. Topics absent from a bag
    are simply not yielded from it. salvage=True reads damaged recordings as
    `extract --salvage` does: a read error ends that recording's messages
    (those read before it are kept), and what was lost, per recording, is
    appended to the list `losses` as one line.
    """
    bags = []
    try:
        for p in bag_paths:
            bags.append(open_bag(p, salvage=salvage, max_message_bytes=max_message_bytes))
        streams = [((m.log_time_ns, i, m) for m in _readable(b, topics, salvage, losses))
                   for i, b in enumerate(bags)]
        for _, _, message in heapq.merge(*streams, key=lambda e: (e[0], e[1])):
            yield message
    finally:
        for b in bags:
            b.close()


def _readable(bag, topics, salvage, losses):
    """Yield bag.messages(topics); in a salvage, stop at a read error and note the loss."""
    try:
        yield from bag.messages(topics)
    except BagReadError as exc:
        if not salvage:
            raise
        if losses is not None:
            losses.append(str(exc))
        return
    loss = bag.salvage_loss()
    if loss and losses is not None:
        losses.append(f'{bag.name}: {loss}')


def deserializer_for(bag_paths: Iterable[str | os.PathLike[str]],
                     topics: Collection[str] | None = None, salvage: bool = False,
                     max_message_bytes: int = DEFAULT_MAX_MESSAGE_BYTES
                     ) -> Callable[[bytes, str], object]:
    """
    Return deserialize(rawdata, msgtype) -> message, with the definitions of these bags.

    `topics` limits which stored definitions are parsed (default: all topics
    whose definitions parse). Types the bags do not define come from the
    default store (Jazzy + vision_msgs 4.x). salvage, max_message_bytes: as open_bag.
    """
    stores = []
    for p in bag_paths:
        with open_bag(p, salvage=salvage, max_message_bytes=max_message_bytes) as bag:
            names = topics if topics is not None else [t.name for t in bag.topics()]
            stores.append(bag.typestore_for(names)[0])
    default = default_typestore()

    def deserialize(rawdata: bytes, msgtype: str) -> object:
        for store in stores + [default]:
            if msgtype in store.fielddefs:
                return store.deserialize_cdr(rawdata, msgtype)
        raise DataFileError(f'no definition of {msgtype} in {", ".join(map(str, bag_paths))} '
                            f'or the default store')

    return deserialize
