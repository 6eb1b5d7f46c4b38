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
Gated association (prediction_association gated): false positives, occlusions, new tracks.

A target moving right at 15 deg/s seen by a static UAV (its gyro at 0), frames at 30 Hz
reaching the pipeline 60 ms after capture; what each frame shows is scripted.
"""

import math

from fuzzy_yaw_ros import live
import numpy as np
import pytest

from test_prediction import box_at, Clock, EPOCH_NS, H, LATENCY_S, pipeline

RATE_DEG_S = 15.0


def theta_true(t):
    return -20.0 + RATE_DEG_S * t


def run(p, clock, shown, seconds=2.0):
    """
    Frames whose candidates are shown(k, t_cap, ugv) (ugv: the target's candidate).

    Return one row per frame: (t_cap, t_pub, value deg positive right or NaN, reason,
    command or None, variance or NaN).
    """
    rows, t_gyro = [], 0.0
    for k in range(int(seconds * 30)):
        t_cap = k / 30.0
        clock.t = t_cap + LATENCY_S
        while p.predicting and t_gyro <= clock.t:
            p.predictor.gyro('imu', EPOCH_NS + int(round(t_gyro * 1e9)), 0.0)
            t_gyro += 0.005
        ugv = live.Candidate('ugv', 0.9, box_at(theta_true(t_cap)))
        r = p.frame(shown(k, t_cap, ugv), EPOCH_NS + int(round(t_cap * 1e9)))
        out = p.last_output
        rows.append((t_cap, clock.t, -math.degrees(r.value) if r.value is not None else math.nan,
                     r.reason, out.command if out is not None else None,
                     out.variance_deg2 if out is not None else math.nan))
        p.check_lost()
    return rows


def run_gated(shown, seconds=2.0, **settings):
    """run() on a new pipeline, prediction on and gated unless settings say: (p, clock, rows)."""
    clock = Clock()
    p = pipeline(clock, **{'prediction': True, 'prediction_association': 'gated', **settings})
    return p, clock, run(p, clock, shown, seconds)


def error_at_publish(rows):
    return np.array([r[2] - theta_true(r[1]) for r in rows if math.isfinite(r[2])])


def false_positive(theta_deg, score=0.99):
    return live.Candidate('ugv', score, box_at(theta_deg))


def test_a_competing_false_positive_scored_above_the_target_is_not_taken():
    """Every 4th frame a box of the target's class, scored higher, 12-20 deg off the target."""
    def shown(k, t, ugv):
        if k >= 10 and k % 4 == 0:
            fp = false_positive(theta_true(t) + (12.0, -20.0, 16.0)[(k // 4) % 3])
            return [fp] if k % 12 == 0 else [fp, ugv]      # every 3rd: the target missed
        return [ugv]

    p, _, gated = run_gated(shown)
    err = error_at_publish(gated[10:])
    assert len(err) == len(gated) - 10                     # every frame answered (or coasted)
    assert np.abs(err).max() < 1.0
    coasted = [r for r in gated[10:] if r[3] == live.pipeline.COASTING]
    assert len(coasted) == 8      # the frames with the FP alone, and the next (held: below)
    assert p.predictor.gate_rejected == 4
    # Today's association takes the highest score: it follows the false positive.
    clock = Clock()
    restart = run(pipeline(clock, prediction=True), clock, shown)
    assert np.abs(error_at_publish(restart[10:])).max() > 15.0


def test_an_occlusion_is_coasted_on_the_prediction_up_to_the_coast_limit():
    """The target unseen from 1.0 s for 0.3 s, then from 1.6 s for 1 s."""
    def shown(k, t, ugv):
        return [] if 1.0 <= t < 1.3 or 1.6 <= t < 2.6 else [ugv]

    p, _, rows = run_gated(shown, 3.0, prediction_coast_s=0.4, target_timeout=0.5)
    short = [r for r in rows if 1.0 <= r[0] < 1.3]
    assert all(r[3] == live.pipeline.COASTING for r in short)
    assert np.abs(error_at_publish(short)).max() < 0.5     # the target's motion predicted
    variances = [r[5] for r in short]
    assert all(b > a for a, b in zip(variances, variances[1:]))   # growing
    for r in short:      # the command law on the prediction: P on it, feed-forward of its rate
        assert r[4] == pytest.approx(live.command_law(r[2], RATE_DEG_S, p.settings), abs=2e-3)
    long = [r for r in rows if 1.6 <= r[0] < 2.6]
    coasting = [r for r in long if r[3] == live.pipeline.COASTING]
    assert coasting and max(r[0] for r in coasting) - 1.6 <= 0.4 + 1e-9   # the coast limit
    assert all(math.isnan(r[2]) for r in long if r[0] - 1.6 > 0.4 + 1e-9)
    assert p.counters.lost_events == 1                     # lost at target_timeout
    # Back in view: a new track, published once confirmed (2 frames).
    back = [r for r in rows if r[0] >= 2.6 - 1e-9]
    assert [math.isfinite(r[2]) for r in back[:3]] == [False, True, True]
    # Today's association publishes nothing while the target is unseen.
    clock = Clock()
    restart = run(pipeline(clock, prediction=True), clock, shown, seconds=3.0)
    assert all(math.isnan(r[2]) for r in restart if 1.0 <= r[0] < 1.3)


def test_a_box_after_a_gap_waits_for_the_next_frame_to_agree():
    """
    One frame missed, then a false positive 2.5 deg off the track (inside its gate).

    Taken at once it would bend the track's rate and steer the coast that follows: it is
    held, and dropped when the next frame (nothing) does not confirm it.
    """
    def shown(k, t, ugv):
        if k == 30:
            return []
        if k == 31:
            return [false_positive(theta_true(t) + 2.5)]
        return [] if 31 < k < 40 else [ugv]

    _, _, rows = run_gated(shown)
    coast = [r for r in rows if 30 / 30.0 <= r[0] < 40 / 30.0]
    assert all(r[3] == live.pipeline.COASTING for r in coast)
    assert np.abs(error_at_publish(coast)).max() < 0.3
    assert np.abs(error_at_publish(rows[41:])).max() < 0.5


@pytest.mark.parametrize('predicting', [True, False])
def test_an_outlying_box_just_before_an_occlusion_does_not_steer_the_coast(predicting):
    """
    A false positive 3.3 deg off the target as it is hidden, then nothing for 11 frames.

    The box is 3.6 sigma off (inside the 4-sigma gate, outside OUTLIER_SIGMA): it updates the
    track. Taken as it is, the box would bend the track's rate (by ~45 deg/s) and the coast would
    turn the UAV ~20 deg away from the hidden target. The next frame does not confirm it: the
    coast goes on from the track before it. With prediction off (capture-time outputs, the
    reference controllers) nothing changes.
    """
    def shown(k, t, ugv):
        if k == 30:
            return [false_positive(theta_true(t) + 3.3)]
        return [] if 30 < k < 42 else [ugv]

    p, clock, rows = run_gated(shown, prediction=predicting)
    assert rows[30][3] is None and math.isfinite(rows[30][2])     # the box is published
    coast = [r for r in rows if 31 / 30.0 <= r[0] < 42 / 30.0]
    assert len(coast) == 11 and all(r[3] == live.pipeline.COASTING for r in coast)
    if predicting:
        assert np.abs(error_at_publish(coast)).max() < 0.1
        assert p.predictor.status(clock.ns())['tracker_outliers_dropped'] == '1'
    else:
        err = [r[2] - theta_true(r[0]) for r in coast]          # at capture time
        assert max(abs(e) for e in err) > 10.0 and p.predictor.outliers_dropped == 0
    after = rows[45:]     # the target back: a new track (or the old one) follows it again
    at = 1 if predicting else 0
    assert max(abs(r[2] - theta_true(r[at])) for r in after) < 0.5


def test_an_outlying_box_the_next_frame_confirms_is_kept():
    """The target itself jumps 3.3 deg (3.6 sigma) and goes on from there: not dropped."""
    def theta(t):
        return theta_true(t) + (3.3 if t >= 30 / 30.0 - 1e-9 else 0.0)

    p, _, rows = run_gated(lambda k, t, ugv: [false_positive(theta(t), 0.9)])
    assert all(r[3] is None for r in rows[30:])              # every frame's box taken
    assert p.predictor.outliers_dropped == 0
    assert abs(rows[-1][2] - theta(rows[-1][1])) < 0.3


def test_a_new_track_needs_confirming_frames_a_lone_box_never_publishes():
    def shown(k, t, ugv):
        if k < 20:        # a false positive somewhere else each frame
            return [false_positive(-25.0 + 2.5 * (k % 2) * 10.0 + k)]
        return [ugv]

    for confirm in (1, 3):
        _, _, rows = run_gated(shown, 1.0, prediction_confirm_frames=confirm)
        published = [math.isfinite(r[2]) for r in rows]
        if confirm == 3:
            assert not any(published[:22]) and all(published[22:])
            assert rows[0][3] == live.pipeline.OFF_TRACK
        else:
            assert all(published)              # every box starts a track at once


@pytest.mark.parametrize('replace', [3, 2])
def test_two_false_positives_during_an_occlusion_do_not_replace_the_coasting_track(replace):
    """
    The target (15 deg/s) hidden from 1.0 to 1.4 s; two false positives 24 deg off it.

    At 1.03 and 1.13 s: a new track's rate is unknown and its gate wide, the two make a
    consistent pair. prediction_replace_frames 3 (the default): while the track coasts a
    new one needs 3 frames, the coast goes on and the target is taken back; 2 (and with
    prediction off, whatever it says): the pair becomes the track.
    """
    def shown(k, t, ugv):
        if k in (31, 34):
            return [false_positive(theta_true(31 / 30.0) + 24.0)]
        return [] if 1.0 <= t < 1.4 else [ugv]

    p, _, rows = run_gated(shown, prediction_replace_frames=replace)
    hidden = [r for r in rows if 1.0 <= r[0] < 1.4]
    err = np.abs(error_at_publish(hidden))
    if replace == 2:
        assert hidden[4][3] is None and err.max() > 20.0       # the pair took over
        return
    off = run_gated(shown, prediction=False)[2]
    assert [r[3] for r in off if 1.0 <= r[0] < 1.4][4] is None      # (capture-time outputs)
    assert all(r[3] == live.pipeline.COASTING for r in hidden) and err.max() < 0.5
    after = [r for r in rows if r[0] >= 1.4 - 1e-9]
    assert [r[3] for r in after[:2]] == [live.pipeline.COASTING, None]    # after the gap
    assert np.abs(error_at_publish(after)).max() < 0.5
    assert p.counters.lost_events == 0


@pytest.mark.parametrize('replace', [3, 2])
def test_a_new_track_replaces_a_coasting_one_after_prediction_replace_frames(replace):
    """The target hidden at 1.0 s; from 1.03 s it is back 22 deg off the coast (it swerved)."""
    def shown(k, t, ugv):
        return [] if k == 30 else [false_positive(theta_true(t) + 22.0)] if k > 30 else [ugv]

    _, _, rows = run_gated(shown, 1.6, prediction_replace_frames=replace)
    back = rows[31:]
    assert [r[3] for r in back[:replace]] == [live.pipeline.COASTING] * (replace - 1) + [None]
    assert all(abs(r[2] - (theta_true(r[1]) + 22.0)) < 1.0 for r in back[replace + 3:])
    # Without a track to replace, prediction_confirm_frames (2) as before.
    _, _, rows = run_gated(lambda k, t, ugv: [] if t < 1.0 else [ugv], 1.2,
                           prediction_replace_frames=replace)
    assert [r[3] for r in rows[30:32]] == [live.pipeline.OFF_TRACK, None]


@pytest.mark.parametrize('mode', ['restart', 'gated'])
def test_with_the_target_alone_both_associations_answer_alike(mode):
    p, clock, rows = run_gated(lambda k, t, ugv: [ugv], prediction_association=mode)
    err = error_at_publish(rows[10:])
    assert len(err) == len(rows) - 10 and np.abs(err).max() < 0.3
    status = p.status(clock.ns())[2]
    assert status['prediction_association'] == mode and status['tracker_coasted'] == '0'


def test_with_prediction_off_the_gated_tracker_chooses_the_box_at_capture_time():
    """With prediction false and gated association: capture-time values, the track's box."""
    def shown(k, t, ugv):
        if k >= 10 and k % 4 == 0:
            fp = false_positive(theta_true(t) + (12.0, -20.0, 16.0)[(k // 4) % 3])
            return [fp] if k % 12 == 0 else [fp, ugv]
        return [ugv]

    clock = Clock()
    p = pipeline(clock, prediction_association='gated')
    assert p.predictor is not None and not p.predicting
    rows = run(p, clock, shown)
    assert all(r[4] is None for r in rows)                 # no command, no prediction record
    answered = [r for r in rows[10:] if r[3] is None]
    assert answered and all(abs(r[2] - theta_true(r[0])) < 1e-6 for r in answered)  # capture
    coasted = [r for r in rows[10:] if r[3] == live.pipeline.COASTING]
    assert len(coasted) == 8 and all(abs(r[2] - theta_true(r[0])) < 0.3 for r in coasted)
    assert p.status(clock.ns())[2]['prediction'].startswith('off')
    # The default (restart) has no tracker: the false positives are taken.
    clock = Clock()
    p = pipeline(clock)
    assert p.predictor is None
    rows = run_without_gyro(p, clock, shown)
    assert max(abs(r[1] - theta_true(r[0])) for r in rows if math.isfinite(r[1])) > 10.0


def run_without_gyro(p, clock, shown, seconds=2.0):
    """Frames as run() shows them, to a pipeline with no predictor: (t_cap, value)."""
    rows = []
    for k in range(int(seconds * 30)):
        t_cap = k / 30.0
        clock.t = t_cap + LATENCY_S
        ugv = live.Candidate('ugv', 0.9, box_at(theta_true(t_cap)))
        r = p.frame(shown(k, t_cap, ugv), EPOCH_NS + int(round(t_cap * 1e9)))
        rows.append((t_cap, -math.degrees(r.value) if r.value is not None else math.nan))
    return rows


@pytest.mark.parametrize('predicting', [True, False])
def test_a_noisy_estimator_is_not_gated_out_the_measurement_variance_adapts(predicting):
    """2 deg of noise per frame (4x prediction_meas_deg): the estimated R keeps the track."""
    def shown(k, t, ugv):
        return [live.Candidate('ugv', 0.9, box_at(theta_true(t) + noise[k]))]

    noise = np.random.default_rng(5).normal(0.0, 2.0, 90)
    out = {}
    for meas_max in (0.0, 3.0):          # 0: no estimate, prediction_meas_deg throughout
        p, clock, rows = run_gated(shown, 3.0, prediction=predicting,
                                   prediction_meas_max_deg=meas_max)
        out[meas_max] = (p.predictor.gate_rejected,
                         sum(r[3] is None for r in rows), p.predictor.tracker.r_est)
        status = p.predictor.status(clock.ns())
        assert status['tracker_meas_deg'] == f'{math.sqrt(out[meas_max][2]):.3f}'
    assert out[0.0][0] > 10 and out[0.0][1] < 75 and out[0.0][2] == 0.25
    assert out[3.0][0] <= 2 and out[3.0][1] >= 87        # all but the confirming frame
    assert 1.0 < out[3.0][2] < 9.0


def _at_bottom(theta_deg):
    """Return the target's box cut by the bottom of the image (the UGV passing under the UAV)."""
    x1, _, x2, _ = box_at(theta_deg)
    return (x1, H - 50.0, x2, float(H))


def _leaving(edge, bias_deg=0.0):
    """
    From 1.0 s the box is at the image's bottom edge (edge) or inside it, from 1.2 s gone.

    The box's bearing falls behind the target's, by up to bias_deg at 1.2 s (the visible part
    of a box cut by the edge): the target has left the image (or is hidden in it).
    """
    def shown(k, t, ugv):
        if t >= 1.2:
            return []
        if t >= 1.0:
            theta = theta_true(t) - bias_deg * (t - 1.0) / 0.2
            box = _at_bottom(theta) if edge else box_at(theta)
            return [live.Candidate('ugv', 0.9, box)]
        return [ugv]
    return shown


@pytest.mark.parametrize('predicting', [True, False])
def test_a_target_leaving_through_the_image_edge_is_not_coasted_with_prediction(predicting):
    """Its box cut by the bottom edge, then gone: it left the image, it is not occluded."""
    out = {}
    for edge in (True, False):
        p, clock, rows = run_gated(_leaving(edge), prediction=predicting,
                                   yaw_rate_exit_behavior='hold')
        gone = [r for r in rows if r[0] >= 1.2 - 1e-9]
        out[edge] = (sum(r[3] == live.pipeline.COASTING for r in gone),
                     p.predictor.border_exits, p.predictor.status(clock.ns()))
        assert all(math.isfinite(r[2]) for r in rows if 0.1 < r[0] < 1.2)   # all answered
    assert out[False][0] >= 10 and out[False][1] == 0       # inside the image: coasted
    if predicting:     # the last box at the edge: silent at once, one exit counted
        assert out[True][0] == 0 and out[True][1] == 1
        assert out[True][2]['tracker_border_exits'] == '1'
    else:              # capture-time outputs coast as before (docs/prediction.md)
        assert out[True][0] == out[False][0] and out[True][1] == 0


@pytest.mark.parametrize('back', [False, True])
def test_after_an_exit_through_the_image_edge_the_command_turns_at_the_clamp(back):
    """
    yaw_rate_exit_behavior clamp (the default): the exit coasts, its command the clamp.

    Signed as the last box's command; a box inside the image again (back) ends it: the
    command law's command, no longer the clamp.
    """
    leaving = _leaving(True)

    def shown(k, t, ugv):
        return [ugv] if back and t >= 1.4 else leaving(k, t, ugv)

    p, _, rows = run_gated(shown, yaw_rate_exit_min_deg_s=1.0)
    last_box = [r for r in rows if r[0] < 1.2 - 1e-9][-1]
    assert last_box[3] is None and math.radians(1.0) < abs(last_box[4]) < math.radians(45.0)
    clamp = math.copysign(math.radians(90.0), last_box[4])
    exit_coast = [r for r in rows if r[3] == live.pipeline.COASTING]
    assert all(r[4] == clamp for r in exit_coast) and p.predictor.border_exits == 1
    assert all(1.2 - 1e-9 <= r[0] <= 1.2 + 0.5 for r in exit_coast)   # prediction_coast_s
    if back:
        assert 6 <= len(exit_coast) <= 7     # 1.2 s up to the box at 1.4 s, which waits a frame
        after = [r for r in rows if r[0] >= 1.4 - 1e-9 and r[3] is None]
        assert len(after) >= 15 and all(abs(r[4]) < math.radians(80.0) for r in after)
        assert abs(error_at_publish(after[3:])).max() < 1.0
    else:
        assert len(exit_coast) >= 14


def test_an_exit_after_a_slow_command_coasts_with_the_command_law():
    """
    Below yaw_rate_exit_min_deg_s an exit coasts with the command law, not the clamp.

    The last box's command says nothing of the side the target left by there (its sign is
    noise for a centred UGV leaving through the bottom).
    """
    coasts = {}
    for exit_min in (1.0, 45.0):
        p, _, rows = run_gated(_leaving(True), yaw_rate_exit_min_deg_s=exit_min)
        coasts[exit_min] = [r[4] for r in rows if r[3] == live.pipeline.COASTING]
        assert p.predictor.border_exits == 1 and len(coasts[exit_min]) >= 14
    assert all(abs(c) == math.radians(90.0) for c in coasts[1.0])
    assert all(0.0 < abs(c) < math.radians(45.0) for c in coasts[45.0])


def test_boxes_cut_by_the_image_edge_bend_the_tracks_rate_less():
    """Six frames up to 2 deg behind the target (the visible part of a cut box)."""
    rates = {}
    for edge in (True, False):
        p = run_gated(_leaving(edge, bias_deg=2.0), 1.19)[0]
        rates[edge] = p.predictor.tracker.a_dot
    # (the track's 60 deg/s^2 of process noise lets the rate follow some of it anyway)
    assert abs(rates[True] - RATE_DEG_S) < 0.8 * abs(rates[False] - RATE_DEG_S)


def test_a_gated_frame_integrates_the_gyro_once_for_its_capture_time():
    # associate() and published() answer the same frame: the UAV's yaw at its capture time
    # is looked up once (published reuses it), the publish time's once.
    clock = Clock()
    p = pipeline(clock, prediction=True, prediction_association='gated')
    yaw = p.predictor.yaw
    asked = []
    psi = yaw.psi
    yaw.psi = lambda t: asked.append(t) or psi(t)
    rows = run(p, clock, lambda k, t, ugv: [ugv], seconds=1.0)
    answered = sum(math.isfinite(r[2]) for r in rows)
    assert answered >= 25
    # per answered frame: the capture time (associate) and the publish time (the prediction)
    assert len(asked) == 2 * answered + (len(rows) - answered)
    assert np.abs(error_at_publish(rows[10:])).max() < 0.3


def test_the_rate_dependent_acceleration_setting_reaches_both_tracks():
    """prediction_rate_accel: the track's and the tentative track's process noise, restarted."""
    p, _, rows = run_gated(lambda k, t, ugv: [ugv], 0.5, prediction_rate_accel=3.0)
    want = (3.0 * math.pi / 180.0) ** 2
    pr = p.predictor
    assert pr.tracker.q_rate == pytest.approx(want) and pr.tentative.q_rate == pytest.approx(want)
    assert pr.tracker.started and np.isfinite(rows[-1][2])
    assert pr.tracker.q_at(RATE_DEG_S) == pytest.approx(
        60.0 ** 2 + (3.0 * math.radians(RATE_DEG_S) * RATE_DEG_S) ** 2)
    p.apply(dict(p.settings, prediction_rate_accel=0.0))
    assert pr.tracker.q_rate == 0.0 and pr.tentative.q_rate == 0.0
    assert not pr.tracker.started                   # new noise levels: the filter restarts
