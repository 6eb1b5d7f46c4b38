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
In view on every scenario: the camera model with prediction against the oracle.

    .venv/bin/python bench/flight_in_view.py [--seeds 10] [--seconds 20] [--gains 8,16,24]

For each `fly --scenario` (and `mixed` again at --max-yaw-rate-deg-s 45) one `fly` run of the
oracle and the shipped camera model with `prediction`, each at its own best gain of the sweep
(the node settings of bench/flight_targets.py: --association, --lost-command);
prints both in-view fractions and bearing_rms_all_deg per scenario, whether the model's in view
is at least the oracle's, and the load average. The last line of stdout is one JSON object.
"""

import json
import os
from pathlib import Path
import sys
import tempfile
import time

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from flight_targets import node_args, sweep_parser  # noqa: E402
from fuzzy_yaw_ros import cli  # noqa: E402
from fuzzy_yaw_ros.eval.flight_scene import SCENARIOS  # noqa: E402

CAMERA = Path(__file__).resolve().parents[1] / 'params' / 'sugeno_camera.json'


def main(argv=None):
    args = sweep_parser(__doc__).parse_args(argv)
    cases = [(s, []) for s in SCENARIOS] + [('mixed', ['--max-yaw-rate-deg-s', '45'])]
    out, t0 = {}, time.perf_counter()
    print(f'load average {os.getloadavg()[0]:.2f} at the start')
    with tempfile.TemporaryDirectory() as tmp:
        for scenario, extra in cases:
            name = scenario + (' ' + ' '.join(extra) if extra else '')
            folder = Path(tmp) / f'{len(out)}'
            argv = ['fly', '--out', str(folder), '--seeds', str(args.seeds), '--seed',
                    str(args.seed), '--seconds', str(args.seconds), '--gains', args.gains,
                    '--gain', args.gains.split(',')[0], '--scenario', scenario,
                    '--controllers', 'oracle', '--model', str(CAMERA),
                    *node_args(args, predicting=True)] + extra
            if cli.main(argv) != 0:
                sys.exit(f'fly failed: {name}')
            res = json.loads((folder / 'results.json').read_text())['controllers']
            cam, oracle = res['sugeno_camera'], res['oracle']
            out[name] = {n: {'in_view': m['in_view_fraction'], 'rms_all': m['bearing_rms_all_deg'],
                             'best_gain': m['best_gain']}
                         for n, m in (('prediction', cam), ('oracle', oracle))}
            out[name]['met'] = cam['in_view_fraction'] >= oracle['in_view_fraction']
    for name, v in out.items():
        p, o = v['prediction'], v['oracle']
        print(f"{name:36s} in view {p['in_view']:.2%} (oracle {o['in_view']:.2%}) rms_all "
              f"{p['rms_all']:.2f} (oracle {o['rms_all']:.2f}) {'met' if v['met'] else 'NOT met'}")
    print(f'{time.perf_counter() - t0:.0f} s; load average {os.getloadavg()[0]:.2f} at the end')
    print(json.dumps(out))


if __name__ == '__main__':
    main()
