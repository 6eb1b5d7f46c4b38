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

"""The live pipeline alone (no rclpy): the node's decisions with injected clocks."""

import subprocess
import sys

from fuzzy_yaw_ros import live
from fuzzy_yaw_ros.core import load_model
import pytest
from ros_fixtures import H, offline_yaw_deg, REPO, W

BOX = (300.0, 180.0, 380.0, 300.0)


class FakeClocks:
    """A node clock and a steady clock that move only when told."""

    def __init__(self):
        self.node_ns = 0
        self.steady_s = 100.0

    def now_ns(self):
        return self.node_ns

    def monotonic(self):
        return self.steady_s


def pipeline(model_path, clocks, **settings):
    from fuzzy_yaw_ros.core import load_model
    return live.LivePipeline(load_model(model_path),
                             live.default_settings(image_width=W, image_height=H, **settings),
                             now_ns=clocks.now_ns, monotonic=clocks.monotonic)


def target(box=BOX, class_id='ugv'):
    return [live.Candidate(class_id, 0.9, box)]


def test_importing_the_pipeline_loads_no_rclpy():
    code = ('import sys, fuzzy_yaw_ros.live; '
            "print([m for m in ('rclpy', 'cv2') if m in sys.modules])")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True, cwd=REPO)
    assert out.stdout.strip() == '[]'


def test_a_frame_gives_the_offline_yaw_in_the_output_convention(model_files):
    clocks = FakeClocks()
    p = pipeline(model_files['sugeno'], clocks, max_abs_yaw_deg=0.0)
    result = p.frame(target(), 5)
    theta = offline_yaw_deg(model_files['sugeno'], BOX)
    assert result.reason is None and result.decision.box == BOX
    assert result.value == pytest.approx(live.to_output(theta), abs=1e-12)
    assert live.from_output(result.value) == pytest.approx(theta, abs=1e-9)
    assert (p.counters.accepted, p.counters.published, p.lost) == (1, 1, False)


def test_target_loss_on_the_steady_clock_then_zero_for_frames_without_target(model_files):
    clocks = FakeClocks()
    p = pipeline(model_files['sugeno'], clocks, lost_target_behavior='zero', target_timeout=0.5)
    assert p.check_lost() is None            # never tracked: nothing to lose
    assert p.frame(target(), 0).reason is None
    clocks.steady_s += 0.4
    assert p.check_lost() is None
    clocks.steady_s += 0.2
    age, value = p.check_lost()
    assert age == pytest.approx(0.6) and value == 0.0 and p.lost
    assert p.check_lost() is None            # lost once, not at every tick
    wrong = p.frame(target(class_id='person'), 0)
    assert (wrong.value, wrong.reason) == (0.0, 'wrong_class')
    p.settings['image_width'] = 0            # no size: says nothing about the target now
    assert p.frame(target(), 0).value is None
    assert p.counters.lost_events == 1 and p.counters.published == 3


def test_rate_limit_of_unstamped_frames_runs_on_the_node_clock(model_files):
    clocks = FakeClocks()
    p = pipeline(model_files['sugeno'], clocks, output_units='deg', output_sign='positive_right',
                 max_yaw_rate_deg_s=2.0, max_abs_yaw_deg=0.0)
    left, right = (100.0, 200.0, 160.0, 260.0), (500.0, 220.0, 560.0, 250.0)
    clocks.node_ns = 10_000_000_000
    a = p.frame(target(left), 0).value
    clocks.node_ns += 250_000_000
    b = p.frame(target(right), 0).value
    assert a == pytest.approx(offline_yaw_deg(model_files['sugeno'], left), abs=1e-9)
    assert b == pytest.approx(a + 0.5, abs=1e-9)


def test_stamp_order_drops_a_late_frame_and_restarts_after_a_jump(model_files):
    clocks = FakeClocks()
    p = pipeline(model_files['sugeno'], clocks, clock_jump_threshold=1.0)
    assert p.frame(target(), 10_000_000_000).reason is None
    late = p.frame(target(), 9_500_000_000)
    assert late.reason == live.OUT_OF_ORDER and late.value is None and not late.stamp_jump
    jump = p.frame(target(), 5_000_000_000)
    assert jump.stamp_jump and jump.reason is None
    assert p.counters.stamp_jumps == 1 and p.counters.no_output[live.OUT_OF_ORDER] == 1


def test_settings_table_refuses_unknown_choices():
    assert live.check_setting('smoothing', 'ema') is None
    assert 'not one of none, ema' in live.check_setting('smoothing', 'kalman')
    with pytest.raises(ValueError, match="setting 'output_units'"):
        live.default_settings(output_units='grad')


def test_camera_info_of_absurd_size_is_rejected(model_files):
    """
    Check check width = height = 2**32 - 1 is no camera.

    Counted as rejected, the size stays unknown.
    """
    clocks = FakeClocks()
    p = live.LivePipeline(load_model(model_files['sugeno']), live.default_settings(),
                          now_ns=clocks.now_ns, monotonic=clocks.monotonic)
    p.camera_info(4294967295, 4294967295)
    p.camera_info(65536, 480)
    assert p.counters.camera_info_rejected == 2 and p.image_size() is None
    p.camera_info(65535, 480)
    assert p.counters.camera_info_rejected == 2 and p.image_size() == (65535, 480)


def test_a_model_fitted_on_paper_labels_is_turned_around_before_the_output(
        model_files, tmp_path):
    """
    Check that a paper-label model (positive-LEFT, its file says so) is turned around.

    The node's output convention must still be met, so its yaw is that of the
    same geometry in model space.
    """
    from fuzzy_yaw_ros.core import load_model, save_model, SugenoYaw
    from synthetic import synthetic_training_set
    X, y = synthetic_training_set()
    paper = SugenoYaw().fit(X, -y)  # the same scenes, labelled positive-left
    paper.label_mode = 'paper'
    path = tmp_path / 'paper.json'
    save_model(paper, path, {'source': 'synthetic test set, paper labels'})
    assert load_model(path).label_mode == 'paper'
    box = (500.0, 180.0, 580.0, 300.0)  # right of the centre: a right turn, negative in REP-103
    values = {}
    for name, model_path in (('relative', model_files['sugeno']), ('paper', path)):
        result = pipeline(model_path, FakeClocks(), max_abs_yaw_deg=0.0).frame(target(box), 5)
        assert result.reason is None
        values[name] = result.value
    assert values['relative'] < 0
    assert values['paper'] == pytest.approx(values['relative'], abs=1e-9)
