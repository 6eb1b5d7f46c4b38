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

import hashlib
import os
from pathlib import Path


def sha256_of(path: str | os.PathLike) -> str:
    """sha256 of a file, or of a directory's files (sorted names and contents)."""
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
