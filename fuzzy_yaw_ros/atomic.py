"""Atomic file writes: a reader sees the old file or the new one, never half of one."""

import os
import tempfile
from contextlib import contextmanager


@contextmanager
def atomic_open(path, mode='w', encoding='utf-8', newline=None):
    """Open a temporary file next to `path`; on clean exit fsync and rename over it.

    On any exception the temporary file is removed and `path` is untouched.
    """
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix='.' + os.path.basename(path) + '.', suffix='.tmp',
                               dir=directory)
    try:
        os.chmod(tmp, _final_mode(path))
        kwargs = {} if 'b' in mode else {'encoding': encoding, 'newline': newline}
        with os.fdopen(fd, mode, **kwargs) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def umask_mode(directory=False):
    """The mode open()/mkdir() would give a new entry (mkstemp/mkdtemp give 0600/0700)."""
    umask = os.umask(0)
    os.umask(umask)
    return (0o777 if directory else 0o666) & ~umask


def _final_mode(path):
    """The old file's mode, else what a plain open() would give."""
    try:
        return os.stat(path).st_mode & 0o7777
    except FileNotFoundError:
        return umask_mode()


def atomic_write_text(path, text):
    """Write `text` to `path` atomically."""
    with atomic_open(path, 'w') as handle:
        handle.write(text)
