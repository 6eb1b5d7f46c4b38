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
The interval on another camera: how much of the coverage band's misses is sampling.

Usage: .venv/bin/python bench/interval_sampling.py [--recordings 40:1 40:11 120:1 120:11]
       [--work DIR] [--rho PX] [--norm P] [--border-quantile Q]
       .venv/bin/python bench/interval_sampling.py --grid [--work DIR]

For each recording (seconds:seed) of bench/camera_transfer.py's five cameras x platforms
(simulated into --work unless there already) and each session: its rows, their effective
number n_eff for a 90 % coverage (the moving-block bootstrap variance of the covered
indicator, 5 s blocks: 0.09 / var), the binomial standard error with n and with n_eff, and
the pairs an exactly calibrated interval would put in 0.87-0.93 (normal approximation, the
calibration's and the test's sampling added). Then the 20 pairs' coverage (the shipped
interval) over all recordings split into what is the same in every recording (a pair
shifted: a real miscalibration) and what is not (sampling), and each session's own 90 %
scale per recording against the median of all. The models are not fitted: with the
platform known a camera Sugeno gives another camera its target bearing alone (the bearing
at the border), so the error on a test session does not depend on the training one; only
the calibrated quantiles do (docs/camera.md, sampling or miscalibration). --rho, --norm and
--border-quantile put another pixel-noise weight (core.camera_interval.RHO_PX), another
norm of the two terms (NORM; 2: in quadrature, as before it) or one border quantile for
every camera (BORDER_FALLBACK, never the training camera's own) in place of the shipped ones.

--grid: a calibration grid apart from those recordings: the five lenses on each of the five
platforms (25 sessions of 60 s, seeds 501-525); each session's own 90 % scale, the spread of
their logarithms split into lens, platform and interaction (5 sessions a mean: sampling alone
leaves interaction / sqrt(5) in each), the share of its 600 pairs whose coverage is in
0.87-0.93, and both for other weights, powers and norms. Boxes
whose error exceeds 10 deg are left out there and counted (a simulator that imaged a UGV past
a lens's field, where its distortion polynomial folds back, made such boxes).
"""

import argparse
import dataclasses
import math
from pathlib import Path
import sys
import tempfile

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from fuzzy_yaw_ros.core import camera_interval  # noqa: E402
from fuzzy_yaw_ros.core.camera_interval import (  # noqa: E402
    _block_draw, BAND, calibrate_camera_interval, conformal_quantile, FLOOR_BLOCK_ROWS, scale)
import numpy as np  # noqa: E402

NOMINAL_VAR = 0.9 * 0.1


def effective_rows(covered, block=FLOOR_BLOCK_ROWS, draws=300, seed=0):
    """Return n_eff of a 0/1 series for its mean: p (1 - p) / (its block-bootstrap variance)."""
    x = np.asarray(covered, dtype=float).reshape(-1)
    rng = np.random.default_rng(seed)
    var = float(np.var([_block_draw(rng, x, block).mean() for _ in range(draws)]))
    p = float(x.mean())
    return len(x) if var <= 0 else p * (1.0 - p) / var


def expected_in_band(n_eff, band=BAND, nominal=0.9):
    """
    Return (expected pairs in band, chance all are) of an exactly calibrated interval.

    Pair (i, j): coverage ~ normal(nominal, var_i + var_j), var_k = p (1 - p) / n_eff[k]
    (the quantile's sampling on session i, the coverage's on session j), pairs independent.
    """
    half = min(nominal - band[0], band[1] - nominal)
    p = [math.erf(half / math.sqrt(2 * NOMINAL_VAR * (1 / a + 1 / b)))
         for i, a in enumerate(n_eff) for j, b in enumerate(n_eff) if i != j]
    return float(sum(p)), float(np.prod(p))


def split_systematic(coverage):
    """
    Return (rms, systematic rms, sampling rms, systematic pair means) of the pairs' misses.

    coverage: (R, S, S) coverages of R recordings of the same S sessions (the diagonal
    ignored). A pair's deviation from 0.90 that is the same in every recording is
    systematic; its spread across recordings is sampling (the mean of R recordings still
    holds 1/R of the sampling variance, taken off the systematic part).
    """
    c = np.asarray(coverage, dtype=float)
    off = ~np.eye(c.shape[1], dtype=bool)
    d = c[:, off] - 0.9
    within = d.var(axis=0, ddof=1)
    total = float(np.mean(d ** 2))
    systematic = max(float(np.mean(d.mean(axis=0) ** 2) - within.mean() / len(d)), 0.0)
    means = np.full(c.shape[1:], np.nan)
    means[off] = d.mean(axis=0)
    return (math.sqrt(total), math.sqrt(systematic), math.sqrt(float(within.mean())), means)


def session_rows(bag):
    """Return {e, theta, dpp, border} of one recording: another camera's error, box scales."""
    from fuzzy_yaw_ros.core.camera import AT_BORDER, TARGET_BEARING
    from fuzzy_yaw_ros.data.cameras import usable_camera_samples
    from fuzzy_yaw_ros.data.recording import extract_samples
    from fuzzy_yaw_ros.data.uncertainty import _box_terms
    samples, _ = extract_samples([bag], progress=False)
    samples, F, _ = usable_camera_samples(samples, 'interval_sampling')
    border = F[:, AT_BORDER] > 0
    theta, dpp, _ = _box_terms(samples, F)
    base = np.where(border, F[:, 0], F[:, TARGET_BEARING])
    return {'e': base - samples.yaw_deg, 'theta': theta, 'dpp': dpp, 'border': border}


def coverages(sessions):
    """
    Return ((S, S) coverage, (S, S) mean width / MAE, the CameraIntervals): train row, test col.

    Each session's interval calibrated on its own rows (core.camera_interval), used elsewhere.
    """
    cal = [calibrate_camera_interval(d['e'], d['theta'], d['dpp'], d['border'])
           for d in sessions]
    out = np.full((len(sessions), len(sessions)), np.nan)
    ratio = out.copy()
    for i, interval in enumerate(cal):
        for j, d in enumerate(sessions):
            if i != j:
                hw, e = interval.half_width(d['theta'], d['dpp'], d['border']), np.abs(d['e'])
                out[i, j] = float(np.mean(e <= hw))
                ratio[i, j] = float(2.0 * hw.mean() / e.mean())
    return out, ratio, cal


def own_scale(d):
    """Return the session's own 90 % scale: the conformal quantile of its interior scores."""
    b = d['border']
    return conformal_quantile(np.abs(d['e'][~b]) / scale(d['theta'][~b], d['dpp'][~b]))


def recording_lines(tag, names, sessions):
    """Print one recording's rows, n_eff, standard errors and expected pairs; return coverage."""
    cov, ratio, cal = coverages(sessions)
    n_eff = []
    for name, d, interval in zip(names, sessions, cal):
        covered = np.abs(d['e']) <= interval.half_width(d['theta'], d['dpp'], d['border'])
        n_eff.append(effective_rows(covered))
        n = len(covered)
        print(f'{tag} {name:12s} rows {n:5d}, n_eff {n_eff[-1]:6.0f} ({n / n_eff[-1]:4.1f}x): '
              f'binomial SE {math.sqrt(NOMINAL_VAR / n):.4f}, with n_eff '
              f'{math.sqrt(NOMINAL_VAR / n_eff[-1]):.4f}')
    iid, _ = expected_in_band([len(d['e']) for d in sessions])
    exp, all_in = expected_in_band(n_eff)
    off = cov[~np.isnan(cov)]
    inside = int(((off >= BAND[0]) & (off <= BAND[1])).sum())
    print(f'{tag} exactly calibrated: pairs in band expected {iid:.1f} of {len(off)} were the '
          f'rows independent, {exp:.1f} with n_eff (all {len(off)}: {all_in:.3f}); the '
          f'interval: {inside}, coverage {off.min():.3f}-{off.max():.3f}, mean width / MAE '
          f'{np.nanmean(ratio):.2f}')
    return cov


def _bag(path, cfg):
    """Return the recording at `path`, simulated there first when it is not."""
    from fuzzy_yaw_ros.data.simulator import simulate, write_bag
    if not path.exists():
        write_bag(simulate(cfg), path, tf_static='/tf_static')
    return path


GRID_LENS = ('image_size', 'focal_px', 'distortion_model', 'distortion')
GRID_ERROR_DEG = 10.0


def grid(work):
    """Print the 25-session grid's own scales and their spread (--grid)."""
    from camera_transfer import sessions as bench_sessions
    base = bench_sessions(60.0)
    names, data = list(base), {}
    for k, (lens, (platform, cfg)) in enumerate(
            (lens, p) for lens in names for p in base.items()):
        cfg = dataclasses.replace(cfg, seed=501 + k,
                                  **{f: getattr(base[lens], f) for f in GRID_LENS})
        d = session_rows(_bag(work / 'grid' / f'{lens}@{platform}', cfg))
        keep = np.abs(d['e']) < GRID_ERROR_DEG
        if not keep.all():
            print(f'{lens}@{platform}: {int((~keep).sum())} of {len(keep)} boxes off by more '
                  f'than {GRID_ERROR_DEG:g} deg left out')
        data[lens, platform] = {key: v[keep] for key, v in d.items()}
    shipped = camera_interval.RHO_PX, camera_interval.POWER, camera_interval.NORM
    for rho, power, norm in (shipped, (23.0, 1.4, 2.0), (27.0, 1.4, 2.0), (35.0, 1.4, 2.0),
                             (23.0, 1.6, 2.0), (23.0, 1.0, 2.0), (23.0, 1.4, 4.0)):
        camera_interval.RHO_PX, camera_interval.POWER, camera_interval.NORM = rho, power, norm
        q = np.log([[own_scale(data[lens, p]) for p in names] for lens in names])
        q -= np.median(q)
        inter = q - q.mean(axis=1, keepdims=True) - q.mean(axis=0, keepdims=True) + q.mean()
        cov = coverages(list(data.values()))[0]
        cov = cov[~np.isnan(cov)]
        inside = np.mean((cov >= BAND[0]) & (cov <= BAND[1]))
        print(f'weight {rho:g} px, power {power:g}, norm {norm:g}: sd of log own scale '
              f'{q.std():.3f} (max / min {math.exp(q.max() - q.min()):.2f}); lens '
              f'{q.mean(axis=1).std():.3f}, platform {q.mean(axis=0).std():.3f}, interaction '
              f'{inter.std():.3f}; pairs in band {inside:.3f}, rms of coverage - 0.90 '
              f'{math.sqrt(np.mean((cov - 0.9) ** 2)):.4f}')
        for lens, row in zip(names, q):
            print(f'  lens {lens:12s} on ' + ' '.join(f'{p} {v:+.3f}' for p, v in zip(names, row)))


def main():
    from camera_transfer import sessions as bench_sessions
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--recordings', nargs='+', default=['40:1', '40:11', '120:1', '120:11'],
                    help='seconds:seed of each recording (camera_transfer --seconds, --seed)')
    ap.add_argument('--work', default=None, help='the bags: DIR/s<seed>_<seconds>/<session>')
    ap.add_argument('--rho', type=float, default=None, help='the pixel-noise weight (px)')
    ap.add_argument('--norm', type=float, default=None,
                    help="the two terms' norm (2: in quadrature)")
    ap.add_argument('--border-quantile', type=float, default=None,
                    help='one border quantile for every camera')
    ap.add_argument('--grid', action='store_true', help='the 25-session calibration grid')
    args = ap.parse_args()
    work = Path(args.work or tempfile.mkdtemp(prefix='interval_sampling.'))
    if args.rho is not None:
        camera_interval.RHO_PX = args.rho
    if args.norm is not None:
        camera_interval.NORM = args.norm
    if args.border_quantile is not None:
        camera_interval.MIN_BORDER, camera_interval.BORDER_FALLBACK = (
            sys.maxsize, args.border_quantile)
    if args.grid:
        return grid(work)
    covs, scales, names = [], [], None
    for spec in args.recordings:
        seconds, seed = float(spec.split(':')[0]), int(spec.split(':')[1])
        configs = bench_sessions(seconds, seed)
        names, data = list(configs), []
        for name, cfg in configs.items():
            data.append(session_rows(_bag(work / f's{seed}_{seconds:g}' / name, cfg)))
        covs.append(recording_lines(f'{seconds:g} s seed {seed}:', names, data))
        scales.append([own_scale(d) for d in data])
    rms, systematic, sampling, means = split_systematic(covs)
    print(f'{len(covs)} recordings x {len(names) * (len(names) - 1)} pairs: coverage - 0.90 rms '
          f'{rms:.4f}; the same in every recording (systematic) {systematic:.4f} '
          f'({systematic ** 2 / rms ** 2:.0%} of the mean square), sampling {sampling:.4f}')
    for name, row in zip(names, means):
        print(f'  systematic, trained on {name:12s} ' + ' '.join(
            '    -  ' if np.isnan(v) else f'{v:+.4f}' for v in row))
    s = np.array(scales)
    rel = s / np.median(s)
    for k, name in enumerate(names):
        v = rel[:, k]
        print(f'  own 90 % scale / median, {name:12s} ' + ' '.join(f'{x:.3f}' for x in v)
              + f'  (mean {v.mean():.3f}, sd across recordings {v.std(ddof=1):.3f})')


if __name__ == '__main__':
    main()
