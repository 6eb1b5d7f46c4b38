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
The platform in the camera features: airframe attitude, lever arm and height.

The geometry is checked against the simulator's noise-free truth: with 5 deg of attitude
wander and a 0.25 m lever arm the attitude-aware bearing stays on the label, the pitch-only
one does not. CSVs carry the six platform columns; older CSVs still read.
"""

from fuzzy_yaw_ros.core.airframe import PLATFORM_COLUMNS, unknown_platform
from fuzzy_yaw_ros.core.camera import camera_features
from fuzzy_yaw_ros.data.csv_io import read_samples_csv, write_samples_csv
from fuzzy_yaw_ros.data.simulator import SimConfig, simulate
import numpy as np
import pytest


def _truth_platform(sim):
    """Per detected frame: boxes, labels and the noise-free platform at the capture time."""
    pos, ypr = sim.uav_truth
    t = sim.frame_t
    seen = np.isfinite(sim.ugv_box[:, 0])
    whole = seen & (sim.visible_fraction >= 0.999)
    platform = np.column_stack([np.degrees(np.interp(t, sim.pose_t, ypr[:, 2])),
                                np.degrees(np.interp(t, sim.pose_t, ypr[:, 1])),
                                np.tile(sim.config.camera_offset_m, (len(t), 1)),
                                np.interp(t, sim.pose_t, pos[:, 2])])
    return sim.ugv_box[whole], sim.truth_bearing_deg[whole], platform[whole]


def test_attitude_and_lever_arm_put_the_bearing_back_on_the_label():
    cfg = SimConfig(seconds=30, seed=3, attitude_jitter_deg=5.0, camera_offset_m=(0.25, 0, -0.05),
                    pixel_noise_px=0.0, range_m=(1.0, 4.0))
    boxes, label, platform = _truth_platform(simulate(cfg))
    cam = cfg.camera
    level_only = np.abs(camera_features(boxes, cam)[:, 0] - label)
    aware = np.abs(camera_features(boxes, cam, platform)[:, 0] - label)
    assert np.mean(level_only) > 1.0            # 5 deg of wander: degrees off
    assert np.mean(aware) < 0.35 < np.mean(level_only) / 3
    # Without a lever arm the attitude alone (no offset, no height known) does it.
    cfg = SimConfig(seconds=30, seed=4, attitude_jitter_deg=5.0, camera_offset_m=(0, 0, 0),
                    pixel_noise_px=0.0, range_m=(1.0, 4.0))
    boxes, label, platform = _truth_platform(simulate(cfg))
    platform[:, 2:] = np.nan
    level_only = np.abs(camera_features(boxes, cam)[:, 0] - label)
    aware = np.abs(camera_features(boxes, cam, platform)[:, 0] - label)
    assert np.mean(aware) < 0.35 < np.mean(level_only) / 3


def test_an_unknown_platform_is_exactly_the_pitch_only_levelling():
    cfg = SimConfig(seconds=5, seed=1)
    boxes, _, _ = _truth_platform(simulate(cfg))
    cam = cfg.camera
    assert np.allclose(camera_features(boxes, cam, unknown_platform(len(boxes))),
                       camera_features(boxes, cam), atol=1e-12, rtol=0)


def test_platform_columns_round_trip_and_older_csvs_read(tmp_path):
    path = tmp_path / 'a.csv'
    path.write_text('x1,y1,x2,y2,image_width,image_height,yaw_deg,uav_roll_deg,uav_pitch_deg,'
                    'camera_x_m,camera_y_m,camera_z_m,uav_z_m\n'
                    '300,200,340,230,640,480,1.0,2.5,-1.5,0.08,0,-0.04,1.35\n'
                    '300,200,340,230,640,480,1.0,,,,,,\n')
    s = read_samples_csv(path)
    assert s.platform[0].tolist() == [2.5, -1.5, 0.08, 0.0, -0.04, 1.35]
    assert np.isnan(s.platform[1]).all()
    write_samples_csv(tmp_path / 'b.csv', s)
    again = read_samples_csv(tmp_path / 'b.csv')
    assert np.array_equal(again.platform, s.platform, equal_nan=True)
    assert (tmp_path / 'b.csv').read_text().split('\n')[0].endswith(','.join(PLATFORM_COLUMNS))
    old = tmp_path / 'old.csv'
    old.write_text('x1,y1,x2,y2,image_width,image_height,yaw_deg\n300,200,340,230,640,480,1\n')
    assert read_samples_csv(old).platform is None
    assert read_samples_csv(old).subset([0]).platform is None


@pytest.mark.parametrize('column', PLATFORM_COLUMNS)
def test_a_bad_platform_value_names_line_and_column(tmp_path, column):
    path = tmp_path / 'a.csv'
    path.write_text(f'x1,y1,x2,y2,image_width,image_height,yaw_deg,{column}\n'
                    '300,200,340,230,640,480,1.0,abc\n')
    with pytest.raises(Exception, match=f'line 2, column {column}: not a number'):
        read_samples_csv(path)


def test_fit_records_the_training_platform_in_the_model_file(tmp_path):
    import json

    from fuzzy_yaw_ros.cli import main
    from fuzzy_yaw_ros.data.cameras import camera_row_fields
    from fuzzy_yaw_ros.data.csv_io import write_rows_csv

    cfg = SimConfig(seconds=20, seed=5, attitude_jitter_deg=3.0)
    boxes, label, platform = _truth_platform(simulate(cfg))
    cam = camera_row_fields(cfg.camera)
    rows = [dict(cam, **{k: repr(float(v)) for k, v in zip(('x1', 'y1', 'x2', 'y2'), b)},
                 **{k: repr(float(v)) for k, v in zip(PLATFORM_COLUMNS, p)},
                 image_width='640', image_height='480', yaw_deg=repr(float(y)))
            for b, y, p in zip(boxes, label, platform)]
    write_rows_csv(tmp_path / 's.csv', ['x1', 'y1', 'x2', 'y2', 'image_width', 'image_height',
                                        'yaw_deg', *cam, *PLATFORM_COLUMNS], rows)
    out = tmp_path / 'm.json'
    assert main(['fit', '--csv', str(tmp_path / 's.csv'), '--model', 'sugeno', '--features',
                 'camera', '--out', str(out)]) == 0
    rec, = json.loads(out.read_text())['provenance']['platforms']
    assert rec['n_samples'] == rec['with_attitude'] == len(rows)
    assert rec['camera_offset_m'] == [0.08, 0.0, -0.04]
    assert 1.0 < rec['roll_std_deg'] < 5.0 and 1.2 < rec['uav_z_m'][1] < 1.5
    assert json.loads(out.read_text())['camera_sugeno']['platform_geometry'] is True


def test_with_the_platform_known_another_camera_gets_the_geometry_alone(tmp_path):
    """
    Fitted with attitude, lever arm and height, the residual is that camera's.

    It is not used on another (it predicts the target bearing there), and on its own as
    before. Without the platform the residual carries the lever arm, which the platform's
    other cameras share: used on every camera (as model files without the record were).
    """
    from fuzzy_yaw_ros.core import load_model, save_model
    from fuzzy_yaw_ros.core.camera import AT_BORDER, TARGET_BEARING
    from fuzzy_yaw_ros.core.camera_sugeno import CameraSugenoYaw
    from fuzzy_yaw_ros.errors import ModelFileError
    cfg = SimConfig(seconds=20, seed=5, attitude_jitter_deg=3.0)
    boxes, label, platform = _truth_platform(simulate(cfg))
    F = camera_features(boxes, cfg.camera, platform)
    model = CameraSugenoYaw().fit(F, label)
    assert not model.platform_geometry_                     # the caller says (cli, transfer)
    own = model.predict(F)
    assert np.abs(model.predict(F, own_camera=False) - own).max() > 1e-3
    model.platform_geometry_ = True
    assert np.array_equal(model.predict(F), own)
    base = np.where(F[:, AT_BORDER] > 0, F[:, 0], F[:, TARGET_BEARING])
    assert np.array_equal(model.predict(F, own_camera=False), base)
    row = F[0]
    assert model.predict_one(*row[[0, 2, 3, 4]], False, row[TARGET_BEARING]) == base[0]
    assert model.predict_one(*row[[0, 2, 3, 4]], True, row[TARGET_BEARING]) == \
        pytest.approx(own[0], abs=1e-12)
    assert model.parts_used(False, own_camera=False) == []
    save_model(model, tmp_path / 'm.json', {})
    assert load_model(tmp_path / 'm.json').platform_geometry_ is True
    model.platform_geometry_ = False
    save_model(model, tmp_path / 'old.json', {})
    text = (tmp_path / 'old.json').read_text()
    assert 'platform_geometry' not in text
    assert not load_model(tmp_path / 'old.json').platform_geometry_
    (tmp_path / 'bad.json').write_text(text.replace('"base":', '"platform_geometry": 1, "base":'))
    with pytest.raises(ModelFileError, match='camera_sugeno.platform_geometry'):
        load_model(tmp_path / 'bad.json')
