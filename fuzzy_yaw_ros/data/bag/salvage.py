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
Salvage: what can still be read from a storage file rosbags refuses to open.

Truncated MCAP is scanned record by record; damaged sqlite3 is read from a padded private copy;
metadata.yaml's counts, when readable, say what was lost.
"""

from collections.abc import Collection, Iterator
import os
from pathlib import Path
import sqlite3
import tempfile
from typing import Any

from rosbags.interfaces import Connection

from .inflate import MessageInflater
from .mcap_scan import scan_mcap
from .records import RawMessage, Record, TopicInfo
from .sqlite_scan import SQLITE_COLUMNS
from .storage import batched
from .text import one_line
from ..limits import DEFAULT_MAX_MESSAGE_BYTES
from ...errors import DataFileError


class SalvageSource:
    """
    The readable part of one damaged recording (directory or storage file).

    A storage.Storage backend of either format, read record by record.
    """

    salvaged = True

    def __init__(self, path, name, problem, max_message_bytes=DEFAULT_MAX_MESSAGE_BYTES):
        self.path, self.name, self.problem = path, name, problem
        self.max_message_bytes = max_message_bytes
        self._inflate = MessageInflater(max_message_bytes)
        self.errors = []
        self._tmp = None
        self._dbs = []
        files = [path] if path.is_file() else sorted(
            list(path.glob('*.mcap')) + list(path.glob('*.db3')))
        meta = {}
        if path.is_dir():
            meta = read_metadata(path)
            rel = meta.get('relative_file_paths') or []
            if rel:
                files = [path / Path(str(r)).name for r in rel
                         if (path / Path(str(r)).name).is_file()]
        if not files:
            raise DataFileError(f'{name}: {problem}; nothing to salvage (no storage files)')
        self.files = files
        self.storage_id = 'mcap' if files[0].suffix == '.mcap' else 'sqlite3'
        self.notes = []
        mode = (meta.get('compression_mode') or '').lower()
        self.unzip = mode == 'message'
        self.compression = f'{meta.get("compression_format")} {mode}' if mode else 'none'
        if mode == 'file':
            raise DataFileError(f'{name}: {problem}; cannot salvage a FILE-compressed bag')
        self._topics = {}  # name -> [msgtype, count]
        self._encodings = {}  # name -> 'message encoding/schema encoding' (MCAP)
        if self.storage_id == 'mcap':
            for f in files:
                for topic, _, _ in scan_mcap(f, None, on_schema=self._schema, stop_on_error=True,
                                             errors=[], max_message_bytes=max_message_bytes):
                    self._topics[topic][1] += 1
        else:
            self._open_sqlite()
        self.indexed = False  # counts: what the scan read, unless metadata.yaml has them
        for item in meta.get('topics_with_message_count') or []:
            try:  # the count the bag was meant to have, so the loss can be reported
                tm = item['topic_metadata']
                count = int(item['message_count'])
                self._topics.setdefault(tm['name'], [tm['type'], 0])[1] = count
                self.indexed = True
            except (KeyError, TypeError, ValueError):
                pass

    @property
    def file_count(self) -> int:
        """Return the number of storage files."""
        return len(self.files)

    def connections(self, topics: Collection[str]) -> list[Connection]:
        """Return no rosbags connections: a salvage reads past rosbags."""
        return []

    def record_batches(self, topics: Collection[str]) -> Iterator[list[Record]]:
        """Yield messages() as (topic, log_time_ns, rawdata) lists."""
        yield from batched((m.topic, m.log_time_ns, m.rawdata) for m in self.messages(topics))

    def loss(self) -> str | None:
        """Return what the salvage could not read (one line), or None when it lost nothing."""
        if not (self.problem or self.errors):
            return None
        return '; '.join([self.problem or 'read error'] + self.errors)

    def quirks(self) -> list[str]:
        """Return no quirks: the salvage counted what it read."""
        return []

    def _schema(self, topic, msgtype, encoding, text, message_encoding):
        self._topics.setdefault(topic, [msgtype, 0])
        self._encodings[topic] = f'{message_encoding or "?"}/{encoding or "no schema"}'

    def _open_sqlite(self):
        self._tmp = tempfile.TemporaryDirectory(prefix='fuzzy_yaw_salvage_')
        for i, f in enumerate(self.files):
            data = f.read_bytes()
            copy = os.path.join(self._tmp.name, f'{i}.db3')
            with open(copy, 'wb') as handle:
                handle.write(data)
                if len(data) >= 100 and data[:16] == b'SQLite format 3\x00':
                    page = int.from_bytes(data[16:18], 'big') or 65536
                    pages = int.from_bytes(data[28:32], 'big')
                    # Pad a truncated file back to its page count: the lost pages
                    # read as empty and rows before them stay readable. (Sparsely:
                    # a damaged header can claim terabytes; beyond the file system's
                    # limit the file stays as it is.)
                    try:
                        handle.truncate(max(len(data), page * pages))
                    except OSError:
                        pass
            con = sqlite3.connect(f'file:{copy}?immutable=1', uri=True)
            try:
                rows = con.execute('SELECT id, name, type FROM topics').fetchall()
            except (sqlite3.Error, UnicodeDecodeError) as exc:  # damaged text cells
                self.errors.append(f'{f.name}: topics table unreadable: {exc}')
                con.close()
                continue
            ids = {}
            for tid, topic, msgtype in rows:
                if isinstance(topic, str) and isinstance(msgtype, str):  # else a damaged row
                    self._topics.setdefault(topic, [msgtype, 0])
                    ids[tid] = topic
            self._dbs.append((f.name, con, ids))

    def topics(self) -> list[TopicInfo]:
        """List a TopicInfo per topic by name; counts from metadata.yaml when it has them."""
        return [TopicInfo(k, v[0], v[1], self._encodings.get(k, 'none'))
                for k, v in sorted(self._topics.items())]

    def messages(self, topics: Collection[str]) -> Iterator[RawMessage]:
        """Yield a RawMessage per message of those topics, up to the damage."""
        want = set(topics)
        types = {k: v[0] for k, v in self._topics.items()}
        if self.storage_id == 'mcap':
            for f in self.files:
                for topic, t, raw in scan_mcap(f, want, stop_on_error=True, errors=self.errors,
                                               max_message_bytes=self.max_message_bytes):
                    if self.unzip:
                        try:
                            raw = self._inflate(raw)
                        except Exception as exc:  # a damaged message ends the file there
                            self.errors.append(f'{f.name}: {one_line(exc)}')
                            break
                    yield RawMessage(topic, types[topic], t, raw)
            return
        for fname, con, ids in self._dbs:
            wanted = [i for i, tname in ids.items() if tname in want]
            if not wanted:
                continue
            marks = ','.join('?' * len(wanted))
            try:
                cur = con.execute(f'SELECT {SQLITE_COLUMNS} FROM messages WHERE topic_id IN '
                                  f'({marks}) ORDER BY id', wanted)
                for tid, t, raw in cur:
                    topic = ids[tid]
                    yield RawMessage(topic, types[topic], t,
                                     self._inflate(raw) if self.unzip else raw)
            except Exception as exc:  # sqlite3 or zstd errors: the file is read up to there
                self.errors.append(f'{fname}: {one_line(exc)}')

    def close(self) -> None:
        """Close the database copies and remove them."""
        for _, con, _ in self._dbs:
            con.close()
        self._dbs = []
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None


# The metadata.yaml fields a salvage uses, and their types.
_SALVAGE_METADATA = {'relative_file_paths': list, 'compression_mode': str,
                     'compression_format': str, 'topics_with_message_count': list}


def read_metadata(path: Path) -> dict[str, Any]:
    """Read the metadata.yaml fields a salvage uses; a missing or garbage one is left out."""
    import yaml
    try:
        info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    except Exception:
        return {}
    if not isinstance(info, dict):
        return {}
    return {key: info[key] for key, kind in _SALVAGE_METADATA.items()
            if isinstance(info.get(key), kind)}
