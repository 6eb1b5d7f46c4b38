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
`fuzzy-yaw simulate`: rates, geometry and sign of the labels, timing, storages, determinism.

The label checks use geometry written here from docs/conventions.md (angles and signs), on the
poses read back from the bag, not the simulator's own helpers.
"""

import csv
import math
from pathlib import Path

from fuzzy_yaw_ros.cli import main
from fuzzy_yaw_ros.data.simulator import SimConfig, simulate, write_bag
from fuzzy_yaw_ros.errors import InputError, SettingsError
import numpy as np
import pytest
from rosbags.highlevel import AnyReader

SECONDS = 12
W, H = 640, 480
POSE_TOPICS = ('/vicon/uav/uav', '/vicon/ugv/ugv')


def run(out, *extra, seconds=SECONDS):
    return main(['simulate', '--out', str(out), '--seconds', str(seconds), *map(str, extra)])


def read_bag(path):
    """{topic: [(receive_ns, msg)]} read with rosbags' AnyReader and the bag's own definitions."""
    out = {}
    with AnyReader([Path(path)]) as reader:
        for conn, t, raw in reader.messages():
            out.setdefault(conn.topic, []).append((t, reader.deserialize(raw, conn.msgtype)))
        types = {c.topic: c.msgtype for c in reader.connections}
    return out, types


def stamp_ns(msg):
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def pose_arrays(entries):
    """(stamps ns, xyz (N,3), unwrapped yaw (N,)) from PoseStamped or TransformStamped."""
    t, xyz, yaw = [], [], []
    for _, m in entries:
        if hasattr(m, 'pose'):
            p, q = m.pose.position, m.pose.orientation
        else:
            p, q = m.transform.translation, m.transform.rotation
        t.append(stamp_ns(m))
        xyz.append((p.x, p.y, p.z))
        yaw.append(math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z)))
    return np.array(t), np.array(xyz), np.unwrap(np.array(yaw))


def labelled_ugv_detections(msgs, offset_deg=0.0):
    """(c_x, theta_deg) of every 'ugv' detection, theta from the interpolated poses."""
    (tu, pu, yu), (tg, pg, _) = (pose_arrays(msgs[t]) for t in POSE_TOPICS)
    cx, theta = [], []
    for _, arr in msgs['/detections']:
        for det in arr.detections:
            if det.results[0].hypothesis.class_id != 'ugv':
                continue
            ts = stamp_ns(arr)
            u = [np.interp(ts, tu, pu[:, j]) for j in range(2)]
            g = [np.interp(ts, tg, pg[:, j]) for j in range(2)]
            psi = np.interp(ts, tu, yu)
            rel = math.degrees(math.atan2(g[1] - u[1], g[0] - u[0]) - psi) - offset_deg
            theta.append(-((rel + 180.0) % 360.0 - 180.0))
            cx.append(det.bbox.center.position.x / W)
    return np.array(cx), np.array(theta)


@pytest.fixture(scope='module')
def default_bag(tmp_path_factory):
    root = tmp_path_factory.mktemp('sim')
    assert run(root / 'bag', '--seed', 4, '--distractors', '--roi',
               '--truth-csv', root / 'truth.csv') == 0
    msgs, types = read_bag(root / 'bag')
    return root, msgs, types


def test_topics_types_and_counts_match_rates(default_bag):
    _, msgs, types = default_bag
    assert types == {'/vicon/uav/uav': 'geometry_msgs/msg/PoseStamped',
                     '/vicon/ugv/ugv': 'geometry_msgs/msg/PoseStamped',
                     '/camera/camera_info': 'sensor_msgs/msg/CameraInfo',
                     '/detections': 'vision_msgs/msg/Detection2DArray',
                     '/detections/roi': 'sensor_msgs/msg/RegionOfInterest',
                     '/tf_static': 'tf2_msgs/msg/TFMessage'}    # the mount: on by default
    assert len(msgs['/tf_static']) == 1
    for topic in POSE_TOPICS:                       # 100 Hz, both ends included
        assert len(msgs[topic]) == 100 * SECONDS + 1
    frames = len(msgs['/detections'])               # 30 Hz over the pose stream minus margins
    assert abs(frames - 30 * SECONDS) <= 8
    assert len(msgs['/camera/camera_info']) == frames
    with_ugv = sum(any(d.results[0].hypothesis.class_id == 'ugv' for d in a.detections)
                   for _, a in msgs['/detections'])
    assert len(msgs['/detections/roi']) == with_ugv
    assert 0.5 * frames < with_ugv <= frames


def test_no_tf_static_leaves_the_mount_out_and_every_other_message_alone(tmp_path):
    assert run(tmp_path / 'with', '--seed', 2, seconds=2) == 0
    assert run(tmp_path / 'without', '--seed', 2, '--no-tf-static', seconds=2) == 0
    with_mount, _ = read_bag(tmp_path / 'with')
    without, types = read_bag(tmp_path / 'without')
    assert '/tf_static' not in types and len(with_mount.pop('/tf_static')) == 1
    assert {k: [t for t, _ in v] for k, v in with_mount.items()} == \
        {k: [t for t, _ in v] for k, v in without.items()}


def test_boxes_inside_image_scores_and_classes(default_bag):
    _, msgs, _ = default_bag
    classes = set()
    for _, arr in msgs['/detections']:
        ugv = 0
        for det in arr.detections:
            b, hyp = det.bbox, det.results[0].hypothesis
            x1, x2 = b.center.position.x - b.size_x / 2, b.center.position.x + b.size_x / 2
            y1, y2 = b.center.position.y - b.size_y / 2, b.center.position.y + b.size_y / 2
            assert -1e-9 <= x1 < x2 <= W + 1e-9 and -1e-9 <= y1 < y2 <= H + 1e-9
            assert stamp_ns(det) == stamp_ns(arr)
            classes.add(hyp.class_id)
            if hyp.class_id == 'ugv':
                ugv += 1
                assert 0.6 <= hyp.score <= 0.99
        assert ugv <= 1
    assert classes == {'ugv', 'person'}


def test_roi_is_the_ugv_box_rounded_outwards(default_bag):
    _, msgs, _ = default_bag
    boxes = [next(d.bbox for d in a.detections if d.results[0].hypothesis.class_id == 'ugv')
             for _, a in msgs['/detections']
             if any(d.results[0].hypothesis.class_id == 'ugv' for d in a.detections)]
    for (_, roi), b in zip(msgs['/detections/roi'], boxes):
        x1, y1 = b.center.position.x - b.size_x / 2, b.center.position.y - b.size_y / 2
        assert roi.x_offset <= x1 < roi.x_offset + 1 and roi.y_offset <= y1 < roi.y_offset + 1
        assert roi.x_offset + roi.width >= x1 + b.size_x - 1e-9


def test_right_of_image_centre_is_positive_bearing(default_bag):
    _, msgs, _ = default_bag
    cx, theta = labelled_ugv_detections(msgs)
    clear = np.abs(cx - 0.5) > 0.03
    assert clear.sum() > 100
    assert np.all(np.sign(theta[clear]) == np.sign(cx[clear] - 0.5))
    assert np.corrcoef(cx, theta)[0, 1] > 0.99


@pytest.mark.parametrize('extra, offset', [
    (('--uav-heading-deg', 35, '--uav-heading-drift-deg-s', 0.8, '--camera-yaw-offset-deg', -15,
      '--pose-type', 'transform'), -15.0),
    (('--uav-heading-deg', -120, '--camera-yaw-offset-deg', 20, '--camera-pitch-deg', 35,
      '--focal-px', 400), 20.0),
])
def test_label_sign_with_heading_drift_and_camera_offset(tmp_path, extra, offset):
    assert run(tmp_path / 'bag', '--seed', 11, *extra) == 0
    msgs, types = read_bag(tmp_path / 'bag')
    if 'transform' in extra:
        assert types['/vicon/uav/uav'] == 'geometry_msgs/msg/TransformStamped'
        assert msgs['/vicon/uav/uav'][0][1].child_frame_id == 'vicon/uav/uav'
    cx, theta = labelled_ugv_detections(msgs, offset)
    clear = np.abs(cx - 0.5) > 0.03
    assert clear.sum() > 100
    assert np.all(np.sign(theta[clear]) == np.sign(cx[clear] - 0.5))
    # A camera yawed left (CCW) sees a target ahead of the body to its right.
    _, body = labelled_ugv_detections(msgs, 0.0)
    assert np.allclose(theta - body, offset, atol=1e-9)


def test_truth_csv_matches_bearing_from_poses(default_bag):
    root, msgs, _ = default_bag
    with open(root / 'truth.csv', newline='') as handle:
        rows = list(csv.DictReader(handle))
    cx, theta = labelled_ugv_detections(msgs)
    truth = np.array([float(r['yaw_deg']) for r in rows])
    assert len(rows) == len(theta)
    assert np.allclose([(float(r['x1']) + float(r['x2'])) / 2 / W for r in rows], cx)
    assert np.abs(truth - theta).max() < 0.5       # mm pose noise and hover jitter only


def test_stamps_and_receive_times(default_bag):
    _, msgs, _ = default_bag
    lat = np.array([(t - stamp_ns(m)) / 1e6 for t, m in msgs['/detections']])
    assert lat.min() >= 25.0 and lat.max() <= 61.0
    info = [stamp_ns(m) for _, m in msgs['/camera/camera_info']]
    assert info == [stamp_ns(m) for _, m in msgs['/detections']]
    for topic in POSE_TOPICS:
        stamps = np.array([stamp_ns(m) for _, m in msgs[topic]])
        assert np.all(np.diff(stamps) == 10_000_000)            # VICON frames, exact 100 Hz
        delay = np.array([t for t, _ in msgs[topic]]) - stamps
        assert delay.min() >= 1_500_000 and delay.max() <= 5_400_000
    recv = [t for t, _ in msgs['/detections']]
    assert recv == sorted(recv)


def test_lens_options_have_the_short_names_extract_and_predict_use(tmp_path):
    def boxes(name, *extra):
        assert run(tmp_path / name, *extra, seconds=1) == 0
        msgs, _ = read_bag(tmp_path / name)
        return ([list(m.k) for _, m in msgs['/camera/camera_info']],
                [(d.bbox.center.position.x, d.bbox.center.position.y, d.bbox.size_y)
                 for _, m in msgs['/detections'] for d in m.detections])
    short = boxes('a', '--hfov', 90, '--camera-pitch', 30)
    assert short == boxes('b', '--hfov-deg', 90, '--camera-pitch-deg', 30)
    assert short[1] and short != boxes('c', '--hfov', 60, '--camera-pitch', 10)


def test_camera_info_is_consistent_with_the_intrinsics(tmp_path):
    assert run(tmp_path / 'bag', '--seconds', 2, '--image-size', 800, 600, '--hfov-deg', 90,
               seconds=2) == 0
    msgs, _ = read_bag(tmp_path / 'bag')
    info = msgs['/camera/camera_info'][0][1]
    assert (info.width, info.height, info.distortion_model) == (800, 600, 'plumb_bob')
    k = info.k.reshape(3, 3)
    assert np.allclose(k, [[400, 0, 400], [0, 400, 300], [0, 0, 1]])
    assert np.allclose(info.p.reshape(3, 4)[:, :3], k) and np.allclose(info.d, 0)
    for _, arr in msgs['/detections']:
        for det in arr.detections:
            assert det.bbox.center.position.x + det.bbox.size_x / 2 <= 800 + 1e-9


def test_same_seed_same_bytes_other_seed_other_data(tmp_path):
    for sub in ('a', 'b'):
        assert run(tmp_path / sub / 'bag', '--seed', 7, '--distractors', seconds=4) == 0
    files = sorted(p.name for p in (tmp_path / 'a' / 'bag').iterdir())
    assert files == ['bag.mcap', 'metadata.yaml']
    for name in files:
        assert (tmp_path / 'a' / 'bag' / name).read_bytes() == \
            (tmp_path / 'b' / 'bag' / name).read_bytes()
    assert run(tmp_path / 'c' / 'bag', '--seed', 8, '--distractors', seconds=4) == 0
    assert (tmp_path / 'c' / 'bag' / 'bag.mcap').read_bytes() != \
        (tmp_path / 'a' / 'bag' / 'bag.mcap').read_bytes()


@pytest.mark.parametrize('storage, compression, suffix', [
    ('sqlite3', 'none', '.db3'), ('sqlite3', 'message', '.db3'), ('mcap', 'file', '.mcap.zstd'),
    ('mcap', 'none', '.mcap')])
def test_storages_and_compression_modes_read_back(tmp_path, storage, compression, suffix):
    assert run(tmp_path / 'bag', '--storage', storage, '--compression', compression,
               seconds=3) == 0
    assert (tmp_path / 'bag' / f'bag{suffix}').is_file()
    msgs, types = read_bag(tmp_path / 'bag')
    assert len(msgs['/vicon/uav/uav']) == 301
    assert types['/detections'] == 'vision_msgs/msg/Detection2DArray'
    assert msgs['/detections'][0][1].header.frame_id == 'camera_optical_frame'


def test_mcap_stores_ros2msg_schemas(default_bag):
    from mcap.reader import make_reader

    root = default_bag[0]
    with open(root / 'bag' / 'bag.mcap', 'rb') as handle:
        summary = make_reader(handle).get_summary()
    schemas = {s.name: s for s in summary.schemas.values()}
    assert set(schemas) >= {'vision_msgs/msg/Detection2DArray', 'geometry_msgs/msg/PoseStamped',
                            'sensor_msgs/msg/CameraInfo'}
    for schema in schemas.values():
        assert schema.encoding == 'ros2msg' and schema.data
    assert b'vision_msgs/BoundingBox2D' in schemas['vision_msgs/msg/Detection2DArray'].data
    assert all(c.message_encoding == 'cdr' for c in summary.channels.values())


def test_roi_only_bag_has_no_vision_msgs(tmp_path):
    assert run(tmp_path / 'bag', '--roi-only', '--camera-info-every', 0, seconds=3) == 0
    _, types = read_bag(tmp_path / 'bag')
    assert set(types) == {'/vicon/uav/uav', '/vicon/ugv/ugv', '/detections/roi', '/tf_static'}


def test_refuses_to_overwrite_unless_forced(tmp_path, capsys):
    out = tmp_path / 'bag'
    out.mkdir()
    (out / 'keep.txt').write_text('mine')
    assert run(out, seconds=2) == 2
    assert 'not empty (--force replaces it)' in capsys.readouterr().err
    assert [p.name for p in out.iterdir()] == ['keep.txt']
    assert run(out, '--force', seconds=2) == 0
    assert sorted(p.name for p in out.iterdir()) == ['bag.mcap', 'metadata.yaml']
    assert sorted(p.name for p in tmp_path.iterdir()) == ['bag']      # no staging left
    empty = tmp_path / 'empty'
    empty.mkdir()
    assert run(empty, seconds=2) == 0


@pytest.mark.parametrize('extra, message', [
    (('--focal-px', 500, '--hfov-deg', 60), 'not both'),
    (('--miss-rate', 1.5), 'miss_rate must be in [0, 1)'),
    (('--range', 4, 2), 'range_m needs 0.3 <= min < max'),
    (('--storage', 'sqlite3', '--compression', 'storage'), "needs storage 'mcap'"),
])
def test_bad_options_exit_2_and_write_nothing(tmp_path, capsys, extra, message):
    assert run(tmp_path / 'bag', *extra, seconds=2) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / 'bag').exists()


def test_write_bag_reports_progress_to_the_bar_factory_it_is_given(tmp_path):
    bars = []

    class Bar:
        def __init__(self, **kw):
            self.kw, self.n, self.closed = kw, 0, False
            bars.append(self)

        def update(self, n):
            self.n += n

        def close(self):
            self.closed = True

    counts = write_bag(simulate(SimConfig(seconds=2)), tmp_path / 'bag', progress=Bar)
    assert len(bars) == 1 and bars[0].closed
    assert bars[0].n == bars[0].kw['total'] == sum(counts.values())


def test_bad_scene_settings_are_settings_errors_not_input_errors():
    with pytest.raises(SettingsError, match='miss.rate') as info:
        SimConfig(miss_rate=1.5).validate()
    assert not isinstance(info.value, InputError)


def test_ugv_range_misses_and_out_of_view_over_a_long_session():
    sim = simulate(SimConfig(seconds=150, seed=1))
    detected = np.isfinite(sim.ugv_box[:, 0])
    assert 0.7 < detected.mean() < 0.99
    assert (sim.visible_fraction == 0).any()                 # the UGV leaves the view
    assert ((sim.visible_fraction >= 0.99) & ~detected).any()  # and is sometimes just missed
    dist = np.linalg.norm(sim.ugv_truth[0][:, :2] - sim.uav_truth[0][:, :2], axis=1)
    assert 0.6 < dist.min() and dist.max() < 7.5
    b = sim.truth_bearing_deg[detected]
    assert b.min() < -20 and b.max() > 20
    speed = np.linalg.norm(np.diff(sim.ugv_truth[0][:, :2], axis=0), axis=1) * 100
    assert speed.max() < 1.0 and np.abs(np.diff(speed)).max() < 0.02   # smooth, bounded


def test_reader_extracts_the_simulated_labels(default_bag):
    from fuzzy_yaw_ros.data.recording import extract_samples

    root, _, _ = default_bag
    samples, summary = extract_samples([root / 'bag'], progress=False)
    with open(root / 'truth.csv', newline='') as handle:
        rows = list(csv.DictReader(handle))
    assert len(samples) == len(rows) == summary.used
    truth = np.array([float(r['yaw_deg']) for r in rows])
    assert np.allclose(samples.boxes, [[float(r[k]) for k in ('x1', 'y1', 'x2', 'y2')]
                                       for r in rows])
    assert np.abs(samples.yaw_deg - truth).max() < 0.5
