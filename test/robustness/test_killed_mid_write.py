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
A writer command killed at any moment never damages its output (issue 6).

`fuzzy-yaw fit` (a model file) and `fuzzy-yaw extract` (a 1.2 MB CSV from the
shipped bag) are killed with SIGKILL, SIGTERM or SIGINT at moments drawn
uniformly over 0..1.2 x an unkilled run's duration, plus, for extract, a few
kills sent the moment the write starts (inside the 0.1 s CSV write).
After every kill the output is the previous file byte for byte or the
complete new one (byte-identical to an unkilled run), and nothing else is
left in the directory, except, after SIGKILL only, atomic_open's temporary
file, which nothing can remove under SIGKILL. The exit status is 0 (the
command finished first), 128 + N (handled in cli.main: one line on stderr, no
traceback; the executable holds both signals while it imports) or -N: the
signal came before the executable's first line ran or after main returned;
a SIGINT inside CPython's own start-up is CPython's error, status 1. Nothing
is being written then.

The draws come from a seed named in every assertion message;
FUZZY_YAW_KILL_SEED=N repeats them.
"""

import collections
import errno
import os
from pathlib import Path
import random
import signal
import stat
import subprocess
import sys
import threading
import time

from fuzzy_yaw_ros.core import load_model
from fuzzy_yaw_ros.data.csv_io import read_samples_csv
import numpy as np
import pytest

BAG = Path(__file__).resolve().parents[2] / 'bags' / 'sample_arena'
SEED = int(os.environ.get('FUZZY_YAW_KILL_SEED') or random.SystemRandom().randrange(2 ** 32))
SIGNALS = (signal.SIGKILL, signal.SIGTERM, signal.SIGINT)
FIT_KILLS = 32
EXTRACT_KILLS = 18
EXTRACT_KILLS_AT_WRITE_START = 6
OLD_EXTRACT_ROWS = 3000
CPYTHON_STARTUP_FAILURES = ('Fatal Python error: init_', 'Could not import runpy module')


def cli(*args):
    return [sys.executable, '-m', 'fuzzy_yaw_ros', *map(str, args)]  # the executable's path


def temp_files(out):
    """atomic_open's temporary files for `out` (`.NAME.<random>.tmp`)."""
    return sorted(p.name for p in out.parent.iterdir()
                  if p.name.startswith(f'.{out.name}.') and p.name.endswith('.tmp'))


def timed_run(cmd):
    t0 = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return time.monotonic() - t0


def signature(path):
    st = path.stat()
    return st.st_ino, st.st_size, st.st_mtime_ns


def kill_once(cmd, out, signum, delay=None):
    """
    Run `cmd`, send `signum` after `delay` s (None: as soon as the write starts, i.e.

    A temporary file appears or `out` changes). Returns (where the kill landed, exit status,
    stderr).
    """
    before = signature(out)
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if delay is None:
        while proc.poll() is None and not temp_files(out) and signature(out) == before:
            time.sleep(0.0005)
    else:
        time.sleep(max(0.0, t0 + delay - time.monotonic()))
    if proc.poll() is not None:
        landed = 'after exit (no signal sent)'
    else:
        landed = ('during the write' if temp_files(out) else
                  'after the write' if signature(out) != before else 'before the write')
        proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    return landed, proc.returncode, err


def check_outcome(what, out, signum, rc, err, old, new, others):
    """Return the old bytes or the new ones, the right exit status, no stray file."""
    # A SIGINT inside the interpreter's own start-up (importing site, or runpy) is
    # reported by CPython itself, status 1: long before any of our code runs.
    in_startup = rc == 1 and signum == signal.SIGINT and any(
        text in err for text in CPYTHON_STARTUP_FAILURES)
    assert rc in (0, -signum, 128 + signum) or in_startup, f'{what}: exit status {rc}\n{err}'
    if rc == 128 + signum:     # handled in cli.main: one line, no traceback
        assert 'Traceback' not in err and err.splitlines()[-1].endswith(
            f': interrupted ({signum.name})'), f'{what}:\n{err}'
    data = out.read_bytes()
    intact = data in (old, new)
    assert intact, f'{what}: {out.name} is neither the old nor the new file'
    assert data == new or rc != 0, f'{what}: exit status 0 but the old file'
    left = temp_files(out)
    if signum == signal.SIGKILL:
        assert len(left) <= 1, f'{what}: {left}'
        for name in left:
            (out.parent / name).unlink()
    else:
        assert left == [], f'{what}: {signum.name} left {left}'
    names = sorted(p.name for p in out.parent.iterdir())
    assert names == sorted([out.name, *others]), f'{what}: directory holds {names}'
    return 'new' if data == new else 'old'


def report(title, tally):
    print(f'\n{title} (seed {SEED}):')
    for (name, landed, rc, kept), n in sorted(tally.items()):
        print(f'  {name:8} {landed:28} exit {rc:4} -> {kept} file: {n}')


@pytest.fixture(scope='module')
def extracted(tmp_path_factory):
    """Return the shipped bag's samples CSV (reference bytes) and an unkilled run's duration."""
    path = tmp_path_factory.mktemp('extract') / 'reference.csv'
    seconds = timed_run(cli('extract', BAG, '--out', path))
    return path.read_bytes(), seconds


def test_killed_fit_leaves_old_or_complete_model(tmp_path, extracted):
    samples_bytes, _ = extracted
    data = tmp_path / 'data.csv'
    data.write_bytes(samples_bytes)
    X = read_samples_csv(data).X
    out = tmp_path / 'model.json'
    commands, reference, seconds = {}, {}, {}
    for kind in ('sugeno', 'mamdani'):
        commands[kind] = cli('fit', '--csv', data, '--model', kind, '--out', out)
        seconds[kind] = min(timed_run(commands[kind]) for _ in range(2))  # a cold and a warm run
        reference[kind] = out.read_bytes()
        model = load_model(out)
        assert model.kind == kind and np.all(np.isfinite(model.predict(X)))
    assert reference['sugeno'] != reference['mamdani']
    rng = random.Random(SEED)
    tally = collections.Counter()
    for i in range(FIT_KILLS):
        kind, signum = rng.choice(sorted(commands)), rng.choice(SIGNALS)
        delay = rng.uniform(0.0, 1.2 * seconds[kind])
        other = 'mamdani' if kind == 'sugeno' else 'sugeno'
        if out.read_bytes() == reference[kind]:      # so that old and new differ
            out.write_bytes(reference[other])
        landed, rc, err = kill_once(commands[kind], out, signum, delay)
        what = (f'seed {SEED} (FUZZY_YAW_KILL_SEED), kill {i}: fit {kind}, {signum.name} '
                f'after {delay:.3f} s, {landed}')
        kept = check_outcome(what, out, signum, rc, err, reference[other], reference[kind],
                             [data.name])
        if kept == 'new':
            model = load_model(out)
            assert model.kind == kind and np.all(np.isfinite(model.predict(X))), what
        tally[signum.name, landed, rc, kept] += 1
    report('fit kills', tally)


def test_killed_extract_leaves_old_or_complete_csv(tmp_path, extracted):
    new, seconds = extracted
    old = b''.join(new.splitlines(keepends=True)[:OLD_EXTRACT_ROWS + 1])  # a shorter extraction
    out = tmp_path / 'samples.csv'
    command = cli('extract', BAG, '--out', out)
    rng = random.Random(SEED + 1)
    plan = [(rng.choice(SIGNALS), rng.uniform(0.0, 1.2 * seconds)) for _ in range(EXTRACT_KILLS)]
    plan += [(SIGNALS[i % len(SIGNALS)], None) for i in range(EXTRACT_KILLS_AT_WRITE_START)]
    tally = collections.Counter()
    for i, (signum, delay) in enumerate(plan):
        out.write_bytes(old)
        landed, rc, err = kill_once(command, out, signum, delay)
        when = 'when the write started' if delay is None else f'after {delay:.3f} s'
        what = (f'seed {SEED} (FUZZY_YAW_KILL_SEED), kill {i}: extract, {signum.name} {when}, '
                f'{landed}')
        kept = check_outcome(what, out, signum, rc, err, old, new, [])
        tally[signum.name, landed, rc, kept] += 1
    report('extract kills', tally)


def test_sigint_and_sigterm_exit_with_one_line(tmp_path):
    """
    130 / 143 and `fuzzy-yaw fit: interrupted (SIG...)`, no traceback, no file.

    The CSV is a FIFO: the command blocks reading it (inside cli.main) until
    the signal comes, so the signal surely lands inside the command.
    """
    fifo, out = tmp_path / 'data.csv', tmp_path / 'model.json'
    os.mkfifo(fifo)
    for signum in (signal.SIGINT, signal.SIGTERM):
        proc = subprocess.Popen(cli('fit', '--csv', fifo, '--model', 'sugeno', '--out', out),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        writer = None
        while writer is None and proc.poll() is None:
            try:   # succeeds once the command has opened the FIFO for reading
                writer = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
            except OSError as exc:
                assert exc.errno == errno.ENXIO, exc     # no reader yet
                time.sleep(0.01)
        try:
            proc.send_signal(signum)
            stdout, stderr = proc.communicate(timeout=60)
        finally:
            if writer is not None:
                os.close(writer)
        assert (proc.returncode, stdout, stderr) == (
            128 + signum, '', f'fuzzy-yaw fit: interrupted ({signum.name})\n')
        assert sorted(p.name for p in tmp_path.iterdir()) == ['data.csv']


def test_atomic_open_fsyncs_the_file_then_the_directory_entry(tmp_path, monkeypatch):
    """
    Durability after a power cut.

    The data before the rename, the directory (the new entry) after it.
    """
    import fuzzy_yaw_ros.atomic as atomic
    out = tmp_path / 'model.json'
    out.write_text('old')
    synced = []

    def recording_fsync(fd):
        kind = 'directory' if stat.S_ISDIR(os.fstat(fd).st_mode) else 'file'
        synced.append((kind, out.read_text()))
    monkeypatch.setattr(atomic.os, 'fsync', recording_fsync)
    atomic.atomic_write_text(out, 'new')
    assert synced == [('file', 'old'), ('directory', 'new')]


def test_replace_directory_swaps_whole_directories_and_puts_the_old_back_on_failure(
        tmp_path, monkeypatch):
    import fuzzy_yaw_ros.atomic as atomic
    out, new = tmp_path / 'report', tmp_path / '.report.tmp'
    out.mkdir()
    (out / 'old.txt').write_text('old')
    new.mkdir()
    (new / 'new.txt').write_text('new')
    real_rename = os.rename

    def failing_second_rename(src, dst):
        if os.fspath(src) == os.fspath(new):
            raise OSError(28, 'No space left on device')
        real_rename(src, dst)
    monkeypatch.setattr(atomic.os, 'rename', failing_second_rename)
    with pytest.raises(OSError):
        atomic.replace_directory(new, out)
    assert [p.name for p in out.iterdir()] == ['old.txt']          # the old one is back
    assert sorted(p.name for p in tmp_path.iterdir()) == ['.report.tmp', 'report']
    monkeypatch.setattr(atomic.os, 'rename', real_rename)
    atomic.replace_directory(new, out)
    assert [p.name for p in out.iterdir()] == ['new.txt']
    assert [p.name for p in tmp_path.iterdir()] == ['report']      # nothing old left


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_held_during_the_imports_ends_in_one_line(signum, capsys):
    """
    The executable holds SIGINT/SIGTERM while it imports (entry.py).

    One that arrived meanwhile is raised where cli.main handles it: one line, 128 + N.
    """
    from fuzzy_yaw_ros import cli
    held = signal.pthread_sigmask(signal.SIG_BLOCK, {signum})
    try:
        # At this thread: one sent to the process may go to a thread that lets it through
        # (the executable blocks before any thread exists, so all of them inherit the mask).
        signal.pthread_kill(threading.get_ident(), signum)
        assert signum in signal.sigpending()             # held, like one during the imports
        status = cli.main(['split', '--help'], release_signals=held)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)
    assert status == 128 + signum
    assert capsys.readouterr().err == f'fuzzy-yaw: interrupted ({signum.name})\n'
