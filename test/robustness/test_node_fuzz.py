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
A live fuzz of yaw_node.

Over 11,000 random Detection2DArray, RegionOfInterest and CameraInfo messages (NaN, inf, huge,
negative, zero-size, unknown classes, scores outside [0, 1], stamps out of order, jumping back or
garbage) published at four nodes on one executor.

The nodes must stay up, publish only finite values inside the clamp, and account
for every message: messages_in = sent = accepted + the no_output counters. Two
nodes are also checked message by message against an oracle written from the
documented rules with the batch feature path (core.features.box_features), so
a frame that was answered, refused or miscounted is caught individually.
"""

import math
import os
import time

from fuzzy_yaw_ros import live
from fuzzy_yaw_ros.core import box_features, load_model, model_inputs
from fuzzy_yaw_ros.core.features import OUTSIDE_TOLERANCE, valid_image_size
from fuzzy_yaw_ros.core.selection import select_target
from fuzzy_yaw_ros.errors import InputError
from fuzzy_yaw_ros.live.candidates import clip_box
from fuzzy_yaw_ros.ros import yaw_node as yn
import numpy as np
import pytest
from rclpy.parameter import Parameter
from ros_fixtures import diag_values, reliable_qos

N_DETECTION_ARRAYS = 7000
N_ROIS = 3500
BLOCK = 500                 # detection messages between two CameraInfo messages
BATCH = 100                 # published before waiting for the nodes to catch up
MAX_ABS_YAW_DEG = 60.0
MIN_SCORE = 0.3
JUMP_S = 1.0
SPECIAL_FLOATS = [math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -0.0, 0.0, -1.0,
                  1e-9, 3e4]
SPECIAL_UINTS = [0, 1, 2**31, 2**32 - 1]
CLASSES = ['ugv', 'ugv', 'ugv', 'person', '', 'UGV', 'ugv ', 'ü' * 40, 'x' * 2000]
IMAGE_SIZES = [(640, 480), (1280, 960), (0, 480), (640, 0), (1, 1), (16, 16),
               (2**32 - 1, 2**32 - 1), (320, 240)]


class Fuzzer:
    """Random messages plus what an independent reading of the rules expects of them."""

    def __init__(self, seed):
        self.rng = np.random.default_rng(seed)
        self.t_ns = time.time_ns()

    def real(self, lo, hi):
        if self.rng.random() < 0.15:
            return float(self.rng.choice(SPECIAL_FLOATS))
        return float(self.rng.uniform(lo, hi))

    def uint(self, hi):
        if self.rng.random() < 0.1:
            return int(self.rng.choice(SPECIAL_UINTS))
        return int(self.rng.integers(0, hi))

    def stamp(self):
        """Mostly 30 Hz forward; sometimes unset, a little back, far back or garbage."""
        u = self.rng.random()
        if u < 0.03:
            return 0, 0
        if u < 0.06:
            return divmod(self.t_ns - int(self.rng.uniform(0.01, 0.9) * 1e9), 10**9)
        if u < 0.07:
            self.t_ns -= int(self.rng.uniform(2.0, 5000.0) * 1e9)
        elif u < 0.075:
            return (int(self.rng.integers(-2**31, 2**31)), int(self.rng.integers(0, 2**32)))
        self.t_ns += 33_000_000
        return divmod(self.t_ns, 10**9)

    def detection_array(self, msg_types):
        Detection2DArray, Detection2D, ObjectHypothesisWithPose = msg_types
        msg = Detection2DArray()
        msg.header.stamp.sec, msg.header.stamp.nanosec = self.stamp()
        candidates = []
        for _ in range(int(self.rng.choice([0, 1, 1, 1, 2, 2, 3, 6]))):
            det = Detection2D()
            det.bbox.center.position.x = self.real(-50, 1300)
            det.bbox.center.position.y = self.real(-50, 1000)
            det.bbox.size_x = self.real(-5, 400)
            det.bbox.size_y = self.real(-5, 400)
            for _ in range(int(self.rng.choice([0, 1, 1, 1, 2]))):
                hyp = ObjectHypothesisWithPose()
                hyp.hypothesis.class_id = str(self.rng.choice(CLASSES))
                hyp.hypothesis.score = self.real(0.0, 1.0)
                det.results.append(hyp)
            msg.detections.append(det)
            b = det.bbox
            box = (b.center.position.x - b.size_x / 2.0, b.center.position.y - b.size_y / 2.0,
                   b.center.position.x + b.size_x / 2.0, b.center.position.y + b.size_y / 2.0)
            candidates += ([(r.hypothesis.class_id, r.hypothesis.score, box) for r in det.results]
                           or [('', 0.0, box)])
        stamp_ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        return msg, candidates, stamp_ns

    def camera_info(self):
        """Any CameraInfo: sizes from 0 to 2**32 - 1, NaN in the matrices, odd strings."""
        from sensor_msgs.msg import CameraInfo
        msg = CameraInfo(width=self.uint(2000), height=self.uint(2000),
                         distortion_model=str(self.rng.choice(['plumb_bob', '', 'ü' * 300])),
                         binning_x=self.uint(8), binning_y=self.uint(8))
        msg.header.stamp.sec, msg.header.stamp.nanosec = self.stamp()
        msg.d = [self.real(-1, 1) for _ in range(int(self.rng.integers(0, 9)))]
        msg.k = [self.real(-1e3, 1e3) for _ in range(9)]
        msg.p = [self.real(-1e3, 1e3) for _ in range(12)]
        return msg

    def roi(self):
        from sensor_msgs.msg import RegionOfInterest
        msg = RegionOfInterest(x_offset=self.uint(1300), y_offset=self.uint(1000),
                               width=self.uint(500), height=self.uint(500),
                               do_rectify=bool(self.rng.random() < 0.5))
        x1, y1 = float(msg.x_offset), float(msg.y_offset)
        return msg, [('ugv', 1.0, (x1, y1, x1 + msg.width, y1 + msg.height))]


def expected_outcome(model, candidates, size, target_class):
    """('yaw', model degrees) or ('no_output', reason), plus per-box rejection reasons."""
    valid, rejected = [], []
    w, h = size
    tol_x, tol_y = OUTSIDE_TOLERANCE * w, OUTSIDE_TOLERANCE * h
    for cand in candidates:
        x1, y1, x2, y2 = cand[2]
        if (x1 < -tol_x or y1 < -tol_y or x2 > w + tol_x or y2 > h + tol_y) \
                and clip_box(cand[2], w, h) is not None:      # partly outside: clipped
            cand = (cand[0], cand[1], clip_box(cand[2], w, h))
        try:
            feats = box_features(np.array([cand[2]], float), *size)[0]
        except InputError as err:
            rejected.append(err.reason)
            continue
        valid.append((cand, feats))
    if candidates and not valid:
        return ('no_output', live.ALL_BOXES_INVALID), rejected
    index, reason = select_target([c for c, _ in valid], target_class, MIN_SCORE)
    if index is None:
        return ('no_output', reason), rejected
    f = valid[index][1]
    theta = float(model.predict(model_inputs(f).reshape(1, 3))[0])
    if not math.isfinite(theta):
        return ('no_output', live.NON_FINITE_OUTPUT), rejected
    return ('yaw', float(np.clip(theta, -MAX_ABS_YAW_DEG, MAX_ABS_YAW_DEG))), rejected


class Expected:
    """Running expectation for one node: outputs in order and its counters."""

    def __init__(self):
        self.yaws = []
        self.no_output = {}
        self.rejected = {}
        self.newest = None

    def stale(self, stamp_ns):
        """Return the documented stamp rule, in the test's own words."""
        if stamp_ns == 0:
            return False
        if self.newest is not None and stamp_ns < self.newest \
                and (self.newest - stamp_ns) * 1e-9 <= JUMP_S:
            return True
        self.newest = stamp_ns
        return False

    def add(self, outcome, rejected):
        for r in rejected:
            self.rejected[r] = self.rejected.get(r, 0) + 1
        kind, value = outcome
        if kind == 'yaw':
            self.yaws.append(-math.radians(value))
        else:
            self.no_output[value] = self.no_output.get(value, 0) + 1


def start(ros, name, model_path, detection_type, remaps=(), **params):
    overrides = [Parameter('model_path', value=str(model_path)),
                 Parameter('detection_type', value=detection_type),
                 Parameter('input_qos', value='reliable'),
                 Parameter('max_abs_yaw_deg', value=MAX_ABS_YAW_DEG),
                 Parameter('min_score', value=MIN_SCORE)]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(yn.YawNode(name, context=ros.context, parameter_overrides=overrides,
                              cli_args=['--ros-args', '-r', f'yaw_correction:={name}/yaw']
                              + [a for remap in remaps for a in ('-r', remap)]))


def test_live_fuzz_of_the_node(ros, model_files, vision_msgs_install):
    from sensor_msgs.msg import CameraInfo, RegionOfInterest
    from std_msgs.msg import Float64
    from vision_msgs.msg import Detection2D, Detection2DArray, ObjectHypothesisWithPose
    seed = int(os.environ.get('FUZZ_SEED', np.random.SeedSequence().entropy % 2**32))
    where = f'(FUZZ_SEED={seed})'
    fuzz = Fuzzer(seed)
    model = load_model(model_files['sugeno'])
    exact_det = start(ros, 'fuzz_det', model_files['sugeno'], 'detection2d_array')
    stateful_det = start(ros, 'fuzz_det_filters', model_files['mamdani'], 'detection2d_array',
                         selection='nearest_previous', smoothing='ema', ema_alpha=0.3,
                         max_yaw_rate_deg_s=200.0, lost_target_behavior='zero',
                         target_timeout=0.05, target_class_id='')
    exact_roi = start(ros, 'fuzz_roi', model_files['sugeno'], 'roi')
    # Its own CameraInfo stream: random ones, many, interleaved with the boxes.
    cam_roi = start(ros, 'fuzz_cam', model_files['sugeno'], 'roi',
                    remaps=['camera/camera_info:=fuzz_cam/camera_info'])
    nodes = (exact_det, stateful_det, exact_roi, cam_roi)

    peer = ros.node('fuzzer')
    qos = reliable_qos(1000)
    det_pub = peer.create_publisher(Detection2DArray, 'detections', qos)
    roi_pub = peer.create_publisher(RegionOfInterest, 'detections/roi', qos)
    info_pub = peer.create_publisher(CameraInfo, 'camera/camera_info', qos)
    random_info_pub = peer.create_publisher(CameraInfo, 'fuzz_cam/camera_info', qos)
    got = {node.get_name(): [] for node in nodes}
    for node in nodes:
        name = node.get_name()
        peer.create_subscription(Float64, f'{name}/yaw', lambda m, n=name: got[n].append(m.data),
                                 qos)
    assert ros.spin_until(lambda: det_pub.get_subscription_count() == 2
                          and roi_pub.get_subscription_count() == 2
                          and info_pub.get_subscription_count() == 3
                          and random_info_pub.get_subscription_count() == 1)

    expected = {'fuzz_det': Expected(), 'fuzz_roi': Expected()}
    size, n_info, n_info_bad, sent_det, sent_roi = None, 0, 0, 0, 0
    n_random_info = n_random_info_bad = 0
    msg_types = (Detection2DArray, Detection2D, ObjectHypothesisWithPose)
    for block in range(0, N_DETECTION_ARRAYS, BLOCK):
        w, h = IMAGE_SIZES[0] if block == 0 else IMAGE_SIZES[fuzz.rng.integers(len(IMAGE_SIZES))]
        info_pub.publish(CameraInfo(width=w, height=h))
        n_info += 1
        n_info_bad += not valid_image_size(w, h)
        size = (w, h) if valid_image_size(w, h) else size
        assert ros.spin_until(lambda: all(node.pipeline.counters.camera_info_in == n_info
                                          for node in nodes if node is not cam_roi)), where
        for start_i in range(0, BLOCK, BATCH):
            for _ in range(BATCH):
                msg, cands, stamp_ns = fuzz.detection_array(msg_types)
                det_pub.publish(msg)
                sent_det += 1
                e = expected['fuzz_det']
                if e.stale(stamp_ns):
                    e.add(('no_output', live.OUT_OF_ORDER), [])
                else:
                    e.add(*expected_outcome(model, cands, size, 'ugv'))
                if fuzz.rng.random() < N_ROIS / N_DETECTION_ARRAYS:
                    roi, cands = fuzz.roi()
                    roi_pub.publish(roi)
                    sent_roi += 1
                    expected['fuzz_roi'].add(*expected_outcome(model, cands, size, 'ugv'))
                if fuzz.rng.random() < 0.1:
                    info = fuzz.camera_info()
                    random_info_pub.publish(info)
                    n_random_info += 1
                    n_random_info_bad += not valid_image_size(info.width, info.height)

            def received():
                return ([n.pipeline.counters.messages_in for n in nodes]
                        == [sent_det, sent_det, sent_roi, sent_roi]
                        and cam_roi.pipeline.counters.camera_info_in == n_random_info)
            assert ros.spin_until(received, timeout=30.0), where
    assert ros.spin_until(lambda: all(len(got[n.get_name()]) == n.pipeline.counters.published
                                      for n in nodes),
                          timeout=10.0), where
    ros.spin_for_idle(0.3)

    total = sent_det + sent_roi + n_info + n_random_info
    assert sent_det == N_DETECTION_ARRAYS and sent_roi > 3000 and n_random_info > 500, where
    assert total > 11_000, where
    for node in nodes:
        name, d = node.get_name(), diag_values(node)
        values = got[name]
        assert all(math.isfinite(v) and abs(v) <= math.radians(MAX_ABS_YAW_DEG) + 1e-12
                   for v in values), (name, where)
        assert len(values) == int(d['published']), (name, where)
        no_output = {k.split('.', 1)[1]: int(v) for k, v in d.items()
                     if k.startswith('no_output.')}
        sent = sent_roi if node.get_parameter('detection_type').value == 'roi' else sent_det
        assert int(d['messages_in']) == sent == int(d['accepted']) + sum(no_output.values()), \
            (name, d, where)
        infos = (n_random_info, n_random_info_bad) if node is cam_roi else (n_info, n_info_bad)
        assert (int(d['camera_info_in']), int(d['camera_info_rejected'])) == infos, (name, where)
        if name in expected:
            e = expected[name]
            assert values == pytest.approx(e.yaws, abs=1e-9), (name, where)
            assert no_output == e.no_output, (name, where)
            rejected = {k.split('.', 1)[1]: int(v) for k, v in d.items()
                        if k.startswith('rejected_box.')}
            assert rejected == e.rejected, (name, where)
    # Every outcome the rules define occurred, so none of them went untested.
    assert set(expected['fuzz_det'].no_output) >= {
        'no_detections', 'wrong_class', 'low_score', live.ALL_BOXES_INVALID,
        live.OUT_OF_ORDER}, where
    assert set(expected['fuzz_det'].rejected) == {'non_finite', 'degenerate', 'outside_image'}
    assert int(diag_values(exact_det)['stamp_jumps']) > 0, where
