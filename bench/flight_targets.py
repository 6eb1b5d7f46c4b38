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
The flight benchmark's targets (docs/flight.md "Targets"), measured with `fuzzy-yaw fly`.

    .venv/bin/python bench/flight_targets.py [--seeds 10] [--seconds 20] [--gains 8,16,24]
        [--scenario mixed] [--fly-args '--occlusion-rate-hz 0 ...'] [--association gated]
        [--lost-command silent] [--keep DIR]

Runs `fly` three times on the same seeds: the references and the shipped models (prediction
off), the shipped camera model with prediction, and both again at --max-yaw-rate-deg-s 45;
every controller with the node's prediction_association --association (gated unless told:
docs/prediction.md), the predicting node with yaw_rate_lost_behavior --lost-command (silent
unless told: the autopilot holds the last command, as it does for every other controller);
then prints every target's paired per-seed ratio of bearing_rms_all_deg (each controller at
its own best gain of the sweep) two ways: the mean with its 95 % Student-t CI, and the
Hodges-Lehmann ratio (exp of the HL estimate of the log ratio) with its exact signed-rank 95 %
CI (eval/flight_stats.py); the in-view fractions and the effort, and
the open-loop error at the publish time (publish_error_fast_deg: mean |answer - true bearing
at the publish time| over the answers published while the UAV turned faster than 60 deg/s),
the camera model with prediction against without. --keep DIR keeps the three fly outputs
(DIR/ref, DIR/pred, DIR/slow: results.json with every per-seed metric).
The last line of stdout is one JSON object.
"""

import argparse
import json
from pathlib import Path
import sys
import tempfile

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fuzzy_yaw_ros import cli  # noqa: E402
from fuzzy_yaw_ros.eval.flight_stats import ratio_stats  # noqa: E402

PARAMS = Path(__file__).resolve().parents[1] / 'params'
METRIC = 'bearing_rms_all_deg'


def run(out, common, *extra):
    """Fly; return results.json."""
    if cli.main(['fly', '--out', str(out)] + common + list(extra)) != 0:
        sys.exit(f'fly failed: {extra}')
    return json.loads((out / 'results.json').read_text())


def ratio(a, b, metric=METRIC):
    """Paired per-seed ratio a / b of two per_seed lists: mean, HL ratio, their 95 % CIs."""
    r = ratio_stats([s[metric] for s in a], [s[metric] for s in b])
    return {'mean': r['ratio'], 'ci95': r['ratio_ci95'], 'n': r['n'], 'hl': r['ratio_hl'],
            'hl_ci95': r['ratio_hl_ci95']}


def sweep_parser(doc):
    """Return the parser of the flight sweeps' options (10 seeds x 20 s, gains 8,16,24)."""
    parser = argparse.ArgumentParser(description=doc.split('\n\n')[0])
    parser.add_argument('--seeds', type=int, default=10)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--seconds', type=float, default=20.0)
    parser.add_argument('--gains', default='8,16,24')
    parser.add_argument('--association', default='gated', choices=('gated', 'restart'),
                        help="every node's prediction_association")
    parser.add_argument('--lost-command', default='silent', choices=('silent', 'zero'),
                        help="the predicting node's yaw_rate_lost_behavior")
    return parser


def node_args(args, predicting=False):
    """Return the fly --node-param options of every node (and of the predicting one)."""
    out = ['--node-param', f'prediction_association={args.association}']
    if predicting:
        out += ['--node-param', 'prediction=true', '--node-param',
                f'yaw_rate_lost_behavior={args.lost_command}']
    return out


def main(argv=None):
    parser = sweep_parser(__doc__)
    parser.add_argument('--scenario', default='mixed')
    parser.add_argument('--fly-args', default='', help='more fly options (one string)')
    parser.add_argument('--keep', default=None, help='keep the fly outputs in this directory')
    args = parser.parse_args(argv)
    first = args.gains.split(',')[0]
    common = ['--seeds', str(args.seeds), '--seed', str(args.seed), '--seconds',
              str(args.seconds), '--gains', args.gains, '--gain', first,
              '--scenario', args.scenario] + args.fly_args.split()
    camera = str(PARAMS / 'sugeno_camera.json')
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(args.keep) if args.keep else Path(tmp)
        tmp.mkdir(parents=True, exist_ok=True)
        ref = run(tmp / 'ref', common, '--controllers', 'oracle,oracle_ff,ibvs,noisy:2',
                  '--model', str(PARAMS / 'sugeno.json'), '--model',
                  str(PARAMS / 'mamdani.json'), '--model', camera, *node_args(args))
        pred = run(tmp / 'pred', common, '--controllers', '', '--model', camera,
                   *node_args(args, predicting=True))
        # (fly gives the references prediction off whatever --node-param says)
        slow = run(tmp / 'slow', common, '--controllers', 'oracle', '--model', camera,
                   *node_args(args, predicting=True), '--max-yaw-rate-deg-s', '45')
    ps, pp, sl = ref['per_seed'], pred['per_seed']['sugeno_camera'], slow['per_seed']
    out = {
        'seeds': ref['seeds'], 'seconds': args.seconds, 'gains': ref['gains'],
        'scenario': args.scenario, 'fly_args': args.fly_args, 'association': args.association,
        'lost_command': args.lost_command,
        'best_gain': {**{n: m['best_gain'] for n, m in ref['controllers'].items()},
                      'sugeno_camera+prediction': pred['controllers']['sugeno_camera'][
                          'best_gain']},
        'rms_all': {**{n: m[METRIC] for n, m in ref['controllers'].items()},
                    'sugeno_camera+prediction': pred['controllers']['sugeno_camera'][METRIC]},
        'discrimination': {
            'noisy:2 / oracle (>= 1.3)': ratio(ps['noisy:2'], ps['oracle']),
            'ibvs / sugeno_camera (>= 1.15)': ratio(ps['ibvs'], ps['sugeno_camera']),
            'mamdani / sugeno (>= 1.3)': ratio(ps['mamdani'], ps['sugeno']),
        },
        'prediction': {
            'sugeno_camera+prediction / oracle (<= 0.6)': ratio(pp, ps['oracle']),
            'sugeno_camera+prediction / oracle_ff (<= 1.25)': ratio(pp, ps['oracle_ff']),
            'effort: yaw rate RMS / oracle (<= 1.3)': ratio(pp, ps['oracle'],
                                                            'yaw_rate_rms_deg_s'),
            'in view (default scenario)': {
                'sugeno_camera+prediction': pred['controllers']['sugeno_camera'][
                    'in_view_fraction'],
                'oracle': ref['controllers']['oracle']['in_view_fraction']},
            'in view (--max-yaw-rate-deg-s 45)': {
                'sugeno_camera+prediction': slow['controllers']['sugeno_camera'][
                    'in_view_fraction'],
                'oracle': slow['controllers']['oracle']['in_view_fraction']},
            'rms_all ratio at --max-yaw-rate-deg-s 45': ratio(sl['sugeno_camera'],
                                                              sl['oracle']),
        },
    }
    cam_on, cam_off = pred['controllers']['sugeno_camera'], ref['controllers']['sugeno_camera']
    out['open_loop'] = {
        'publish error, |yaw rate| > 60 deg/s, prediction on (<= 0.5)': cam_on.get(
            'publish_error_fast_deg'),
        'publish error, |yaw rate| > 60 deg/s, prediction off': cam_off.get(
            'publish_error_fast_deg'),
        'answers published at |yaw rate| > 60 deg/s (on, off)': [
            cam_on.get('fast_turn_answers'), cam_off.get('fast_turn_answers')],
        'publish error, every answer (on, off)': [cam_on.get('publish_error_deg'),
                                                  cam_off.get('publish_error_deg')]}
    for name, v in out['open_loop'].items():
        print(f'{name:60s} {v}')
    for section in ('discrimination', 'prediction'):
        for name, v in out[section].items():
            if 'ci95' in v:
                ci = v['ci95'] or [float('nan')] * 2
                hci = v['hl_ci95'] or [float('nan')] * 2
                print(f'{name:48s} {v["mean"]:.3f}  95 % CI [{ci[0]:.3f}, {ci[1]:.3f}]  '
                      f'HL {v["hl"]:.3f}  signed-rank CI [{hci[0]:.3f}, {hci[1]:.3f}]')
            else:
                print(f'{name:48s} ' + ', '.join(f'{k} {x:.2%}' for k, x in v.items()))
    print(json.dumps(out))


if __name__ == '__main__':
    main()
