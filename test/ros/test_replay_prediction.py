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

"""A recorded flight through `replay --prediction`: its gyro and its clock reach the node."""

import re

from fuzzy_yaw_ros import cli
from fuzzy_yaw_ros.eval.flight import flight_metrics, write_flight_bag
from fuzzy_yaw_ros.eval.flight_replay import (predicting_flight, replay_answers,
                                              replay_publish_errors, scenario)
from fuzzy_yaw_ros.live import default_model_path
import numpy as np

CAMERA = str(default_model_path('sugeno_camera.json'))
PLAIN = str(default_model_path('sugeno.json'))    # no camera model: replay sends no attitude


def _by_frame(flight, answers):
    """Per replayed answer: (publish time - the in-process one, value - the in-process one)."""
    inproc = {int(k): (t, v) for t, k, v in flight.publish[:, :3]}
    assert {int(r[1]) for r in answers} <= set(inproc)
    return np.array([(t - inproc[int(k)][0], v - inproc[int(k)][1]) for t, k, v in answers])


def _replayed(tmp_path, scn, flight, model, gyro, capsys):
    bag, yaws = tmp_path / f'{gyro}', tmp_path / f'{gyro}.csv'
    counts = write_flight_bag(scn, flight, bag, gyro=gyro)
    assert ('/imu' in counts) == gyro
    assert cli.main(['replay', str(bag), '--model', model, '--prediction',
                     '--yaws', str(yaws)]) == 0
    text = capsys.readouterr().out
    assert ("gyro from the recording's /imu" in text) == gyro
    answers = replay_answers(scn, str(yaws))
    assert len(answers) > 250
    return _by_frame(flight, answers), text, replay_publish_errors(scn, flight, str(yaws))


def test_a_recorded_flight_replays_answer_for_answer_only_with_its_gyro(
        tmp_path, vision_msgs_install, capsys):
    # fly --record writes the UAV's gyro on /imu; replay --prediction publishes it on the
    # node's imu and drives the node's clock with the log times (/clock, use_sim_time), so the
    # node over DDS answers each frame as the in-process node did in flight: same publish
    # time, same value. The same recording without its gyro does not. (A model without the
    # camera's features: replay sends the node nothing the flight's node did not get.)
    scn = scenario(1, 10.0)       # a crossing at gain 24, the plain scene
    flight = predicting_flight(scn, PLAIN)
    runs = {gyro: _replayed(tmp_path, scn, flight, PLAIN, gyro, capsys) for gyro in (True, False)}
    diff = {gyro: run[0] for gyro, run in runs.items()}
    for d in diff.values():   # answered at its flight time (a /clock sample may come late)
        assert np.mean(np.abs(d[:, 0]) < 1e-6) >= 0.98
    same = {gyro: float(np.mean(np.abs(d[:, 1]) < 1e-3)) for gyro, d in diff.items()}
    assert same[True] >= 0.9, same         # the node on the recording's gyro and clock
    assert same[False] < 0.5, same         # without the gyro: other answers
    # Scored at their publish stamps, the replayed answers give the flight's own error.
    assert abs(runs[True][2]['publish_error_deg']
               - flight_metrics(flight)['publish_error_deg']) < 0.005


def test_a_camera_model_replayed_on_the_recorded_clock_answers_at_the_flights_times(
        tmp_path, vision_msgs_install, tf2_msgs_install, capsys):
    # A camera model's replay also sends the mount and the UAV's motion-capture poses (the
    # attitude it levels with: the in-process flight's node had none, so values differ by
    # that). The node may hold a frame for the pose after its stamp; the clock stands still
    # meanwhile, so every answer still carries its frame's flight time.
    scn = scenario(2, 10.0)
    flight = predicting_flight(scn, CAMERA)
    diff, text, _ = _replayed(tmp_path, scn, flight, CAMERA, True, capsys)
    assert 'Odometry' in text and 'TFMessage' in text and 'Imu' in text
    assert 'the node reports gyro_source imu' in text      # the Imu, not the poses' twist
    assert np.mean(np.abs(diff[:, 0]) < 1e-6) >= 0.98, np.abs(diff[:, 0]).max()
    assert np.mean(np.abs(diff[:, 1])) < 0.5         # the levelling: a fraction of a degree


def _plan_line(text):
    """(equal, outputs, coasted) of replay's 'live vs plan' line."""
    m = re.search(r'live vs plan: (\d+) of (\d+) outputs equal \(.*?; (\d+) coasted\)', text)
    assert m, text
    return tuple(map(int, m.groups()))


def test_a_gated_predicting_node_replays_one_for_one_with_its_plan(
        tmp_path, vision_msgs_install, capsys):
    # The realism options on: competing false positives and occlusions, so the gated
    # tracker coasts through frames without a box on the track and leaves a new track's
    # first frame unanswered. Replay plans with the node's own settings (gated, prediction,
    # the gyro, on the recording's clock): every answer is expected, coasted ones included,
    # and each answered at its planned time equals the plan's value (under load a /clock
    # sample can reach the node after its detection: that answer is then for an earlier time).
    scn = scenario(2, 10.0, realism=True)
    flight = predicting_flight(scn, PLAIN, prediction_association='gated')
    bag, yaws = tmp_path / 'gated', tmp_path / 'gated.csv'
    write_flight_bag(scn, flight, bag, gyro=True)
    assert cli.main(['replay', str(bag), '--model', PLAIN, '--prediction', '--node-param',
                     'prediction_association=gated', '--yaws', str(yaws)]) == 0
    text = capsys.readouterr().out
    equal, outputs, coasted = _plan_line(text)
    on_time = int(re.search(r'(\d+) of \d+ answers stamped at their detection', text).group(1))
    assert coasted >= 5 and outputs > 250, text
    assert equal >= on_time >= 0.9 * outputs, text
    assert 'warning' not in text      # none lost, none unexpected (else replay fails too)
    # The in-process flight's node (the same settings) answered the same frames with a box;
    # the rest the node answered are the coasted ones (fly does not score those).
    answered = {int(k) for k in replay_answers(scn, str(yaws))[:, 1]}
    boxed = {int(k) for k in flight.publish[:, 1]}
    assert boxed <= answered and len(answered - boxed) == coasted


def test_the_gated_association_alone_also_runs_on_the_recorded_clock(
        tmp_path, vision_msgs_install, capsys):
    # Gated with prediction off: capture-time answers, the tracker choosing the box and
    # coasting; the node's target timeout then follows the recording's clock, as the plan's.
    scn = scenario(2, 10.0, realism=True)
    flight = predicting_flight(scn, PLAIN, prediction_association='gated')
    bag = tmp_path / 'gated'
    write_flight_bag(scn, flight, bag, gyro=False)
    assert cli.main(['replay', str(bag), '--model', PLAIN, '--node-param',
                     'prediction_association=gated']) == 0
    equal, outputs, coasted = _plan_line(capsys.readouterr().out)
    assert coasted >= 5 and equal == outputs


def test_replay_refuses_a_node_setting_it_does_not_take(capsys):
    # Replay fixes what keeps its comparison raw (e.g. no smoothing): one line, exit 2.
    from pathlib import Path
    bag = str(Path(__file__).resolve().parents[2] / 'bags' / 'sample_arena')
    assert cli.main(['replay', bag, '--node-param', 'smoothing=ema']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'smoothing: not a node setting replay takes' in err[0]
    assert cli.main(['replay', bag, '--node-param', 'prediction_association=x']) == 2
    assert "'x' is not one of restart, gated" in capsys.readouterr().err
