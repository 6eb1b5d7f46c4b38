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
Sequential MCAP reading, record by record.

Fast for well-ordered files (rosbag2 writes chunks in receive order), and the
only way into a truncated file (it has no summary section to index from).
"""

import enum
from pathlib import Path
import struct

from .inflate import check_chunk, inflate, inflate_partial, InflateError
from .text import one_line
from ..limits import chunk_limit, DEFAULT_MAX_MESSAGE_BYTES
from ...errors import BagReadError, DataFileError

MCAP_MAGIC = b'\x89MCAP0\r\n'


class Opcode(enum.IntEnum):
    """MCAP record opcodes (the ones this scanner acts on)."""

    HEADER = 0x01
    FOOTER = 0x02
    SCHEMA = 0x03
    CHANNEL = 0x04
    MESSAGE = 0x05
    CHUNK = 0x06
    DATA_END = 0x0F


# Plain ints for the hot loops (an IntEnum member compares slower than an int).
_SCHEMA, _CHANNEL, _MESSAGE, _CHUNK = (int(Opcode.SCHEMA), int(Opcode.CHANNEL),
                                       int(Opcode.MESSAGE), int(Opcode.CHUNK))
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


def scan_mcap(path, topics, on_schema=None, stop_on_error=False, errors=None,
              max_message_bytes=DEFAULT_MAX_MESSAGE_BYTES):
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


def scan_mcap_batches(path, topics, on_schema=None, stop_on_error=False, errors=None,
                      max_message_bytes=DEFAULT_MAX_MESSAGE_BYTES):
    """Yield scan_mcap's messages in lists: those of one chunk (or one loose message) each."""
    max_chunk = chunk_limit(max_message_bytes)
    channels = {}  # channel id -> topic (wanted ones only)
    schemas = {}
    want = None if topics is None else set(topics)
    name = Path(path).name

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

    def inner_records(buf):
        """[(topic, log, raw)] of a decompressed chunk, and the damage if any."""
        out = []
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

    def chunk(body, start):
        """Messages of one chunk record (body possibly cut short by truncation)."""
        _, _, size, crc = struct.unpack_from('<QQQI', body, 0)
        comp, off = _mcap_str(body, 28)
        (clen,) = struct.unpack_from('<Q', body, off)
        data = body[off + 8:off + 8 + clen]
        if size > max_chunk:
            raise _Cut(f'chunk at byte {start} declares {size:,} bytes uncompressed, more than '
                       f'the {max_chunk:,} accepted (twice --max-message-mib)')
        try:
            if len(data) == clen:
                inner = inflate(data, comp, size)
                check_chunk(inner, size, crc)
            elif comp == '':
                inner = data
            else:
                inner = inflate_partial(data, comp, size)
        except InflateError as exc:
            raise _Cut(f'chunk at byte {start}: {exc}') from None
        out, damage = inner_records(inner)
        if len(out) > 1:
            out.sort(key=_log_time)
        return out, damage and f'chunk at byte {start}: {damage}'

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
                        try:
                            out, damage = chunk(body, pos)
                        except _Cut as exc:
                            if not stop_on_error or len(body) < length:
                                raise
                            out, damage = [], str(exc)
                        except Exception as exc:  # a damaged chunk header
                            if not stop_on_error or len(body) < length:
                                raise _Cut(f'chunk at byte {pos}: {one_line(exc)}') from None
                            out, damage = [], f'chunk at byte {pos}: {one_line(exc)}'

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
