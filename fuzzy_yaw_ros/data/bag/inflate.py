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
Decompression with a ceiling: never more bytes than the file declares or a stated limit.

Every decompression in the package goes through here and stops once the output would pass its
limit (a chunk's uncompressed_size, or the per-message limit) instead of allocating it.
"""

from zlib import crc32

from lz4.frame import LZ4FrameDecompressor

from .rosbags_adapter import limit_chunk_decompressors, zstd
from .text import one_line
from ..limits import MIB
from ...errors import InflateError

try:  # mcap's zstd binding: a frame that declares its size is inflated straight into its output
    import zstandard
except ImportError:  # pragma: no cover (mcap, which the MCAP storage needs, brings it)
    zstandard = None  # type: ignore[assignment]

ZSTD_MAGIC = b'\x28\xb5\x2f\xfd'

_DECOMPRESSORS = {'zstd': zstd.ZstdDecompressor, 'lz4': LZ4FrameDecompressor}


def _declared(data):
    """Return the size a zstd frame declares it inflates to, or None when it does not say."""
    try:
        return zstd.get_frame_info(data[:18]).decompressed_size
    except zstd.ZstdError:
        return None  # not a frame start: the decompressor says what is wrong


def _one_frame(data, limit):
    """
    Return `data` inflated if it is one zstd frame declaring at most `limit` bytes, else None.

    One allocation of the declared size, written once: the decompressor of _frames
    collects its output in growing blocks and joins them, a second copy of every byte
    (of a camera image: 0.08 s against 0.05 s per 430 MB of chunks, docs/performance.md).
    None (the caller's general path then says what is wrong) for several frames, damage,
    or a frame that does not declare its size.
    """
    if zstandard is None:
        return None
    size = _declared(data)
    if size is None or size > limit:
        return None
    try:
        return zstandard.ZstdDecompressor().decompress(data, allow_extra_data=False)
    except zstandard.ZstdError:
        return None


def _frames(make, data, limit):
    """Decompress the concatenated frames of `data`, at most `limit` bytes in all."""
    parts, total = [], 0
    while True:
        d = make()
        size = _declared(data) if make is zstd.ZstdDecompressor else None
        if size is not None and size <= limit - total:
            # Declared and within the limit (libzstd refuses more than a frame declares): no
            # max_length, which costs up to 10x on images (docs/performance.md).
            out = d.decompress(data)
        else:
            out = d.decompress(data, max_length=limit - total + 1)
        total += len(out)
        parts.append(out)
        if total > limit:
            raise InflateError(f'inflates to more than {limit:,} bytes')
        if not d.eof:
            raise InflateError(f'compressed data cut off after {total:,} bytes')
        data = d.unused_data
        if not data:
            return parts[0] if len(parts) == 1 else b''.join(parts)


def check_chunk(inner: bytes | memoryview, size: int, crc: int) -> None:
    """Raise InflateError unless an MCAP chunk's records have the declared size and CRC."""
    if len(inner) != size:
        raise InflateError(f'holds {len(inner):,} bytes, not the {size:,} it declares')
    if crc and crc32(inner) != crc:
        raise InflateError('checksum mismatch (CRC32 of its records)')


def inflate(data: bytes | memoryview, compression: str, limit: int) -> bytes:
    """Decompress zstd or lz4 `data` ('' = stored as is) to at most `limit` bytes."""
    if compression == '':
        return bytes(data)  # stored data is bytes already: bytes() returns the same object
    make = _DECOMPRESSORS.get(compression)
    if make is None:
        raise InflateError(f'unsupported compression {compression!r} (supported: zstd, lz4)')
    if compression == 'zstd':
        whole = _one_frame(data, limit)
        if whole is not None:
            return whole
    try:
        return _frames(make, data, limit)
    except InflateError:
        raise
    except Exception as exc:  # the libraries' own errors for damaged data
        raise InflateError(f'damaged {compression} data ({" ".join(str(exc).split())})') from None


def inflate_partial(data: bytes | memoryview, compression: str, limit: int) -> bytes:
    """Inflate what there is of a zstd stream cut off part-way, to at most `limit` bytes."""
    if compression != 'zstd':
        raise InflateError(f'a cut-off {compression} stream cannot be read')
    try:
        out = zstd.ZstdDecompressor().decompress(data, max_length=limit + 1)
    except zstd.ZstdError as exc:
        raise InflateError(f'damaged zstd data ({exc})') from None
    if len(out) > limit:
        raise InflateError(f'inflates to more than {limit:,} bytes')
    return out


limit_chunk_decompressors(inflate)  # rosbags' own chunk reading stops at the declared size


class Prefix:
    """The first bytes of a compressed stream, as far as they are asked for (take(n))."""

    def __init__(self, data: bytes | memoryview, compression: str) -> None:
        self.done = b''
        if compression == '':
            self.done, self._d = bytes(data), None  # stored: bytes already, not copied
        elif compression in _DECOMPRESSORS:
            self._d, self._data = _DECOMPRESSORS[compression](), data
        else:
            raise InflateError(f'unsupported compression {compression!r} (supported: zstd, lz4)')

    def take(self, n: int) -> bytes:
        """Return the first n bytes (fewer when the stream ends first)."""
        if self._d is not None and len(self.done) < n:
            try:
                more = self._d.decompress(self._data, max_length=n - len(self.done))
            except Exception as exc:  # the libraries' own errors for damaged data
                raise InflateError(f'damaged data ({one_line(exc)})') from None
            self._data = b''
            self.done = self.done + more if self.done else more
        return self.done[:n]


class MessageInflater:
    """Undoes rosbag2's MESSAGE compression (one zstd frame per message), capped per message."""

    def __init__(self, max_message_bytes: int) -> None:
        self.limit = max_message_bytes

    def __call__(self, raw: bytes) -> bytes:
        """Return the message's CDR bytes; InflateError when damaged or too big."""
        try:
            return inflate(raw, 'zstd', self.limit)
        except InflateError as exc:
            limit = f' (--max-message-mib {self.limit / MIB:g})' if 'more than' in str(exc) else ''
            raise InflateError(f'compressed message: {exc}{limit}') from None
