"""Opening rosbag2 recordings and reading raw messages from them.

Reads rosbag2 directories (sqlite3 or MCAP storage, split across files, zstd
FILE or MESSAGE compression) and single ``.mcap`` / ``.db3`` files, through
``rosbags.rosbag2.Reader``. That lower-level reader never parses message
definitions, so a topic whose stored definition rosbags cannot parse (e.g.
the service-event schemas of rosbag2's own test bags) does not stop the
topics we need: only the definitions of the requested topics are parsed, and
when a bag stores none, or one that does not parse, the package's default
typestore (ROS 2 Jazzy + vision_msgs 4.x, see typestore.py) is used.

Public API (also used by the replay tool, fuzzy_yaw_ros/ros/replay.py):

``iter_raw_messages(bag_paths, topics)``
    yields ``(topic, msgtype, log_time_ns, rawdata)`` for the given topics of
    all the given bags, merged in bag receive-time (log time) order. ``rawdata``
    is the uncompressed CDR bytes exactly as recorded (publishable as-is).
``deserializer_for(bag_paths, topics=None)``
    returns ``deserialize(rawdata, msgtype) -> message object`` using the
    definitions those bags store for those topics (else the default store).
``open_bag(path)`` -> ``Bag``
    the per-recording handle: ``.topics()`` (name, msgtype, count, stored
    definition), ``.messages(topics)``, ``.typestore_for(topics)``.
``scan_topics(path)``
    per-topic counts and first/last log times by reading every record
    (what ``fuzzy-yaw info`` prints).

Fast decoders for the fixed-layout messages the trainer reads
(``decode_pose_stamped``, ``decode_transform_stamped``,
``decode_camera_info_size``, ``decode_region_of_interest``,
``decode_detection2d_array``) unpack little-endian CDR with ``struct``;
they are used only when the bag's definition of the type hashes the same as
the default one (otherwise the generic rosbags deserializer is used).

Every failure becomes a one-line ``DataFileError`` naming the recording.
"""

import heapq
import sqlite3
import struct
from dataclasses import dataclass
from pathlib import Path

from rosbags.interfaces import MessageDefinitionFormat
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

from ..errors import DataFileError
from .typestore import default_typestore

POSE_STAMPED = 'geometry_msgs/msg/PoseStamped'
TRANSFORM_STAMPED = 'geometry_msgs/msg/TransformStamped'
CAMERA_INFO = 'sensor_msgs/msg/CameraInfo'
ROI = 'sensor_msgs/msg/RegionOfInterest'
DETECTION_ARRAY = 'vision_msgs/msg/Detection2DArray'

@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag: name, type, message count, and how it is defined."""

    name: str
    msgtype: str
    count: int
    definition: str  # 'stored', 'none'

    def describe(self):
        return f'{self.name} ({self.msgtype}, {self.count} msgs)'


class Bag:
    """An open recording. Use as a context manager or call close().

    salvage=True: when rosbags cannot open a damaged file (a truncated MCAP
    has no footer, a truncated sqlite3 file is 'malformed'), read what can be
    read record by record instead; `.salvaged` then says how.
    """

    def __init__(self, path, salvage=False):
        self.path = Path(path)
        self.name = str(path)
        self.reader = None
        self.salvaged = None
        self._typestores = {}
        if not self.path.exists():
            raise DataFileError(f'{self.name}: no such recording (file or directory)')
        if self.path.is_dir() and not (self.path / 'metadata.yaml').exists():
            # A recording that was killed never wrote metadata.yaml.
            files = sorted(self.path.glob('*.mcap')) + sorted(self.path.glob('*.db3'))
            if len(files) == 1:
                self.path = files[0]
            else:
                raise DataFileError(f'{self.name}: not a rosbag2 directory (no metadata.yaml'
                                    f' and {len(files)} .mcap/.db3 files)')
        try:
            self.reader = Reader(self.path)
            self.reader.open()
        except Exception as exc:  # rosbags raises many kinds for damaged files
            self.reader = None
            problem = f'cannot open recording (corrupt or truncated?): {_one_line(exc)}'
            if not salvage:
                raise DataFileError(f'{self.name}: {problem}') from None
            self.salvaged = _SalvageSource(self.path, self.name, problem)

    def close(self):
        if self.salvaged is not None:
            self.salvaged.close()
        if self.reader is not None:
            try:
                self.reader.close()
            except Exception:  # pragma: no cover - closing a damaged file
                pass
            self.reader = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def storage(self):
        """'mcap' or 'sqlite3'."""
        if self.salvaged is not None:
            return self.salvaged.storage
        suffix = self.path.suffix if self.path.is_file() else ''
        if suffix == '.mcap':
            return 'mcap'
        if suffix == '.db3':
            return 'sqlite3'
        kind = type(self.reader.storage.storages[0]).__name__ if getattr(
            self.reader.storage, 'storages', None) else ''
        return 'mcap' if 'Mcap' in kind else 'sqlite3'

    @property
    def compression(self):
        if self.salvaged is not None:
            return self.salvaged.compression
        mode = self.reader.compression_mode
        if mode:
            return f'{self.reader.compression_format} {mode}'
        if self.storage == 'mcap':
            chunks = self._mcap_chunk_compression()
            if chunks:
                return f'none (MCAP chunks: {chunks})'
        return 'none'

    def _mcap_chunk_compression(self):
        """The chunk compression of the MCAP files ('zstd', 'lz4'), from their summaries."""
        from mcap.reader import make_reader
        files = [self.path] if self.path.is_file() else sorted(self.path.glob('*.mcap'))
        kinds = set()
        for file in files:
            try:
                with open(file, 'rb') as handle:
                    summary = make_reader(handle).get_summary()
            except Exception:  # a damaged summary: say nothing rather than guess
                return ''
            if summary is not None:
                kinds.update(c.compression for c in summary.chunk_indexes if c.compression)
        return ', '.join(sorted(kinds))

    def topics(self):
        """TopicInfo per topic, sorted by name (counts from the bag's own index)."""
        if self.salvaged is not None:
            return self.salvaged.topics()
        out = {}
        for con in self.reader.connections:
            stored = con.msgdef.format != MessageDefinitionFormat.NONE and bool(con.msgdef.data)
            prev = out.get(con.topic)
            count = con.msgcount + (prev.count if prev else 0)
            out[con.topic] = TopicInfo(con.topic, con.msgtype, count,
                                       'stored' if stored or (prev and prev.definition ==
                                                              'stored') else 'none')
        return [out[k] for k in sorted(out)]

    def topic(self, name):
        """TopicInfo of `name` or None."""
        return next((t for t in self.topics() if t.name == name), None)

    def describe_topics(self):
        """'/a (type, n msgs), /b (...)' or 'no topics'."""
        topics = self.topics()
        return ', '.join(t.describe() for t in topics) if topics else 'no topics at all'

    def connections(self, topics):
        if self.reader is None:
            return []
        return [c for c in self.reader.connections if c.topic in set(topics)]

    def _fast_mcap_files(self):
        """The MCAP storage files when they can be read sequentially in log-time order."""
        storage = self.reader.storage
        storages = getattr(storage, 'storages', None)
        if storages is None:
            storages = [storage]
        paths = []
        for st in storages:
            chunks = getattr(st, 'chunks', None)
            if type(st).__name__ != 'McapReader' or not chunks:
                return None
            ordered = sorted(chunks, key=lambda c: c.chunk_start_offset)
            for a, b in zip(ordered, ordered[1:]):
                if b.message_start_time < a.message_end_time:
                    return None  # overlapping chunks: let rosbags merge them
            paths.append(Path(st.path))
        return paths

    def messages(self, topics):
        """(topic, msgtype, log_time_ns, rawdata) of those topics, in storage order.

        Storage order is log-time order within each file of a rosbag2 bag and
        files follow one another in time. Read errors become DataFileError.
        """
        if self.salvaged is not None:
            yield from self.salvaged.messages(topics)
            return
        types = {c.topic: c.msgtype for c in self.connections(topics)}
        for topic, t, raw in self.records(topics):
            yield topic, types[topic], t, raw

    def records(self, topics):
        """(topic, log_time_ns, rawdata): messages() without the type, a little faster."""
        for batch in self.record_batches(topics):
            yield from batch

    def record_batches(self, topics):
        """Lists of (topic, log_time_ns, rawdata), together in storage order: records()
        in blocks (one MCAP chunk, a few thousand sqlite3 rows), for hot loops.

        Uncompressed MCAP files whose chunks do not overlap in time are read
        sequentially (scan_mcap); sqlite3 files with one ordered query each;
        anything else through rosbags' own reader.
        """
        if self.salvaged is not None:
            yield from _batched((topic, t, raw) for topic, _, t, raw in
                                self.salvaged.messages(topics))
            return
        cons = self.connections(topics)
        if not cons:
            return
        try:
            unzip = self.reader.compression_mode == 'message'
            files = self._fast_mcap_files()
            if files is not None:
                for path in files:
                    for batch in _scan_mcap_batches(path, topics):
                        if unzip:  # message by message: a bad one ends the batch there
                            yield from _batched(((topic, t, _zstd_decompress(raw))
                                                 for topic, t, raw in batch), len(batch))
                        else:
                            yield batch
                return
            sqlite = self._sqlite_storages()
            if sqlite is not None:
                for st in sqlite:
                    yield from _sqlite_batches(st, topics, unzip)
                return
            yield from _batched((con.topic, t, raw) for con, t, raw in
                                self.reader.messages(connections=cons))
        except DataFileError:
            raise
        except Exception as exc:
            raise BagReadError(f'{self.name}: corrupt or truncated recording: '
                               f'{_one_line(exc)}') from None

    def _sqlite_storages(self):
        storage = self.reader.storage
        storages = getattr(storage, 'storages', None)
        if storages is None:
            storages = [storage]
        if all(type(st).__name__ == 'Sqlite3Reader' and getattr(st, 'dbconn', None)
               for st in storages):
            return storages
        return None

    def typestore_for(self, topics):
        """A typestore that knows the types of `topics` as this bag defines them.

        Only those topics' stored definitions are parsed; a definition that is
        missing or does not parse falls back to the default store's type.
        Returns (typestore, notes) where notes list the fallbacks.
        """
        key = tuple(sorted(topics))
        if key in self._typestores:
            return self._typestores[key]
        default = default_typestore()
        parsed, notes = {}, []
        for con in self.connections(topics):
            if con.msgdef.format == MessageDefinitionFormat.NONE or not con.msgdef.data:
                continue
            try:
                parsed.update(_parse_definition(con.msgdef, con.msgtype))
            except Exception as exc:
                notes.append(f'{con.topic}: stored definition of {con.msgtype} does not parse '
                             f'({_one_line(exc)[:80]}); using the default definition')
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


class BagReadError(DataFileError):
    """Reading stopped part-way through a damaged recording."""


def open_bag(path, salvage=False):
    """Open one recording (rosbag2 directory, .mcap or .db3 file)."""
    return Bag(path, salvage=salvage)


def _batched(records, size=4096):
    """Lists of up to `size` items of an iterator.

    When the iterator fails, what it gave before is yielded first, then the
    error raised: a salvage keeps every message read before the damage.
    """
    batch = []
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


# A damaged file can hold a cell of another type (sqlite3 is dynamically typed):
# cast, a wrong value is then a message that does not decode or a stamp out of order.
_SQLITE_COLUMNS = ("CAST(ifnull(topic_id, 0) AS INTEGER), CAST(ifnull(timestamp, 0) AS INTEGER), "
                   "CAST(ifnull(data, X'') AS BLOB)")


def _sqlite_batches(storage, topics, unzip):
    """Lists of (topic, t, raw) from one rosbag2 sqlite3 file, ordered by receive time."""
    con = storage.dbconn
    ids = {tid: name for tid, name in con.execute('SELECT id, name FROM topics')
           if name in set(topics)}
    if not ids:
        return
    marks = ','.join('?' * len(ids))
    cur = con.execute(f'SELECT {_SQLITE_COLUMNS} FROM messages WHERE topic_id IN ({marks}) '
                      f'ORDER BY timestamp', tuple(ids))
    batch = []
    append = batch.append
    try:  # _batched written out: this is the hot path of sqlite3 reading
        for tid, t, raw in cur:
            append((ids[tid], t, _zstd_decompress(raw) if unzip else raw))
            if len(batch) >= 4096:
                yield batch
                batch = []
                append = batch.append
    except Exception:
        if batch:  # what was read before the damage first, as _batched does
            yield batch
        raise
    if batch:
        yield batch


def _zstd_decompress(data):
    from rosbags.rosbag2.storage_mcap import zstd
    return zstd.decompress(data)


# --------------------------------------------------------------------------
# Sequential MCAP reading: fast for well-ordered files (rosbag2 writes chunks
# in receive order), and the only way into a truncated file (no summary).

_MCAP_MAGIC = b'\x89MCAP0\r\n'
_REC = struct.Struct('<BQ')
_MSG = struct.Struct('<BQHIQ')  # opcode, length, channel id, sequence, log time
_U16 = struct.Struct('<H')


def _mcap_str(buf, off):
    (n,) = _U32.unpack_from(buf, off)
    return bytes(buf[off + 4:off + 4 + n]).decode('utf-8'), off + 4 + n


def scan_mcap(path, topics, on_schema=None, stop_on_error=False, errors=None):
    """Yield (topic, log_time_ns, rawdata) of `topics` from one MCAP file, record by record.

    Reads one record (at most one chunk) at a time, so memory stays bounded
    by the chunk size. Messages of each chunk are yielded in log-time order.
    `topics` is a collection of topic names (None = all). on_schema(topic,
    msgtype, encoding, text) is called for each channel as it appears. With
    stop_on_error the scan ends quietly at the first damaged record (a
    damaged chunk is skipped) and appends the problem to `errors` (a list).
    """
    for batch in _scan_mcap_batches(path, topics, on_schema, stop_on_error, errors):
        yield from batch


def _scan_mcap_batches(path, topics, on_schema=None, stop_on_error=False, errors=None):
    """scan_mcap in lists: the messages of one chunk (or one loose message) each."""
    from rosbags.rosbag2.storage_mcap import decompress
    channels = {}  # channel id -> topic (wanted ones only)
    schemas = {}
    want = None if topics is None else set(topics)
    name = Path(path).name

    def control(op, buf, body):
        """Schema and channel records (inside or outside chunks)."""
        if op == 0x03:
            (sid,) = _U16.unpack_from(buf, body)
            sname, off = _mcap_str(buf, body + 2)
            enc, off = _mcap_str(buf, off)
            (n,) = _U32.unpack_from(buf, off)
            schemas[sid] = (sname, enc, bytes(buf[off + 4:off + 4 + n]).decode('utf-8'))
        elif op == 0x04:
            cid, sid = struct.unpack_from('<HH', buf, body)
            topic, _ = _mcap_str(buf, body + 4)
            sname, enc, text = schemas.get(sid, ('', '', ''))
            if on_schema is not None:
                on_schema(topic, sname, enc, text)
            if want is None or topic in want:
                channels[cid] = topic

    def inner_records(buf):
        """[(topic, log, raw)] of a decompressed chunk, and the damage if any."""
        out = []
        pos, end = 0, len(buf)
        unpack_msg, unpack_rec = _MSG.unpack_from, _REC.unpack_from
        while pos < end:
            try:
                op, length, ch, _, log = unpack_msg(buf, pos)
            except struct.error:
                if end - pos < 9:
                    return out, f'record header cut off at byte {pos} of the chunk'
                op, length = unpack_rec(buf, pos)
            body = pos + 9
            nxt = body + length
            if nxt > end:
                return out, f'record at byte {pos} of the chunk runs past its end'
            if op == 0x05:
                if ch in channels:
                    out.append((channels[ch], log, buf[body + 22:nxt]))
            elif op == 0x03 or op == 0x04:
                control(op, buf, body)
            pos = nxt
        return out, None

    def chunk(body, start):
        """Messages of one chunk record (body possibly cut short by truncation)."""
        _, _, size, crc = struct.unpack_from('<QQQI', body, 0)
        comp, off = _mcap_str(body, 28)
        (clen,) = struct.unpack_from('<Q', body, off)
        data = body[off + 8:off + 8 + clen]
        if len(data) == clen:
            inner = decompress(data, comp, size, crc)
        elif comp == '':
            inner = data
        elif comp == 'zstd':
            from rosbags.rosbag2.storage_mcap import zstd
            inner = zstd.ZstdDecompressor().decompress(data)
        else:
            raise _Cut(f'{comp} chunk at byte {start} cut off')
        out, damage = inner_records(inner)
        if len(out) > 1:
            out.sort(key=_log_time)
        return out, damage

    with open(path, 'rb') as handle:
        if handle.read(8) != _MCAP_MAGIC:
            raise DataFileError(f'{path}: not an MCAP file (bad magic)')
        pos = 8
        while True:
            try:
                hdr = handle.read(9)
                if len(hdr) < 9:
                    if hdr or not stop_on_error:
                        raise _Cut(f'file ends inside a record header at byte {pos}')
                    break
                op, length = _REC.unpack(hdr)
                if op in (0x0F, 0x02):
                    break  # data end / footer: the summary section follows
                if op in (0x03, 0x04, 0x05, 0x06):
                    body = handle.read(length)
                    if len(body) < length and not (op == 0x06 and stop_on_error):
                        raise _Cut(f'record at byte {pos} runs past the end of the file')
                    if op == 0x06:
                        try:
                            out, damage = chunk(body, pos)
                        except Exception as exc:
                            if not stop_on_error or len(body) < length:
                                raise
                            out, damage = [], _one_line(exc)
                        if out:
                            yield out
                        if damage and stop_on_error and len(body) == length:
                            # The chunk's frame is intact: skip its damaged rest, go on.
                            errors.append(f'{name}: chunk at byte {pos}: {damage}')
                        elif damage:
                            raise _Cut(damage)
                        if len(body) < length:
                            raise _Cut(f'file cut off inside the chunk at byte {pos}')
                    elif op == 0x05:
                        ch, _, log = struct.unpack_from('<HIQ', body, 0)
                        if ch in channels:
                            yield [(channels[ch], log, body[22:])]
                    else:
                        control(op, body, 0)
                else:
                    handle.seek(length, 1)
                pos += 9 + length
            except _Cut as exc:
                if not stop_on_error:
                    raise BagReadError(f'{path}: corrupt or truncated recording: {exc}') from None
                errors.append(f'{name}: {exc}')
                break
            except Exception as exc:
                if not stop_on_error:
                    raise
                errors.append(f'{name}: {_one_line(exc)}')
                break


class _Cut(Exception):
    """A record that does not fit in what is left of the file or chunk."""


def _log_time(item):
    return item[1]


class _SalvageSource:
    """What can still be read from a storage file rosbags refuses to open."""

    def __init__(self, path, name, problem):
        self.path, self.name, self.problem = path, name, problem
        self.errors = []
        self._tmp = None
        files = [path] if path.is_file() else sorted(
            list(path.glob('*.mcap')) + list(path.glob('*.db3')))
        meta = {}
        if path.is_dir():
            meta = _read_metadata(path)
            rel = meta.get('relative_file_paths') or []
            if rel:
                files = [path / Path(str(r)).name for r in rel
                         if (path / Path(str(r)).name).is_file()]
        if not files:
            raise DataFileError(f'{name}: {problem}; nothing to salvage (no storage files)')
        self.files = files
        self.storage = 'mcap' if files[0].suffix == '.mcap' else 'sqlite3'
        mode = (meta.get('compression_mode') or '').lower()
        self.unzip = mode == 'message'
        self.compression = f'{meta.get("compression_format")} {mode}' if mode else 'none'
        if mode == 'file':
            raise DataFileError(f'{name}: {problem}; cannot salvage a FILE-compressed bag')
        self._topics = {}  # name -> [msgtype, count]
        if self.storage == 'mcap':
            for f in files:
                for topic, _, _ in scan_mcap(f, None, on_schema=self._schema,
                                             stop_on_error=True, errors=[]):
                    self._topics[topic][1] += 1
        else:
            self._open_sqlite()
        for item in meta.get('topics_with_message_count') or []:
            try:  # the count the bag was meant to have, so the loss can be reported
                tm = item['topic_metadata']
                self._topics.setdefault(tm['name'], [tm['type'], 0])[1] = int(item['message_count'])
            except (KeyError, TypeError, ValueError):
                pass

    def _schema(self, topic, msgtype, encoding, text):
        self._topics.setdefault(topic, [msgtype, 0])

    def _open_sqlite(self):
        import os
        import tempfile
        self._tmp = tempfile.TemporaryDirectory(prefix='fuzzy_yaw_salvage_')
        self._dbs = []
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

    def topics(self):
        return [TopicInfo(k, v[0], v[1], 'none') for k, v in sorted(self._topics.items())]

    def messages(self, topics):
        want = set(topics)
        types = {k: v[0] for k, v in self._topics.items()}
        if self.storage == 'mcap':
            for f in self.files:
                for topic, t, raw in scan_mcap(f, want, stop_on_error=True, errors=self.errors):
                    if self.unzip:
                        try:
                            raw = _zstd_decompress(raw)
                        except Exception as exc:  # a damaged message ends the file there
                            self.errors.append(f'{f.name}: {_one_line(exc)}')
                            break
                    yield topic, types[topic], t, raw
            return
        for fname, con, ids in self._dbs:
            wanted = [i for i, tname in ids.items() if tname in want]
            if not wanted:
                continue
            marks = ','.join('?' * len(wanted))
            try:
                cur = con.execute(f'SELECT {_SQLITE_COLUMNS} FROM messages WHERE topic_id IN '
                                  f'({marks}) ORDER BY id', wanted)
                for tid, t, raw in cur:
                    topic = ids[tid]
                    yield topic, types[topic], t, _zstd_decompress(raw) if self.unzip else raw
            except Exception as exc:  # sqlite3 or zstd errors: the file is read up to there
                self.errors.append(f'{fname}: {_one_line(exc)}')

    def close(self):
        for _, con, _ in getattr(self, '_dbs', []):
            con.close()
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None


# The metadata.yaml fields a salvage uses, and their types.
_SALVAGE_METADATA = {'relative_file_paths': list, 'compression_mode': str,
                     'compression_format': str, 'topics_with_message_count': list}


def _read_metadata(path):
    """The fields of metadata.yaml a salvage uses; a missing or garbage one is left out."""
    import yaml
    try:
        info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    except Exception:
        return {}
    if not isinstance(info, dict):
        return {}
    return {key: info[key] for key, kind in _SALVAGE_METADATA.items()
            if isinstance(info.get(key), kind)}


def _parse_definition(msgdef, msgtype):
    if msgdef.format == MessageDefinitionFormat.MSG:
        return get_types_from_msg(msgdef.data, msgtype)
    sep = '=' * 80 + '\n'
    types = {}
    if msgdef.data.startswith(f'{sep}IDL: '):
        for part in msgdef.data.split(sep)[1:]:
            _, idl = part.split('\n', 1)
            types.update(get_types_from_idl(idl))
    else:
        types.update(get_types_from_idl(msgdef.data))
    return types


def _one_line(exc):
    text = ' '.join(str(exc).split())
    return f'{type(exc).__name__}: {text}' if text else type(exc).__name__


def same_layout(store, msgtype):
    """True when `store` defines msgtype exactly as the default store does."""
    default = default_typestore()
    if store is default:
        return True
    try:
        return store.hash_rihs01(msgtype) == default.hash_rihs01(msgtype)
    except Exception:
        return False


def scan_topics(path, progress=None):
    """Read every record: {topic: [count, first_ns, last_ns]} plus the Bag's TopicInfo.

    Returns (bag_description dict, topic rows). Counts come from the records
    themselves, not the metadata (rosbag2's metadata can be stale).
    """
    with open_bag(path) as bag:
        infos = bag.topics()
        stats = {t.name: [0, None, None] for t in infos}
        total = sum(t.count for t in infos)
        bar = progress(total=total, desc=f'scan {Path(path).name}', unit='msg') if progress \
            else None
        for topic, _, t, _ in bag.messages([t.name for t in infos]):
            s = stats[topic]
            s[0] += 1
            s[1] = t if s[1] is None or t < s[1] else s[1]
            s[2] = t if s[2] is None or t > s[2] else s[2]
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
        desc = {'path': str(path), 'storage': bag.storage, 'compression': bag.compression,
                'files': len(getattr(bag.reader.storage, 'storages', [None]) or [None])}
        return desc, infos, stats


def iter_raw_messages(bag_paths, topics):
    """Yield (topic, msgtype, log_time_ns, rawdata) of `topics` from all bags in log-time order.

    rawdata is uncompressed CDR (zstd message compression already undone).
    Topics absent from a bag are simply not yielded from it.
    """
    bags = [open_bag(p) for p in bag_paths]
    try:
        streams = [((t, i, topic, msgtype, raw) for topic, msgtype, t, raw in b.messages(topics))
                   for i, b in enumerate(bags)]
        for t, _, topic, msgtype, raw in heapq.merge(*streams, key=lambda m: (m[0], m[1])):
            yield topic, msgtype, t, raw
    finally:
        for b in bags:
            b.close()


def deserializer_for(bag_paths, topics=None):
    """deserialize(rawdata, msgtype) -> message, with the definitions of these bags.

    `topics` limits which stored definitions are parsed (default: all topics
    whose definitions parse). Types the bags do not define come from the
    default store (Jazzy + vision_msgs 4.x).
    """
    stores = []
    for p in bag_paths:
        with open_bag(p) as bag:
            names = topics if topics is not None else [t.name for t in bag.topics()]
            stores.append(bag.typestore_for(names)[0])
    default = default_typestore()

    def deserialize(rawdata, msgtype):
        for store in stores + [default]:
            if msgtype in store.fielddefs:
                return store.deserialize_cdr(rawdata, msgtype)
        raise DataFileError(f'no definition of {msgtype} in {", ".join(map(str, bag_paths))} '
                            f'or the default store')

    return deserialize


# --------------------------------------------------------------------------
# Fast decoders (little-endian CDR). Offsets are absolute in the buffer; CDR
# alignment is relative to the end of the 4-byte encapsulation header.

_U32 = struct.Struct('<I')
_HDR = struct.Struct('<iII')
_I32U32 = struct.Struct('<iI')
_D7 = struct.Struct('<7d')
_D2 = struct.Struct('<2d')
_D = struct.Struct('<d')
_BBOX = struct.Struct('<5d')  # center.position.x, .y, center.theta, size_x, size_y
_ROI = struct.Struct('<4I')


class DecodeError(ValueError):
    """A message whose bytes do not fit its type."""


def _align(off, n):
    rel = off - 4
    return off + (-rel) % n


def _header(raw):
    """(stamp_ns, offset after frame_id) of a message that starts with std_msgs/Header."""
    sec, nsec = _I32U32.unpack_from(raw, 4)
    (n,) = _U32.unpack_from(raw, 12)
    end = 16 + n
    if end > len(raw):
        raise DecodeError('frame_id runs past the end of the message')
    return sec * 1_000_000_000 + nsec, end


def decode_pose_stamped(raw):
    """(stamp_ns, x, y, z, qx, qy, qz, qw) of a geometry_msgs/PoseStamped.

    Layout: 4-byte encapsulation, stamp sec int32 + nanosec uint32, frame_id
    (uint32 length incl. NUL, bytes), pad to 8 (relative to byte 4), 7 doubles.
    """
    sec, nsec, n = _HDR.unpack_from(raw, 4)
    off = 16 + n
    if n > len(raw):
        raise DecodeError('frame_id runs past the end of the message')
    return (sec * 1_000_000_000 + nsec,) + _D7.unpack_from(raw, off + ((4 - off) & 7))


def decode_transform_stamped(raw):
    """(stamp_ns, x, y, z, qx, qy, qz, qw) of a geometry_msgs/TransformStamped."""
    stamp, off = _header(raw)
    off = _align(off, 4)
    (n,) = _U32.unpack_from(raw, off)
    return (stamp,) + _D7.unpack_from(raw, _align(off + 4 + n, 8))


def pose_layout(msgtype, raw):
    """(unpack_from, k, lengths) reading pose messages laid out like `raw`, or None.

    For the trainer's hot loop: ``v = unpack_from(msg)`` gives (endianness,
    sec, nsec, *string lengths, x, y, z, qx, qy, qz, qw); the message has this
    layout, and the fields mean what decode_pose_stamped /
    decode_transform_stamped would read, exactly when ``v[0] == 1 and
    v[3:k] == lengths`` (otherwise use the decoder). None when raw is not
    little-endian CDR of msgtype.
    """
    try:
        if raw[1] != 1:
            return None
        (n,) = _U32.unpack_from(raw, 12)
        off = 16 + n
        if msgtype == POSE_STAMPED:
            fmt, lengths = f'<xB2xiII{_align(off, 8) - 16}x7d', (n,)
            if n > len(raw):
                return None
        elif msgtype == TRANSFORM_STAMPED:
            if off > len(raw):
                return None
            at = _align(off, 4)
            (n2,) = _U32.unpack_from(raw, at)
            pad = _align(at + 4 + n2, 8) - (at + 4)
            fmt, lengths = f'<xB2xiII{n + at - off}xI{pad}x7d', (n, n2)
        else:
            return None
        unpack = struct.Struct(fmt).unpack_from
        unpack(raw)
    except (struct.error, IndexError):
        return None
    return unpack, 3 + len(lengths), lengths


def decode_camera_info_size(raw):
    """(stamp_ns, width, height) of a sensor_msgs/CameraInfo (height comes first)."""
    stamp, off = _header(raw)
    height, width = struct.unpack_from('<2I', raw, _align(off, 4))
    return stamp, width, height


def decode_region_of_interest(raw):
    """(x_offset, y_offset, width, height) of a sensor_msgs/RegionOfInterest."""
    x, y, h, w = _ROI.unpack_from(raw, 4)
    return x, y, w, h


def _string(raw, off):
    off = _align(off, 4)
    (n,) = _U32.unpack_from(raw, off)
    end = off + 4 + n
    if n == 0 or end > len(raw):
        raise DecodeError('string length runs past the end of the message')
    return raw[off + 4:end - 1].decode('utf-8', 'replace'), end


def decode_detection2d_array(raw):
    """(stamp_ns, candidates) of a vision_msgs 4.x Detection2DArray.

    candidates: [(class_id, score, (x1, y1, x2, y2)), ...], one per hypothesis
    (a detection without hypotheses gives one candidate with class '' and
    score 0), boxes are bbox.center.position ± size/2.

    Consecutive messages of a stream usually share one layout (same number of
    detections and hypotheses, same string lengths), so the layout found by
    walking a message is kept (by message length) as one struct that reads the
    next message in a single call; it is used only when every length field it
    covers matches, i.e. when the walk would have found the same offsets.
    """
    layout = _DET_LAYOUTS.get(len(raw))
    if layout is not None:
        unpack, check, expected, dets = layout
        try:
            v = unpack(raw)
        except struct.error:
            v = None
        if v is not None and check(v) == expected:
            cands = []
            for b, hyps in dets:
                cx, cy, sx, sy = v[b], v[b + 1], v[b + 3], v[b + 4]
                box = (cx - sx / 2.0, cy - sy / 2.0, cx + sx / 2.0, cy + sy / 2.0)
                if hyps:
                    for c, k in hyps:
                        cands.append((v[c].decode('utf-8', 'replace'), v[k], box))
                else:
                    cands.append(('', 0.0, box))
            return v[1] * 1_000_000_000 + v[2], cands
    stamp, cands, layout = _walk_detection2d_array(raw)
    if len(_DET_LAYOUTS) >= 64:
        _DET_LAYOUTS.clear()
    _DET_LAYOUTS[len(raw)] = layout
    return stamp, cands


_DET_LAYOUTS = {}  # message length -> layout of the last message of that length


class _LayoutBuilder:
    """A struct format over a message, built while walking it field by field."""

    def __init__(self):
        self.fmt = ['<']
        self.pos = 0
        self.n = 0  # fields so far
        self.checks = []  # (field index, value the field must have)

    def field(self, off, code, size, expect=None):
        if off > self.pos:
            self.fmt.append(f'{off - self.pos}x')
        self.fmt.append(code)
        self.pos = off + size
        if expect is not None:
            self.checks.append((self.n, expect))
        self.n += 1
        return self.n - 1

    def build(self, end, dets):
        """(unpack_from, check, expected, dets): the struct spans the message up to end."""
        import operator
        if end > self.pos:
            self.fmt.append(f'{end - self.pos}x')
        check = operator.itemgetter(*(i for i, _ in self.checks))  # >= 3 checks: a tuple
        expected = tuple(v for _, v in self.checks)
        return struct.Struct(''.join(self.fmt)).unpack_from, check, expected, dets


def _walk_detection2d_array(raw):
    """decode_detection2d_array the long way, and the layout of this message."""
    lay = _LayoutBuilder()
    lay.field(1, 'B', 1, expect=raw[1])  # CDR endianness
    lay.field(4, 'i', 4)
    lay.field(8, 'I', 4)
    stamp, off = _header(raw)
    lay.field(12, 'I', 4, expect=off - 16)

    def string(off):
        off = _align(off, 4)
        text, end = _string(raw, off)
        lay.field(off, 'I', 4, expect=end - off - 4)
        return text, end, off

    off = _align(off, 4)
    (ndet,) = _U32.unpack_from(raw, off)
    lay.field(off, 'I', 4, expect=ndet)
    off += 4
    if ndet > len(raw):
        raise DecodeError(f'detections sequence length {ndet} exceeds the message')
    cands, dets = [], []
    for _ in range(ndet):
        _, end = _header_at(raw, off)
        at = _align(off, 4)
        lay.field(at + 8, 'I', 4, expect=end - at - 12)
        off = _align(end, 4)
        (nres,) = _U32.unpack_from(raw, off)
        lay.field(off, 'I', 4, expect=nres)
        off += 4
        if nres > len(raw):
            raise DecodeError(f'results sequence length {nres} exceeds the message')
        hyps, fields = [], []
        for _ in range(nres):
            cls, end, at = string(off)
            c = lay.field(at + 4, f'{end - at - 5}s', end - at - 5)
            off = _align(end, 8)
            (score,) = _D.unpack_from(raw, off)
            k = lay.field(off, 'd', 8)
            hyps.append((cls, score))
            fields.append((c, k))
            off += 8 + 7 * 8 + 36 * 8  # score, pose.pose, pose.covariance
        off = _align(off, 8)
        cx, cy, _, sx, sy = _BBOX.unpack_from(raw, off)
        b = lay.field(off, '5d', 40)
        lay.n += 4  # '5d' is five fields
        off += 40
        _, off, _ = string(off)  # id
        box = (cx - sx / 2.0, cy - sy / 2.0, cx + sx / 2.0, cy + sy / 2.0)
        if hyps:
            cands.extend((cls, score, box) for cls, score in hyps)
        else:
            cands.append(('', 0.0, box))
        dets.append((b, tuple(fields)))
    return stamp, cands, lay.build(off, tuple(dets))


def _header_at(raw, off):
    off = _align(off, 4)
    sec, nsec = _I32U32.unpack_from(raw, off)
    (n,) = _U32.unpack_from(raw, off + 8)
    end = off + 12 + n
    if end > len(raw):
        raise DecodeError('frame_id runs past the end of the message')
    return sec * 1_000_000_000 + nsec, end


# Generic-path extractors: the same results from deserialized message objects,
# for big-endian data or bags whose definitions differ from the default ones.

def _stamp_ns(header):
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def generic_pose(msg):
    if hasattr(msg, 'transform'):
        p, q = msg.transform.translation, msg.transform.rotation
    else:
        p, q = msg.pose.position, msg.pose.orientation
    return (_stamp_ns(msg.header), p.x, p.y, p.z, q.x, q.y, q.z, q.w)


def generic_camera_info_size(msg):
    return _stamp_ns(msg.header), int(msg.width), int(msg.height)


def generic_roi(msg):
    return int(msg.x_offset), int(msg.y_offset), int(msg.width), int(msg.height)


def generic_detection2d_array(msg):
    cands = []
    for det in msg.detections:
        center = det.bbox.center
        pos = getattr(center, 'position', center)  # vision_msgs 4.x vs 3.x
        cx, cy = float(pos.x), float(pos.y)
        sx, sy = float(det.bbox.size_x), float(det.bbox.size_y)
        box = (cx - sx / 2.0, cy - sy / 2.0, cx + sx / 2.0, cy + sy / 2.0)
        hyps = []
        for res in det.results:
            hyp = getattr(res, 'hypothesis', res)
            cls = getattr(hyp, 'class_id', getattr(hyp, 'id', ''))
            hyps.append((str(cls), float(hyp.score)))
        cands.extend((c, s, box) for c, s in hyps) if hyps else cands.append(('', 0.0, box))
    return _stamp_ns(msg.header), cands


FAST_DECODERS = {
    POSE_STAMPED: decode_pose_stamped,
    TRANSFORM_STAMPED: decode_transform_stamped,
    CAMERA_INFO: decode_camera_info_size,
    ROI: decode_region_of_interest,
    DETECTION_ARRAY: decode_detection2d_array,
}
GENERIC_EXTRACTORS = {
    POSE_STAMPED: generic_pose,
    TRANSFORM_STAMPED: generic_pose,
    CAMERA_INFO: generic_camera_info_size,
    ROI: generic_roi,
    DETECTION_ARRAY: generic_detection2d_array,
}


def decoder_for(store, msgtype):
    """decode(raw) for one of the supported types: fast when layouts agree.

    The fast decoders read little-endian CDR; anything else (big-endian data,
    a bag defining the type differently) goes through the generic path.
    """
    fast = FAST_DECODERS[msgtype]
    extract = GENERIC_EXTRACTORS[msgtype]

    def generic(raw):
        return extract(store.deserialize_cdr(raw, msgtype))

    if not same_layout(store, msgtype):
        return generic

    def decode(raw):
        if raw[1] != 1:  # big-endian CDR: rare, take the generic path
            return generic(raw)
        return fast(raw)

    return decode
