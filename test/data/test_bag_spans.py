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

"""A recording's chunks: from the page cache where they are in it, else read past it."""

import ctypes
import mmap
import os
import sys

from fuzzy_yaw_ros.data.bag import mcap_scan, spans
from fuzzy_yaw_ros.errors import BagReadError
import numpy as np
import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith('linux'),
                                reason='mincore and O_DIRECT as Linux has them')


def _direct_or_skip(path):
    try:
        os.close(os.open(path, os.O_RDONLY | os.O_DIRECT))
    except OSError:
        pytest.skip(f'the file system of {path} refuses O_DIRECT: the page cache is used')


def _resident_pages(path):
    """Pages of the file in the page cache (asked of every page; the mapping never read)."""
    size = os.path.getsize(path)
    with open(path, 'rb') as f:
        m = mmap.mmap(f.fileno(), size, access=mmap.ACCESS_COPY)
    holder = ctypes.c_char.from_buffer(m)
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.mincore.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
        vec = (ctypes.c_ubyte * ((size + mmap.PAGESIZE - 1) // mmap.PAGESIZE))()
        assert libc.mincore(ctypes.addressof(holder), size, vec) == 0, ctypes.get_errno()
        return sum(b & 1 for b in bytes(vec))
    finally:
        del holder
        m.close()


def _drop_from_page_cache(path):
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
        os.posix_fadvise(fd, 0, 0, os.POSIX_FADV_DONTNEED)
    finally:
        os.close(fd)
    if _resident_pages(path) > 2:
        pytest.skip(f'the page cache of {path} cannot be emptied here')


def _plan(size, rng):
    """Spans of every kind: unaligned, page-sized, past the end, empty, repeated."""
    plan = [(0, 9), (1, 4095), (4095, 2), (8192, 4096), (size - 100, 5000), (size + 10, 50),
            (123, 0), (100_000, 300_000), (100_000, 300_000)]
    plan += [(int(s), int(n)) for s, n in zip(rng.integers(0, size, 40),
                                              rng.integers(1, 400_000, 40))]
    return plan


@pytest.mark.parametrize('cached', ['all', 'none', 'changing'])
def test_every_span_is_the_files_bytes_whichever_way_it_is_read(tmp_path, monkeypatch, cached):
    rng = np.random.default_rng(3)
    data = rng.bytes(3_000_001)
    path = tmp_path / 'f.bin'
    path.write_bytes(data)
    _direct_or_skip(path)
    calls = []
    answers = {'all': lambda k: True, 'none': lambda k: False,
               'changing': lambda k: (k * 7919) % 5 < 2}[cached]  # a read-ahead gone stale too

    def asked(self, start, n):
        calls.append(1)
        return answers(len(calls))
    monkeypatch.setattr(spans._Mapping, 'cached', asked)
    direct = []
    read = spans._Direct.read
    monkeypatch.setattr(spans._Direct, 'read',
                        lambda self, *a: direct.append(a) or read(self, *a))
    plan = _plan(len(data), rng)
    got = [bytes(view) for view in spans.read_spans(path, plan)]
    assert got == [data[s:s + n] for s, n in plan]
    assert (len(direct) == 0) == (cached == 'all')


def test_a_span_o_direct_refuses_is_read_through_the_page_cache(tmp_path, monkeypatch):
    data = np.random.default_rng(4).bytes(1_000_000)
    path = tmp_path / 'f.bin'
    path.write_bytes(data)
    _direct_or_skip(path)
    monkeypatch.setattr(spans._Mapping, 'cached', lambda self, start, n: False)

    def refused(self, which, start, n):
        raise OSError(22, 'Invalid argument')
    monkeypatch.setattr(spans._Direct, 'read', refused)
    plan = [(10, 300_000), (400_000, 300_000), (999_000, 5000)]
    assert [bytes(v) for v in spans.read_spans(path, plan)] == [data[s:s + n] for s, n in plan]


def _image_chunks_mcap(path, n_chunks):
    """Write an MCAP of zstd chunks, each a box, a 300 KB image and a pose, then its indexes."""
    import mcapkit
    rng = np.random.default_rng(5)
    return mcapkit.indexed_file(path, n_chunks, image=lambda k: rng.bytes(300_000))


def test_a_recording_not_in_the_page_cache_is_read_without_filling_it(tmp_path):
    """Its chunks are read past the page cache: the same records, its pages left out."""
    path = tmp_path / 'a.mcap'
    index, wanted = _image_chunks_mcap(path, 12)
    _direct_or_skip(path)
    _drop_from_page_cache(path)
    out = [(t, log, bytes(raw)) for batch in mcap_scan.scan_mcap_indexed(path, {1: '/a'}, index)
           for t, log, raw in batch]
    assert out == wanted
    pages = os.path.getsize(path) // mmap.PAGESIZE
    assert _resident_pages(path) < pages // 10, (_resident_pages(path), pages)
    # In the page cache (just read): read from it, the same records.
    path.read_bytes()
    assert _resident_pages(path) > pages * 9 // 10
    assert [(t, log, bytes(raw)) for batch in mcap_scan.scan_mcap_indexed(
        path, {1: '/a'}, index) for t, log, raw in batch] == wanted


def test_a_chunk_index_pointing_at_no_chunk_is_refused_before_a_buffer_grows(tmp_path,
                                                                             monkeypatch):
    path = tmp_path / 'a.mcap'
    index, _ = _image_chunks_mcap(path, 3)
    grown = []
    direct_read = spans._Direct.read
    monkeypatch.setattr(spans._Direct, 'read', lambda self, which, start, n: grown.append(n)
                        or direct_read(self, which, start, n))
    start, length, offsets, index_length = index[1]
    bad = index[:1] + [(start + 7, os.path.getsize(path) - start - 7, offsets, 0)]
    with pytest.raises(BagReadError, match=f'chunk index points at byte {start + 7}, where no '
                       'chunk of'):
        for _ in mcap_scan.scan_mcap_indexed(path, {1: '/a'}, bad):
            pass
    assert all(n < 1_000_000 for n in grown)
