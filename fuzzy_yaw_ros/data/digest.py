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
