"""Atomic file writes: a reader sees the old file or the new one, never half of one."""

import errno
import os
import secrets
from contextlib import contextmanager

_CREATE_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, 'O_CLOEXEC', 0)


@contextmanager
def atomic_open(path, mode='w', encoding='utf-8', newline=None):
    """Open a temporary file next to `path`; on clean exit fsync it, rename it
    over `path` and fsync the directory (so the new entry survives a power cut).

    On any exception, including the one a signal handler raises (`fuzzy-yaw`
    turns SIGINT and SIGTERM into exceptions), the temporary file is removed
    and `path` is untouched. Only SIGKILL or a crash can leave the temporary
    file (`.NAME.<random>.tmp`) behind.
    """
    path = os.fspath(path)
    directory, name = os.path.split(os.path.abspath(path))
    # The name is fixed before the file exists, so that the cleanup knows it
    # even when an exception lands just after os.open created the file.
    tmp = os.path.join(directory, f'.{name}.{secrets.token_hex(8)}.tmp')
    try:
        fd = os.open(tmp, _CREATE_FLAGS, 0o600)
        os.fchmod(fd, _final_mode(path))
        kwargs = {} if 'b' in mode else {'encoding': encoding, 'newline': newline}
        with os.fdopen(fd, mode, **kwargs) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
        _fsync_directory(directory)
    except BaseException as exc:
        # An O_EXCL clash means that file is someone else's.
        if not (isinstance(exc, FileExistsError) and exc.filename == tmp):
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass
        raise


def _fsync_directory(directory):
    """Make a rename in `directory` durable (file systems that cannot are skipped)."""
    try:
        fd = os.open(directory, os.O_RDONLY | getattr(os, 'O_DIRECTORY', 0))
    except OSError as exc:
        if exc.errno in (errno.EACCES, errno.EINVAL, errno.ENOTSUP):
            return
        raise
    try:
        os.fsync(fd)
    except OSError as exc:
        if exc.errno not in (errno.EINVAL, errno.ENOTSUP):
            raise
    finally:
        os.close(fd)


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
