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

"""Content fingerprints for provenance: which data a model was fitted on."""

from array import array
from collections.abc import Sequence
import hashlib
import os
from pathlib import Path


def sha256_of(path: str | os.PathLike | Sequence[str | os.PathLike]) -> str:
    """
    sha256 of a file, or of a directory's files (sorted names and contents).

    Several paths (fit --csv A.csv B.csv): one path is that file's sha256; more,
    the sha256 of their names and sha256s in the order given.
    """
    if isinstance(path, (list, tuple)):
        if len(path) == 1:
            return sha256_of(path[0])
        h = hashlib.sha256()
        for p in path:
            h.update(str(p).encode() + b'\0' + bytes.fromhex(sha256_of(p)))
        return h.hexdigest()
    assert isinstance(path, (str, os.PathLike))
    path = Path(path)
    if path.is_dir():
        h = hashlib.sha256()
        for child in sorted(p for p in path.rglob('*') if p.is_file()):
            h.update(child.relative_to(path).as_posix().encode() + b'\0')
            h.update(bytes.fromhex(sha256_of(child)))
        return h.hexdigest()
    h = hashlib.sha256()
    with open(path, 'rb') as handle:
        for chunk in iter(lambda: handle.read(1 << 20), b''):
            h.update(chunk)
    return h.hexdigest()


class RecordingFingerprint:
    """
    A recording's fingerprint, computed while it is read: no second pass over its files.

    sha256 over, in order: a version tag; each file of the recording (the
    directory's files, sorted, or the one storage file): its relative name and
    size; the whole metadata.yaml; then every message the reading handed out:
    topic, receive time and bytes, in reading order. So every byte a sample
    can depend on is in it (a changed detection, pose or CameraInfo byte
    changes it), as are the files' layout; the bytes of topics that were not
    read (camera images) are not: no sample depends on them.
    """

    VERSION = b'fuzzy_yaw_ros recording fingerprint 1\0'

    def __init__(self, path: str | os.PathLike):
        path = Path(path)
        h = hashlib.sha256(self.VERSION)
        files = sorted(p for p in path.rglob('*') if p.is_file()) if path.is_dir() else [path]
        for f in files:
            name = f.relative_to(path).as_posix() if path.is_dir() else f.name
            h.update(f'{name}\0{f.stat().st_size}\0'.encode())
        meta = path / 'metadata.yaml'
        if path.is_dir() and meta.is_file():
            h.update(meta.read_bytes())
        self._h = h

    def update(self, batch: list) -> None:
        """Take in a batch of (topic, log_time_ns, rawdata) records, as read."""
        h = self._h
        h.update('\0'.join([r[0] for r in batch]).encode())
        times = [r[1] for r in batch]
        try:
            h.update(array('q', times).tobytes())
        except OverflowError:  # a damaged stamp beyond int64
            h.update(repr(times).encode())
        for r in batch:
            h.update(r[2])

    def hexdigest(self) -> str:
        """Return the fingerprint of what has been read so far (64 hex digits)."""
        return self._h.hexdigest()
