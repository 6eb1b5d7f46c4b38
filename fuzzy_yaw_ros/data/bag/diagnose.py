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
Say what is wrong with a path that does not open as a recording, before and after trying.

One line: not a recording, unsupported (what is) or damaged (where). Only regular files and
directories are opened, so nothing blocks on a FIFO.
"""

import errno
import os
import re
import stat
from typing import Any, TypeGuard

from .inflate import ZSTD_MAGIC
from .mcap_scan import MCAP_MAGIC
from .text import one_line

SUPPORTED = 'rosbag2 (ROS 2) recordings: MCAP or sqlite3 storage, uncompressed or zstd'
SQLITE_MAGIC = b'SQLite format 3\x00'
ROS1_MAGIC = b'#ROSBAG V'
MAX_METADATA_VERSION = 9


def not_a_recording(what: str) -> str:
    """Word the problem of a path that is no recording at all."""
    return f'not a recording: {what}'


def unsupported(what: str) -> str:
    """Word the problem of a valid input this reader does not read."""
    return f'unsupported recording: {what}; supported: {SUPPORTED}'


def damaged(where: str) -> str:
    """Word the problem of a recording damaged at `where`."""
    return f'damaged recording (corrupt or truncated): {where}'


def path_problem(path: str | os.PathLike[str]) -> str | None:
    """None when `path` is a regular file or a directory, else why not (a one-line text)."""
    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return not_a_recording('a symbolic link loop')
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            return 'no such recording (file or directory)'
        return f'cannot read: {exc.strerror or exc}'
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):
        return None
    kind = ('a FIFO (named pipe)' if stat.S_ISFIFO(mode) else 'a socket' if stat.S_ISSOCK(mode)
            else 'a device' if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else 'a special file')
    return not_a_recording(f'{kind}, not a regular file or directory')


def storage_file_problem(path: str | os.PathLike[str]) -> str | None:
    """None when a single storage file looks readable by format, else the one-line reason."""
    problem = path_problem(path)
    if problem:
        return problem
    with open(path, 'rb') as handle:
        head = handle.read(16)
    size = os.path.getsize(path)
    if head.startswith(ROS1_MAGIC):
        return unsupported('a ROS 1 bag (rosbag format 2.0); convert it to rosbag2 first, '
                           'e.g. with rosbags-convert')
    if head.startswith(ZSTD_MAGIC):
        return unsupported('a zstd-compressed storage file (FILE compression) without its '
                           'metadata.yaml; decompress it first (zstd -d) or give the bag '
                           'directory')
    if head.startswith(MCAP_MAGIC):
        if size < len(MCAP_MAGIC) + 9:
            return damaged(f'the MCAP file ends at byte {size}, inside its header record')
        return None
    if head.startswith(SQLITE_MAGIC):
        return None
    if size == 0:
        return not_a_recording('an empty file')
    return not_a_recording('neither MCAP nor sqlite3 (no MCAP or SQLite magic at byte 0)')


_UNSUPPORTED_TEXT = re.compile(r'not supported|unsupported|Unrecognized storage format',
                               re.IGNORECASE)


def open_problem(exc: BaseException) -> str:
    """Classify an exception rosbags raised while opening: unsupported or damaged."""
    text = ' '.join(str(exc).split())
    if _UNSUPPORTED_TEXT.search(text):
        return unsupported(text.replace('; please report issue', '').rstrip('.'))
    return damaged(one_line(exc))


def _number(value: object) -> TypeGuard[int]:
    return isinstance(value, int) and not isinstance(value, bool)


def metadata_problem(info: Any) -> str | None:
    """None when a rosbag2 metadata.yaml mapping has what the reader needs, else why not."""
    if not isinstance(info, dict):
        return damaged('metadata.yaml has no rosbag2_bagfile_information mapping')
    version = info.get('version')
    if not _number(version):
        return damaged(f'metadata.yaml: version is {version!r}, not a number')
    if version > MAX_METADATA_VERSION:
        return unsupported(f'rosbag2 metadata version {version} (this reader knows versions '
                           f'up to {MAX_METADATA_VERSION})')
    storage = info.get('storage_identifier')
    if storage not in ('sqlite3', 'mcap'):
        return unsupported(f'storage plugin {storage!r}')
    mode = str(info.get('compression_mode') or '').lower()
    if mode not in ('', 'none', 'file', 'message'):
        return unsupported(f'compression mode {mode!r}')
    fmt = info.get('compression_format') or ''
    if mode in ('file', 'message') and fmt != 'zstd':
        return unsupported(f'compression format {fmt!r}')
    for field, sub in (('duration', 'nanoseconds'), ('starting_time', 'nanoseconds_since_epoch')):
        value = info.get(field)
        if not (isinstance(value, dict) and _number(value.get(sub))):
            return damaged(f'metadata.yaml: {field}.{sub} is missing or not a number')
    if not _number(info.get('message_count')):
        return damaged('metadata.yaml: message_count is missing or not a number')
    files = info.get('relative_file_paths')
    if not (isinstance(files, list) and all(isinstance(f, str) for f in files)):
        return damaged('metadata.yaml: relative_file_paths is not a list of file names')
    topics = info.get('topics_with_message_count')
    if not isinstance(topics, list):
        return damaged('metadata.yaml: topics_with_message_count is not a list')
    for i, item in enumerate(topics):
        tm = item.get('topic_metadata') if isinstance(item, dict) else None
        if not (isinstance(tm, dict) and isinstance(tm.get('name'), str)
                and isinstance(tm.get('type'), str) and _number(item.get('message_count'))):
            return damaged(f'metadata.yaml: topics_with_message_count entry {i + 1} lacks a '
                           f'name, type or message_count')
        fmt = tm.get('serialization_format')
        if fmt != 'cdr':
            return unsupported(f'serialization format {fmt!r} on topic {tm["name"]} '
                               f'(only cdr is read)')
    return None
