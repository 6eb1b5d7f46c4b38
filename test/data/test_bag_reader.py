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

"""Reading recordings: storages, compression, decoders, the CLI, bad recordings."""

import json
from pathlib import Path
import shutil

import bagkit
from fuzzy_yaw_ros.cli import main
from fuzzy_yaw_ros.data.bag import (decoder_for, deserializer_for, fast_decoder,
                                    GENERIC_EXTRACTORS, iter_raw_messages)
from fuzzy_yaw_ros.data.csv_io import read_samples_csv
from fuzzy_yaw_ros.data.recording import extract_samples, RecordingConfig
from fuzzy_yaw_ros.data.typestore import default_typestore
from fuzzy_yaw_ros.errors import DataFileError
import numpy as np
import pytest
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import StoragePlugin


def _bag(tmp_path, name='bag', storage='mcap', seconds=1.0, compression=None, **scene):
    return bagkit.write_bag(tmp_path / name, bagkit.scene(seconds=seconds, **scene),
                            storage=storage, compression=compression)


def _storage_file(bag):
    return next(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))


@pytest.mark.parametrize('msg', [
    bagkit.pose_stamped(123_456_789_012, 1.0, -2.0, 3.0, 0.5),
    bagkit.transform_stamped(5, 1.0, 2.0, 3.0, -2.0, child='uav/base_link'),
    bagkit.camera_info(7, 1280, 720),
    bagkit.roi(1, 2, 3, 4),
    bagkit.detection_array(9, [('ugv', 0.5, 10.0, 20.0, 4.0, 6.0), (None, 0.0, 1, 2, 3, 4),
                               ('person', 0.7, 5.0, 5.0, 2.0, 2.0)]),
    bagkit.detection_array(11, []),
])
def test_fast_decoders_match_generic_deserializer(msg):
    raw = bytes(bagkit.serialize(msg))
    generic = GENERIC_EXTRACTORS[msg.__msgtype__](
        default_typestore().deserialize_cdr(raw, msg.__msgtype__))
    assert fast_decoder(msg.__msgtype__)(raw) == generic


def test_truncated_message_is_a_decode_error():
    raw = bytes(bagkit.serialize(bagkit.detection_array(9, [('ugv', 0.5, 1, 2, 3, 4)])))
    with pytest.raises(Exception):
        fast_decoder(bagkit.DETECTIONS)(raw[:60])


@pytest.mark.parametrize('storage,compression', [('mcap', None), ('sqlite3', None),
                                                 ('mcap', 'message'), ('sqlite3', 'file'),
                                                 ('sqlite3', 'message')])
def test_round_trip_storages_and_compression(tmp_path, storage, compression):
    bag = _bag(tmp_path, storage=storage, compression=compression)
    samples, summary = extract_samples([bag], progress=False)
    ref, _ = extract_samples([_bag(tmp_path, 'ref')], progress=False)
    assert len(samples) == 29
    assert np.array_equal(samples.features, ref.features)
    assert np.array_equal(samples.yaw_deg, ref.yaw_deg)
    assert summary.bags[0].storage == storage


def test_single_mcap_file_and_split_bag(tmp_path):
    bag = _bag(tmp_path)
    single, _ = extract_samples([_storage_file(bag)], progress=False)
    assert len(single) == 29
    # Two recordings are two sessions: concatenated, each synced on its own poses.
    both, summary = extract_samples([bag, _bag(tmp_path, 'b2', storage='sqlite3')],
                                    progress=False)
    assert len(both) == 58 and len(summary.bags) == 2


def test_iter_raw_messages_and_deserializer(tmp_path):
    a = _bag(tmp_path, 'a', seconds=0.3)
    b = _bag(tmp_path, 'b', storage='sqlite3', seconds=0.3)
    msgs = list(iter_raw_messages([a, b], ['/detections', '/vicon/uav/uav']))
    times = [m.log_time_ns for m in msgs]
    assert times == sorted(times)
    assert {m.topic for m in msgs} == {'/detections', '/vicon/uav/uav'}
    assert {m.msgtype for m in msgs} == {bagkit.DETECTIONS, bagkit.POSE}
    deserialize = deserializer_for([a, b])
    det = next(m for m in msgs if m.topic == '/detections')
    msg = deserialize(det.rawdata, det.msgtype)
    assert msg.detections[0].results[0].hypothesis.class_id == 'ugv'


def test_samples_carry_stamp_ns_and_provenance(tmp_path):
    samples, _ = extract_samples([_bag(tmp_path)], progress=False)
    assert samples.stamp_ns.dtype == np.int64 and len(samples.stamp_ns) == len(samples)
    prov = samples.provenance
    assert prov['recording_config']['label_mode'] == 'relative'
    json.dumps(prov)


def test_roi_detections_use_receive_time(tmp_path):
    msgs = [m for m in bagkit.scene(seconds=1.0) if m[0] != '/detections']
    for i in range(1, 30):
        t = bagkit.T0 + i * 33_000_000
        msgs.append(('/detections/roi', t, bagkit.roi(360, 210, 80, 60)))
    msgs.append(('/detections/roi', bagkit.T0 + 990_000_000, bagkit.roi(0, 0, 0, 0)))
    msgs.sort(key=lambda m: m[1])
    bag = bagkit.write_bag(tmp_path / 'roi', msgs)
    samples, summary = extract_samples([bag], progress=False)
    assert len(samples) == 29
    assert np.allclose(samples.boxes[0], [360, 210, 440, 270])
    assert 'receive time' in summary.bags[0].detection_stamps
    assert summary.bags[0].dropped == {'empty_roi': 1}


def test_custom_topic_names_and_image_size(tmp_path):
    bag = _bag(tmp_path, uav_topic='/vrpn/drone/pose', ugv_topic='/vrpn/rover/pose',
               camera=False)
    with pytest.raises(DataFileError, match='required topic missing'):
        extract_samples([bag], progress=False)
    cfg = RecordingConfig(uav_pose_topic='/vrpn/drone/pose', ugv_pose_topic='/vrpn/rover/pose',
                          image_size=(640, 480))
    samples, _ = extract_samples([bag], cfg, progress=False)
    assert len(samples) == 29 and np.all(samples.image_size == [640, 480])


def test_other_topic_with_unparseable_definition(tmp_path):
    """A sibling topic whose stored definition rosbags cannot parse does not matter."""
    svc = bagkit.REAL_BAGS / 'mcap_topics_and_service_events'
    from rosbags.rosbag2 import Reader
    with Reader(svc) as r:
        con = next(c for c in r.connections if c.msgtype.endswith('_Event'))
        bad_def, rihs = con.msgdef.data, con.digest
    msgs = bagkit.scene(seconds=1.0)
    path = tmp_path / 'mixed'
    store = default_typestore()
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        ev = w.add_connection('/svc/_service_event', con.msgtype, msgdef=bad_def, rihs01=rihs)
        cons = {}
        for topic, t, msg in msgs:
            if topic not in cons:
                cons[topic] = w.add_connection(topic, msg.__msgtype__, typestore=store)
            w.write(cons[topic], t, store.serialize_cdr(msg, msg.__msgtype__))
            if topic == '/detections':
                w.write(ev, t, b'\x00\x01\x00\x00garbage')
    from rosbags.highlevel import AnyReader
    with pytest.raises(Exception, match='parse'):  # what the plain high-level reader does
        with AnyReader([path], default_typestore=store):
            pass
    samples, _ = extract_samples([path], progress=False)
    assert len(samples) == 29


def _cli(argv, capsys):
    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_cli_extract_writes_contract_csv_and_summary(tmp_path, capsys):
    bag = _bag(tmp_path)
    out = tmp_path / 'samples.csv'
    rc, stdout, err = _cli(['extract', bag, '--out', out, '--summary-json',
                            tmp_path / 's.json'], capsys)
    assert rc == 0, err
    samples = read_samples_csv(out)
    assert len(samples) == 29
    assert '29 used' in err and '/vicon/uav/uav' in err
    doc = json.loads((tmp_path / 's.json').read_text())
    assert doc['used'] == 29
    # The layout is a contract (scripts read it): keys in this order, the typed summary's values.
    assert list(doc) == ['bags', 'used', 'detection_frames', 'dropped', 'config']
    bag_doc, = doc['bags']
    assert list(bag_doc) == [
        'bag', 'storage', 'compression', 'topics', 'types', 'messages_read',
        'messages_expected', 'detection_frames', 'used', 'dropped', 'pose_samples_dropped',
        'choices', 'streams', 'notes', 'read_error', 'image_size_source', 'detection_stamps',
        'camera_pitch', 'calibrated_cameras']
    assert list(bag_doc['streams'][0]) == ['topic', 'type', 'messages', 'first_stamp',
                                           'last_stamp', 'first_receive', 'last_receive']
    _, summary = extract_samples([bag], progress=False)
    assert json.loads(json.dumps(summary.as_dict())) == doc
    assert bag_doc['messages_read'] == summary.bags[0].messages_read > 0
    assert [s['type'] for s in bag_doc['streams']] == [s.msgtype for s in summary.bags[0].streams]


def test_cli_config_file_and_flags(tmp_path, capsys):
    bag = _bag(tmp_path, uav_topic='/a', ugv_topic='/b')
    cfg = tmp_path / 'rec.yaml'
    cfg.write_text('uav-pose-topic: /a\nugv_pose_topic: /b\ncamera_yaw_offset: 5\n')
    out = tmp_path / 'o.csv'
    rc, _, err = _cli(['extract', bag, '--out', out, '--config', cfg], capsys)
    assert rc == 0, err
    base = read_samples_csv(out).yaw_deg
    rc, _, err = _cli(['extract', bag, '--out', out, '--config', cfg,
                       '--camera-yaw-offset', '0'], capsys)
    assert rc == 0 and np.allclose(read_samples_csv(out).yaw_deg, base - 5.0)
    cfg.write_text('uav_topic: /a\n')
    rc, _, err = _cli(['extract', bag, '--out', tmp_path / 'x.csv', '--config', cfg], capsys)
    assert rc == 2 and 'unknown option' in err and not (tmp_path / 'x.csv').exists()


def test_cli_fit_and_evaluate_take_bags(tmp_path, capsys):
    bag = bagkit.write_bag(tmp_path / 'moving', bagkit.scene(
        seconds=3.0, ugv=(4.0, -1.5), ugv_velocity=(0.0, 1.0),
        boxes=(('ugv', 0.9, 300.0, 240.0, 60.0, 50.0),)))
    model = tmp_path / 'm.json'
    rc, _, err = _cli(['fit', bag, '--model', 'sugeno', '--out', model], capsys)
    assert rc == 0, err
    prov = json.loads(model.read_text())
    assert 'moving' in json.dumps(prov)
    rc, _, err = _cli(['evaluate', bag, '--model', model], capsys)
    assert rc == 0, err


def test_cli_info(tmp_path, capsys):
    rc, out, _ = _cli(['info', _bag(tmp_path)], capsys)
    assert rc == 0
    assert '/vicon/ugv/ugv' in out and 'geometry_msgs/msg/PoseStamped' in out and '101' in out


# ---- bad recordings: one line, exit 2, no output file; --salvage keeps the rest ----

def _bad(argv, capsys, tmp_path, match):
    out = tmp_path / 'never.csv'
    rc, _, err = _cli(['extract', *argv, '--out', out], capsys)
    assert rc == 2
    line = err.strip().splitlines()[-1]
    assert line.startswith('fuzzy-yaw extract: error:') and match in line, err
    assert not out.exists()
    return err


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_truncated_bag_and_salvage(tmp_path, capsys, storage):
    bag = _bag(tmp_path, storage=storage, seconds=20.0)
    f = _storage_file(bag)
    f.write_bytes(f.read_bytes()[:int(f.stat().st_size * 0.6)])
    _bad([bag], capsys, tmp_path, 'corrupt or truncated')
    out = tmp_path / 'salvaged.csv'
    rc, _, err = _cli(['extract', bag, '--out', out, '--salvage'], capsys)
    assert rc == 0, err
    n = len(read_samples_csv(out))
    assert 100 < n < 599
    assert 'salvage:' in err and 'lost' in err


def test_corrupt_bytes_in_mcap(tmp_path, capsys):
    bag = _bag(tmp_path, seconds=20.0)
    f = _storage_file(bag)
    data = bytearray(f.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 3000] = b'\xab' * 3000
    f.write_bytes(bytes(data))
    _bad([bag], capsys, tmp_path, 'corrupt or truncated')
    samples, summary = extract_samples([bag], RecordingConfig(salvage=True), progress=False)
    assert 100 < len(samples) < 599 and summary.bags[0].read_error


def test_not_a_bag(tmp_path, capsys):
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(b'hello world' * 10)
    _bad([junk], capsys, tmp_path, 'junk.mcap')
    _bad([tmp_path / 'missing_dir'], capsys, tmp_path, 'no such recording')


def test_missing_topic_lists_what_the_bag_has(tmp_path, capsys):
    msgs = [m for m in bagkit.scene(seconds=0.5) if m[0] != '/vicon/ugv/ugv']
    bag = bagkit.write_bag(tmp_path / 'nougv', msgs)
    err = _bad([bag], capsys, tmp_path, 'required topic missing: /vicon/ugv/ugv')
    assert '/vicon/uav/uav (geometry_msgs/msg/PoseStamped, 51 msgs)' in err


def test_no_overlap_between_detections_and_poses(tmp_path, capsys):
    msgs = bagkit.scene(seconds=1.0)
    shifted = []
    for topic, t, msg in msgs:
        if topic == '/detections':
            msg = bagkit.detection_array(t + 3600 * 10**9, [('ugv', 0.9, 400, 240, 80, 60)])
        shifted.append((topic, t, msg))
    bag = bagkit.write_bag(tmp_path / 'shift', shifted)
    _bad([bag], capsys, tmp_path, 'no overlap between detections')


def test_poses_jumping_backwards(tmp_path, capsys):
    msgs = bagkit.scene(seconds=1.0)
    msgs.append(('/vicon/uav/uav', bagkit.T0 + 500_000_000 + 5_000_000,
                 bagkit.pose_stamped(bagkit.T0 + 100_000_000, 0.0, 0.0)))
    msgs.sort(key=lambda m: m[1])
    bag = bagkit.write_bag(tmp_path / 'back', msgs)
    _bad([bag], capsys, tmp_path, 'jumps backwards in time')
    samples, summary = extract_samples([bag], RecordingConfig(salvage=True), progress=False)
    assert len(samples) == 29
    assert summary.bags[0].pose_samples_dropped == {'/vicon/uav/uav backwards': 1}


def test_undecodable_detection_and_salvage(tmp_path, capsys):
    msgs = bagkit.scene(seconds=1.0)
    msgs.append(('/detections', bagkit.T0 + 500_000_001, b'\x00\x01\x00\x00\x05',
                 bagkit.DETECTIONS))
    msgs.sort(key=lambda m: m[1])
    bag = bagkit.write_bag(tmp_path / 'undec', msgs)
    _bad([bag], capsys, tmp_path, 'cannot be decoded')
    samples, summary = extract_samples([bag], RecordingConfig(salvage=True), progress=False)
    assert len(samples) == 29
    assert summary.bags[0].dropped == {'undecodable_message on /detections': 1}


def test_big_endian_takes_generic_path():
    msg = bagkit.pose_stamped(5, 1.0, 2.0, 3.0, 0.3)
    store = default_typestore()
    raw = bytes(store.serialize_cdr(msg, msg.__msgtype__, little_endian=False))
    decode = decoder_for(store, msg.__msgtype__)
    assert decode(raw) == GENERIC_EXTRACTORS[msg.__msgtype__](msg)


def test_copy_of_bag_is_independent(tmp_path):
    bag = _bag(tmp_path)
    shutil.copytree(bag, tmp_path / 'copy')
    a, _ = extract_samples([bag], progress=False)
    b, _ = extract_samples([tmp_path / 'copy'], progress=False)
    assert np.array_equal(a.yaw_deg, b.yaw_deg)


def test_info_names_mcap_chunk_compression(capsys):
    from fuzzy_yaw_ros.cli import main
    sample = Path(__file__).resolve().parents[2] / 'bags' / 'sample_arena'
    assert main(['info', str(sample)]) == 0
    assert 'compression none (MCAP chunks: zstd)' in capsys.readouterr().out
