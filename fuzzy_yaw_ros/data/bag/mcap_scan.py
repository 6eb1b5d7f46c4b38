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

"""Sequential MCAP reading, record by record: for well-ordered and truncated files alike."""

from collections.abc import Callable, Collection, Iterable, Iterator
from contextlib import closing
import enum
import os
from pathlib import Path
import struct
from typing import BinaryIO, NamedTuple

from .inflate import check_chunk, inflate, inflate_partial, InflateError, Prefix
from .records import ChunkIndex, Record
from .spans import read_spans
from .text import one_line
from ..limits import chunk_limit, DEFAULT_MAX_MESSAGE_BYTES
from ...errors import BagReadError, DataFileError

MCAP_MAGIC = b'\x89MCAP0\r\n'
# control(opcode, buf, body offset): takes in a schema or channel record
Control = Callable[[int, bytes, int], None]
# on_schema(topic, msgtype, schema encoding, text, message encoding)
OnSchema = Callable[[str, str, str, str, str], object]


class Opcode(enum.IntEnum):
    """MCAP record opcodes (the ones this scanner acts on)."""

    HEADER = 0x01
    FOOTER = 0x02
    SCHEMA = 0x03
    CHANNEL = 0x04
    MESSAGE = 0x05
    CHUNK = 0x06
    MESSAGE_INDEX = 0x07
    DATA_END = 0x0F


# Plain ints for the hot loops (an IntEnum member compares slower than an int).
_SCHEMA, _CHANNEL, _MESSAGE, _CHUNK = (int(Opcode.SCHEMA), int(Opcode.CHANNEL),
                                       int(Opcode.MESSAGE), int(Opcode.CHUNK))
_MESSAGE_INDEX = int(Opcode.MESSAGE_INDEX)
_SUMMARY_STARTS = (int(Opcode.DATA_END), int(Opcode.FOOTER))
_READ_BODY = (_SCHEMA, _CHANNEL, _MESSAGE, _CHUNK)

_REC = struct.Struct('<BQ')  # opcode, record length
_MSG = struct.Struct('<BQHIQ')  # opcode, length, channel id, sequence, log time
_U16 = struct.Struct('<H')
_U32 = struct.Struct('<I')


def _mcap_str(buf, off):
    (n,) = _U32.unpack_from(buf, off)
    return bytes(buf[off + 4:off + 4 + n]).decode('utf-8'), off + 4 + n


class _Cut(Exception):
    """A record that does not fit in what is left of the file or chunk."""


def _log_time(item):
    return item[1]


def verify_crc(crc: int, size: int, wanted: int) -> bool:
    """
    Tell whether a chunk's CRC is checked: when it has one and it is mostly wanted bytes.

    The CRC covers the whole chunk. In a chunk of boxes and poses (every bag
    without a camera stream) the wanted messages are nearly all of it and the
    CRC is checked. In a chunk that is mostly camera images, hashing it would
    cost more than the whole extraction; its wanted messages are then checked
    by their record framing and their decoders only (docs/performance.md).
    """
    return bool(crc) and 2 * wanted >= size


def chunk_records(buf: bytes, channels: dict[int, str],
                  control: Control) -> tuple[list[Record], str | None]:
    """
    Return ([(topic, log, raw)] of the wanted channels in a decompressed chunk, damage or None).

    channels: {channel id: topic} of the wanted channels (more may be added by
    control, called as control(opcode, buf, body offset) on schema and channel
    records). Unwanted messages are skipped by their record length, never decoded.
    """
    out: list[Record] = []
    pos, end = 0, len(buf)
    unpack_msg, unpack_rec = _MSG.unpack_from, _REC.unpack_from
    message, schema, channel = _MESSAGE, _SCHEMA, _CHANNEL  # locals: read per message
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
        if op == message:
            if ch in channels:
                out.append((channels[ch], log, buf[body + 22:nxt]))
        elif op == schema or op == channel:
            control(op, buf, body)
        pos = nxt
    return out, None


def read_chunk(body: bytes, start: int, channels: dict[int, str], control: Control,
               max_chunk: int, last: int | None = None) -> tuple[list[Record], str | None]:
    """
    Return (messages of one chunk record's body in log-time order, damage or None).

    The body may be cut short by truncation. Raises _Cut for a chunk that
    cannot be read at all (too big, damaged compression, wrong CRC).
    last: where the last wanted message starts in the uncompressed chunk (its
    message index says), or None; when more than a quarter of the chunk
    follows it, the chunk is inflated only up to that message's end (a camera
    image that closes the chunk is never inflated) and its CRC, which covers
    the whole chunk, cannot be checked.
    """
    _, _, size, crc = struct.unpack_from('<QQQI', body, 0)
    comp, off = _mcap_str(body, 28)
    (clen,) = struct.unpack_from('<Q', body, off)
    # A compressed chunk's data is only inflated: a view, not a copy of it.
    data = (memoryview(body) if comp else body)[off + 8:off + 8 + clen]
    if size > max_chunk:
        raise _Cut(f'chunk at byte {start} declares {size:,} bytes uncompressed, more than '
                   f'the {max_chunk:,} accepted (twice --max-message-mib)')
    if last is not None and len(data) == clen and 4 * (last + 9) < 3 * size:
        out = _prefix_records(data, comp, last, size, start, channels)
        if out is not None:
            return out, None
    try:
        if len(data) == clen:
            inner = inflate(data, comp, size)
            check_chunk(inner, size, 0)
        elif comp == '':
            inner = bytes(data)  # stored: data is a slice of body, bytes() returns it
        else:
            inner = inflate_partial(data, comp, size)
    except InflateError as exc:
        raise _Cut(f'chunk at byte {start}: {exc}') from None
    out, damage = chunk_records(inner, channels, control)
    if len(data) == clen and verify_crc(crc, size, sum(len(m[2]) for m in out)):
        try:
            check_chunk(inner, size, crc)
        except InflateError as exc:
            raise _Cut(f'chunk at byte {start}: {exc}') from None
    if len(out) > 1:
        out.sort(key=_log_time)
    return out, damage and f'chunk at byte {start}: {damage}'


def _prefix_records(data, comp, last, size, start, channels):
    """Return the wanted messages of a chunk inflated up to its last wanted one, or None."""
    try:
        prefix = Prefix(data, comp)
        head = prefix.take(last + 9)
        if len(head) < last + 9:
            return None
        op, length = _REC.unpack_from(head, last)
        end = last + 9 + length
        if op != _MESSAGE or end > size:
            return None  # the index does not match the chunk: read it whole
        inner = prefix.take(end)
    except InflateError as exc:
        raise _Cut(f'chunk at byte {start}: {exc}') from None
    out, damage = chunk_records(inner, channels, _no_control)
    if damage or len(inner) < end:
        return None
    if len(out) > 1:
        out.sort(key=_log_time)
    return out


def last_wanted(span: bytes | memoryview, base: int, indexes: Iterable[int],
                handle: BinaryIO | None = None) -> int | None:
    """
    Return where the last wanted message starts in its chunk, from the message indexes.

    indexes: file offsets of the wanted channels' message index records; span:
    the file's bytes from offset `base` on, as far as they were read (the chunk
    and the index records after it); an index beyond the span is read from
    `handle` (when given). None when an index does not read as one (the chunk is
    then read whole).
    """
    last = -1
    for offset in indexes:
        at = offset - base
        if 0 <= at and at + 15 <= len(span):
            (n,) = _U32.unpack_from(span, at + 11)
            hdr, entries = span[at:at + 1], span[at + 15:at + 15 + n]
        elif handle is not None:
            handle.seek(offset)
            head = handle.read(15)
            if len(head) < 15:
                return None
            (n,) = _U32.unpack_from(head, 11)
            hdr, entries = head[:1], handle.read(n)
        else:
            return None
        if hdr[0] != _MESSAGE_INDEX or len(entries) < n or n % 16:
            return None
        if n:
            last = max(last, max(o for _, o in struct.iter_unpack('<QQ', entries)))
    return last if last >= 0 else None


def scan_mcap(path: str | os.PathLike[str], topics: Collection[str] | None,
              on_schema: OnSchema | None = None, stop_on_error: bool = False,
              errors: list[str] | None = None,
              max_message_bytes: int = DEFAULT_MAX_MESSAGE_BYTES) -> Iterator[Record]:
    """
    Yield (topic, log_time_ns, rawdata) of `topics` from one MCAP file, record by record.

    Reads one record (at most one chunk) at a time, so memory stays bounded
    by the chunk size. Messages of each chunk are yielded in log-time order.
    `topics` is a collection of topic names (None = all). on_schema(topic,
    msgtype, schema encoding, text, message encoding) is called for each
    channel as it appears. With
    stop_on_error the scan ends quietly at the first damaged record (a
    damaged chunk is skipped) and appends the problem to `errors` (a list).
    A chunk may declare at most limits.chunk_limit(max_message_bytes) bytes
    and never inflates beyond what it declares.
    """
    for batch in scan_mcap_batches(path, topics, on_schema, stop_on_error, errors,
                                   max_message_bytes):
        yield from batch


def _chunk_record(body, length, pos, channels, control, max_chunk, stop_on_error):
    """Return a chunk record's wanted messages and its damage ('' when intact); _Cut if fatal."""
    try:
        return read_chunk(body, pos, channels, control, max_chunk)
    except _Cut as exc:
        if not stop_on_error or len(body) < length:
            raise
        return [], str(exc)
    except Exception as exc:  # a damaged chunk header
        if not stop_on_error or len(body) < length:
            raise _Cut(f'chunk at byte {pos}: {one_line(exc)}') from None
        return [], f'chunk at byte {pos}: {one_line(exc)}'


def scan_mcap_batches(path: str | os.PathLike[str], topics: Collection[str] | None,
                      on_schema: OnSchema | None = None, stop_on_error: bool = False,
                      errors: list[str] | None = None,
                      max_message_bytes: int = DEFAULT_MAX_MESSAGE_BYTES
                      ) -> Iterator[list[Record]]:
    """Yield scan_mcap's messages in lists: those of one chunk (or one loose message) each."""
    max_chunk = chunk_limit(max_message_bytes)
    channels = {}  # channel id -> topic (wanted ones only)
    schemas = {}
    want = None if topics is None else set(topics)
    name = Path(path).name
    errors = [] if errors is None else errors  # the problems stop_on_error appends

    def control(op, buf, body):
        """Take in a schema or channel record (inside or outside chunks)."""
        if op == _SCHEMA:
            (sid,) = _U16.unpack_from(buf, body)
            sname, off = _mcap_str(buf, body + 2)
            enc, off = _mcap_str(buf, off)
            (n,) = _U32.unpack_from(buf, off)
            schemas[sid] = (sname, enc, bytes(buf[off + 4:off + 4 + n]).decode('utf-8'))
        elif op == _CHANNEL:
            cid, sid = struct.unpack_from('<HH', buf, body)
            topic, off = _mcap_str(buf, body + 4)
            sname, enc, text = schemas.get(sid, ('', '', ''))
            if on_schema is not None:
                on_schema(topic, sname, enc, text, _mcap_str(buf, off)[0])
            if want is None or topic in want:
                channels[cid] = topic

    with open(path, 'rb') as handle:
        if handle.read(8) != MCAP_MAGIC:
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
                if op in _SUMMARY_STARTS:
                    break  # data end / footer: the summary section follows
                if op in _READ_BODY:
                    body = handle.read(length)
                    if len(body) < length and not (op == _CHUNK and stop_on_error):
                        raise _Cut(f'record at byte {pos} runs past the end of the file')
                    if op == _CHUNK:
                        out, damage = _chunk_record(body, length, pos, channels, control,
                                                    max_chunk, stop_on_error)
                        if out:
                            yield out
                        if damage and stop_on_error and len(body) == length:
                            # The chunk's frame is intact: skip its damaged rest, go on.
                            errors.append(f'{name}: {damage}')
                        elif damage:
                            raise _Cut(damage)
                        if len(body) < length:
                            raise _Cut(f'file cut off inside the chunk at byte {pos}')
                    elif op == _MESSAGE:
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
                    raise BagReadError(f'{path}: damaged recording (corrupt or truncated): '
                                       f'{exc}') from None
                errors.append(f'{name}: {exc}')
                break
            except Exception as exc:
                if not stop_on_error:
                    raise
                errors.append(f'{name}: {one_line(exc)}')
                break


def scan_mcap_indexed(path: str | os.PathLike[str], channels: dict[int, str],
                      chunks: ChunkIndex,
                      max_message_bytes: int = DEFAULT_MAX_MESSAGE_BYTES
                      ) -> Iterator[list[Record]]:
    """
    Yield lists of (topic, log_time_ns, rawdata) of one MCAP file through its chunk index.

    channels: {channel id: topic} of the wanted channels (from the summary);
    chunks: [(chunk record offset, record length, {channel id: file offset of
    its message index}, or None when the file has no message index, length of
    the message index records)] in file order. A chunk with no wanted channel is
    never read; the others are read with the message index records that follow
    them in one read (spans.read_spans: from the page cache where the chunk is in
    it, else past it), only the wanted messages are sliced out, and a chunk is
    inflated only as far as its last wanted message (read_chunk). Damage is a
    BagReadError naming the chunk.
    """
    max_chunk = chunk_limit(max_message_bytes)
    size = os.stat(path).st_size
    todo = []  # (start, length, the wanted channels' index offsets) of the chunks to read
    plan = []  # (start, bytes to read) of each
    for start, length, indexes, index_length in chunks:
        mine = None
        if indexes is not None:
            mine = [off for cid, off in indexes.items() if cid in channels]
            if not mine:
                continue
        end = start + length
        if mine and all(end <= off < end + index_length for off in mine):
            end += index_length  # the indexes follow the chunk: one read for both
        todo.append((start, length, mine))
        plan.append((start, max(0, min(end, size) - start)))  # never more than the file holds
    lengths = {start: length for start, length, _ in todo}

    def check(start, head):  # before a buffer grows for it: a chunk record is there
        _chunk_header(head, start, lengths[start])

    spans = read_spans(path, plan, check)
    with closing(spans), open(path, 'rb', buffering=0) as handle:
        for start, length, mine in todo:
            try:
                span = next(spans)
                out = _indexed_chunk(span, start, length, mine, channels, max_chunk, handle)
            except _Cut as exc:
                raise BagReadError(f'{path}: damaged recording (corrupt or truncated): '
                                   f'{exc}') from None
            except (struct.error, UnicodeDecodeError) as exc:  # a damaged chunk header
                raise BagReadError(f'{path}: damaged recording (corrupt or truncated): chunk '
                                   f'at byte {start}: {one_line(exc)}') from None
            if isinstance(out, _Damaged):  # what was read before the damage first
                if out.records:
                    yield out.records
                raise BagReadError(f'{path}: damaged recording (corrupt or truncated): '
                                   f'{out.damage}')
            if out:
                yield out


def _chunk_header(span, start, length):
    """Raise _Cut unless `span` starts with the header of a chunk record of `length` bytes."""
    if len(span) < 9 or span[0] != _CHUNK or _REC.unpack_from(span, 0)[1] != length - 9:
        raise _Cut(f'the chunk index points at byte {start}, where no chunk of '
                   f'{length - 9:,} bytes starts')


class _Damaged(NamedTuple):
    """The messages of a chunk read up to its damage, and the damage."""

    records: list[Record]
    damage: str


def _indexed_chunk(span, start, length, mine, channels, max_chunk, handle):
    """Return the wanted messages of the chunk at the start of `span` (or _Damaged); _Cut."""
    last = None if not mine else last_wanted(span, start, mine, handle)
    _chunk_header(span, start, length)
    if len(span) < length:
        raise _Cut(f'chunk at byte {start} runs past the end of the file')
    out, damage = read_chunk(span[9:length], start, channels, _no_control, max_chunk, last)
    return _Damaged(out, damage) if damage else out


def _no_control(op, buf, body):
    """Ignore schema and channel records inside chunks (the summary has them all)."""
