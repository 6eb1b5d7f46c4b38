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
Recordings that real and hostile inputs are: bombs, write-ahead logs, FIFOs, foreign files.

Each test builds its own input (bagkit, mcapkit, a few bytes) and checks the
one-line outcome: what was wrong, where, and that nothing was inflated,
blocked on or silently lost.
"""

import os
import re
import shutil
import signal
import sqlite3
import struct

import bagkit
from fuzzy_yaw_ros.cli import main
from fuzzy_yaw_ros.data.bag.mcap_scan import scan_mcap
from fuzzy_yaw_ros.data.csv_io import read_samples_csv
from fuzzy_yaw_ros.data.recording import extract_samples, RecordingConfig
from fuzzy_yaw_ros.errors import DataFileError
import mcapkit
import pytest

CLASS_NAME = re.compile(r'\b[A-Z][A-Za-z]*(Error|Exception)\b')


def zstd_bomb(n_blocks, byte=b'\0'):
    """Build a valid zstd frame of n_blocks RLE blocks: 4 bytes each, 128 KiB of output each."""
    out = bytearray(b'\x28\xb5\x2f\xfd\x00\x38')  # magic; no content size; 4 MiB window
    for i in range(n_blocks):
        last = i == n_blocks - 1
        out += ((131072 << 3) | (1 << 1) | last).to_bytes(3, 'little') + byte
    return bytes(out)


@pytest.fixture(autouse=True)
def _no_hang():
    """Fail a run that blocks (a FIFO) after 20 s instead of hanging the suite."""
    def fail(*_):
        raise TimeoutError('blocked for 20 s')
    old = signal.signal(signal.SIGALRM, fail)
    signal.alarm(20)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def _run(argv, capsys):
    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def _refused(argv, capsys, *words):
    """Check for exit 2 with one error line holding `words` and no exception class name."""
    rc, out, err = _run(argv, capsys)
    assert rc == 2, (out, err)
    line = err.strip().splitlines()[-1]
    assert ': error: ' in line and not CLASS_NAME.search(line), line
    for word in words:
        assert word in line, line
    return line


def _scene_bag(tmp_path, name='bag', **kw):
    return bagkit.write_bag(tmp_path / name, bagkit.scene(seconds=1.0), **kw)


def _storage_file(bag):
    return next(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))


# ---- 1. decompression bombs ----

def _mcap_with_chunk(path, compressed, declared, compression='zstd'):
    inner = (mcapkit.schema(1, bagkit.POSE) + mcapkit.channel(1, 1, '/vicon/uav/uav'))
    path.write_bytes(mcapkit.finish(mcapkit.header() + inner + mcapkit.chunk(
        b'', compression, compressed=compressed, declared=declared)))
    return path


def test_chunk_inflating_beyond_its_declared_size(tmp_path, capsys):
    """1,000 bytes declared, 3 GiB inside (98 KB of file): stops at the declared size."""
    mcap = _mcap_with_chunk(tmp_path / 'bomb.mcap', zstd_bomb(24576), 1000)
    assert mcap.stat().st_size < 100_000
    _refused(['info', mcap], capsys, 'damaged recording', 'more than 1,000 bytes')
    _refused(['extract', mcap, '--out', tmp_path / 'x.csv'], capsys, 'more than 1,000 bytes')
    assert not (tmp_path / 'x.csv').exists()
    errors = []  # the salvage's scanner: the chunk is skipped, the damage noted
    assert list(scan_mcap(mcap, None, stop_on_error=True, errors=errors)) == []
    assert 'chunk at byte' in errors[0] and 'more than 1,000 bytes' in errors[0], errors


def test_chunk_declaring_more_than_the_limit(tmp_path, capsys):
    """A chunk may declare at most twice --max-message-mib; beyond, it is not inflated."""
    mcap = _mcap_with_chunk(tmp_path / 'big.mcap', zstd_bomb(3), 3 * 131072)
    errors = []
    list(scan_mcap(mcap, None, stop_on_error=True, errors=errors, max_message_bytes=100_000))
    assert 'declares 393,216 bytes uncompressed, more than the 200,000 accepted' in errors[0]
    errors = []  # within the limit it is inflated (and its records, zeros, are damage)
    list(scan_mcap(mcap, None, stop_on_error=True, errors=errors))
    assert 'accepted' not in errors[0] and 'chunk at byte' in errors[0], errors


def test_message_compression_bomb(tmp_path, capsys):
    """One MESSAGE-compressed message inflating to 9 GiB fails at the per-message limit."""
    bag = _scene_bag(tmp_path, storage='sqlite3', compression='message')
    bomb = zstd_bomb(73728)  # 9 GiB in 295 KB
    with sqlite3.connect(_storage_file(bag)) as con:
        con.execute('UPDATE messages SET data = ? WHERE id = 50', (bomb,))
    con.close()
    line = _refused(['extract', bag, '--out', tmp_path / 'x.csv'], capsys,
                    'more than 67,108,864 bytes', '--max-message-mib 64', 'message on /')
    assert 'damaged' in line
    rc, _, err = _run(['extract', bag, '--out', tmp_path / 's.csv', '--salvage'], capsys)
    assert rc == 0 and 'more than 67,108,864 bytes' in err, err


def test_max_message_mib_applies_to_real_messages(tmp_path, capsys):
    bag = _scene_bag(tmp_path, storage='sqlite3', compression='message')
    _refused(['extract', bag, '--out', tmp_path / 'x.csv', '--max-message-mib', '0.00001'],
             capsys, 'more than 10 bytes')
    rc, _, err = _run(['extract', bag, '--out', tmp_path / 'y.csv'], capsys)
    assert rc == 0, err


# ---- 2. the sqlite3 write-ahead log ----

def _bag_in_wal(tmp_path):
    """Build a sqlite3 bag copied while its messages were still only in the -wal file."""
    src = _scene_bag(tmp_path, 'src', storage='sqlite3')
    db = _storage_file(src)
    con = sqlite3.connect(db, isolation_level=None)
    rows = con.execute('SELECT id, topic_id, timestamp, data FROM messages').fetchall()
    con.execute('DELETE FROM messages')
    con.execute('VACUUM')
    con.execute('PRAGMA journal_mode=WAL')
    con.execute('PRAGMA wal_autocheckpoint=0')
    con.executemany('INSERT INTO messages VALUES (?, ?, ?, ?)', rows)
    copy = tmp_path / 'copied'
    copy.mkdir()
    for f in src.iterdir():
        if not f.name.endswith('-shm'):
            shutil.copyfile(f, copy / f.name)  # while the writer still runs: no checkpoint
    con.close()
    assert (copy / (db.name + '-wal')).stat().st_size > 0
    return copy, len(rows)


def test_messages_only_in_the_write_ahead_log_are_read(tmp_path, capsys):
    bag, n = _bag_in_wal(tmp_path)
    before = {f.name: f.read_bytes() for f in bag.iterdir()}
    rc, out, err = _run(['info', bag], capsys)
    assert rc == 0, err
    assert f'{n} messages' in out and 'write-ahead log' in out and 'not read' not in out
    ref, _ = extract_samples([_scene_bag(tmp_path, 'ref', storage='sqlite3')], progress=False)
    samples, summary = extract_samples([bag], progress=False)
    assert len(samples) == len(ref) == 29
    assert any('write-ahead log' in note for note in summary.bags[0].notes)
    assert {f.name: f.read_bytes() for f in bag.iterdir()} == before  # never written


def test_read_only_bag_with_a_write_ahead_log(tmp_path, capsys):
    bag, n = _bag_in_wal(tmp_path)
    for f in bag.iterdir():
        f.chmod(0o444)
    bag.chmod(0o555)
    try:
        rc, out, err = _run(['info', bag], capsys)
    finally:
        bag.chmod(0o755)
    assert rc == 0 and f'{n} messages' in out, err


# ---- 3. FIFOs and other files that are no recordings ----

@pytest.mark.parametrize('where', ['path', 'storage', 'metadata'])
def test_fifo_is_refused_without_blocking(tmp_path, capsys, where):
    if where == 'path':
        target = tmp_path / 'pipe.mcap'
        os.mkfifo(target)
    else:
        target = _scene_bag(tmp_path)
        victim = _storage_file(target) if where == 'storage' else target / 'metadata.yaml'
        victim.unlink()
        os.mkfifo(victim)
    for argv in (['info', target], ['extract', target, '--out', tmp_path / 'x.csv'],
                 ['extract', target, '--out', tmp_path / 'x.csv', '--salvage']):
        _refused(argv, capsys, 'not a recording', 'FIFO')


def test_symlink_loop(tmp_path, capsys):
    os.symlink(tmp_path / 'a', tmp_path / 'b')
    os.symlink(tmp_path / 'b', tmp_path / 'a')
    _refused(['info', tmp_path / 'a'], capsys, 'symbolic link loop')


# ---- 5. absurd image sizes ----

def test_camera_info_of_absurd_size_is_ignored(tmp_path, capsys):
    msgs = [m for m in bagkit.scene(seconds=1.0) if m[0] != '/camera/camera_info']
    msgs.append(('/camera/camera_info', bagkit.T0,
                 bagkit.camera_info(bagkit.T0, 4294967295, 4294967295)))
    msgs.sort(key=lambda m: m[1])
    bag = bagkit.write_bag(tmp_path / 'huge', msgs)
    line = _refused(['extract', bag, '--out', tmp_path / 'x.csv'], capsys)
    assert 'no_image_size_yet' in line, line
    _, err = capsys.readouterr()
    with pytest.raises(DataFileError):
        extract_samples([bag], progress=False)
    # With a usable size the same frames are labelled.
    samples, summary = extract_samples([bag], RecordingConfig(image_size=(640, 480)),
                                       progress=False)
    assert len(samples) == 29


def test_camera_info_rejections_are_counted(tmp_path):
    msgs = bagkit.scene(seconds=1.0)
    msgs.append(('/camera/camera_info', bagkit.T0 + 500_000_000,
                 bagkit.camera_info(bagkit.T0 + 500_000_000, 70000, 480)))
    msgs.sort(key=lambda m: m[1])
    samples, summary = extract_samples([bagkit.write_bag(tmp_path / 'b', msgs)], progress=False)
    assert summary.bags[0].camera_info_rejected == 1
    assert 0 < len(samples) < 29  # frames after the bad size wait for a good one


def test_image_size_flag_and_csv_are_bounded(tmp_path, capsys):
    bag = _scene_bag(tmp_path)
    _refused(['extract', bag, '--out', tmp_path / 'x.csv', '--image-size', '70000', '480'],
             capsys, '65535')
    csv = tmp_path / 's.csv'
    csv.write_text('x1,y1,x2,y2,image_width,image_height,yaw_deg\n'
                   '10,10,20,20,640,480,1.0\n10,10,20,20,640,65536,1.0\n')
    with pytest.raises(DataFileError, match='line 3, column image_height: image size exceeds '
                       '65535 px a side'):
        read_samples_csv(csv)


# ---- 6. messages that say what is wrong ----

def _metadata_bag(tmp_path, old, new):
    bag = _scene_bag(tmp_path)
    meta = (bag / 'metadata.yaml').read_text()
    assert old in meta
    (bag / 'metadata.yaml').write_text(meta.replace(old, new, 1))
    return bag


@pytest.mark.parametrize('make,words', [
    (lambda d: d / 'old.bag', ('unsupported recording', 'ROS 1 bag')),
    (lambda d: d / 'only_magic.mcap', ('damaged recording', 'byte 8')),
    (lambda d: d / 'x.db3.zstd', ('unsupported recording', 'zstd-compressed storage file')),
    (lambda d: d / 'text.mcap', ('not a recording', 'neither MCAP nor sqlite3')),
    (lambda d: d / 'empty.db3', ('not a recording', 'empty file')),
])
def test_files_that_are_no_readable_storage(tmp_path, capsys, make, words):
    path = make(tmp_path)
    content = {'old.bag': b'#ROSBAG V2.0\nE\x00\x00\x00', 'only_magic.mcap': mcapkit.MAGIC,
               'x.db3.zstd': bytes.fromhex('28b52ffd') + b'\x00' * 20,
               'text.mcap': b'hello, world\n', 'empty.db3': b''}[path.name]
    path.write_bytes(content)
    if path.suffix not in ('.mcap', '.db3'):  # rosbags keys files by suffix: a bag directory
        bag = tmp_path / 'bag'
        bag.mkdir()
        shutil.move(path, bag / path.name)
        (bag / 'metadata.yaml').write_text('x: 1\n')
        path = bag
        words = ('damaged recording', 'rosbag2_bagfile_information')
    _refused(['info', path], capsys, *words)


@pytest.mark.parametrize('old,new,words', [
    ('version: 9', 'version: 99', ('unsupported recording', 'version 99', 'up to 9')),
    ('serialization_format: cdr', 'serialization_format: wrong_format',
     ('unsupported recording', "'wrong_format'", 'only cdr')),
    ('    nanoseconds: ', '    nanoseconds: null\n    was: ',
     ('damaged recording', 'duration.nanoseconds')),
    ('storage_identifier: mcap', 'storage_identifier: hdf5', ('unsupported', "'hdf5'")),
])
def test_metadata_that_is_unsupported_or_damaged(tmp_path, capsys, old, new, words):
    bag = _metadata_bag(tmp_path, old, new)
    _refused(['info', bag], capsys, *words)


def test_empty_message_names_topic_and_message(tmp_path, capsys):
    msgs = bagkit.scene(seconds=1.0)
    msgs.append(('/detections', bagkit.T0 + 500_000_001, b'', bagkit.DETECTIONS))
    msgs.sort(key=lambda m: m[1])
    bag = bagkit.write_bag(tmp_path / 'empty_msg', msgs)
    _refused(['extract', bag, '--out', tmp_path / 'x.csv'], capsys, 'topic /detections',
             'shorter than a CDR header')


# ---- 8. sqlite3 rows the counts would leave out silently ----

def test_sqlite_rows_of_unknown_topics_and_text_timestamps_are_counted(tmp_path, capsys):
    bag = _scene_bag(tmp_path, storage='sqlite3')
    with sqlite3.connect(_storage_file(bag)) as con:
        con.execute('UPDATE messages SET topic_id = 99 WHERE id <= 3')
        con.execute("UPDATE messages SET timestamp = 'noon' WHERE id IN (10, 11)")
    con.close()
    rc, out, err = _run(['info', bag], capsys)
    assert rc == 0, err
    assert '3 rows of the messages table have a topic_id of no known topic' in out
    assert '2 rows have a timestamp that is not an integer' in out
    assert 'not read: 3 of the' in out


# ---- 7. bare MESSAGE-compressed storage files ----

@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_bare_message_compressed_storage_file(tmp_path, capsys, storage):
    """A storage file without its metadata.yaml: the zstd magic says MESSAGE compression."""
    bag = _scene_bag(tmp_path, storage=storage, compression='message')
    bare = _storage_file(bag)
    rc, out, err = _run(['info', bare], capsys)
    assert rc == 0, err
    assert 'compression zstd message' in out and 'not read' not in out, out
    samples, summary = extract_samples([bare], progress=False)
    assert len(samples) == 29
    assert summary.bags[0].compression.startswith('zstd message')


# ---- 9. our own bags carry CRCs ----

def _chunks(data):
    """[(offset of the chunk's stored bytes, their length, its CRC)] of an MCAP file."""
    out, pos = [], 8
    while pos + 9 <= len(data):
        op, length = struct.unpack_from('<BQ', data, pos)
        if op == 0x06:
            crc = struct.unpack_from('<I', data, pos + 9 + 24)[0]
            (n,) = struct.unpack_from('<I', data, pos + 9 + 28)
            (clen,) = struct.unpack_from('<Q', data, pos + 9 + 32 + n)
            out.append((pos + 9 + 40 + n, clen, crc))
        if op == 0x0F:
            break
        pos += 9 + length
    return out


def test_simulated_bags_carry_chunk_crcs_and_a_flipped_byte_is_found(tmp_path, capsys):
    bag = tmp_path / 'sim'
    rc, _, err = _run(['simulate', '--out', bag, '--seconds', '20', '--seed', '3'], capsys)
    assert rc == 0, err
    mcap = _storage_file(bag)
    data = bytearray(mcap.read_bytes())
    chunks = _chunks(data)
    assert chunks and all(crc != 0 for _, _, crc in chunks)
    from mcap.reader import make_reader  # an independent reader checks them too
    with open(mcap, 'rb') as handle:
        assert sum(1 for _ in make_reader(handle, validate_crcs=True).iter_messages()) > 100
    start, length, _ = chunks[len(chunks) // 2]
    data[start + length // 2] ^= 0x10
    mcap.write_bytes(bytes(data))
    line = _refused(['extract', bag, '--out', tmp_path / 'x.csv'], capsys, 'chunk at byte')
    assert 'checksum mismatch' in line or 'damaged zstd data' in line, line


# ---- 4. a valid MCAP whose profile is not ros2 ----

def test_mcap_with_an_empty_profile_is_read(tmp_path, capsys):
    """The spec allows profile ''; cdr channels with ros2msg schemas extract as usual."""
    msgs = bagkit.scene(seconds=1.0)
    ids = {}
    records = mcapkit.header(profile='')
    for topic, _, msg in msgs:
        if topic not in ids:
            ids[topic] = len(ids) + 1
            records += mcapkit.schema(ids[topic], msg.__msgtype__)
            records += mcapkit.channel(ids[topic], ids[topic], topic)
    records += mcapkit.schema(99, 'Telemetry', 'jsonschema', b'{}')
    records += mcapkit.channel(99, 99, '/telemetry', 'json')
    records += mcapkit.message(99, bagkit.T0, b'{"battery": 0.9}')
    for topic, t, msg in msgs:
        records += mcapkit.message(ids[topic], t, bytes(bagkit.serialize(msg)))
    mcap = tmp_path / 'foreign.mcap'
    mcap.write_bytes(mcapkit.finish(records))
    rc, out, err = _run(['info', mcap], capsys)
    assert rc == 0, err
    assert 'json/jsonschema' in out and 'cdr/ros2msg' in out and 'profile is not ros2' in out
    assert f'{len(msgs) + 1} messages' in out, out
    ref, _ = extract_samples([_scene_bag(tmp_path, 'ref')], progress=False)
    samples, summary = extract_samples([mcap], progress=False)
    assert len(samples) == len(ref) == 29 and not summary.bags[0].read_error
