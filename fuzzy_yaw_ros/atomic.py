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

"""Atomic writes: a reader sees the old file (or directory) or the new one, never half of one."""

from contextlib import contextmanager
import contextvars
import errno
import os
import secrets
import shutil
import signal
import tempfile
from typing import Any, Collection, IO, Iterator, Mapping

from .errors import FuzzyYawError

_CREATE_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, 'O_CLOEXEC', 0)
# The (temporary, final) names of the files written inside all_or_none(), if any.
_PENDING: contextvars.ContextVar[list[tuple[str, str]] | None] = contextvars.ContextVar(
    'fuzzy_yaw_atomic_pending', default=None)


@contextmanager
def atomic_open(path: str | os.PathLike, mode: str = 'w', encoding: str = 'utf-8',
                newline: str | None = None) -> Iterator[IO[Any]]:
    """
    Open a temporary file next to `path`.

    On clean exit fsync it, rename it over `path` and fsync the directory (so the new entry
    survives a power cut).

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
    pending = _PENDING.get()
    try:
        try:
            fd = os.open(tmp, _CREATE_FLAGS, 0o600)
        except OSError as exc:  # name the file the user asked for, not our temporary one
            if exc.filename != tmp or isinstance(exc, FileExistsError):
                raise
            raise OSError(exc.errno, exc.strerror, path) from None
        os.fchmod(fd, _final_mode(path))
        kwargs: dict[str, Any] = {} if 'b' in mode else {'encoding': encoding,
                                                         'newline': newline}
        with os.fdopen(fd, mode, **kwargs) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        if pending is not None:  # all_or_none() renames it with the others
            pending.append((tmp, path))
            return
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


@contextmanager
def all_or_none() -> Iterator[None]:
    """
    Write every output of a command, or none of them.

    Files written with atomic_open inside the block stay complete and fsynced
    under their temporary names until the block ends without an exception;
    then they are renamed into place together, with SIGINT and SIGTERM held
    so that an interruption cannot fall between two renames. An exception in
    the block removes all of them and leaves every output untouched.
    """
    pending: list[tuple[str, str]] = []
    token = _PENDING.set(pending)
    try:
        yield
    except BaseException:
        _unlink_all(tmp for tmp, _ in pending)
        raise
    finally:
        _PENDING.reset(token)
    held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        for i, (tmp, path) in enumerate(pending):
            try:
                os.replace(tmp, path)
            except BaseException:
                _unlink_all(t for t, _ in pending[i:])
                raise
        for directory in sorted({os.path.dirname(os.path.abspath(p)) for _, p in pending}):
            _fsync_directory(directory)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)


def _unlink_all(paths):
    for tmp in paths:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass


def _label(name):
    return 'BAG' if name == 'bags' else '--' + name.replace('_', '-')


def _paths(value):
    if value is None:
        return []
    return [os.fspath(v) for v in value] if isinstance(value, (list, tuple)) else [value]


def _same(a, b):
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)  # hard links
    except OSError:
        return False


def _inside(inner, outer):
    return os.path.realpath(inner).startswith(os.path.realpath(outer).rstrip(os.sep) + os.sep)


def check_outputs(outputs: Mapping[str, Any], inputs: Mapping[str, Any],
                  directories: Collection[str] = ()) -> None:
    """
    Refuse, before any input is read, outputs that cannot work.

    outputs and inputs map an argument name (`out`, `csv`, `bags`) to a path,
    a list of paths or None; names in `directories` are directory outputs.
    An output must not be an input, lie inside an input directory or contain
    an input, nor be the same file as another output, and a file output needs
    an existing parent directory and must not be a directory itself. Raises
    FuzzyYawError with one line naming the arguments.
    """
    seen: list[tuple[str, str]] = []
    for name, value in outputs.items():
        for out in _paths(value):
            parent = os.path.dirname(os.path.abspath(out))
            if not os.path.isdir(parent):
                raise FuzzyYawError(f'{_label(name)} {out}: directory {parent} does not exist')
            if name not in directories and os.path.isdir(out):
                raise FuzzyYawError(f'{_label(name)} {out}: is a directory')
            for in_name, in_value in inputs.items():
                for src in _paths(in_value):
                    if _same(out, src) or _inside(out, src) or _inside(src, out):
                        how = ('is' if _same(out, src) else 'is inside' if _inside(out, src)
                               else 'contains')
                        raise FuzzyYawError(f'{_label(name)} {out} {how} the input '
                                            f'{_label(in_name)} {src}; refusing to overwrite it')
            for other_name, other in seen:
                if _same(out, other):
                    raise FuzzyYawError(f'{_label(other_name)} and {_label(name)} are the same '
                                        f'file {out}; give each output its own path')
            seen.append((name, out))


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


def umask_mode(directory: bool = False) -> int:
    """Return the mode open()/mkdir() would give a new entry (mkstemp/mkdtemp give 0600/0700)."""
    umask = os.umask(0)
    os.umask(umask)
    return (0o777 if directory else 0o666) & ~umask


def _final_mode(path):
    """Return the old file's mode, else what a plain open() would give."""
    try:
        return os.stat(path).st_mode & 0o7777
    except FileNotFoundError:
        return umask_mode()


def replace_directory(new: str | os.PathLike, out: str | os.PathLike) -> None:
    """
    Move the finished directory `new` to `out` (same file system) in two renames.

    An existing `out` is renamed aside first and removed only once `new` is in
    its place; if that second rename fails, the old `out` is put back. Callers
    decide beforehand whether `out` may be replaced.
    """
    new, out = os.fspath(new), os.fspath(out)
    parent, name = os.path.split(os.path.abspath(out))
    old = None
    if os.path.lexists(out):
        old = os.path.join(parent, f'.{name}.{secrets.token_hex(8)}.old')
        os.rename(out, old)
    try:
        os.rename(new, out)
    except BaseException:
        if old:
            os.rename(old, out)
        raise
    _fsync_directory(parent)
    if old:
        shutil.rmtree(old, ignore_errors=True)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write `text` to `path` atomically."""
    with atomic_open(path, 'w') as handle:
        handle.write(text)


@contextmanager
def staged_directory(out: str | os.PathLike) -> Iterator[str]:
    """
    Yield a hidden directory beside `out`; on success it replaces `out` whole.

    Entries get the usual umask modes (mkstemp/mkdtemp make them 0600/0700). On
    any exception, a signal included, the staging directory is removed and `out`
    is left as it was.
    """
    out = os.path.abspath(os.fspath(out))
    staging = tempfile.mkdtemp(prefix='.' + os.path.basename(out) + '.tmp.',
                               dir=os.path.dirname(out))
    try:
        yield staging
        os.chmod(staging, umask_mode(directory=True))
        for name in os.listdir(staging):
            os.chmod(os.path.join(staging, name), umask_mode())
        replace_directory(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
