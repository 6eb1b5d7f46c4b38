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
The figure of docs/prediction.md: the tracker open loop, and the command law closed loop.

    .venv/bin/python bench/flight_prediction_figure.py [--out docs/fig_prediction.png]

Left: the node's pipeline on a synthetic turn (the UAV yaws left at 45 deg/s, the target
stands still, frames reach the node 60 ms after capture): the correction at capture time
(prediction off) lags the bearing at the publish time; with prediction (gyro on `imu`) it
is the bearing then. Right: one 20 s crossing flight of `fuzzy-yaw fly` (seed 1): the
oracle's P loop at its gain against the shipped camera model with prediction (P +
feed-forward, yaw_rate_command) at the same gain. A few seconds on one core.
"""

import argparse
import math
from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fuzzy_yaw_ros import live  # noqa: E402
from fuzzy_yaw_ros.eval.flight_node import IbvsModel  # noqa: E402
import numpy as np  # noqa: E402

EPOCH_NS = 1_700_000_000 * 10**9
W, H, HFOV = 640, 480, 60.0


def open_loop(prediction, rate_deg_s=45.0, latency_s=0.06, seconds=1.0):
    """Rows (publish time, published bearing, true bearing then) of the synthetic turn."""
    clock = [0.0]
    p = live.LivePipeline(IbvsModel(HFOV), live.default_settings(
        image_width=W, image_height=H, prediction=prediction),
        now_ns=lambda: EPOCH_NS + int(round(clock[0] * 1e9)), monotonic=lambda: clock[0])
    rows, t_gyro = [], 0.0
    for k in range(int(seconds * 30)):
        t_cap = k / 30.0
        clock[0] = t_cap + latency_s
        while prediction and t_gyro <= clock[0]:
            p.predictor.gyro('imu', EPOCH_NS + int(round(t_gyro * 1e9)),
                             math.radians(rate_deg_s))
            t_gyro += 0.005
        theta = -20.0 + rate_deg_s * t_cap
        cx = (0.5 + theta / HFOV) * W
        r = p.frame([live.Candidate('ugv', 0.9, (cx - 30, 200, cx + 30, 260))],
                    EPOCH_NS + int(round(t_cap * 1e9)))
        rows.append((clock[0], -math.degrees(r.value), -20.0 + rate_deg_s * clock[0]))
    return np.array(rows)


def closed_loop():
    """Fly the oracle and the camera model with prediction on one crossing (gain 8)."""
    from dataclasses import fields
    from fuzzy_yaw_ros.core import load_model
    from fuzzy_yaw_ros.data.simulator import SimConfig
    from fuzzy_yaw_ros.eval.flight import (controllers_from, FlightConfig, fly,
                                           in_process_node, make_scenario)
    from fuzzy_yaw_ros.eval.flight_scene import scene_defaults
    base = scene_defaults()
    sim = SimConfig(**dict({f.name: getattr(base, f.name) for f in fields(base)},
                           seconds=20.0, seed=1))
    scn = make_scenario(sim, FlightConfig(scenario='crossing', gain=8.0))
    camera = str(live.default_model_path('sugeno_camera.json'))
    out = {}
    for c in controllers_from([camera], ['oracle']):
        model = load_model(c.model_path) if c.law == 'model' else None
        settings = live.default_settings(prediction=c.law == 'model')
        out[c.name] = fly(scn, in_process_node(c, model, scn, settings))
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', default='docs/fig_prediction.png')
    args = parser.parse_args(argv)
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, (a, b) = plt.subplots(1, 2, figsize=(11.0, 3.8), dpi=110)
    off, on = open_loop(False), open_loop(True)
    a.plot(off[:, 0], off[:, 2], color='black', lw=1.2, label='true bearing at publish time')
    a.plot(off[:, 0], off[:, 1], 'o', ms=3, color='tab:red',
           label=f'prediction off (capture time): {np.mean(off[5:, 1] - off[5:, 2]):+.2f} deg')
    a.plot(on[:, 0], on[:, 1], 'x', ms=4, color='tab:blue',
           label=f'prediction on (publish time): {np.mean(on[5:, 1] - on[5:, 2]):+.2f} deg')
    a.set_xlabel('time (s)')
    a.set_ylabel('bearing (deg, + = right)')
    a.set_title('open loop: UAV yawing left 45 deg/s, static target,\n60 ms capture -> node',
                fontsize=9)
    a.legend(fontsize=7, loc='upper left')
    a.grid(alpha=0.3)
    flights = closed_loop()
    for name, color in (('oracle', 'tab:red'), ('sugeno_camera', 'tab:blue')):
        f = flights[name]
        rms = math.sqrt(np.mean(f.bearing_deg ** 2))
        label = ('oracle, P at capture' if name == 'oracle' else
                 'camera model, prediction: P + feed-forward')
        b.plot(f.frame_t, f.bearing_deg, lw=0.8, color=color,
               label=f'{label}: RMS {rms:.2f} deg')
    b.set_xlabel('time (s)')
    b.set_ylabel('true bearing of the UGV (deg)')
    b.set_title('closed loop: fuzzy-yaw fly --scenario crossing, gain 8 /s, seed 1', fontsize=9)
    b.legend(fontsize=7, loc='upper left')
    b.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.out)
    print(f'wrote {args.out}')


if __name__ == '__main__':
    main()
