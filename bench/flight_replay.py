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
Open loop on recorded flights replayed through yaw_node over DDS (issue target: <= 0.5 deg).

    .venv/bin/python bench/flight_replay.py [--seeds 6] [--seconds 20] [--realism]
                                            [--association gated|restart]

Per seed: the shipped camera model flies `--scenario` with prediction in process (gain 24,
the node's `prediction_association` as --association: gated by default, as the flight
benchmark flies every node),
the flight is recorded twice (with its gyro on /imu, and without), and each recording goes
through `fuzzy-yaw replay --prediction` (a child-process node, its clock on the recording's
log times). Prints the mean |correction - true bearing at the publish time| over the answers
while the UAV turned faster than 60 deg/s, pooled over seeds: in process, replayed with the
gyro, replayed without. Needs vision_msgs importable (source .cache/vision_msgs/env.sh).
"""

import argparse
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fuzzy_yaw_ros.eval.flight import flight_metrics, write_flight_bag  # noqa: E402
from fuzzy_yaw_ros.eval.flight_replay import (predicting_flight, replay_publish_errors,  # noqa
                                              scenario)
from fuzzy_yaw_ros.live import default_model_path  # noqa: E402

KEYS = ('publish_error_deg', 'publish_error_fast_deg', 'fast_turn_answers')


def replay(bag, model, csv_path, association):
    """Run `fuzzy-yaw replay --prediction` on `bag`; its CPU seconds (children), clock line."""
    before = os.times()
    proc = subprocess.run([sys.executable, '-m', 'fuzzy_yaw_ros', 'replay', str(bag), '--model',
                           model, '--prediction', '--node-param',
                           f'prediction_association={association}', '--yaws', str(csv_path)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f'replay of {bag} failed: {proc.stdout[-400:]}{proc.stderr[-400:]}')
    after = os.times()
    line = [s for s in proc.stdout.splitlines() if 'answers stamped at' in s
            or s.startswith('live vs plan')]
    return (after.children_user + after.children_system - before.children_user
            - before.children_system), '; '.join(line)


def pooled(rows):
    """Mean of the per-answer errors pooled over seeds (weighted by their counts)."""
    n = sum(r['fast_turn_answers'] for r in rows)
    fast = sum((r['publish_error_fast_deg'] or 0.0) * r['fast_turn_answers'] for r in rows)
    return (fast / n if n else float('nan')), n


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seeds', type=int, default=6)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--seconds', type=float, default=20.0)
    parser.add_argument('--scenario', default='crossing')
    parser.add_argument('--gain', type=float, default=24.0)
    parser.add_argument('--realism', action='store_true',
                        help="fly's realism options at their defaults (default: the plain scene)")
    parser.add_argument('--association', choices=('gated', 'restart'), default='gated',
                        help="the node's prediction_association, in flight and replayed")
    args = parser.parse_args(argv)
    model = str(default_model_path('sugeno_camera.json'))
    results = {'in process': [], 'replay, gyro': [], 'replay, no gyro': []}
    t0, cpu = time.monotonic(), 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.seed, args.seed + args.seeds):
            scn = scenario(seed, args.seconds, args.scenario, args.gain, args.realism)
            flight = predicting_flight(scn, model, prediction_association=args.association)
            m = flight_metrics(flight)
            results['in process'].append({k: m[k] for k in KEYS})
            for gyro, name in ((True, 'replay, gyro'), (False, 'replay, no gyro')):
                bag = Path(tmp) / f'seed{seed}_{"gyro" if gyro else "none"}'
                write_flight_bag(scn, flight, bag, gyro=gyro)
                used, clock = replay(bag, model, bag.with_suffix('.csv'), args.association)
                cpu += used
                r = replay_publish_errors(scn, flight, str(bag.with_suffix('.csv')))
                results[name].append(r)
                print(f'seed {seed} {name}: fast {r["publish_error_fast_deg"]} deg '
                      f'({r["fast_turn_answers"]} answers), all {r["publish_error_deg"]:.3f} '
                      f'deg; {clock}', flush=True)
    print(f'\n{args.seeds} seed(s) x {args.seconds:g} s, {args.scenario}, gain {args.gain:g}, '
          f'{"realism on" if args.realism else "plain scene"}, {args.association}; '
          f'{time.monotonic() - t0:.0f} s '
          f'wall, replays {cpu:.0f} s CPU, load {os.getloadavg()[0]:.1f}')
    print('mean |correction - true bearing at the publish time|, |yaw rate| > 60 deg/s:')
    for name, rows in results.items():
        fast, n = pooled(rows)
        every = sum(r['publish_error_deg'] for r in rows) / len(rows)
        print(f'  {name:16s} {fast:.4f} deg over {n} answers (all answers: {every:.3f} deg)')


if __name__ == '__main__':
    main()
