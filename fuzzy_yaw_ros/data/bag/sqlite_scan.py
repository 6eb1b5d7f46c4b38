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

"""Reading the messages table of rosbag2 sqlite3 files with one ordered query."""

from collections.abc import Callable, Collection, Iterator
from pathlib import Path
import shutil
import sqlite3
import tempfile

from .inflate import InflateError
from .records import Record

# A damaged file can hold a cell of another type (sqlite3 is dynamically typed):
# cast, a wrong value is then a message that does not decode or a stamp out of order.
SQLITE_COLUMNS = ('CAST(ifnull(topic_id, 0) AS INTEGER), CAST(ifnull(timestamp, 0) AS INTEGER), '
                  "CAST(ifnull(data, X'') AS BLOB)")

BATCH = 4096  # records per list


def sqlite_batches(con: sqlite3.Connection, topics: Collection[str],
                   unzip: Callable[[bytes], bytes] | None) -> Iterator[list[Record]]:
    """
    Yield lists of (topic, t, raw) of one rosbag2 sqlite3 file in receive-time order.

    unzip: inflate.MessageInflater for MESSAGE compression, or None.
    """
    ids = {tid: name for tid, name in con.execute('SELECT id, name FROM topics')
           if name in set(topics)}
    if not ids:
        return
    marks = ','.join('?' * len(ids))
    cur = con.execute(f'SELECT {SQLITE_COLUMNS} FROM messages WHERE topic_id IN ({marks}) '
                      f'ORDER BY timestamp', tuple(ids))
    batch: list[Record] = []
    append = batch.append
    try:  # storage.batched written out: this is the hot path of sqlite3 reading
        for tid, t, raw in cur:
            append((ids[tid], t, unzip(raw) if unzip else raw))
            if len(batch) >= BATCH:
                yield batch
                batch = []
                append = batch.append
    except InflateError as exc:
        if batch:  # what was read before the damage first, as storage.batched does
            yield batch
        raise InflateError(f'message on {ids[tid]} at receive time {t} ns: {exc}') from None
    except Exception:
        if batch:
            yield batch
        raise
    if batch:
        yield batch


def checkpointed_copy(path: Path,
                      databases: list[Path]) -> tempfile.TemporaryDirectory[str]:
    """
    Copy `path` (a bag directory or one .db3) to a TemporaryDirectory, WALs folded in.

    Copies the recording's files and the databases' -wal files, then lets
    sqlite3 checkpoint each log into its database copy.
    """
    tmp = tempfile.TemporaryDirectory(prefix='fuzzy_yaw_wal_')
    try:
        if path.is_dir():
            dest = Path(tmp.name) / path.name
            dest.mkdir()
            for f in path.iterdir():
                if f.is_file() and not f.name.endswith('-shm'):
                    shutil.copyfile(f, dest / f.name)
            copies = [dest / db.name for db in databases]
        else:
            shutil.copyfile(path, Path(tmp.name) / path.name)
            shutil.copyfile(path.with_name(path.name + '-wal'),
                            Path(tmp.name) / (path.name + '-wal'))
            copies = [Path(tmp.name) / path.name]
        for db in copies:
            con = sqlite3.connect(db)
            try:
                con.execute('PRAGMA wal_checkpoint(TRUNCATE)')
            finally:
                con.close()
    except BaseException:
        tmp.cleanup()
        raise
    return tmp


def quirks(con: sqlite3.Connection) -> list[str]:
    """
    Describe rows the counts leave out or misplace: unknown topic ids, text timestamps.

    One pass over the messages table (for `info`, which reads every row anyway).
    """
    unknown, untimed = con.execute(
        'SELECT count(*) FILTER (WHERE topic_id NOT IN (SELECT id FROM topics)), '
        "count(*) FILTER (WHERE typeof(timestamp) != 'integer') FROM messages").fetchone()
    notes: list[str] = []
    if unknown:
        notes.append(f'{unknown} rows of the messages table have a topic_id of no known '
                     f'topic: not counted')
    if untimed:
        notes.append(f'{untimed} rows have a timestamp that is not an integer: read as its '
                     f'number (0 for text), so the time range may start at 0')
    return notes
