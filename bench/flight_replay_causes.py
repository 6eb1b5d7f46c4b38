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
The open loop of a replayed flight, broken down by cause (fast turns, |yaw rate| > 60 deg/s).

    .venv/bin/python bench/flight_replay_causes.py [--seeds 6] [--seed 1] [--seconds 20]
                                                   [--variants NAMES] [--true-gyro]
                                                   [--node-param NAME=VALUE ...]
                                                   [--replay-param NAME=VALUE ...]

Per seed and scene variant (the realism defaults; each of tilt, box bias, competing false
positives and occlusions off; tilt and bias off; all off), the shipped camera model flies
`crossing` at gain 24 gated with prediction in process, the flight is recorded with its gyro,
and replay's plan gives the answers of the replayed node: the node's own pipeline on the
recording's clock, which bench/flight_replay.py shows equal to the node's answers over DDS one
for one (its `live vs plan` line). No DDS here, so it takes a minute. Over the fast-turn answers
it prints, pooled over seeds: the mean |answer - true bearing at the publish time|, split by
frame (a box on the UGV, the same within 0.5 s of a frame without it, coasted, a competing
false positive's box); the capture error of the model on the box (levelled with the recorded
attitude, vs the true bearing at the capture stamp) and of the box's own geometric bearing
(core.camera's levelled ray through its centre), the part the prediction adds, the error of
predicting from the capture value with the UAV's true yaw change alone (no target motion), and
the mean error signed along the turn (and the capture error's). --true-gyro records the UAV's
true body yaw rate on /imu (the derivative of its yaw, hover wander included) instead of the
flight's gyro;
--node-param sets a node setting (e.g. prediction_accel_deg_s2=200) in flight and in the plan;
--replay-param in the plan only (the replayed node), so that the same recorded flights (flown
with the defaults and --node-param) are compared answer for answer.
"""

import argparse
from dataclasses import replace
from pathlib import Path
import sys
import tempfile
import time

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fuzzy_yaw_ros import cli  # noqa: E402
from fuzzy_yaw_ros.cli.node_params import node_overrides  # noqa: E402
from fuzzy_yaw_ros.core import load_model  # noqa: E402
from fuzzy_yaw_ros.core.camera import CAMERA_FEATURE_NAMES  # noqa: E402
from fuzzy_yaw_ros.core.camera_one import attitude_features_one  # noqa: E402
from fuzzy_yaw_ros.data.sources import config_from_args  # noqa: E402
from fuzzy_yaw_ros.eval.flight import FAST_TURN_DEG_S, truth_at, write_flight_bag  # noqa: E402
from fuzzy_yaw_ros.eval.flight_replay import predicting_flight, scenario  # noqa: E402
from fuzzy_yaw_ros.live import default_model_path, FLIGHT_NODE_SETTINGS  # noqa: E402
from fuzzy_yaw_ros.ros import replay_plan as rp  # noqa: E402
import numpy as np  # noqa: E402

VARIANTS = {
    'realism defaults': {},
    'tilt off': {'tilt': 0.0},
    'box bias off': {'box_bias_px': 0.0},
    'competing FPs off': {'competing_fp_rate': 0.0},
    'occlusions off': {'occlusion_rate_hz': 0.0},
    'tilt + bias off': {'tilt': 0.0, 'box_bias_px': 0.0},
    'all off': {'tilt': 0.0, 'box_bias_px': 0.0, 'competing_fp_rate': 0.0,
                'occlusion_rate_hz': 0.0, 'standoff_m': 0.0},
}
KINDS = ('UGV box', 'after a gap', 'coasted', 'FP box')
NODE = {'prediction': True, 'prediction_association': 'gated'}
GEOMETRIC = CAMERA_FEATURE_NAMES.index('bearing')


def planned(bag, model, node):
    """Return the Plan (messages, frames, tf_mount) replay makes for `bag` with settings `node`."""
    config = config_from_args(cli.build_parser().parse_args(['replay', str(bag)]))
    config.label_mode = model.label_mode
    bags = [str(bag)]
    det, det_type, cam = rp.recorded_topics(bags, config)
    platform = rp.platform_topics(bags, config, model, False)
    settings = {'class_id': config.class_id, 'min_score': config.min_score}
    params = rp.node_settings(settings, config.image_size, False, det_type,
                              platform[1] is not None, node)
    return rp.plan_messages(bags, det, det_type, cam, config.image_size, False, settings, model,
                            platform=platform, imu_topic=rp.recorded_imu_topic(bags, config),
                            node_params=params)


def fast_answers(scn, flight, model, bag, node):
    """Per fast-turn answer: (kind, publish, capture, geometric, yaw-change-only error, sign)."""
    messages, frames, _ = planned(bag, model, node)
    start = scn.sim.start_epoch
    frame_stamp = scn.frame_t + scn.sim.camera_clock_offset_ms / 1e3
    t_cap = np.array([f.stamp_ns * 1e-9 - start for f in frames])
    t_pub = np.array([messages[f.message_index].log_ns * 1e-9 - start for f in frames])
    k = np.array([int(np.argmin(np.abs(frame_stamp - t))) for t in t_cap])
    truth_pub, rate = truth_at(scn, flight.uav_pos, flight.uav_ypr, flight.yaw_rate, t_pub)
    truth_cap, _ = truth_at(scn, flight.uav_pos, flight.uav_ypr, flight.yaw_rate, t_cap)
    offline, _ = rp.offline_predictions(model, frames)
    yaw_change = (np.interp(t_pub, scn.pose_t, flight.uav_ypr[:, 0])
                  - np.interp(t_cap, scn.pose_t, flight.uav_ypr[:, 0]))   # deg, + = left
    seen = np.isfinite(flight.ugv_box[:, 0])
    out = []
    for j, f in enumerate(frames):
        ugv = flight.ugv_box[k[j]]
        if abs(rate[j]) <= FAST_TURN_DEG_S or not np.isfinite(ugv[0]):
            continue     # as fly scores: a fast turn, a frame with the UGV detected
        geometric = np.nan
        if f.coasted:
            kind = 'coasted'
        elif not np.allclose(f.box, ugv, atol=0.05):
            kind = 'FP box'
        else:
            kind = 'after a gap' if not seen[max(0, k[j] - 15):k[j]].all() else 'UGV box'
            roll, pitch, offset, height = f.platform
            geometric = attitude_features_one(*f.box, f.camera, roll, pitch, offset,
                                              height)[GEOMETRIC] - truth_cap[j]
        out.append((kind, f.value - truth_pub[j], offline[j] - truth_cap[j], geometric,
                    offline[j] + yaw_change[j] - truth_pub[j], np.sign(rate[j])))
    return out


def _kind_text(kind, pub, cap, rows):
    """'KIND N x publish error (capture error)' of one kind of frame."""
    text = f'{kind} {np.sum(rows)} x {np.abs(pub[rows]).mean():.3f}'
    boxed = rows & np.isfinite(cap)
    return text + (f' (capture {np.abs(cap[boxed]).mean():.3f})' if boxed.any() else '')


def report(name, rows):
    """Print one variant's pooled breakdown."""
    kinds = np.array([r[0] for r in rows])
    pub, cap, geo, turn, sign = (np.array([r[i] for r in rows], dtype=float)
                                 for i in range(1, 6))
    if not len(rows):
        print(f'{name}: no fast-turn answers')
        return
    total = np.abs(pub).sum()
    split = ', '.join(_kind_text(kind, pub, cap, kinds == kind) for kind in KINDS
                      if np.any(kinds == kind))
    boxed = np.isfinite(cap)
    print(f'{name}: {np.abs(pub).mean():.3f} deg over {len(rows)} ({split}; '
          f'share of the error off the UGV box: '
          f'{np.abs(pub[kinds != "UGV box"]).sum() / total:.0%}); capture error: model '
          f'{np.abs(cap[boxed]).mean():.3f}, geometric {np.nanmean(np.abs(geo)):.3f}; the '
          f'prediction adds |publish - capture| {np.abs(pub - cap)[boxed].mean():.3f} (the '
          f'capture value + the true yaw change alone: {np.abs(turn[boxed]).mean():.3f}); '
          f'signed along the turn {np.mean(pub * sign):+.3f} (capture '
          f'{np.mean((cap * sign)[boxed]):+.3f})', flush=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seeds', type=int, default=6)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--seconds', type=float, default=20.0)
    parser.add_argument('--variants', default=','.join(VARIANTS),
                        help='comma-separated, of: ' + ', '.join(VARIANTS))
    parser.add_argument('--true-gyro', action='store_true',
                        help="record the UAV's true body yaw rate on /imu")
    parser.add_argument('--node-param', action='append', default=[], metavar='NAME=VALUE')
    parser.add_argument('--replay-param', action='append', default=[], metavar='NAME=VALUE')
    args = parser.parse_args(argv)
    node = NODE | node_overrides(args.node_param, FLIGHT_NODE_SETTINGS)
    replayed = node | node_overrides(args.replay_param, FLIGHT_NODE_SETTINGS)
    model_path = str(default_model_path('sugeno_camera.json'))
    model = load_model(model_path)
    t0 = time.process_time()
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.variants.split(','):
            rows = []
            for seed in range(args.seed, args.seed + args.seeds):
                scn = scenario(seed, args.seconds, realism=True, **VARIANTS[name])
                flight = predicting_flight(scn, model_path, **node)
                bag = Path(tmp) / f'{len(rows)}_{seed}_{name.replace(" ", "_")}'
                recorded = flight
                if args.true_gyro:   # d/dt of the true yaw (the hover's wander included)
                    recorded = replace(flight, yaw_rate=np.gradient(
                        np.radians(flight.uav_ypr[:, 0]), scn.pose_t))
                write_flight_bag(scn, recorded, bag, gyro=True)
                rows += fast_answers(scn, flight, model, bag, replayed)
            report(name, rows)
    print(f'\nseeds {args.seed}-{args.seed + args.seeds - 1} x {args.seconds:g} s, crossing, '
          f'gain 24, node {node}{", true gyro" if args.true_gyro else ""}'
          + (f', replayed with {replayed}' if replayed != node else '') + '; '
          f'{time.process_time() - t0:.0f} s CPU')


if __name__ == '__main__':
    main()
