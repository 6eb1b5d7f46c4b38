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

"""`fuzzy-yaw benchmark`: the paper's evaluation (scikit-learn, matplotlib imported when run)."""

import os
import sys
import time
from typing import Any

from . import argtypes
from .argtypes import add_force_argument
from .options import add_source_arguments
from ..atomic import atomic_write_text, staged_directory
from ..data.cameras import dropped_rays_text, usable_camera_samples
from ..data.csv_io import write_rows_csv
from ..data.digest import sha256_of
from ..data.sources import load_samples, SAMPLE_INPUTS
from ..eval import figures as figs, report
from ..eval.benchmark import (DEFAULT_MIN_TIMING_S, model_label, MODEL_NAMES, parse_models,
                              PINHOLE, run_benchmark)
from ..eval.extras import require_eval_extra
from ..outdir import check_out_dir, write_marker
from ..progress import StepBar

DEFAULT_OUT = 'benchmark'


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        'benchmark', help="the paper's evaluation: 5 seeded 70/30 splits, fuzzy models and "
        'baselines, tables, figures and a report',
        description="Run the paper's protocol (split k uses seed SEED+k, 70/30, everything "
        'fitted on the train split) for the Mamdani and Takagi-Sugeno models and the '
        'scikit-learn baselines; write DIR/results.json, DIR/report.md and the figures.')
    add_source_arguments(p)
    p.add_argument('--splits', type=argtypes.count, default=5,
                   help='number of random splits (default 5)')
    p.add_argument('--seed', type=argtypes.seed, default=0,
                   help='seed of split 0; split k uses seed+k (default 0)')
    p.add_argument('--models', default=','.join(MODEL_NAMES),
                   help=f'comma-separated subset of {",".join(MODEL_NAMES)} (default: all), '
                   'plus pinhole: the calibrated pinhole bearing, no training (needs the '
                   'camera intrinsics)')
    p.add_argument('--out', default=DEFAULT_OUT, metavar='DIR',
                   help=f'output directory (default ./{DEFAULT_OUT}); one an earlier '
                   'benchmark wrote is replaced, any other is refused (see --force)')
    add_force_argument(p)
    p.add_argument('--min-timing-seconds', type=argtypes.non_negative,
                   default=DEFAULT_MIN_TIMING_S, metavar='S',
                   help='repeat each batch inference for at least S seconds '
                   f'(and 3 runs) before taking the median (default {DEFAULT_MIN_TIMING_S})')
    p.set_defaults(func=cmd_benchmark, **argtypes.paths(inputs=SAMPLE_INPUTS, outputs=('out',),
                                                        directories=('out',)))


def _benchmark_progress(bar, splits, models):
    """Return run_benchmark's progress callback: the bar on a TTY, else a stderr line per split."""
    t0 = time.perf_counter()

    def on_event(event, **info):
        if event == 'model' and bar.shown:
            bar.step(f"split {info['split'] + 1}/{splits} {model_label(info['model'])}")
        elif event == 'split' and not bar.shown:
            s = info['result']
            parts = ', '.join(f"{m} {s['models'][m]['mae']:.3f}" for m in models)
            print(f"split {s['index']} [{s['index'] + 1}/{splits}] (seed {s['seed']}, "
                  f"{s['n_train']} train / {s['n_test']} test): MAE {parts} deg "
                  f'[{time.perf_counter() - t0:.1f} s]', file=sys.stderr, flush=True)
    return on_event


def _pinhole_bearing(samples, models):
    """
    Return (samples, pinhole bearings, dropped counts); (samples, None, None) without pinhole.

    Boxes whose ray has no level-frame bearing (beyond nadir, behind the camera)
    are left out of the whole benchmark, every model alike, and counted on stderr.
    """
    if PINHOLE not in models:
        return samples, None, None
    n = len(samples)
    samples, features, dropped = usable_camera_samples(samples, '--models pinhole')
    if dropped:
        print(f'note: {dropped_rays_text(dropped, n)}', file=sys.stderr)
    return samples, features[:, 0], dropped


def cmd_benchmark(args: Any) -> None:
    models = parse_models(args.models)
    require_eval_extra('the benchmark', models)
    check_out_dir(args.out, 'benchmark', args.force)
    samples, bearing, dropped = _pinhole_bearing(load_samples(args), models)

    meta = {'source': samples.source, 'n_samples': len(samples)}
    if args.csv:
        meta['csv_sha256'] = sha256_of(args.csv)
    if args.bags:
        meta['bags'] = list(args.bags)
    meta.update(samples.provenance or {})
    meta['command'] = argtypes.recorded_command(args)
    if dropped:
        meta['dropped_no_bearing'] = dropped

    t_start = time.perf_counter()
    bar = StepBar(args.splits * len(models), desc='benchmark', unit='fit')
    try:
        result, extras = run_benchmark(samples.X, samples.yaw_deg, seed=args.seed,
                                       splits=args.splits, models=models,
                                       min_timing_s=args.min_timing_seconds,
                                       progress=_benchmark_progress(bar, args.splits, models),
                                       bearing=bearing,
                                       jobs=args.jobs)
    finally:
        bar.close()
    t_models = time.perf_counter() - t_start

    out = args.out
    with staged_directory(out) as tmp_dir:
        write_marker(tmp_dir, 'benchmark')
        figures, qualitative_rows = figs.make_figures(tmp_dir, result, extras, samples)
        _write_predictions(os.path.join(tmp_dir, 'predictions.csv'), samples, extras)
        result['protocol']['elapsed_s'] = {'models': t_models,
                                           'total': time.perf_counter() - t_start}
        atomic_write_text(os.path.join(tmp_dir, 'report.md'),
                          report.report_markdown(result, meta, qualitative_rows, figures))
        # results.json last: its presence marks a complete benchmark directory.
        atomic_write_text(os.path.join(tmp_dir, 'results.json'),
                          report.results_json(result, meta, qualitative_rows, figures))
    print(report.terminal_table(result))
    print(f'representative split {result["protocol"]["representative_split"]}; '
          f'{time.perf_counter() - t_start:.1f} s in all')
    print(f'report: {os.path.join(out, "report.md")}  results: '
          f'{os.path.join(out, "results.json")}')


def _write_predictions(path, samples, extras):
    """Return the representative split's test rows with every model's prediction."""
    test = samples.subset(extras['test_idx'])
    rows = test.to_rows()
    names = list(extras['pred'])
    for i, row in enumerate(rows):
        row['dataset_row'] = str(int(extras['test_idx'][i]))
        for name in names:
            row[f'pred_{name}_deg'] = repr(float(extras['pred'][name][i]))
    fields = ['dataset_row'] + [k for k in rows[0] if k != 'dataset_row']
    write_rows_csv(path, fields, rows)
