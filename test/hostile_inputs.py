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
A seeded generator of hostile recordings, and the runner that holds `info`/`extract` to targets.

Inputs (each under 1 MB): valid small bags of every storage and compression,
then seeded variants of them: cut at random offsets, bytes flipped or
overwritten, one message or chunk replaced by a zstd bomb, metadata.yaml
fields nulled, retyped or set out of range, empty and foreign files.

Targets, per run: no traceback, done in under 10 s, peak RSS under 512 MB
above the interpreter's own, and exit 0 only when every message the recording
declares was read or the loss is reported in numbers. run_all() runs in a
child process (python hostile_inputs.py DIR SEED N) so its peak RSS is its own.
"""

import contextlib
import io
import json
import os
from pathlib import Path
import random
import resource
import shutil
import signal
import sqlite3
import sys
import time

import bagkit

MAX_SECONDS = 10.0
MAX_RSS_MB = 512.0
BASES = (('mcap', None), ('sqlite3', None), ('mcap', 'message'), ('sqlite3', 'message'))


def zstd_bomb(n_blocks):
    """Build a valid zstd frame of n_blocks RLE blocks of 128 KiB each (4 bytes per block)."""
    out = bytearray(b'\x28\xb5\x2f\xfd\x00\x38')
    for i in range(n_blocks):
        out += ((131072 << 3) | 2 | (i == n_blocks - 1)).to_bytes(3, 'little') + b'\0'
    return bytes(out)


def _storage(bag):
    return next(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))


def _copy(bag, root, name):
    dest = root / name
    shutil.copytree(bag, dest)
    return dest


def _cut(rng, bag, root, name):
    dest = _copy(bag, root, name)
    f = _storage(dest)
    data = f.read_bytes()
    f.write_bytes(data[:rng.randrange(len(data))])
    return dest


def _flip(rng, bag, root, name):
    dest = _copy(bag, root, name)
    f = _storage(dest)
    data = bytearray(f.read_bytes())
    for _ in range(rng.choice((1, 3, 30))):
        data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
    f.write_bytes(bytes(data))
    return dest


def _overwrite(rng, bag, root, name):
    dest = _copy(bag, root, name)
    f = _storage(dest)
    data = bytearray(f.read_bytes())
    at, n = rng.randrange(len(data)), rng.choice((8, 200, 4000))
    data[at:at + n] = rng.choice((b'\xff', b'\x00', bytes([rng.randrange(256)]))) * n
    f.write_bytes(bytes(data[:len(f.read_bytes())]))
    return dest


def _bomb(rng, bag, root, name):
    dest = _copy(bag, root, name)
    f = _storage(dest)
    if f.suffix == '.db3':
        with sqlite3.connect(f) as con:
            con.execute('UPDATE messages SET data = ? WHERE id = ?',
                        (zstd_bomb(rng.choice((600, 24576))), rng.randrange(1, 200)))
        con.close()
    else:  # a loose zstd chunk declaring little and inflating to GBs, appended as data
        import mcapkit
        data = f.read_bytes()
        body = mcapkit.chunk(b'', 'zstd', compressed=zstd_bomb(24576), declared=1000)
        at = data.index(b'\x06', 8)  # the first chunk record: put the bomb before it
        f.write_bytes(data[:at] + body + data[at:])
    return dest


_META_EDITS = (
    ('version: 9', 'version: 99'), ('version: 9', 'version: null'),
    ('serialization_format: cdr', 'serialization_format: json'),
    ('message_count: ', 'message_count: null\n    old: '),
    ('storage_identifier: ', 'storage_identifier: hdf5\n  old: '),
    ('relative_file_paths:', 'relative_file_paths: 7\n  old:'),
    ('nanoseconds_since_epoch: ', 'nanoseconds_since_epoch: x\n    old: '),
    ('name: /vicon/uav/uav', 'name: [1, 2]'),
)


def _metadata(rng, bag, root, name):
    dest = _copy(bag, root, name)
    meta = dest / 'metadata.yaml'
    text = meta.read_text()
    old, new = rng.choice([e for e in _META_EDITS if e[0] in text])
    meta.write_text(text.replace(old, new, 1))
    return dest


def _foreign(rng, bag, root, name):
    kind = rng.choice(('empty.mcap', 'magic.mcap', 'ros1.db3', 'text.mcap', 'zeros.db3'))
    path = root / f'{name}_{kind}'
    path.write_bytes({'empty.mcap': b'', 'magic.mcap': b'\x89MCAP0\r\n',
                      'ros1.db3': b'#ROSBAG V2.0\n' + bytes(100),
                      'text.mcap': b'not a bag\n' * 10, 'zeros.db3': bytes(4096)}[kind])
    return path


MUTATIONS = (_cut, _flip, _overwrite, _bomb, _metadata, _foreign)


def make_inputs(root, seed, n):
    """[(name, path)]: the valid bases and n seeded variants of them, all under 1 MB."""
    root = Path(root)
    rng = random.Random(seed)
    bases = []
    for storage, compression in BASES:
        bases.append(bagkit.write_bag(root / f'base_{storage}_{compression}',
                                      bagkit.scene(seconds=2.0), storage=storage,
                                      compression=compression))
    cases = [(b.name, b) for b in bases]
    for i in range(n):
        mutate, base = rng.choice(MUTATIONS), rng.choice(bases)
        name = f'{i:03d}_{mutate.__name__[1:]}_{base.name[5:]}'
        cases.append((name, mutate(rng, base, root, name)))
    return cases


def _size(path):
    return sum(f.stat().st_size for f in Path(path).rglob('*')) if Path(path).is_dir() \
        else Path(path).stat().st_size


def _run(argv):
    from fuzzy_yaw_ros.cli import main
    out, err = io.StringIO(), io.StringIO()
    t = time.perf_counter()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main([str(a) for a in argv])
        crash = None
    except BaseException as exc:  # the target: there is none
        import traceback
        rc, crash = None, ''.join(traceback.format_exception(exc))[-2000:]
    return rc, out.getvalue(), err.getvalue(), time.perf_counter() - t, crash


def _alarm(*_):
    raise TimeoutError(f'a run took more than {MAX_SECONDS:.0f} s')


def rss_mb():
    """Return this process's resident memory now (MB)."""
    with open('/proc/self/statm') as handle:
        return int(handle.read().split()[1]) * resource.getpagesize() / 2**20


def peak_rss_mb():
    """
    Return this process's own peak resident memory (VmHWM, MB).

    Not getrusage's ru_maxrss: in a child of a big process it starts at the
    parent's RSS (the kernel carries it across the vfork + exec that subprocess
    does), so growth below the parent's size would not show.
    """
    with open('/proc/self/status') as handle:
        line = next(x for x in handle if x.startswith('VmHWM:'))
    return int(line.split()[1]) / 1024


def run_all(root, seed, n):
    """Run info, extract and extract --salvage on every input; return the problems found."""
    import fuzzy_yaw_ros.cli  # noqa: F401 (imports done before the RSS baseline)
    import fuzzy_yaw_ros.data.bag  # noqa: F401
    base_rss = rss_mb()
    root = Path(root)
    problems, runs = [], 0
    signal.signal(signal.SIGALRM, _alarm)
    for name, path in make_inputs(root, seed, n):
        if _size(path) >= 1_000_000:
            problems.append(f'{name}: input of {_size(path)} bytes')
        out = root / f'{name}.csv'
        summary = root / f'{name}.json'
        for argv in (['info', path],
                     ['extract', path, '--out', out, '--summary-json', summary],
                     ['extract', path, '--out', out, '--summary-json', summary, '--salvage']):
            signal.alarm(int(MAX_SECONDS) + 1)
            rc, stdout, stderr, seconds, crash = _run(argv)
            signal.alarm(0)
            runs += 1
            what = f'{name}: {" ".join(map(str, argv[:1] + argv[5:]))}'
            if crash:
                problems.append(f'{what}: traceback\n{crash}')
                continue
            if seconds > MAX_SECONDS:
                problems.append(f'{what}: {seconds:.1f} s')
            if rc not in (0, 2):
                problems.append(f'{what}: exit {rc}')
            if rc == 2 and len(stderr.strip().splitlines()) < 1:
                problems.append(f'{what}: exit 2 without a message')
            if rc == 0:
                problems += _loss_unreported(what, argv, path, stdout, stderr, summary)
            for f in (out, summary):
                if rc != 0 and f.exists():
                    problems.append(f'{what}: exit {rc} left {f.name}')
                f.unlink(missing_ok=True)
    peak = peak_rss_mb()
    if peak - base_rss > MAX_RSS_MB:
        problems.append(f'peak RSS {peak:.0f} MB, {peak - base_rss:.0f} MB above the start')
    return {'runs': runs, 'problems': problems, 'peak_rss_mb': peak, 'base_rss_mb': base_rss}


def _loss_unreported(what, argv, path, stdout, stderr, summary):
    """Exit 0 is allowed only when all declared messages were read or the loss is in numbers."""
    if argv[0] == 'info':
        if 'not read:' in stdout:
            return []
        from fuzzy_yaw_ros.data.bag import scan_topics
        scan = scan_topics(path)
        declared, read = scan.messages_declared, scan.messages_read
        return [] if read >= declared else [f'{what}: {read} of {declared} read, not said']
    doc = json.loads(Path(summary).read_text())
    out = []
    for s in doc['bags']:
        lost = s['messages_expected'] - s['messages_read']
        if lost > 0 and not ('not read:' in stderr or 'lost' in stderr):
            out.append(f'{what}: {s["messages_read"]} of {s["messages_expected"]} read, not said')
    return out


if __name__ == '__main__':
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    result = run_all(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]))
    print(json.dumps(result))
