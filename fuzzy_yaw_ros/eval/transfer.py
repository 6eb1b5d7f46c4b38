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

"""`fuzzy-yaw transfer`: each model fitted on each session, its MAE on every other (trainer.md)."""

import dataclasses
import json
import os
import sys
from typing import Any, Sequence

import numpy as np

from .extras import require_eval_extra
from .protocol import split_indices
from ..atomic import atomic_open, atomic_write_text, staged_directory
from ..core.camera import AT_BORDER
from ..core.camera_interval import coverage_floor, MIN_INTERIOR
from ..core.camera_sugeno import CameraSugenoYaw
from ..core.sugeno import SugenoYaw
from ..core.uncertainty import coverage, difficulty_deciles, narrowest_width
from ..data.cameras import (platform_known, predict_samples, sample_cameras, sample_inputs,
                            samples_camera_features, usable_camera_samples)
from ..data.csv_io import read_samples_csv
from ..data.sources import config_from_args, max_message_bytes
from ..data.uncertainty import (fit_camera_interval, fit_interval, interior_scores,
                                interval_metrics, sample_half_widths)
from ..errors import InputError
from ..outdir import check_out_dir, write_marker
from ..parallel import run_tasks

MODELS = ('sugeno', 'camera', 'pinhole')
# Labelled frames of the test camera a recalibration gets (drawn at random, seeded); its
# coverage is reported on the other rows, apart from the no-label numbers.
RECALIBRATION_FRAMES = 100
LABELS = {'sugeno': 'Sugeno, paper features', 'camera': 'Sugeno, camera features',
          'pinhole': 'pinhole bearing (no training)'}


def _fit(name, samples):
    """Return a model fitted on samples (None for the pinhole bearing), interval calibrated."""
    if name == 'pinhole':
        return None
    if name == 'camera':
        make, inputs = CameraSugenoYaw, samples_camera_features(samples)
    else:
        make, inputs = SugenoYaw, samples.X
    model = make().fit(inputs, samples.yaw_deg)
    if name == 'camera':
        model.platform_geometry_ = platform_known(samples)
    model.interval_ = fit_interval(make, model, inputs, samples.yaw_deg)
    if name == 'camera':
        model.camera_interval_ = fit_camera_interval(model, samples, inputs)
    model.cameras_ = sample_cameras(samples)
    return model


def _scores(name, model, samples):
    """
    Return (MAE, 90 % coverage, mean width, narrowest widths) of a model on samples.

    The interval is the model's own on its training camera, the other cameras'
    interval elsewhere (data.uncertainty.sample_half_widths). The narrowest widths
    (core.uncertainty.narrowest_width, oracles reading the test errors): one
    half-width for all rows, and one per decile of the model's half-width and
    border flag: what any interval of that kind reaches at best.
    """
    if name == 'pinhole':
        pred = samples_camera_features(samples)[:, 0]
        return float(np.mean(np.abs(pred - samples.yaw_deg))), None, None, None
    inputs = sample_inputs(model, samples)
    pred = predict_samples(model, samples, inputs)[0]
    m = interval_metrics(model, inputs, samples.yaw_deg, pred, samples)
    err = pred - samples.yaw_deg
    groups = difficulty_deciles(sample_half_widths(model, samples, inputs)) * 2
    if inputs.shape[1] > AT_BORDER:
        groups = groups + (inputs[:, AT_BORDER] > 0)
    narrowest = (narrowest_width(err), narrowest_width(err, groups))
    return (float(np.mean(np.abs(err))), m['interval_coverage_90'],
            m['interval_width_90_deg'], narrowest)


def recalibrated_scores(model: Any, samples: Any, seed: int = 0,
                        frames: int = RECALIBRATION_FRAMES) -> tuple[float, float] | None:
    """
    Return (coverage, mean width) after a recalibration on `frames` labelled test rows.

    Split conformal on the new camera (data.uncertainty.fit_camera_interval on the
    labelled rows): the frames drawn at random (seeded) calibrate the quantiles, the
    rest are scored.
    None for a model without a camera_interval_ or a session with too few rows.
    """
    if getattr(model, 'camera_interval_', None) is None or len(samples) < 2 * frames:
        return None
    inputs = sample_inputs(model, samples)
    order = np.random.default_rng(seed).permutation(len(samples))
    labelled, rest = np.sort(order[:frames]), np.sort(order[frames:])
    interval = fit_camera_interval(model, samples.subset(labelled), inputs[labelled],
                                   fallback=model.camera_interval_)
    if interval is None:        # fewer than 10 of the labelled boxes inside the image
        return None
    test = samples.subset(rest)
    pred = predict_samples(model, test, inputs[rest])[0]
    hw = sample_half_widths(model, test, inputs[rest], interval)
    assert hw is not None      # a camera_interval_ comes with the model's own interval
    return coverage(test.yaw_deg, pred, hw)


def run_transfer(sessions: Sequence[tuple[str, Any]],
                 models: tuple[str, ...] = MODELS,
                 seed: int = 0) -> dict[str, Any]:
    """
    {model: [[MAE train i -> test j]]} and per-session info for named Samples.

    `sessions`: list of (name, Samples), each with known cameras.
    """
    # Every session needs its intrinsics; boxes without a level-frame bearing (beyond nadir,
    # behind the camera) are dropped for every model alike and counted per session.
    usable = [(name, usable_camera_samples(s, 'transfer')) for name, s in sessions]
    dropped = [counts for _, (_, _, counts) in usable]
    sessions = [(name, s) for name, (s, _, _) in usable]
    n = len(sessions)
    matrix, cover, width, narrow = ({m: [[None] * n for _ in range(n)] for m in models}
                                    for _ in range(4))
    recal: list[list[Any]] = [[None] * n for _ in range(n)]
    scores = []                 # the camera model's interior scores on its training rows
    for i, (_, train) in enumerate(sessions):
        fitted = {m: _fit(m, train) for m in models}
        if fitted.get('camera') is not None:
            scores.append(interior_scores(fitted['camera'], train,
                                          sample_inputs(fitted['camera'], train)))
        tr, te = split_indices(len(train), seed, 0.7)
        own = {m: _fit(m, train.subset(tr)) for m in models}
        for j, (_, test) in enumerate(sessions):
            for m in models:
                matrix[m][i][j], cover[m][i][j], width[m][i][j], narrow[m][i][j] = (
                    _scores(m, own[m], train.subset(te)) if i == j
                    else _scores(m, fitted[m], test))
            if i != j and 'camera' in fitted:
                recal[i][j] = recalibrated_scores(fitted['camera'], test, seed)
    trained = [m for m in models if m != 'pinhole']
    cover, width, narrow = ({m: v[m] for m in trained} for v in (cover, width, narrow))
    info = [{'name': name, 'n_samples': len(s), 'dropped_no_bearing': lost,
             'cameras': [dict(c.to_dict(), n_samples=k) for c, k in sample_cameras(s)]}
            for (name, s), lost in zip(sessions, dropped)]
    return {'models': list(models), 'labels': {m: LABELS[m] for m in models},
            'sessions': info, 'mae_deg': matrix, 'split_seed': seed,
            'interval_coverage_90': cover, 'interval_width_90_deg': width,
            'narrowest_width_90_deg': narrow,
            'recalibrated_interval_90': {'frames': RECALIBRATION_FRAMES, 'camera': recal},
            'interval_sampling_floor': _floor(scores),
            'summary': summarize(matrix, cover, width, narrow, recal)}


def _floor(scores):
    """Return coverage_floor of the camera model's sessions, or None (fewer than two)."""
    usable = [s for s in scores if len(s) >= MIN_INTERIOR]
    return coverage_floor(usable) if len(usable) >= 2 and len(usable) == len(scores) else None


def summarize(matrix, cover=None, width=None, narrow=None, recal=None):
    """
    Off-diagonal mean/worst per model, in-camera mean, and pairs not below the pinhole.

    With the interval matrices: the off-diagonal coverage range and mean width / MAE;
    with the narrowest widths, their least ratio to the MAE (one width, grouped);
    with `recal` (the camera model's [[(coverage, width) or None]] after a
    recalibration on labelled test frames), its range, apart from the no-label one.
    """
    out = {}
    pin = matrix.get('pinhole')
    for m, rows in matrix.items():
        n = len(rows)
        off = [rows[i][j] for i in range(n) for j in range(n) if i != j]
        entry = {'off_diagonal_mean': float(np.mean(off)) if off else None,
                 'off_diagonal_worst': float(np.max(off)) if off else None,
                 'in_camera_mean': float(np.mean([rows[i][i] for i in range(n)]))}
        if pin is not None and m != 'pinhole':
            entry['pairs_not_below_pinhole'] = [
                [i, j] for i in range(n) for j in range(n)
                if i != j and not rows[i][j] < pin[i][j]]
        if cover is not None and m in cover and off:
            c = [cover[m][i][j] for i in range(n) for j in range(n) if i != j]
            w = [width[m][i][j] / rows[i][j] for i in range(n) for j in range(n) if i != j]
            entry.update(coverage_off_diagonal_min=float(np.min(c)),
                         coverage_off_diagonal_max=float(np.max(c)),
                         width_over_mae_off_diagonal_mean=float(np.mean(w)))
        if narrow is not None and m in narrow and off:
            for k, key in enumerate(('one_width', 'grouped')):
                r = [narrow[m][i][j][k] / rows[i][j] for i in range(n) for j in range(n)
                     if i != j]
                entry[f'narrowest_{key}_over_mae_off_diagonal_min'] = float(np.min(r))
                entry[f'narrowest_{key}_over_mae_off_diagonal_mean'] = float(np.mean(r))
        pairs = [(recal[i][j], rows[i][j]) for i in range(n) for j in range(n)
                 if m == 'camera' and recal is not None and recal[i][j] is not None]
        if pairs:
            entry.update(recalibrated_coverage_off_diagonal_min=min(c for (c, _), _ in pairs),
                         recalibrated_coverage_off_diagonal_max=max(c for (c, _), _ in pairs),
                         recalibrated_width_over_mae_off_diagonal_mean=float(
                             np.mean([w / mae for (_, w), mae in pairs])))
        out[m] = entry
    return out


def report_text(results: dict[str, Any]) -> str:
    """Return the markdown report: one MAE matrix per model and the summary."""
    names = [s['name'] for s in results['sessions']]
    lines = ['# Camera transfer', '',
             'MAE in degrees. Row: the session a model was fitted on; column: the session it '
             'is evaluated on. Diagonal: in-camera, the 70/30 split (seed '
             f'{results["split_seed"]}), fitted on the train rows only.', '', '## Sessions', '']
    for s in results['sessions']:
        cams = '; '.join(_camera_text(c) for c in s['cameras'])
        lost = s.get('dropped_no_bearing')
        gone = (f' ({sum(lost.values())} boxes without a level-frame bearing dropped: '
                f'{", ".join(f"{k} {v}" for k, v in lost.items())})' if lost else '')
        lines.append(f'- **{s["name"]}**: {s["n_samples"]} samples, {cams}{gone}')
    for m in results['models']:
        rows = results['mae_deg'][m]
        lines += ['', f'## {results["labels"][m]}', '',
                  '| train \\ test | ' + ' | '.join(names) + ' |',
                  '|---|' + '---|' * len(names)]
        for name, row in zip(names, rows):
            lines.append(f'| {name} | ' + ' | '.join(f'{v:.3f}' for v in row) + ' |')
        s = results['summary'][m]
        extra = ''
        if 'pairs_not_below_pinhole' in s:
            extra = (f'; pairs not below the pinhole bearing: '
                     f'{len(s["pairs_not_below_pinhole"])}')
        if s['off_diagonal_mean'] is not None:
            lines += ['', f'Off-diagonal mean {s["off_diagonal_mean"]:.3f}, worst '
                      f'{s["off_diagonal_worst"]:.3f}; in-camera mean '
                      f'{s["in_camera_mean"]:.3f}{extra}.']
        if 'coverage_off_diagonal_min' in s:
            lines += ['', f'90 % interval coverage off the diagonal '
                      f'{s["coverage_off_diagonal_min"]:.3f} .. '
                      f'{s["coverage_off_diagonal_max"]:.3f}; mean width / MAE '
                      f'{s["width_over_mae_off_diagonal_mean"]:.2f}.']
        floor = results.get('interval_sampling_floor')
        if m == 'camera' and floor:
            lines += ['', floor_text(floor)]
        if 'narrowest_grouped_over_mae_off_diagonal_min' in s:
            lines += ['', 'Narrowest 90 % interval any calibration could give (it reads the '
                      'test errors): one width / MAE at least '
                      f'{s["narrowest_one_width_over_mae_off_diagonal_min"]:.2f}, one per '
                      'decile of the half-width and border flag at least '
                      f'{s["narrowest_grouped_over_mae_off_diagonal_min"]:.2f}.']
        if 'recalibrated_coverage_off_diagonal_min' in s:
            lines += ['', f'With {results["recalibrated_interval_90"]["frames"]} labelled '
                      'frames of the test camera (a recalibration, not the numbers above): '
                      f'coverage {s["recalibrated_coverage_off_diagonal_min"]:.3f} .. '
                      f'{s["recalibrated_coverage_off_diagonal_max"]:.3f}; mean width / MAE '
                      f'{s["recalibrated_width_over_mae_off_diagonal_mean"]:.2f}.']
    return '\n'.join(lines) + '\n'


def floor_text(floor: dict[str, Any]) -> str:
    """Return the report's line on the coverage's sampling floor (coverage_floor)."""
    lo, hi = floor['band']
    sd, share = floor['own_scale_sd'], floor['exact_scale_all_in_band_share']
    return ("The sessions' own 90 % scales differ "
            f"{floor['own_scale_spread']:.2f}x (each one's block-bootstrap sd "
            f"{min(sd):.3f}-{max(sd):.3f}, blocks of {floor['block_rows']} rows); with an "
            f'exact common scale, pairs in {lo:g}-{hi:g}: median '
            f"{floor['exact_scale_pairs_in_band_median']:.0f} of {floor['pairs']} (10-90 % "
            f"{floor['exact_scale_pairs_in_band_p10']:.0f}-"
            f"{floor['exact_scale_pairs_in_band_p90']:.0f}), all in band in {share:.0%} of "
            f"{floor['draws']} draws: what the recordings' length leaves.")


def _camera_text(c):
    lens = f', D={c["d"]}' if any(c['d']) else ''
    return (f'{c["width"]:g}x{c["height"]:g} fx={c["fx"]:.1f}{lens}, pitch {c["pitch_deg"]:g} '
            f'deg')


def heatmap(results):
    """
    Return the figure: one heat map per model (log colour scale, shared across models).

    The panels share the train-session axis: its names and label sit left of the
    first panel only, so no label runs into the numbers of the panel before it.
    """
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib.colors import LogNorm
    import matplotlib.pyplot as plt

    names = [s['name'] for s in results['sessions']]
    models = results['models']
    values = np.array([results['mae_deg'][m] for m in models], dtype=float)
    norm = LogNorm(vmin=max(values.min(), 1e-3), vmax=values.max())
    fig, axes = plt.subplots(1, len(models), figsize=(4.2 * len(models), 4.0),
                             squeeze=False, sharey=True, layout='constrained')
    for ax, m, v in zip(axes[0], models, values):
        im = ax.imshow(v, cmap='viridis', norm=norm)
        ax.set_title(results['labels'][m], fontsize=10)
        ax.set_xticks(range(len(names)), names, rotation=45, ha='right', fontsize=8)
        ax.set_xlabel('test session')
        for i in range(len(names)):
            for j in range(len(names)):
                ax.text(j, i, f'{v[i, j]:.2f}', ha='center', va='center', fontsize=7,
                        color='white' if v[i, j] < np.sqrt(norm.vmin * norm.vmax) else 'black')
    axes[0][0].set_yticks(range(len(names)), names, fontsize=8)
    axes[0][0].set_ylabel('train session')
    fig.colorbar(im, ax=axes[0].tolist(), label='MAE (deg)', shrink=0.8)
    return fig


def heatmap_figure(results: dict[str, Any], path: str) -> None:
    """Write heatmap(results) as a PNG, atomically."""
    import matplotlib.pyplot as plt
    fig = heatmap(results)
    with atomic_open(path, 'wb') as handle:
        fig.savefig(handle, format='png', dpi=110, bbox_inches='tight')
    plt.close(fig)


def _load(args, inputs, pitches):
    """Return the Samples of each input: CSVs read, recordings extracted in -j workers."""
    from ..data.jobs import extract_one
    from ..data.summary import format_summary
    config = config_from_args(args)
    tasks = [(path, config if pitch is None else
              dataclasses.replace(config, camera_pitch_deg=pitch), max_message_bytes(args))
             for path, pitch in zip(inputs, pitches) if not str(path).endswith('.csv')]
    extracted = iter(run_tasks(extract_one, tasks, args.jobs))
    out = []
    for path in inputs:
        if str(path).endswith('.csv'):
            out.append(read_samples_csv(path))
            continue
        samples, summary = next(extracted)
        print(format_summary(summary), file=sys.stderr)
        out.append(samples)
    return out


def session_names(paths: Sequence[str]) -> list[str]:
    """
    Name each input by its last path component, with as many parent folders as tell apart.

    `day1/s.csv` and `day2/s.csv` become those two names, not `s.csv` twice.
    """
    parts = [os.path.normpath(os.path.abspath(str(p))).split(os.sep) for p in paths]
    depth = [1] * len(parts)
    while True:
        names = ['/'.join(q[-d:]) for q, d in zip(parts, depth)]
        clash = {n for n in names if names.count(n) > 1}
        grow = [i for i, n in enumerate(names) if n in clash and depth[i] < len(parts[i])]
        if not grow:
            return names
        for i in grow:
            depth[i] += 1


def cmd_transfer(args: Any) -> None:
    check_out_dir(args.out, 'transfer', args.force)   # before any work
    require_eval_extra('transfer (its heat map)')
    pitches = args.camera_pitches or []
    if len(pitches) not in (0, 1, len(args.inputs)):
        raise InputError(f'--camera-pitches: give one value or one per input '
                         f'({len(args.inputs)}), got {len(pitches)}')
    if len(args.inputs) < 2:
        raise InputError('transfer needs at least two sessions (recordings or CSVs)')
    per = pitches * len(args.inputs) if len(pitches) == 1 else pitches or [None] * len(
        args.inputs)
    sessions = list(zip(session_names(args.inputs), _load(args, args.inputs, per)))
    results = run_transfer(sessions)
    with staged_directory(args.out) as tmp_dir:   # all or none
        write_marker(tmp_dir, 'transfer')
        atomic_write_text(os.path.join(tmp_dir, 'results.json'),
                          json.dumps(results, indent=2) + '\n')
        atomic_write_text(os.path.join(tmp_dir, 'report.md'), report_text(results))
        heatmap_figure(results, os.path.join(tmp_dir, 'transfer.png'))
    for m in results['models']:
        s = results['summary'][m]
        print(f'{results["labels"][m]}: off-diagonal MAE mean {s["off_diagonal_mean"]:.3f} '
              f'worst {s["off_diagonal_worst"]:.3f} deg; in-camera mean '
              f'{s["in_camera_mean"]:.3f} deg')
    print(f'-> {args.out}/results.json, report.md, transfer.png')
