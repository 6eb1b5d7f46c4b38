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
A recording's chunks read in order: from the page cache where they are, else past it (O_DIRECT).

Filling the page cache costs system time per page (~2 s per GB on a virtual machine whose
host takes back free memory); a direct read ~0.1 s. Without mincore or O_DIRECT: the page
cache, as before (docs/performance.md, many recordings).
"""

from collections.abc import Callable, Generator, Sequence
import concurrent.futures
import ctypes
import mmap
import os
import sys

PAGE = mmap.PAGESIZE
ALIGN = max(PAGE, 4096)  # offsets, sizes and buffer addresses of an O_DIRECT read
_PROT_READ, _MAP_SHARED = 1, 1
# Check(start, head): raise unless the file's bytes at `start` begin with `head` (9 bytes)
# that make a span of the planned size plausible; called before a buffer grows for it.
Check = Callable[[int, bytes], None]


class _Mapping:
    """The file mapped (never touched) to ask which of its pages are in the page cache."""

    def __init__(self, fd: int, size: int) -> None:
        self.addr = None
        self.size = size
        self._vec = (ctypes.c_ubyte * 1)()
        if size == 0 or not sys.platform.startswith('linux'):
            return
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            self._mincore, self._munmap = libc.mincore, libc.munmap
            libc.mmap.restype = ctypes.c_void_p
            libc.mmap.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int,
                                  ctypes.c_int, ctypes.c_int, ctypes.c_long]
            self._mincore.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
            self._munmap.argtypes = [ctypes.c_void_p, ctypes.c_size_t]
            addr = libc.mmap(None, size, _PROT_READ, _MAP_SHARED, fd, 0)
        except (OSError, AttributeError):
            return
        if addr is not None and addr != ctypes.c_void_p(-1).value:
            self.addr = addr

    def cached(self, start: int, n: int) -> bool:
        """
        Tell whether the file's bytes [start, start + n) are in the page cache.

        Asked of their first, middle and last page (asking of every page costs ~35 us
        a chunk, of three ~6 us): a span the page cache holds in part is read from it,
        its missing pages as before.
        """
        if self.addr is None:
            return True  # cannot tell: read through the page cache
        end = min(start + n, self.size)
        if end <= start:
            return True
        vec = self._vec
        for at in (start, (start + end) // 2, end - 1):
            if self._mincore(self.addr + at // PAGE * PAGE, 1, vec) == 0 and not vec[0] & 1:
                return False
        return True

    def close(self) -> None:
        """Unmap the file."""
        if self.addr is not None:
            self._munmap(self.addr, self.size)
            self.addr = None


class _Direct:
    """O_DIRECT reads of a file into two page-aligned buffers of its own, used in turn."""

    def __init__(self, path: str | os.PathLike, size: int) -> None:
        self.size = size
        self.fd = os.open(path, os.O_RDONLY | getattr(os, 'O_DIRECT', 0) | os.O_CLOEXEC)
        self.buffers: list = [None, None]

    def read(self, which: int, start: int, n: int) -> memoryview:
        """Return the file's n bytes from `start` (fewer at its end), read into buffer `which`."""
        first = start // ALIGN * ALIGN
        end = min(start + n, self.size)
        length = (end - first + ALIGN - 1) // ALIGN * ALIGN
        buf = self.buffers[which]
        if buf is None or len(buf) < length:
            buf = self.buffers[which] = mmap.mmap(-1, max(length, 1 << 20))
        view, got = memoryview(buf), 0
        while got < length:
            k = os.preadv(self.fd, [view[got:length]], first + got)
            if k <= 0:
                break
            got += k
        skip = start - first
        return view[skip:max(skip, min(got, end - first))]

    def close(self) -> None:
        """Close the file (the buffers go with the last view of them)."""
        os.close(self.fd)


def read_spans(path: str | os.PathLike, plan: Sequence[tuple[int, int]],
               check: Check | None = None) -> Generator[memoryview, None, None]:
    """
    Yield the file's bytes [start, start + n) for each (start, n) of `plan`, in order.

    Fewer bytes at the end of the file. A view is valid until the next is asked for.
    A span in the page cache is copied from it; any other is read past the page cache
    (module docstring), the next such span read ahead by a thread. check: called
    before a buffer grows for a span (a damaged index must not make a buffer of
    the file's size for nothing).
    """
    with open(path, 'rb', buffering=0) as handle:
        fd = handle.fileno()
        size = os.fstat(fd).st_size
        mapping = _Mapping(fd, size)
        direct = None
        if mapping.addr is not None:
            try:
                direct = _Direct(path, size)
            except OSError:  # O_DIRECT not supported here: the page cache for all
                direct = None
        try:
            yield from _spans(fd, size, plan, check, mapping, direct)
        finally:
            mapping.close()
            if direct is not None:
                direct.close()


def _spans(fd, size, plan, check, mapping, direct):
    buf = bytearray()
    ahead = concurrent.futures.ThreadPoolExecutor(1) if direct is not None else None
    pending = None  # (plan index, Future of its direct read into buffer `turn`)
    turn = 0  # the direct buffer of the next direct read (never the one last yielded)
    try:
        for k, (start, n) in enumerate(plan):
            n = max(0, min(start + n, size) - start)
            if direct is not None and not mapping.cached(start, n):
                view = pending[1].result() if pending else None  # a stale one is waited for
                if pending is None or pending[0] != k:
                    _checked(fd, start, n, direct.buffers[turn], check)
                    view = _direct_or_cached(direct, turn, fd, start, n)
                pending = _read_ahead(ahead, direct, 1 - turn, plan, k, size, mapping, fd,
                                      check)
                turn = 1 - turn
                if view is not None:
                    yield view
                    continue
                direct = None  # O_DIRECT refused on this file: the page cache from now on
            if len(buf) < n:
                _checked(fd, start, n, buf, check)
                buf = bytearray(n)
            yield _cached(fd, buf, start, n)
    finally:
        if ahead is not None:
            ahead.shutdown(wait=True, cancel_futures=True)


def _read_ahead(ahead, direct, which, plan, k, size, mapping, fd, check):
    """Start the direct read of the next span not in the page cache; (its index, Future)."""
    for j in range(k + 1, min(k + 4, len(plan))):
        start, n = plan[j]
        n = max(0, min(start + n, size) - start)
        if not mapping.cached(start, n):
            try:
                _checked(fd, start, n, direct.buffers[which], check)
            except Exception:  # said when that span is reached and read in turn
                return None
            return j, ahead.submit(_direct_or_cached, direct, which, fd, start, n)
    return None


def _direct_or_cached(direct, which, fd, start, n):
    """Return direct.read of a span, or None when the file refuses O_DIRECT reads."""
    try:
        return direct.read(which, start, n)
    except OSError:  # EINVAL: alignment or O_DIRECT not supported after all
        return None


def _checked(fd, start, n, buf, check):
    """Call check on the span's first bytes when a buffer must grow for it."""
    if check is not None and (buf is None or len(buf) < n):
        check(start, os.pread(fd, 9, start))


def _cached(fd, buf, start, n):
    """Return a view of `buf` holding the file's n bytes from `start`, read as usual."""
    view, got = memoryview(buf), 0
    while got < n:
        k = os.preadv(fd, [view[got:n]], start + got)
        if not k:
            break
        got += k
    return view[:got]
