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
Open-loop accuracy under ego-motion: a recorded flight read back by `extract`.

    .venv/bin/python bench/flight_accuracy.py [--seconds 120] [--seeds 3] [--offsets 0 20]

Flies the shipped Sugeno model in the default scenario, records each flight
as a rosbag2 recording (`fly --record`'s writer), labels it with `extract`
(motion capture interpolated at the detection stamps), predicts every sample
with the same model and bins the absolute error by the UAV's yaw rate at the
frame. With a camera-vs-motion-capture clock offset (`--camera-clock-offset-ms`)
the labels are taken at the wrong instant, and the error grows with the yaw
rate. The last line of stdout is one JSON object.
"""

import argparse
from dataclasses import fields
import json
from pathlib import Path
import sys
import tempfile

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fuzzy_yaw_ros import cli  # noqa: E402
from fuzzy_yaw_ros.core import load_model  # noqa: E402
from fuzzy_yaw_ros.data.csv_io import read_samples_csv  # noqa: E402
from fuzzy_yaw_ros.data.simulator import SimConfig  # noqa: E402
from fuzzy_yaw_ros.eval.flight import (controllers_from, FlightConfig, fly,  # noqa: E402
                                       in_process_node, make_scenario, write_flight_bag)
from fuzzy_yaw_ros.eval.flight_scene import scene_defaults  # noqa: E402
from fuzzy_yaw_ros.live import default_model_path, default_settings, PAPER_MODEL  # noqa: E402
import numpy as np  # noqa: E402

BINS = (0.0, 5.0, 15.0, 30.0, 60.0, 1e9)   # |yaw rate|, deg/s


def errors_by_rate(offset_ms, seconds, seeds, model, tmp):
    base = scene_defaults()
    errs, rates = [], []
    c = controllers_from([str(default_model_path(PAPER_MODEL))], [])[0]
    for seed in seeds:
        sim = SimConfig(**dict({f.name: getattr(base, f.name) for f in fields(base)},
                               seconds=seconds, seed=seed, camera_clock_offset_ms=offset_ms))
        scn = make_scenario(sim, FlightConfig())
        f = fly(scn, in_process_node(c, model, scn, default_settings()))
        bag = Path(tmp) / f'flight_{offset_ms:g}_{seed}'
        write_flight_bag(scn, f, bag)
        csv = Path(tmp) / f'flight_{offset_ms:g}_{seed}.csv'
        assert cli.main(['extract', str(bag), '--out', str(csv)]) == 0
        s = read_samples_csv(csv)
        stamps = np.array([float(r['stamp']) for r in s.rows]) - sim.start_epoch
        capture = stamps - offset_ms / 1e3
        rate = np.interp(capture, f.pose_t, np.abs(np.degrees(f.yaw_rate)))
        errs.append(np.abs(model.predict(s.X) - s.yaw_deg))
        rates.append(rate)
    return np.concatenate(errs), np.concatenate(rates)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=120.0)
    ap.add_argument('--seeds', type=int, default=3)
    ap.add_argument('--offsets', type=float, nargs='+', default=[0.0, 20.0],
                    help='camera clock offsets to try, ms')
    args = ap.parse_args()
    model = load_model(default_model_path(PAPER_MODEL))
    out = {'seconds': args.seconds, 'seeds': args.seeds, 'bins_deg_s': list(BINS[:-1]),
           'by_offset': {}}
    with tempfile.TemporaryDirectory() as tmp:
        for offset in args.offsets:
            err, rate = errors_by_rate(offset, args.seconds, range(args.seeds), model, tmp)
            rows = []
            for lo, hi in zip(BINS[:-1], BINS[1:]):
                sel = (rate >= lo) & (rate < hi)
                rows.append({'from_deg_s': lo, 'n': int(sel.sum()),
                             'mae_deg': float(err[sel].mean()) if sel.any() else None,
                             'p95_deg': float(np.percentile(err[sel], 95)) if sel.any() else None})
            out['by_offset'][f'{offset:g}'] = {'n': len(err), 'mae_deg': float(err.mean()),
                                               'bins': rows}
            print(f'camera clock offset {offset:g} ms: {len(err)} samples, MAE '
                  f'{err.mean():.3f} deg; by |yaw rate|:')
            for r, hi in zip(rows, BINS[1:]):
                span = f'{r["from_deg_s"]:g}-{hi:g}' if hi < 1e8 else f'>= {r["from_deg_s"]:g}'
                mae = '-' if r['mae_deg'] is None else f'{r["mae_deg"]:.3f}'
                p95 = '-' if r['p95_deg'] is None else f'{r["p95_deg"]:.3f}'
                print(f'  {span:>8s} deg/s: n {r["n"]:6d}  MAE {mae}  p95 {p95}')
    print(json.dumps(out))


if __name__ == '__main__':
    main()
