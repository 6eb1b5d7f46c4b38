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
Fuzzed recordings: cut or overwritten files, garbage messages and metadata, no bag.

With and without --salvage.
Extraction gives finite samples that the original recording also gives, or a
DataFileError naming the recording on one line.
"""

import argparse
import re
import shutil
import sqlite3

import bagkit
from fuzzing import FIXTURES_OK, note, offsets, Quiet
from fuzzy_yaw_ros.cli.options import add_source_arguments
from fuzzy_yaw_ros.core import model_inputs
from fuzzy_yaw_ros.data.sources import load_recordings
from fuzzy_yaw_ros.errors import DataFileError
import numpy as np
from optional import need
import pytest

hypothesis = need('hypothesis')
given, settings, st = hypothesis.given, hypothesis.settings, hypothesis.strategies

# name: (storage, compression) of the recordings fuzzed (zstd compresses each message)
_STORAGES = {'mcap': ('mcap', None), 'sqlite3': ('sqlite3', None),
             'mcap+zstd': ('mcap', 'message'), 'sqlite3+zstd': ('sqlite3', 'message')}


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """{name: (bag directory, its storage file's bytes, samples)} of a 1 s scene."""
    root = tmp_path_factory.mktemp('bags')
    out = Quiet()
    for name, (storage, compression) in _STORAGES.items():
        bag = bagkit.write_bag(root / name, bagkit.scene(seconds=1.0), storage=storage,
                               compression=compression)
        samples, _ = _extract(bag, salvage=False)
        out[name] = (bag, _storage_file(bag).read_bytes(), samples)
    return out


def _storage_file(bag):
    return next(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))


def _extract(bag, salvage):
    """Return (samples, summary) as `fuzzy-yaw extract BAG [--salvage]` reads them."""
    parser = argparse.ArgumentParser()
    add_source_arguments(parser)
    args = parser.parse_args([str(bag)] + (['--salvage'] if salvage else []))
    return load_recordings(args, progress=False)


def _bag_outcome(bag, salvage):
    """
    Return (samples, summary).

    Or None after a DataFileError that names the recording on one line.
    """
    try:
        samples, summary = _extract(bag, salvage)
    except DataFileError as err:
        assert str(bag) in str(err) and '\n' not in str(err), err
        note(f'salvage={salvage}: DataFileError')
        return None
    note(f'salvage={salvage}: samples')
    assert len(samples)
    for values in (model_inputs(samples.features), samples.yaw_deg, samples.boxes,
                   samples.image_size, samples.stamp):
        assert np.isfinite(values).all()
    return samples, summary


def _rows(samples):
    """Return {detection stamp: (c_x, area, aspect_ratio, yaw)}."""
    return {int(t): tuple(x) + (y,) for t, x, y in zip(samples.stamp_ns, samples.X,
                                                       samples.yaw_deg)}


def _copy_bag(bag, scratch, name):
    """Return an empty copy of the bag directory (metadata.yaml only) at scratch/name."""
    target = scratch / name
    shutil.rmtree(target, ignore_errors=True)
    target.mkdir()
    shutil.copy(bag / 'metadata.yaml', target / 'metadata.yaml')
    return target


@st.composite
def _overwritten(draw, data):
    """Return data with random byte ranges overwritten (its length kept)."""
    out = bytearray(data)
    for _ in range(draw(st.integers(1, 3), label='ranges')):
        at = draw(offsets(len(out)), label='at')
        n = draw(st.integers(1, 2000), label='length')
        fill = draw(st.one_of(st.binary(min_size=1, max_size=16), st.just(b'\x00'),
                              st.just(b'\xff')), label='fill')
        out[at:at + n] = (fill * (n // len(fill) + 1))[:len(out[at:at + n])]
    return bytes(out)


def _damaged_copy(bags, scratch, data, name, damage):
    """(original, copy, reference samples): a drawn bag copied with damage(bytes) applied."""
    original, raw, reference = bags[data.draw(st.sampled_from(sorted(_STORAGES)),
                                              label='storage')]
    bag = _copy_bag(original, scratch, name)
    (bag / _storage_file(original).name).write_bytes(damage(raw))
    return original, bag, reference


@settings(max_examples=100, **FIXTURES_OK)
@given(st.data())
def test_truncated_storage_files_and_salvage(bags, scratch, data):
    """A cut file fails without --salvage; with it, what is read is the original's start."""
    original, bag, reference = _damaged_copy(
        bags, scratch, data, 'truncated', lambda raw: raw[:data.draw(offsets(len(raw)),
                                                                     label='cut at')])
    if original.name.startswith('mcap') and data.draw(st.booleans(), label='bare .mcap file'):
        bag = bag / _storage_file(original).name
    strict = _bag_outcome(bag, salvage=False)
    if strict is not None:  # (the cut spared everything rosbags reads)
        assert _rows(strict[0]) == _rows(reference)
    salvaged = _bag_outcome(bag, salvage=True)
    if salvaged is not None:
        kept, everything = _rows(salvaged[0]), _rows(reference)
        assert all(everything.get(t) == row for t, row in kept.items())
        assert strict is not None or salvaged[1].bags[0].read_error


@settings(max_examples=100, **FIXTURES_OK)
@given(st.data())
def test_overwritten_storage_files(bags, scratch, data):
    _, bag, reference = _damaged_copy(bags, scratch, data, 'overwritten',
                                      lambda raw: data.draw(_overwritten(raw)))
    for salvage in (False, True):
        outcome = _bag_outcome(bag, salvage)
        if outcome is not None:
            assert len(outcome[0]) <= len(reference)


_MSG_TOPICS = ('/detections', '/vicon/uav/uav', '/vicon/ugv/ugv', '/camera/camera_info')


@settings(max_examples=60, **FIXTURES_OK)
@given(st.data())
def test_messages_with_random_or_cut_payloads(scratch, data):
    """Bags written whole, whose message bytes are garbage: a decoding problem."""
    msgs = bagkit.scene(seconds=0.5)
    topic = data.draw(st.sampled_from(_MSG_TOPICS), label='topic')
    indices = [i for i, m in enumerate(msgs) if m[0] == topic]
    chosen = data.draw(st.lists(st.sampled_from(indices), min_size=1, max_size=4, unique=True),
                       label='messages')
    for i in chosen:
        name, t, msg = msgs[i]
        raw = bytes(bagkit.serialize(msg))
        raw = data.draw(st.one_of(
            offsets(len(raw)).map(lambda n, raw=raw: raw[:n]),
            st.binary(max_size=len(raw) + 8),
            st.tuples(offsets(len(raw)), st.binary(min_size=1, max_size=8)).map(
                lambda c, raw=raw: raw[:c[0]] + c[1] + raw[c[0] + len(c[1]):])), label='bytes')
        msgs[i] = (name, t, raw, msg.__msgtype__)
    storage, compression = _STORAGES[data.draw(st.sampled_from(sorted(_STORAGES)),
                                               label='storage')]
    bag = scratch / 'payloads'
    shutil.rmtree(bag, ignore_errors=True)
    bagkit.write_bag(bag, msgs, storage=storage, compression=compression)
    for salvage in (False, True):
        _bag_outcome(bag, salvage)


_YAML_GARBAGE = st.one_of(
    st.text(max_size=40), st.binary(max_size=40).map(lambda b: b.decode('latin-1')),
    st.sampled_from(['', '- 1\n- 2\n', 'rosbag2_bagfile_information: 5\n',
                     'rosbag2_bagfile_information:\n  version: 99\n',
                     'rosbag2_bagfile_information:\n  relative_file_paths: mcap.mcap\n',
                     'rosbag2_bagfile_information:\n  compression_mode: 3\n',
                     'rosbag2_bagfile_information:\n  topics_with_message_count: 7\n',
                     'rosbag2_bagfile_information: {storage_identifier: nope}\n',
                     ': : :\n', '{{{{', '\t- x']))


@settings(max_examples=100, **FIXTURES_OK)
@given(st.data())
def test_garbage_metadata(bags, scratch, data):
    original, raw, _ = bags[data.draw(st.sampled_from(sorted(_STORAGES)), label='storage')]
    bag = _copy_bag(original, scratch, 'metadata')
    (bag / _storage_file(original).name).write_bytes(
        raw if data.draw(st.booleans(), label='intact storage') else raw[:len(raw) // 2])
    meta = (original / 'metadata.yaml').read_text()
    if data.draw(st.booleans(), label='replace whole'):
        meta = data.draw(_YAML_GARBAGE, label='metadata')
    else:
        lines = meta.splitlines()
        i = data.draw(st.integers(0, len(lines) - 1), label='line')
        lines[i] = data.draw(_YAML_GARBAGE, label='line text')
        meta = '\n'.join(lines)
    (bag / 'metadata.yaml').write_text(meta, encoding='utf-8', errors='surrogatepass')
    for salvage in (False, True):
        _bag_outcome(bag, salvage)


@settings(max_examples=100, **FIXTURES_OK)
@given(st.lists(st.sampled_from(['a.mcap', 'b.mcap', 'c.db3', 'notes.txt', 'metadata.yml',
                                 'sub/']), max_size=3, unique=True),
       st.binary(max_size=64), st.booleans())
def test_directories_that_hold_no_bag(scratch, names, content, salvage):
    bag = scratch / 'nobag'
    shutil.rmtree(bag, ignore_errors=True)
    bag.mkdir()
    for name in names:
        if name.endswith('/'):
            (bag / name).mkdir()
        else:
            (bag / name).write_bytes(content)
    assert _bag_outcome(bag, salvage) is None


# Regressions: the smallest inputs of the bugs the tests above found.

def _salvage_bag(bags, scratch, kind='mcap'):
    """
    Return a copy of a fuzzed bag whose storage file is cut in half.

    Only a salvage reads it.
    """
    original, raw, _ = bags[kind]
    bag = _copy_bag(original, scratch, 'regression')
    (bag / _storage_file(original).name).write_bytes(raw[:len(raw) // 2])
    return bag, bag / _storage_file(original).name


def _refused_sqlite_bag(bags, scratch, kind, sql):
    """
    Return a copy of a sqlite3 bag changed by `sql`.

    Whose metadata.yaml rosbags refuses (version 99), so that only a salvage reads its storage
    file.
    """
    bag, db = _salvage_bag(bags, scratch, kind)
    db.write_bytes(bags[kind][1])
    with sqlite3.connect(db) as con:
        con.executescript(sql)
    con.close()
    meta = (bag / 'metadata.yaml').read_text()
    assert '\n  version: 9\n' in meta
    (bag / 'metadata.yaml').write_text(meta.replace('\n  version: 9\n', '\n  version: 99\n'))
    return bag


@pytest.mark.parametrize('meta', [
    'rosbag2_bagfile_information: 5\n',                                     # AttributeError
    'rosbag2_bagfile_information:\n  compression_mode: 3\n',                # AttributeError
    'rosbag2_bagfile_information:\n  topics_with_message_count: 7\n',       # TypeError
    'rosbag2_bagfile_information:\n  relative_file_paths: mcap.mcap\n',     # IsADirectoryError
])
def test_salvage_reads_past_garbage_metadata(bags, scratch, meta):
    bag, _ = _salvage_bag(bags, scratch)
    (bag / 'metadata.yaml').write_text(meta)
    samples, summary = _bag_outcome(bag, salvage=True)
    assert summary.bags[0].read_error


def test_salvage_of_a_sqlite_file_claiming_terabytes(bags, scratch):
    """The header's page count padded the copy in memory: MemoryError."""
    bag, db = _salvage_bag(bags, scratch, 'sqlite3')
    data = bytearray(db.read_bytes())
    data[18:20] = b'\xff\xff'     # an unsupported file format: rosbags cannot open it
    data[28:32] = b'\xff' * 4     # 2**32 - 1 pages of 64 KiB
    db.write_bytes(bytes(data))
    assert _bag_outcome(bag, salvage=True) is None


@pytest.mark.parametrize('sql', [
    "UPDATE messages SET data = 'text' WHERE id = 5",   # TypeError in the pose fast path
    'UPDATE messages SET data = 7 WHERE id = 5',        # TypeError
    "UPDATE messages SET timestamp = 'x' WHERE id = 5",  # TypeError in the summary
])
@pytest.mark.parametrize('salvage', [False, True])
def test_sqlite_cells_of_another_type(bags, scratch, sql, salvage):
    original = bags['sqlite3'][0]
    bag = scratch / 'typed'
    shutil.rmtree(bag, ignore_errors=True)
    shutil.copytree(original, bag)
    with sqlite3.connect(_storage_file(bag)) as con:
        con.execute(sql)
    con.close()
    outcome = _bag_outcome(bag, salvage)
    assert salvage == (outcome is not None)


def test_salvage_of_a_sqlite_file_with_a_topic_name_null(bags, scratch):
    """Sorting the topics raised TypeError (None < str)."""
    bag = _refused_sqlite_bag(bags, scratch, 'sqlite3', (
        'CREATE TABLE t AS SELECT * FROM topics; DROP TABLE topics; '
        'ALTER TABLE t RENAME TO topics; UPDATE topics SET name = NULL WHERE id = 2'))
    assert _bag_outcome(bag, salvage=True) is None  # topic 2 (a pose stream) is gone


def test_salvage_of_a_sqlite_schema_with_invalid_utf8(bags, scratch):
    """sqlite3's error naming the damaged table could not be decoded: UnicodeDecodeError."""
    bag, db = _salvage_bag(bags, scratch, 'sqlite3')
    data = bytearray(bags['sqlite3'][1])
    data[data.find(b'message_definitionsmessage_definitions')] = 0xe0
    db.write_bytes(bytes(data))
    assert _bag_outcome(bag, salvage=True) is None


def test_salvage_of_a_message_that_does_not_decompress(bags, scratch):
    """A zstd error escaped the salvage of a message-compressed sqlite3 bag."""
    bag = _refused_sqlite_bag(bags, scratch, 'sqlite3+zstd',
                              "UPDATE messages SET data = X'28b52ffd00' WHERE id = 100")
    samples, summary = _bag_outcome(bag, salvage=True)
    assert 'compressed message' in summary.bags[0].read_error


def test_topic_type_with_a_line_break_stays_on_one_line(bags, scratch):
    """metadata.yaml with a folded type made the missing-topic error two lines."""
    original = bags['mcap'][0]
    bag = _copy_bag(original, scratch, 'folded')
    shutil.copy(_storage_file(original), bag)
    meta = (original / 'metadata.yaml').read_text()
    (bag / 'metadata.yaml').write_text(meta.replace(
        'type: sensor_msgs/msg/CameraInfo', 'type: "sensor_msgs/msg/CameraInfo\\nX"'))
    with pytest.raises(DataFileError, match=r'CameraInfo\\nX') as info:
        _extract(bag, salvage=False)
    assert '\n' not in str(info.value)


def test_salvage_of_a_cut_mcap_chunk_with_a_message_that_does_not_decompress(bags, scratch):
    """A cut chunk has no checksum to check: a zstd error escaped the salvage."""
    bag, mcap = _salvage_bag(bags, scratch, 'mcap+zstd')
    data = bytearray(bags['mcap+zstd'][1])
    frames = [m.start() for m in re.finditer(re.escape(b'\x28\xb5\x2f\xfd'), data)]  # zstd
    data[frames[120] + 4:frames[120] + 12] = b'\xff' * 8  # the 121st message
    mcap.write_bytes(bytes(data[:frames[150]]))  # a cut inside the (only) chunk
    samples, summary = _bag_outcome(bag, salvage=True)
    assert 'compressed message' in summary.bags[0].read_error
