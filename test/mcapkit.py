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
Hand-made MCAP files, record by record, for inputs no writer produces (bombs, foreign profiles).

Only what the tests need: a header, schemas, channels, messages (loose or in
one chunk whose compression, declared size and CRC the test chooses), a data
end and a footer without a summary.
"""

import struct
from zlib import crc32

MAGIC = b'\x89MCAP0\r\n'


def _str(s):
    b = s.encode()
    return struct.pack('<I', len(b)) + b


def _bytes(b):
    return struct.pack('<I', len(b)) + b


def record(op, body):
    return struct.pack('<BQ', op, len(body)) + body


def header(profile='ros2'):
    return record(0x01, _str(profile) + _str('mcapkit'))


def schema(sid, name, encoding='ros2msg', data=b''):
    return record(0x03, struct.pack('<H', sid) + _str(name) + _str(encoding) + _bytes(data))


def channel(cid, sid, topic, message_encoding='cdr'):
    return record(0x04, struct.pack('<HH', cid, sid) + _str(topic) + _str(message_encoding)
                  + struct.pack('<I', 0))


def message(cid, log_ns, data, seq=0):
    return record(0x05, struct.pack('<HIQQ', cid, seq, log_ns, log_ns) + data)


def chunk(records, compression='', compressed=None, declared=None, crc=None, start=0, end=0):
    """Build a chunk of `records`; `compressed` replaces the stored bytes, `declared` the size."""
    stored = records if compressed is None else compressed
    size = len(records) if declared is None else declared
    crc = crc32(records) if crc is None else crc
    body = (struct.pack('<QQQI', start, end, size, crc) + _str(compression)
            + struct.pack('<Q', len(stored)) + stored)
    return record(0x06, body)


def finish(data_records):
    """Build a whole file: magic, the records, data end, an empty-summary footer, magic."""
    data_end = record(0x0F, struct.pack('<I', 0))
    footer = record(0x02, struct.pack('<QQI', 0, 0, 0))
    return MAGIC + data_records + data_end + footer + MAGIC


def indexed_file(path, n_chunks, image=lambda k: bytes(5000)):
    """
    Write chunks of a box, an image and a pose, each followed by its message indexes.

    Returns the chunk index as mcap_scan.scan_mcap_indexed takes it and the wanted
    (channel 1, '/a') records in order. image(k): the image bytes of chunk k.
    """
    from rosbags.rosbag2.storage_mcap import zstd
    data, index, wanted = bytearray(MAGIC + header()), [], []
    for k in range(n_chunks):
        records, entries = b'', {1: [], 2: []}
        for i, (cid, payload) in enumerate([(1, b'box%d' % k), (2, image(k)),
                                            (1, b'pose%d' % k)]):
            entries[cid].append(struct.pack('<QQ', 10 * k + i, len(records)))
            records += message(cid, 10 * k + i, payload)
            if cid == 1:
                wanted.append(('/a', 10 * k + i, payload))
        start = len(data)
        data += chunk(records, 'zstd', zstd.compress(records))
        length, offsets = len(data) - start, {}
        for cid, rows in entries.items():
            offsets[cid] = len(data)
            data += record(0x07, struct.pack('<HI', cid, 16 * len(rows)) + b''.join(rows))
        index.append((start, length, offsets, len(data) - start - length))
    path.write_bytes(bytes(data) + finish(b'')[len(MAGIC):])
    return index, wanted
