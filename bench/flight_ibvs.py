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
What the `ibvs` / camera model ratio measures: each flight's error by frame, and the open loop.

    .venv/bin/python bench/flight_ibvs.py [--seeds 10] [--seed 0] [--seconds 20] [--gain 8]
        [--ibvs-gains 10] [--oracle-gains 6.5] [--fly-args '--hfov-deg 90 ...']

Flies, in process on the same seeds with the settings of bench/flight_targets.py (every node
gated, the realism defaults, `mixed`), the oracle, the shipped camera model (prediction off)
and `ibvs` at --gain; `ibvs` again at each of --ibvs-gains (10 = 8 / 0.8: the image law reads
about 0.8 of the level bearing on the default camera, and in a P loop a scale on the answer is
a scale on the gain) and the oracle at each of --oracle-gains (6.5 = 0.8 x 8: a perfect
estimator at the image law's effective gain). Splits each flight's frames into: answered (the
node answered the UGV's own box) and steady, answered within 1 s after a stretch of >= 5
frames without an answer (a coast's or a loss's aftermath), in view without an answer
(coast), out of view; prints each class's share of frames and of the squared bearing error
(bearing_rms_all_deg's), and the paired per-seed ratios (mean with its t interval,
Hodges-Lehmann with its signed-rank interval) over all frames and over the steady answered
frames. Then the open loop on every UGV box of the three flights at --gain, by |c_x - 0.5|:
the mean |answer - true bearing at capture| of the camera model and of the image law on the
same boxes, and the law's slope against the truth. The last line of stdout is one JSON object.
"""

import argparse
from dataclasses import replace
import json
from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fuzzy_yaw_ros import cli  # noqa: E402
from fuzzy_yaw_ros.cli.data import scene_from_args  # noqa: E402
from fuzzy_yaw_ros.cli.fly import flight_from_args, node_settings  # noqa: E402
from fuzzy_yaw_ros.core import load_model  # noqa: E402
from fuzzy_yaw_ros.core.camera_one import camera_features_one  # noqa: E402
from fuzzy_yaw_ros.core.conventions import TO_RIGHT  # noqa: E402
from fuzzy_yaw_ros.core.features import box_features_one  # noqa: E402
from fuzzy_yaw_ros.data.simulator import SimConfig  # noqa: E402
from fuzzy_yaw_ros.eval.flight import controllers_from, fly, in_process_node  # noqa: E402
from fuzzy_yaw_ros.eval.flight import make_scenario  # noqa: E402
from fuzzy_yaw_ros.eval.flight_node import through_message  # noqa: E402
from fuzzy_yaw_ros.eval.flight_scene import scene_camera  # noqa: E402
from fuzzy_yaw_ros.eval.flight_stats import ratio_stats  # noqa: E402
import numpy as np  # noqa: E402

CAMERA = str(Path(__file__).resolve().parents[1] / 'params' / 'sugeno_camera.json')
MODEL = Path(CAMERA).stem
CLASSES = ('answered, steady', 'answered, <= 1 s after a gap', 'in view, no answer',
           'out of view')
BINS = (0.0, 0.02, 0.05, 0.1, 0.2, 0.5)


def frame_classes(answered, in_view, t, gap=5, after_s=1.0):
    """
    Boolean masks of CLASSES over a flight's frames (a partition).

    answered: the node answered the frame's UGV box; a frame answered within after_s of the
    end of a stretch of at least `gap` frames without an answer is 'after a gap'.
    """
    answered, in_view, t = (np.asarray(x) for x in (answered, in_view, t))
    after = np.zeros(len(answered), dtype=bool)
    missing = np.flatnonzero(~answered)
    if len(missing):
        breaks = np.flatnonzero(np.diff(missing) > 1)
        starts = np.r_[missing[0], missing[breaks + 1]]
        ends = np.r_[missing[breaks], missing[-1]] + 1      # the first frame after the stretch
        for a, b in zip(starts, ends):
            if b - a >= gap and b < len(t):
                after |= (t >= t[b]) & (t < t[b] + after_s)
    after &= answered
    return dict(zip(CLASSES, (answered & ~after, after, ~answered & in_view, ~in_view)))


def open_loop(flight, camera, pipeline, model, hfov_deg):
    """(c_x, camera model's answer, image law's answer) per frame of a flight, NaN: no UGV box."""
    n = len(flight.frame_t)
    out = np.full((3, n), np.nan)
    for k in np.flatnonzero(np.isfinite(flight.ugv_box[:, 0])):
        box = through_message(tuple(flight.ugv_box[k]))
        c_x = box_features_one(*box, camera.width, camera.height)[0]
        f = camera_features_one(*box, pipeline.camera)
        theta = model.predict_one(f[0], f[2], f[3], f[4], pipeline._own, f[5])
        out[:, k] = c_x, theta * TO_RIGHT[model.label_mode], (c_x - 0.5) * hfov_deg
    return out


def fly_seed(plan, seed, runs):
    """Fly one seed's runs [(controller, gain)]; return {(name, gain): per-frame arrays}."""
    sim, fc, settings, model = plan['sim'], plan['fc'], plan['settings'], plan['model']
    base = make_scenario(replace(sim, seed=seed), fc)
    camera = scene_camera(base.sim)
    reader = in_process_node(plan['controllers'][MODEL], model, base, settings)
    reader.camera_info(0.0, camera)          # the node's camera mode, for the open loop
    hfov = in_process_node(plan['controllers']['ibvs'], None, base, settings).model.hfov_deg
    out = {}
    for name, gain in runs:
        scn = replace(base, flight=replace(fc, gain=gain))
        f = fly(scn, in_process_node(plan['controllers'][name], model if name == MODEL else None,
                                     scn, settings))
        c_x, ol_model, ol_ibvs = open_loop(f, camera, reader.pipeline, model, hfov)
        answered = np.isfinite(f.ugv_box[:, 0]) & np.isfinite(f.estimate_deg)
        out[(name, gain)] = {'t': f.frame_t, 'bearing': f.bearing_deg, 'est': f.estimate_deg,
                             'answered': answered, 'in_view': f.in_view, 'c_x': c_x,
                             'ol_model': ol_model, 'ol_ibvs': ol_ibvs}
    return out


def classes_summary(seeds):
    """One run over its seeds: each class's frames and share of squared error; per-seed RMS."""
    sq, n, err, per_seed = dict.fromkeys(CLASSES, 0.0), dict.fromkeys(CLASSES, 0), [], []
    for r in seeds:
        b2 = r['bearing'] ** 2
        masks = frame_classes(r['answered'], r['in_view'], r['t'])
        for c, m in masks.items():
            sq[c] += float(b2[m].sum())
            n[c] += int(m.sum())
        steady = masks[CLASSES[0]]
        err.append(r['est'][steady] - r['bearing'][steady])
        per_seed.append({'all': float(np.sqrt(b2.mean())),
                         'steady': float(np.sqrt(b2[steady].mean()))})
    total, frames, err = sum(sq.values()), sum(n.values()), np.concatenate(err)
    return {'bearing_rms_all_deg': float(np.sqrt(total / frames)),
            'classes': {c: {'frames': n[c] / frames, 'sq_error_share': sq[c] / total,
                            'rms_deg': float(np.sqrt(sq[c] / n[c])) if n[c] else 0.0}
                        for c in CLASSES},
            'steady_answer_error_deg': float(np.abs(err).mean()), 'per_seed': per_seed}


def paired(a, b):
    """Paired per-seed ratios a / b over all frames and over the steady answered frames."""
    out = {}
    for key in ('all', 'steady'):
        r = ratio_stats([s[key] for s in a['per_seed']], [s[key] for s in b['per_seed']])
        out[key] = {k: r[k] for k in ('ratio', 'ratio_ci95', 'ratio_hl', 'ratio_hl_ci95')}
    return out


def open_loop_bins(flights):
    """Every UGV box of the flights, by |c_x - 0.5|: boxes, mean |error| of each, law's slope."""
    cat = {k: np.concatenate([f[k] for f in flights])
           for k in ('c_x', 'bearing', 'ol_model', 'ol_ibvs')}
    ok = np.isfinite(cat['c_x'])
    c_x, truth, m, i = (cat[k][ok] for k in ('c_x', 'bearing', 'ol_model', 'ol_ibvs'))
    u, rows = np.abs(c_x - 0.5), []
    for lo, hi in zip(BINS[:-1], BINS[1:]):
        s = (u >= lo) & (u < hi)
        if s.sum() > 2:
            rows.append({'bin': [lo, hi], 'boxes': float(s.mean()),
                         'true_abs_mean_deg': float(np.abs(truth[s]).mean()),
                         'model_abs_error_deg': float(np.abs(m[s] - truth[s]).mean()),
                         'ibvs_abs_error_deg': float(np.abs(i[s] - truth[s]).mean()),
                         'ibvs_slope': float(np.polyfit(truth[s], i[s], 1)[0])})
    return {'bins': rows, 'model_abs_error_deg': float(np.abs(m - truth).mean()),
            'ibvs_abs_error_deg': float(np.abs(i - truth).mean()),
            'ibvs_slope': float(np.polyfit(truth, i, 1)[0]),
            'model_slope': float(np.polyfit(truth, m, 1)[0])}


def make_plan(args):
    """Return the flights' scene, loop and node (fly's options, the benchmark's node settings)."""
    fly_args = cli.build_parser().parse_args(
        ['fly', '--out', 'unused', '--seconds', str(args.seconds), '--gain', str(args.gain),
         '--node-param', 'prediction_association=gated'] + args.fly_args.split())
    controllers = controllers_from([CAMERA], ['oracle', 'ibvs'])
    return {'sim': SimConfig(**scene_from_args(fly_args)).validate(),
            'fc': flight_from_args(fly_args), 'settings': node_settings(fly_args),
            'model': load_model(CAMERA), 'controllers': {c.name: c for c in controllers}}


def report(out):
    """Print the summary (the JSON follows)."""
    for run, s in out['runs'].items():
        print(f"{run}: bearing_rms_all_deg {s['bearing_rms_all_deg']:.3f}, steady answers "
              f"{s['steady_answer_error_deg']:.3f} deg off")
        for c, v in s['classes'].items():
            print(f"    {c:30s} frames {v['frames']:6.1%}  squared error "
                  f"{v['sq_error_share']:6.1%}  RMS {v['rms_deg']:6.2f}")
    for pair, v in out['paired'].items():
        for key, r in v.items():
            ci, hci = r['ratio_ci95'] or [np.nan] * 2, r['ratio_hl_ci95'] or [np.nan] * 2
            print(f"{pair:36s} {key:6s} t {r['ratio']:.3f} [{ci[0]:.3f}, {ci[1]:.3f}]  "
                  f"HL {r['ratio_hl']:.3f} [{hci[0]:.3f}, {hci[1]:.3f}]")
    ol = out['open_loop']
    for b in ol['bins']:
        print(f"|c_x - 0.5| {b['bin'][0]:.2f}-{b['bin'][1]:.2f}: boxes {b['boxes']:6.1%}  "
              f"|true| {b['true_abs_mean_deg']:5.2f}  model {b['model_abs_error_deg']:.3f}  "
              f"ibvs {b['ibvs_abs_error_deg']:.3f} deg off  ibvs slope {b['ibvs_slope']:.3f}")
    print(f"every box: model {ol['model_abs_error_deg']:.3f}, ibvs {ol['ibvs_abs_error_deg']:.3f}"
          f" deg off; slopes {ol['model_slope']:.3f}, {ol['ibvs_slope']:.3f}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seeds', type=int, default=10)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--seconds', type=float, default=20.0)
    parser.add_argument('--gain', type=float, default=8.0)
    parser.add_argument('--ibvs-gains', default='10')
    parser.add_argument('--oracle-gains', default='6.5')
    parser.add_argument('--fly-args', default='', help='more fly options (one string)')
    args = parser.parse_args(argv)
    plan = make_plan(args)
    g = args.gain
    runs = [('oracle', g), (MODEL, g), ('ibvs', g)]
    more = [(n, float(x)) for n, gains in (('ibvs', args.ibvs_gains),
                                           ('oracle', args.oracle_gains))
            for x in gains.split(',') if x.strip()]
    runs += more
    flown = [fly_seed(plan, args.seed + i, runs) for i in range(args.seeds)]
    summary = {f'{n}@{gain:g}': classes_summary([s[(n, gain)] for s in flown])
               for n, gain in runs}
    model, oracle = f'{MODEL}@{g:g}', f'oracle@{g:g}'
    pairs = {f'{model} / {oracle}': paired(summary[model], summary[oracle])}
    for n, gain in [('ibvs', g)] + more:
        for ref in (model, oracle) if n == 'ibvs' else (oracle,):
            pairs[f'{n}@{gain:g} / {ref}'] = paired(summary[f'{n}@{gain:g}'], summary[ref])
    out = {'seeds': [args.seed, args.seed + args.seeds - 1], 'gain': g,
           'fly_args': args.fly_args, 'runs': summary, 'paired': pairs,
           'open_loop': open_loop_bins([s[r] for s in flown for r in runs[:3]])}
    report(out)
    print(json.dumps(out))


if __name__ == '__main__':
    main()
