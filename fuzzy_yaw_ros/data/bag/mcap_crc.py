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

"""Fill in the CRC32 fields rosbags' MCAP writer leaves 0, so that a flipped byte is found."""

import os
import struct
from zlib import crc32

from .inflate import inflate
from .mcap_scan import MCAP_MAGIC, Opcode
from ...errors import DataFileError

_CHUNK_HEAD = struct.Struct('<QQQI')  # start, end, uncompressed size, uncompressed crc


def add_crcs(path: str | os.PathLike[str]) -> int:
    """Write the missing chunk and data-section CRCs of the MCAP file at `path`; count them."""
    written = 0
    with open(path, 'r+b') as handle:
        head = handle.read(8)
        if head != MCAP_MAGIC:
            raise DataFileError(f'{path}: not an MCAP file (bad magic)')
        running = crc32(head)
        pos = 8
        while True:
            hdr = handle.read(9)
            if len(hdr) < 9:
                raise DataFileError(f'{path}: ends before its data end record')
            op, length = struct.unpack('<BQ', hdr)
            if op == Opcode.DATA_END:
                (crc,) = struct.unpack('<I', handle.read(4))
                if crc == 0:
                    handle.seek(pos + 9)
                    handle.write(struct.pack('<I', running))
                    written += 1
                return written
            running = crc32(hdr, running)
            body = handle.read(length)
            if op == Opcode.CHUNK:
                _, _, size, crc = _CHUNK_HEAD.unpack_from(body, 0)
                if crc == 0:
                    (n,) = struct.unpack_from('<I', body, 28)
                    comp = body[32:32 + n].decode()
                    (clen,) = struct.unpack_from('<Q', body, 32 + n)
                    data = body[40 + n:40 + n + clen]
                    crc = crc32(inflate(data, comp, size))
                    body = body[:24] + struct.pack('<I', crc) + body[28:]
                    handle.seek(pos + 9 + 24)
                    handle.write(body[24:28])
                    handle.seek(pos + 9 + length)
                    written += 1
            running = crc32(body, running)
            pos += 9 + length
