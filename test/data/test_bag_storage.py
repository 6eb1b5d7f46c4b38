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

"""The storage backends: only what is needed is read (MCAP chunk index, sqlite3 query)."""

import json
import os
import struct
import subprocess
import sys

import bagkit
from fuzzy_yaw_ros.data.bag import open_bag
from fuzzy_yaw_ros.data.bag.mcap_scan import verify_crc
from fuzzy_yaw_ros.data.bag.reader import STORAGES
from fuzzy_yaw_ros.data.bag.storage import Storage
from fuzzy_yaw_ros.data.recording import extract_samples
import numpy as np
import pytest

IMAGE = 'sensor_msgs/msg/CompressedImage'


def _image(ns, size):
    """Serialize a CompressedImage of `size` bytes of data by hand (CDR, little endian)."""
    frame = b'camera\x00'
    head = struct.pack('<iII', ns // 10**9, ns % 10**9, len(frame)) + frame
    head += b'\x00' * (-len(head) % 4)
    fmt = b'jpeg\x00'
    body = struct.pack('<I', len(fmt)) + fmt
    body += b'\x00' * (-(len(head) + len(body)) % 4)
    return b'\x00\x01\x00\x00' + head + body + struct.pack('<I', size) + bytes(size)


def _image_bag(path, storage='mcap'):
    """Write a 2 s scene, then 3 MiB of images and nothing else: chunks of images only."""
    msgs = bagkit.scene(seconds=2.0)
    t_end = max(m[1] for m in msgs)
    for i in range(24):
        t = t_end + 10**6 * (i + 1)
        msgs.append(('/camera/image/compressed', t, _image(t, 128 * 1024), IMAGE))
    return bagkit.write_bag(path, msgs, storage=storage)


def _chunks(mcap):
    """[(offset, record length, topics)] of an MCAP file's chunks, from its own index."""
    from mcap.reader import make_reader
    with open(mcap, 'rb') as handle:
        summary = make_reader(handle).get_summary()
    names = {cid: ch.topic for cid, ch in summary.channels.items()}
    return [(c.chunk_start_offset, c.chunk_length,
             {names[k] for k in c.message_index_offsets}) for c in summary.chunk_indexes]


def test_every_backend_is_a_storage():
    for backend in STORAGES.values():
        for name in ('topics', 'connections', 'record_batches', 'loss', 'quirks', 'close'):
            assert callable(getattr(backend, name)), (backend, name)
    assert {'topics', 'record_batches', 'loss'} <= set(dir(Storage))


def test_mcap_chunks_without_a_wanted_topic_are_never_read(tmp_path):
    bag = _image_bag(tmp_path / 'img')
    mcap = next(bag.glob('*.mcap'))
    before, _ = extract_samples([bag], progress=False)
    images_only = [(o, n) for o, n, topics in _chunks(mcap)
                   if topics == {'/camera/image/compressed'}]
    assert images_only, 'the burst must fill chunks of its own'
    data = bytearray(mcap.read_bytes())
    for offset, length in images_only:  # wreck them, record framing included
        data[offset + 60:offset + length] = b'\xff' * (length - 60)
    mcap.write_bytes(bytes(data))
    after, _ = extract_samples([bag], progress=False)
    assert np.array_equal(before.features, after.features)
    assert np.array_equal(before.yaw_deg, after.yaw_deg)
    with open_bag(bag) as b:  # reading the images themselves meets the damage
        with pytest.raises(Exception, match='damaged recording'):
            for _ in b.record_batches(['/camera/image/compressed']):
                pass


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_unwanted_messages_are_not_read(tmp_path, storage, monkeypatch):
    """The backends hand out only the wanted topics' messages, in storage order."""
    bag = _image_bag(tmp_path / 'img', storage=storage)
    with open_bag(bag) as b:
        got = [m for batch in b.record_batches(['/detections', '/vicon/uav/uav'])
               for m in batch]
    assert {m[0] for m in got} == {'/detections', '/vicon/uav/uav'}
    assert [m[1] for m in got] == sorted(m[1] for m in got)
    assert len(got) == 59 + 201


def test_crc_is_checked_where_the_wanted_messages_are_most_of_the_chunk():
    assert verify_crc(0x1234, 1000, 500) and verify_crc(0x1234, 1000, 1000)
    assert not verify_crc(0x1234, 1000, 499)  # mostly images: hashing them costs more
    assert not verify_crc(0, 1000, 1000)  # no CRC written


def _truncated(tmp_path):
    bag = bagkit.write_bag(tmp_path / 'cut', bagkit.scene(seconds=20.0))
    mcap = next(bag.glob('*.mcap'))
    mcap.write_bytes(mcap.read_bytes()[:int(mcap.stat().st_size * 0.6)])
    return bag, mcap


def test_salvage_loss_of_a_truncated_bare_mcap_is_unknown_not_zero(tmp_path, capsys):
    """A bare truncated MCAP has no index left: its loss cannot be 'about 0'."""
    from fuzzy_yaw_ros.cli import main
    bag, mcap = _truncated(tmp_path)
    assert main(['info', str(mcap)]) != 0
    capsys.readouterr()
    assert main(['info', str(mcap), '--salvage']) == 0
    out = capsys.readouterr().out
    assert 'salvage: reading stopped early' in out and 'lost is unknown' in out, out
    assert main(['info', str(bag), '--salvage']) == 0  # metadata.yaml still counts them
    out = capsys.readouterr().out
    assert 'indexed messages lost' in out and 'about 0 ' not in out, out


def _fingerprint(bag, topics=('/detections', '/vicon/uav/uav', '/vicon/ugv/ugv')):
    with open_bag(bag) as b:
        for _ in b.record_batches(list(topics)):
            pass
        return b.fingerprint.hexdigest()


def test_fingerprint_changes_with_every_byte_a_sample_can_depend_on(tmp_path):
    bag = _image_bag(tmp_path / 'img')
    mcap = next(bag.glob('*.mcap'))
    first = _fingerprint(bag)
    assert first == _fingerprint(bag) and len(first) == 64
    data = bytearray(mcap.read_bytes())
    at = data.index(b'\x04\x00\x00\x00ugv\x00') + 4  # a detection's class id (CDR)
    data[at + 2] ^= 0x01
    mcap.write_bytes(bytes(data))
    assert _fingerprint(bag) != first
    mcap.write_bytes(bytes(data[:at + 2]) + b'v' + bytes(data[at + 3:]))
    assert _fingerprint(bag) == first
    (bag / 'metadata.yaml').write_text((bag / 'metadata.yaml').read_text() + '\n')
    assert _fingerprint(bag) != first


def test_model_provenance_is_the_fingerprint_taken_while_extracting(tmp_path, monkeypatch):
    """extract_samples names each recording by its reading's fingerprint, with no second read."""
    import fuzzy_yaw_ros.data.digest as digest

    def no_second_read(path):
        raise AssertionError(f'{path} hashed again')
    monkeypatch.setattr(digest, 'sha256_of', no_second_read)
    bag = _image_bag(tmp_path / 'img')
    samples, _ = extract_samples([bag], progress=False)
    fingerprint = samples.provenance['recordings_fingerprint'][str(bag)]
    assert fingerprint == _fingerprint(bag, ['/detections', '/vicon/uav/uav', '/vicon/ugv/ugv',
                                             '/camera/camera_info', '/tf_static'])
    assert 'recordings_sha256' not in samples.provenance


def test_fingerprint_leaves_out_the_bytes_of_topics_not_read(tmp_path):
    bag = _image_bag(tmp_path / 'img')
    mcap = next(bag.glob('*.mcap'))
    first = _fingerprint(bag)
    offset, length = next((o, n) for o, n, topics in _chunks(mcap)
                          if topics == {'/camera/image/compressed'})
    data = bytearray(mcap.read_bytes())
    data[offset + length - 100] ^= 0xff  # inside an image
    mcap.write_bytes(bytes(data))
    assert _fingerprint(bag) == first
    assert _fingerprint(bag, ['/camera/image/compressed']) != first


def test_a_chunk_is_inflated_only_up_to_its_last_wanted_message(monkeypatch):
    """The camera frame that closes a chunk is never inflated (nor its CRC checked)."""
    import mcapkit
    from fuzzy_yaw_ros.data.bag import inflate, mcap_scan
    from rosbags.rosbag2.storage_mcap import zstd
    wanted = mcapkit.message(1, 10, b'box') + mcapkit.message(1, 20, b'pose')
    records = wanted + mcapkit.message(2, 30, bytes(range(256)) * 4000)
    body = mcapkit.chunk(records, 'zstd', zstd.compress(records))[9:]
    asked = []
    take = inflate.Prefix.take
    monkeypatch.setattr(inflate.Prefix, 'take', lambda self, n: asked.append(n) or take(self, n))
    out, damage = mcap_scan.read_chunk(body, 0, {1: '/a'}, None, 1 << 30,
                                       last=len(wanted) - 9 - 22 - 4)
    assert damage is None and [(t, log, bytes(raw)) for t, log, raw in out] == \
        [('/a', 10, b'box'), ('/a', 20, b'pose')]
    assert max(asked) == len(wanted)  # not one byte of the frame
    whole, _ = mcap_scan.read_chunk(body, 0, {1: '/a'}, None, 1 << 30)  # no index: all of it
    assert [bytes(m[2]) for m in whole] == [b'box', b'pose']


def test_a_zstd_frame_that_declares_its_size_is_inflated_in_one_pass(monkeypatch):
    """Into one buffer of its declared size; several frames or damage: the general path."""
    from fuzzy_yaw_ros.data.bag import inflate
    from rosbags.rosbag2.storage_mcap import zstd
    data = bytes(range(256)) * 300 + np.random.default_rng(1).bytes(200_000)
    frame = zstd.compress(data)
    general = []
    frames = inflate._frames
    monkeypatch.setattr(inflate, '_frames', lambda *a: general.append(1) or frames(*a))
    assert inflate.inflate(memoryview(frame), 'zstd', len(data)) == data and general == []
    assert inflate.inflate(frame + frame, 'zstd', 2 * len(data)) == data + data
    assert len(general) == 1  # two frames: frame by frame, as before
    with pytest.raises(inflate.InflateError, match='more than 1,000 bytes'):
        inflate.inflate(frame, 'zstd', 1000)  # declares more than the limit
    with pytest.raises(inflate.InflateError, match='cut off'):
        inflate.inflate(frame[:-50], 'zstd', len(data))


def test_an_indexed_chunk_is_read_with_its_message_indexes_in_one_read(tmp_path, monkeypatch):
    """One read per chunk (the indexes follow it), not a seek and two reads per index."""
    import io
    from fuzzy_yaw_ros.data.bag import mcap_scan
    import mcapkit
    index, wanted = mcapkit.indexed_file(tmp_path / 'a.mcap', 5)
    reads = []

    class Counted(io.FileIO):
        def read(self, *a):
            reads.append('read')
            return super().read(*a)

        def readinto(self, buf):
            reads.append('readinto')
            return super().readinto(buf)

    def counted_open(path, mode='r', buffering=-1):
        raw = Counted(path, mode)
        return raw if buffering == 0 else io.BufferedReader(raw)

    monkeypatch.setattr(mcap_scan, 'open', counted_open, raising=False)
    from fuzzy_yaw_ros.data.bag import spans   # the chunks' own reads, whichever way

    class CountedOs:
        def __getattr__(self, name):
            fn = getattr(os, name)
            if name not in ('pread', 'preadv'):
                return fn
            return lambda *a: reads.append(name) or fn(*a)
    monkeypatch.setattr(spans, 'os', CountedOs())
    out = [(t, log, bytes(raw)) for batch in mcap_scan.scan_mcap_indexed(
        tmp_path / 'a.mcap', {1: '/a'}, index) for t, log, raw in batch]
    assert out == wanted
    assert len(index) <= len(reads) < 2 * len(index)  # one per chunk, one more when a buffer grows
    # Indexes that do not follow their chunk are read where they are.
    moved = [(start, length, offsets, 0) for start, length, offsets, _ in index]
    out = [m[2] for b in mcap_scan.scan_mcap_indexed(tmp_path / 'a.mcap', {1: '/a'}, moved)
           for m in b]
    assert out == [m[2] for m in wanted]


def test_zstd_chunks_extract_as_uncompressed_ones(tmp_path):
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
    from fuzzy_yaw_ros.data.typestore import default_typestore
    msgs = bagkit.scene(seconds=2.0)
    t_end = max(m[1] for m in msgs)
    msgs += [('/camera/image/compressed', t_end - 10**7 * i, _image(t_end, 300_000), IMAGE)
             for i in range(1, 40)]
    msgs.sort(key=lambda m: m[1])
    plain = bagkit.write_bag(tmp_path / 'plain', msgs)
    store = default_typestore()
    writer = Writer(tmp_path / 'zstd', version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer:
        cons = {}
        for topic, t, msg, *kind in msgs:
            msgtype = kind[0] if kind else msg.__msgtype__
            if topic not in cons:
                cons[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(cons[topic], t, msg if isinstance(msg, bytes) else
                         store.serialize_cdr(msg, msgtype))
    with open_bag(tmp_path / 'zstd') as b:
        assert b.compression == 'none (MCAP chunks: zstd)'
    a, _ = extract_samples([plain], progress=False)
    b, _ = extract_samples([tmp_path / 'zstd'], progress=False)
    assert np.array_equal(a.features, b.features) and np.array_equal(a.yaw_deg, b.yaw_deg)


_CHURN = """
import resource, sys
from fuzzy_yaw_ros.allocator import keep_chunk_buffers
if sys.argv[1] == 'kept':
    assert keep_chunk_buffers()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for i in range(300):  # a chunk read and its inflated records, freed, chunk after chunk
    chunk = bytes(768 * 1024)
    records = bytearray(chunk)
    del chunk, records
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='glibc mallopt: Linux only')
def test_chunk_buffers_are_kept_not_faulted_in_again_chunk_after_chunk():
    """The fuzzy-yaw process keeps freed chunk buffers: no page faults per chunk (entry.py)."""
    def faults(mode):
        out = subprocess.run([sys.executable, '-c', _CHURN, mode], capture_output=True,
                             text=True, check=True)
        return int(out.stdout)
    default, kept = faults('default'), faults('kept')
    assert default > 300 * 100, default   # ~190 faults a chunk: each buffer mapped anew
    assert kept < default / 20, (kept, default)


def test_extract_salvage_of_a_truncated_mcap_reports_the_loss_it_can_know(tmp_path, capsys):
    """Bare: no index survived, so the loss is unknown; in its bag folder metadata.yaml counts."""
    from fuzzy_yaw_ros.cli import main
    bag, mcap = _truncated(tmp_path)
    summary = tmp_path / 'bare.json'
    assert main(['extract', str(mcap), '--salvage', '--out', str(tmp_path / 'bare.csv'),
                 '--summary-json', str(summary)]) == 0
    err = capsys.readouterr().err
    assert 'salvage: reading stopped early' in err and 'lost is unknown' in err, err
    assert 'about 0 ' not in err and 'indexed' not in err, err
    assert json.loads(summary.read_text())['bags'][0]['messages_indexed'] is False
    summary = tmp_path / 'dir.json'
    assert main(['extract', str(bag), '--salvage', '--out', str(tmp_path / 'dir.csv'),
                 '--summary-json', str(summary)]) == 0
    err = capsys.readouterr().err
    s = json.loads(summary.read_text())['bags'][0]
    assert 'messages_indexed' not in s and s['messages_expected'] > s['messages_read'] > 0
    lost = s['messages_expected'] - s['messages_read']
    assert f'about {lost} of the {s["messages_expected"]} indexed messages lost' in err, err
