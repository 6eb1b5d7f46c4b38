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
The one place that reaches into rosbags beyond its documented reader API.

Storage plugins, the MCAP chunk index, the sqlite3 connection, chunk decompressors and
definition parsing: a rosbags upgrade is checked in this one module.
"""

from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
import sqlite3
from typing import TYPE_CHECKING

from rosbags.interfaces import Connection, MessageDefinition, MessageDefinitionFormat
from rosbags.rosbag2 import Reader, storage_mcap
from rosbags.rosbag2.storage_mcap import McapReader
# The zstd module rosbags itself uses (compression.zstd or its backport, by Python version).
from rosbags.rosbag2.storage_mcap import zstd  # noqa: F401 (inflate.py uses it)
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader
from rosbags.typesys import get_types_from_idl, get_types_from_msg

from .records import ChunkIndex
from ..limits import chunk_limit, DEFAULT_MAX_MESSAGE_BYTES

if TYPE_CHECKING:
    from rosbags.interfaces.typing import Typesdict

# The ceiling inflate.py installs on rosbags' own chunk decompressors (docs/architecture.md).
ROSBAGS_CHUNK_LIMIT = chunk_limit(DEFAULT_MAX_MESSAGE_BYTES)


def limit_chunk_decompressors(inflate: Callable[[bytes, str, int], bytes]) -> None:
    """Make rosbags inflate chunks with inflate(data, compression, limit) to their size."""
    def declared_size(compression: str) -> Callable[[bytes, int], bytes]:
        def decompress(data: bytes, size: int) -> bytes:
            if size > ROSBAGS_CHUNK_LIMIT:
                raise ValueError(f'chunk declares {size:,} bytes uncompressed, more than the '
                                 f'{ROSBAGS_CHUNK_LIMIT:,} accepted')
            return inflate(data, compression, size)
        return decompress

    storage_mcap.DECOMPRESSORS.update(zstd=declared_size('zstd'), lz4=declared_size('lz4'))


def open_reader(path: Path) -> Reader:
    """Open a rosbags Reader on a rosbag2 directory or one .mcap/.db3 file."""
    reader = Reader(path)
    reader.open()
    return reader


def storage_files(reader: Reader) -> list:
    """List the per-file storage readers of an opened Reader (one for a single file)."""
    storage = reader.storage
    storages = getattr(storage, 'storages', None)
    return [storage] if storages is None else list(storages)


def storage_id(reader: Reader) -> str:
    """Name the plugin of the reader's first storage file: 'mcap' or 'sqlite3'."""
    files = storage_files(reader)
    return 'mcap' if files and isinstance(files[0], McapReader) else 'sqlite3'


def file_count(reader: Reader) -> int:
    """Count the storage files (at least 1)."""
    return len(storage_files(reader)) or 1


def mcap_chunk_indexes(reader: Reader
                       ) -> list[tuple[Path, dict[int, str], ChunkIndex]] | None:
    """
    Return, per MCAP file, (path, {channel id: topic}, chunks) for reading by index, else None.

    chunks: [(chunk record offset, record length, {channel id: file offset
    of its message index} or None, length of its message index records)] in
    file order. None unless every file is MCAP with a chunk index whose chunks,
    in file order, do not overlap in time (rosbag2 writes them so); otherwise
    rosbags must merge the chunks itself.
    """
    files = []
    for st in storage_files(reader):
        chunks = getattr(st, 'chunks', None)
        if not isinstance(st, McapReader) or not chunks:
            return None
        ordered = sorted(chunks, key=lambda c: c.chunk_start_offset)
        for a, b in zip(ordered, ordered[1:]):
            if b.message_start_time < a.message_end_time:
                return None  # overlapping chunks: let rosbags merge them
        topics = {cid: ch.topic for cid, ch in st.channels.items()}
        # rosbags types st.path as its RPath protocol (no __fspath__); it is a pathlib.Path.
        files.append((Path(st.path), topics,  # type: ignore[arg-type]
                      [(c.chunk_start_offset, c.chunk_length,
                        dict(c.message_index_offsets) or None, c.message_index_length)
                       for c in ordered]))
    return files


def sqlite_connections(reader: Reader) -> list[sqlite3.Connection] | None:
    """List the connection of each sqlite3 storage file, or None unless all are sqlite3."""
    files = storage_files(reader)
    if all(isinstance(st, Sqlite3Reader) and getattr(st, 'dbconn', None) for st in files):
        return [st.dbconn for st in files]
    return None


def raw_messages(reader: Reader,
                 connections: Iterable[Connection]) -> Iterator[tuple[str, int, bytes]]:
    """
    Yield (topic, log_time_ns, rawdata) through rosbags, still MESSAGE-compressed.

    Per storage file, so that rosbags' own unlimited zstd never runs on a
    message: the caller decompresses with its limit.
    """
    topics = {c.topic for c in connections}
    for st in storage_files(reader):
        cons = [c for c in st.connections if c.topic in topics]
        if cons:
            for con, t, raw in st.messages(cons):
                yield con.topic, t, raw


def definition_is_stored(connection: Connection) -> bool:
    """Tell whether the bag stores a message definition for this connection."""
    return connection.msgdef.format != MessageDefinitionFormat.NONE and bool(
        connection.msgdef.data)


def parse_definition(msgdef: MessageDefinition, msgtype: str) -> 'Typesdict':
    """Parse a stored .msg or IDL definition into {type name: field definitions}."""
    if msgdef.format == MessageDefinitionFormat.MSG:
        return get_types_from_msg(msgdef.data, msgtype)
    sep = '=' * 80 + '\n'
    types: Typesdict = {}
    if msgdef.data.startswith(f'{sep}IDL: '):
        for part in msgdef.data.split(sep)[1:]:
            _, idl = part.split('\n', 1)
            types.update(get_types_from_idl(idl))
    else:
        types.update(get_types_from_idl(msgdef.data))
    return types
