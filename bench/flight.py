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
Speed of `fuzzy-yaw fly` in-process: one 120 s flight per controller, wall time each.

    .venv/bin/python bench/flight.py [--seconds 120] [--seed 0] [--repeats 3]

Each controller flies the default scenario (the fly command's defaults) on
one core; the time is the median over --repeats flights of the same seed
(scenario drawing included, model loading not). The target is < 10 s per
120 s of flight. The last line of stdout is one JSON object.
"""

import argparse
from dataclasses import fields
import json
from pathlib import Path
import platform
import statistics
import sys
import time

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fuzzy_yaw_ros.core import load_model  # noqa: E402
from fuzzy_yaw_ros.data.simulator import SimConfig  # noqa: E402
from fuzzy_yaw_ros.eval.flight import (controllers_from, flight_metrics,  # noqa: E402
                                       FlightConfig, fly, in_process_node, make_scenario)
from fuzzy_yaw_ros.eval.flight_scene import scene_defaults  # noqa: E402
from fuzzy_yaw_ros.live import default_model_path, default_settings  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=120.0)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--repeats', type=int, default=3)
    args = ap.parse_args()
    params = Path(default_model_path()).parent
    base = scene_defaults()
    sim = SimConfig(**dict({f.name: getattr(base, f.name) for f in fields(base)},
                           seconds=args.seconds, seed=args.seed))
    controllers = controllers_from([params / 'sugeno.json', params / 'mamdani.json'],
                                   ['oracle', 'pinhole', 'none'])
    out = {'seconds': args.seconds, 'seed': args.seed, 'python': platform.python_version(),
           'machine': platform.machine(), 'wall_s': {}, 'in_view_fraction': {}}
    for c in controllers:
        model = load_model(c.model_path) if c.law == 'model' else None
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            scn = make_scenario(sim, FlightConfig())
            f = fly(scn, in_process_node(c, model, scn, default_settings()))
            times.append(time.perf_counter() - t0)
        out['wall_s'][c.name] = statistics.median(times)
        out['in_view_fraction'][c.name] = flight_metrics(f)['in_view_fraction']
        print(f'{c.name:8s} {args.seconds:g} s of flight in {out["wall_s"][c.name]:.2f} s '
              f'(median of {args.repeats}; {args.seconds / out["wall_s"][c.name]:.0f}x real '
              f'time), in view {out["in_view_fraction"][c.name]:.1%}')
    print(json.dumps(out))


if __name__ == '__main__':
    main()
