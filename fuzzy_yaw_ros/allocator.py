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

"""Keep freed chunk-sized buffers in the process instead of handing them back to the kernel."""

import ctypes
import sys

_M_TRIM_THRESHOLD = -1   # glibc's mallopt parameters (malloc.h)
_M_MMAP_THRESHOLD = -3


def keep_chunk_buffers(mmap_threshold: int = 32 << 20, trim_threshold: int = 64 << 20) -> bool:
    """
    Have glibc serve buffers below 32 MiB from its heap and keep up to 64 MiB of it freed.

    Reading a recording allocates and frees a few buffers of about a chunk (768 KiB in
    rosbag2's MCAP) per chunk: the chunk read, its inflated records. By default glibc maps
    each from the kernel and returns it on free, so every chunk costs a page fault per 4 KiB:
    0.7 s of system time per 400 MB of camera images, more than the rest of the extraction
    (docs/performance.md). Set once per process, at its start (the fuzzy-yaw command and its
    worker processes); the node does not need it. Returns False where the C library is not
    glibc (its own settings then stay).
    """
    if not sys.platform.startswith('linux'):
        return False
    try:
        libc = ctypes.CDLL(None)
        libc.gnu_get_libc_version  # glibc only: musl's mallopt ignores these
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, mmap_threshold)
                and mallopt(_M_TRIM_THRESHOLD, trim_threshold))
