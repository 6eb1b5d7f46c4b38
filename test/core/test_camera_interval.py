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
The 90 % interval on another camera (core.camera_interval, data.uncertainty, transfer).

Its scale comes from the deployment camera's own description: degrees per pixel at the
box and the box's angular width through that camera's lens.
"""

import json
import math

from fuzzy_yaw_ros.cli import main
from fuzzy_yaw_ros.core import load_model, save_model
from fuzzy_yaw_ros.core.camera import camera_features, CameraModel, pinhole_bearing_one
from fuzzy_yaw_ros.core.camera_interval import (BORDER_FALLBACK, box_scales, box_scales_one,
                                                calibrate_camera_interval, CameraInterval,
                                                conformal_quantile, coverage_floor,
                                                MIN_BORDER, NORM, OLD_NORM, POWER, RHO_PX,
                                                scale)
from fuzzy_yaw_ros.data.cameras import predict_samples, sample_inputs, usable_camera_samples
from fuzzy_yaw_ros.data.recording import extract_samples
from fuzzy_yaw_ros.data.simulator import SimConfig, simulate, write_bag
from fuzzy_yaw_ros.data.uncertainty import interior_scores, sample_half_widths
from fuzzy_yaw_ros.errors import ModelFileError
from fuzzy_yaw_ros.eval.transfer import _fit, report_text, run_transfer
import numpy as np
import pytest

BARREL = CameraModel(800, 600, 400.0, 400.0, 400.0, 300.0, (-0.3, 0.08, 0.0005, -0.0005, 0.0),
                     pitch_deg=30.0, roll_deg=4.0)


def test_box_scales_are_the_cameras_own_bearing_differences():
    """theta: right minus left edge at the centre row; dpp: a pixel about the centre."""
    boxes = np.array([[100.0, 80.0, 180.0, 160.0], [600.0, 400.0, 790.0, 590.0],
                      [390.0, 290.0, 410.0, 320.0]])
    theta, dpp = box_scales(boxes, BARREL)
    for (x1, y1, x2, y2), t, d in zip(boxes, theta, dpp):
        u, v = (x1 + x2) / 2, (y1 + y2) / 2
        assert t == pytest.approx(pinhole_bearing_one(x2, v, BARREL)
                                  - pinhole_bearing_one(x1, v, BARREL), abs=1e-9)
        assert d == pytest.approx(pinhole_bearing_one(u + 0.5, v, BARREL)
                                  - pinhole_bearing_one(u - 0.5, v, BARREL), abs=1e-9)
    assert np.ptp(dpp) > 0.02                  # the lens and the levelling vary it per box


@pytest.mark.parametrize('camera', [
    BARREL, BARREL.with_mount(30.0),
    CameraModel(640, 480, 300.0, 300.0, 320.0, 240.0, (0.05, -0.01, 0.002, 0.0),
                'equidistant', pitch_deg=20.0, roll_deg=-3.0),
    CameraModel(1280, 800, 560.0, 560.0, 640.0, 400.0,
                (-0.3, 0.1, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0), 'rational_polynomial', 25.0),
    CameraModel(320, 240, 440.0, 440.0, 160.0, 120.0, pitch_deg=10.0, roll_deg=2.0)])
def test_one_box_scales_and_half_width_are_the_batched_ones(camera):
    """The node's one-box path (box_scales_one, half_width_one) = the offline arrays."""
    rng = np.random.default_rng(3)
    w, h = camera.width, camera.height
    x1, y1 = rng.uniform(0, 0.8 * w, 40), rng.uniform(0.3 * h, 0.8 * h, 40)
    boxes = np.column_stack([x1, y1, x1 + rng.uniform(8, 0.2 * w, 40),
                             y1 + rng.uniform(8, 0.2 * h, 40)])
    boxes[:4, 0] = 0.0                          # at the image's edge: the border quantile
    theta, dpp = box_scales(boxes, camera)
    border = camera_features(boxes, camera)[:, 4] > 0
    assert border.sum() >= 4 and (~border).sum() > 20
    for ci in (CameraInterval(2.1, 0.4, 500, 40), CameraInterval(2.1, 0.4, 500, 40, OLD_NORM)):
        hw = ci.half_width(theta, dpp, border)
        for k, box in enumerate(boxes.tolist()):
            one = box_scales_one(*box, camera)
            assert one == pytest.approx((theta[k], dpp[k]), rel=1e-12, abs=1e-15)
            assert ci.half_width_one(*box, camera) == pytest.approx(hw[k], rel=1e-12)


def test_the_scale_is_nearly_the_larger_of_its_two_terms():
    # theta 9 deg: the shape term deg(rad(9)^1.4) = 4.28 deg; the noise term 23 px x dpp.
    theta = 9.0
    shape = math.degrees(math.radians(theta) ** POWER)
    for dpp, expect in ((shape / RHO_PX, 2 ** (1 / 6) * shape),          # equal: 1.12x, not 1.41x
                        (3 * shape / RHO_PX, 3 * shape * (1 + 3 ** -6) ** (1 / 6))):
        assert scale(theta, dpp) == pytest.approx(expect, rel=1e-12)
        assert scale(theta, dpp, OLD_NORM) == pytest.approx(math.hypot(shape, RHO_PX * dpp))
    assert NORM == 6.0 and CameraInterval(1.0, 0.5, 10).to_dict()['norm'] == NORM


def test_the_quantile_is_split_conformal_and_the_border_has_its_own():
    assert conformal_quantile(np.arange(1.0, 100.0)) == 90.0     # ceil(100 x 0.9) = 90th
    rng = np.random.default_rng(0)
    n = 400
    theta, dpp = rng.uniform(3, 20, n), rng.uniform(0.05, 0.3, n)
    border = np.arange(n) < MIN_BORDER
    err = rng.normal(size=n) * np.where(border, 0.2 * theta, scale(theta, dpp))
    ci = calibrate_camera_interval(err, theta, dpp, border)
    inner = np.abs(err[~border]) / scale(theta[~border], dpp[~border])
    assert ci.quantile_ == conformal_quantile(inner)
    assert ci.border_quantile_ == conformal_quantile(np.abs(err[border]) / theta[border])
    assert (ci.n_calibration_, ci.n_border_) == (n, MIN_BORDER)
    hw = ci.half_width(theta, dpp, border)
    assert np.mean(np.abs(err) <= hw) >= 0.9
    few = np.arange(n) < MIN_BORDER - 1       # too few border boxes: the fallback
    assert calibrate_camera_interval(err, theta, dpp, few).border_quantile_ == BORDER_FALLBACK
    kept = calibrate_camera_interval(err, theta, dpp, few, fallback=CameraInterval(1, 0.3, 9, 40))
    assert (kept.border_quantile_, kept.n_border_) == (0.3, 40)
    with pytest.raises(ValueError, match='at least 10 boxes inside'):
        calibrate_camera_interval(err[:5], theta[:5], dpp[:5], border[:5])


def test_the_coverage_floor_is_what_the_sessions_own_sampling_leaves():
    """
    An exact common scale still misses the band when each session's scale wanders.

    Independent rows: each session's 90 % scale has the textbook spread
    (sqrt(p (1 - p) / n) / f(q), half-normal scores), and an exact scale puts all
    20 pairs in 0.87-0.93; the same sessions whose scale wanders block by block
    (150-row blocks, as a target's path makes it): a larger spread, fewer pairs.
    """
    rng = np.random.default_rng(5)
    n = 6000
    iid = [np.abs(rng.normal(size=n)) for _ in range(5)]
    iid[2] = iid[2] * 1.2                            # one camera's own scale 1.2x the rest
    f = coverage_floor(iid)
    assert f['pairs'] == 20 and f['exact_scale_pairs_in_band_median'] == 20
    q, density = 1.6449, 2 * math.exp(-1.6449 ** 2 / 2) / math.sqrt(2 * math.pi)
    textbook = math.sqrt(0.9 * 0.1 / n) / density / q
    assert np.median(f['own_scale_sd']) == pytest.approx(textbook, rel=0.25)
    assert f['own_scale_over_median'][2] == pytest.approx(1.2, rel=0.05)
    assert f['own_scale_spread'] == pytest.approx(1.2, rel=0.06)
    wander = [v * np.repeat(rng.lognormal(0.0, 0.5, n // 150), 150) for v in iid]
    g = coverage_floor(wander)
    assert min(g['own_scale_sd']) > 3 * max(f['own_scale_sd'])
    assert g['exact_scale_pairs_in_band_median'] < 18
    assert g['exact_scale_all_in_band_share'] < f['exact_scale_all_in_band_share']
    assert coverage_floor(wander) == g                 # seeded


def _session(tmp_path, name, cfg):
    bag = tmp_path / name
    write_bag(simulate(cfg), bag, tf_static='/tf_static')
    samples = extract_samples([bag], progress=False)[0]
    samples.bag = bag
    return name, samples


# The cuboid target bearing takes more off this fisheye's error than the interval's shape
# term (its constants chosen with the flat cross) expects: 0.98 here, 0.93 in the bench's
# VGA -> fisheye pair (docs/camera.md, the interval on another camera).
COVERED_AT_MOST = 0.99


@pytest.fixture(scope='module')
def two_cameras(tmp_path_factory):
    """Simulate a 60 deg VGA pinhole and a 150 deg fisheye on another platform (25 s)."""
    tmp = tmp_path_factory.mktemp('camera_interval')
    fisheye = SimConfig(seconds=25, seed=7, image_size=(640, 480),
                        focal_px=320.0 / math.radians(75.0), distortion_model='equidistant',
                        distortion=(0.02, -0.01, 0.003, 0.0), camera_pitch_deg=35.0,
                        camera_offset_m=(0.2, 0.0, -0.05), ugv_size=(0.63, 0.49, 0.35),
                        uav_position=(0.0, 0.0, 1.8), attitude_jitter_deg=2.0,
                        range_m=(1.2, 5.0))
    return [_session(tmp, 'vga', SimConfig(seconds=25, seed=6)),
            _session(tmp, 'fisheye', fisheye)]


def test_on_another_camera_the_interval_takes_that_cameras_scale(two_cameras):
    """
    VGA -> fisheye (0.10 vs 0.25 deg per pixel): at least 85 % covered, not 47 %.

    The training camera's own interval covers far fewer than 90 %; the one scaled by
    the fisheye's description about 90 %. Recalibrated on 100 labelled fisheye frames:
    reported apart, also about 90 %.
    """
    res = run_transfer(two_cameras, models=('camera', 'pinhole'))
    cover = res['interval_coverage_90']['camera']
    assert 0.85 <= cover[0][1] <= COVERED_AT_MOST, cover
    recal = res['recalibrated_interval_90']
    assert recal['frames'] == 100 and recal['camera'][0][0] is None
    assert 0.85 <= recal['camera'][0][1][0] <= 0.95
    s = res['summary']['camera']
    assert s['recalibrated_coverage_off_diagonal_min'] == min(
        recal['camera'][0][1][0], recal['camera'][1][0][0])
    assert 'labelled frames of the test camera' in report_text(res)
    floor = res['interval_sampling_floor']           # each session's own scale, sampled
    own = [conformal_quantile(interior_scores(m, s, sample_inputs(m, s)))
           for m, s in ((_fit('camera', s), s) for _, s in two_cameras)]
    assert floor['pairs'] == 2 and floor['own_scale_spread'] == pytest.approx(
        max(own) / min(own))
    assert 'exact common scale' in report_text(res)

    model = _fit('camera', two_cameras[0][1])
    test, inputs, _ = usable_camera_samples(two_cameras[1][1])
    err = np.abs(predict_samples(model, test, inputs)[0] - test.yaw_deg)
    new = sample_half_widths(model, test, inputs)
    assert np.mean(err <= new) == pytest.approx(cover[0][1])
    model.camera_interval_ = None                 # as before: its own interval everywhere
    old = sample_half_widths(model, test, inputs)
    assert np.mean(err <= old) < 0.80
    own = sample_inputs(model, two_cameras[0][1])  # on its own camera: its own interval
    assert np.array_equal(sample_half_widths(model, two_cameras[0][1], own),
                          model.interval_.half_width(own[:, [0, 2, 3]]))


def test_the_model_file_keeps_the_other_cameras_interval(two_cameras, tmp_path):
    model = _fit('camera', two_cameras[0][1])
    path = tmp_path / 'm.json'
    save_model(model, path)
    back = load_model(path)
    assert vars(back.camera_interval_) == vars(model.camera_interval_)
    data = json.loads(path.read_text())
    rec = data['camera_sugeno']['other_cameras_interval']
    rec['quantile'] = -1.0
    path.write_text(json.dumps(data))
    with pytest.raises(ModelFileError, match="other_cameras_interval'.*positive quantiles"):
        load_model(path)
    rec['quantile'], rec['norm'] = 1.0, 3.0
    path.write_text(json.dumps(data))
    with pytest.raises(ModelFileError, match=r'norm.*expected 6 \(or 2, an older file\)'):
        load_model(path)
    del rec['norm']            # an older file's interval: its terms in quadrature, as fitted
    path.write_text(json.dumps(data))
    old = load_model(path).camera_interval_
    assert old.norm_ == OLD_NORM and old.to_dict()['norm'] == OLD_NORM
    assert old.half_width(np.array([9.0]), np.array([0.2]), np.array([False]))[0] == \
        pytest.approx(math.hypot(23 * 0.2, math.degrees(math.radians(9.0) ** 1.4)))
    rec['rho_px'] = 5.0
    path.write_text(json.dumps(data))
    with pytest.raises(ModelFileError, match='rho_px.*expected 23'):
        load_model(path)
    del data['camera_sugeno']['other_cameras_interval']
    path.write_text(json.dumps(data))
    assert load_model(path).camera_interval_ is None   # older files: no such interval


def test_fit_writes_it_and_evaluate_uses_it_on_another_camera(two_cameras, tmp_path):
    """Fit on the VGA recording, evaluate --json on the fisheye one: at least 85 %, not 47 %."""
    (_, vga), (_, fisheye) = two_cameras
    model = tmp_path / 'vga.json'
    assert main(['fit', str(vga.bag), '--model', 'sugeno', '--features', 'camera',
                 '--out', str(model)]) == 0
    assert load_model(model).camera_interval_ is not None
    assert main(['evaluate', str(fisheye.bag), '--model', str(model),
                 '--json', str(tmp_path / 'e.json')]) == 0
    metrics = json.loads((tmp_path / 'e.json').read_text())
    assert 0.85 <= metrics['interval_coverage_90'] <= COVERED_AT_MOST, \
        metrics['interval_coverage_90']
