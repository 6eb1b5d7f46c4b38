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

"""`fuzzy-yaw fly` output: table, DIR/report.md, figures (matplotlib imported when drawn)."""

import math
import os
from typing import Any

import numpy as np

from .figures import _pyplot, DPI
from .report import _md_table as _plain_md_table

COLUMNS = (('gain', 'best_gain', '{:g}'),
           ('in view', 'in_view_fraction', '{:.1%}'),
           ('RMS all', 'bearing_rms_all_deg', '{:.2f}'),
           ('within 2 deg', 'within_2deg_fraction', '{:.1%}'),
           ('within 5 deg', 'within_5deg_fraction', '{:.1%}'),
           ('|bearing| mean', 'bearing_abs_mean_deg', '{:.2f}'),
           ('RMS', 'bearing_rms_deg', '{:.2f}'),
           ('p95', 'bearing_p95_deg', '{:.2f}'),
           ('losses', 'losses', '{:d}'),
           ('reacquire median s', 'reacquire_median_s', '{:.2f}'),
           ('yaw rate RMS deg/s', 'yaw_rate_rms_deg_s', '{:.1f}'),
           ('frames', 'n_frames', '{:d}'),
           ('correction error', 'correction_error_deg', '{:.2f}'))


def _md_table(header, rows):
    """Return a markdown table whose cells may hold '|' (escaped: the columns stay put)."""
    def esc(cells):
        return [str(c).replace('|', '\\|') for c in cells]
    return _plain_md_table(esc(header), [esc(r) for r in rows])


def _cell(fmt, value):
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return '-'
    return fmt.format(value)


def _rows(metrics_by_name):
    return [[name] + [_cell(fmt, m.get(key)) for _, key, fmt in COLUMNS]
            for name, m in metrics_by_name.items()]


def terminal_table(result: dict[str, Any]) -> str:
    """Return the per-controller table, fixed width, for the terminal."""
    header = ['controller'] + [c[0] for c in COLUMNS]
    rows = _rows(result['controllers'])
    if result.get('live'):
        rows += _rows({f'{n} (live)': v['metrics'] for n, v in result['live'].items()})
    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]
    lines = ['  '.join(h.ljust(w) if i == 0 else h.rjust(w)
                       for i, (h, w) in enumerate(zip(header, widths)))]
    lines += ['  '.join(c.ljust(w) if i == 0 else c.rjust(w)
                        for i, (c, w) in enumerate(zip(r, widths))) for r in rows]
    return '\n'.join(lines)


def report_markdown(result: dict[str, Any]) -> str:
    """DIR/report.md: what was flown, the table, the targets, live agreement, figures."""
    cfg = result['config']
    fl, scene, node = cfg['flight'], cfg['scene'], cfg['node']
    seeds = result['seeds']
    lines = ['# Closed-loop flight (`fuzzy-yaw fly`)', '',
             f"Scenario `{fl['scenario']}`, {scene['seconds']:g} s per flight, "
             f"seed{'s' if len(seeds) > 1 else ''} {_seed_text(seeds)}; every controller "
             'flies the same scenario per seed, at every gain K of the sweep '
             f"{', '.join(f'{g:g}' for g in result['gains'])} (the table: each at its best "
             'K, the lowest RMS all). Yaw-rate command '
             f"clamp(K * correction, +-{fl['max_yaw_rate_deg_s']:g} deg/s) (a node with "
             'prediction, and oracle_ff, command the rate themselves with the same K), '
             f"first-order yaw response tau = {fl['yaw_tau_s']:g} s, detector latency "
             f"{scene['latency_ms'][0]:g}-{scene['latency_ms'][1]:g} ms, node-to-autopilot "
             f"delay {fl['node_delay_ms']:g} ms, miss rate {scene['miss_rate']:g}, "
             f"distractor {'on' if scene['distractors'] else 'off'}, false-positive rate "
             f"{scene['false_positive_rate']:g}, node lost_target_behavior "
             f"`{node['lost_target_behavior']}` (target_timeout {node['target_timeout']:g} s)"
             + (f", stand-off {fl['standoff_m']:g} m" if fl['standoff_m'] else '')
             + f". Camera {scene['image_size'][0]}x{scene['image_size'][1]}, "
             f"HFOV {scene['hfov_deg']:.1f} deg, pitch {scene['camera_pitch_deg']:g} deg.", '',
             'RMS all, within 2/5 deg: the true bearing over every frame, in view or not '
             '(centring). In view: the noise-free UGV box is detectable (in front, >= '
             f"{scene['min_visible_fraction']:.0%} inside the image, >= 3 px; random misses "
             'do not count). Bearings: |true bearing| of the UGV from the camera axis over the '
             'frames in view (degrees). Losses: in view -> out of view; reacquire: how long '
             "until it was back. Yaw rate RMS: the UAV's actual yaw rate (control effort). "
             'Correction error: mean |node answer - true bearing| over the frames in which the '
             "node answered for the UGV's own box (in-process flights only).",
             '', _md_table(['controller'] + [c[0] for c in COLUMNS],
                           _rows(result['controllers'])), '']
    lines += _sweep_sections(result)
    if result.get('targets'):
        lines += ['## Against the oracle', '',
                  _md_table(['controller', 'in view / oracle', 'bearing RMS / oracle'],
                            [[n, _cell('{:.3f}', t['in_view_vs_oracle']),
                              _cell('{:.2f}', t['bearing_rms_vs_oracle'])]
                             for n, t in result['targets'].items()]), '']
    if len(seeds) > 1:
        names = list(result['per_seed'])
        rows = [[str(s)] + [_cell('{:.1%}', result['per_seed'][n][i]['in_view_fraction'])
                            for n in names] for i, s in enumerate(seeds)]
        lines += ['## In view per seed', '', _md_table(['seed'] + names, rows), '']
    if result.get('live'):
        rows = [[n, str(v['in_process_in_view_frames']), str(v['in_view_frames']),
                 f"{v['in_view_difference_fraction']:.2%}",
                 str(v['frames_classified_differently'])] for n, v in result['live'].items()]
        lines += ['## Live node against in-process (seed %d)' % seeds[0], '',
                  'The model in the real `yaw_node` process over loopback DDS, in real time, '
                  'on the same scenario.', '',
                  _md_table(['model', 'in view (in-process)', 'in view (live)', 'difference',
                             'frames differing'], rows), '']
    if result.get('record'):
        r = result['record']
        lines += ['## Recording', '',
                  f"`{r['bag']}`: the flight of `{r['controller']}` (seed {r['seed']}), "
                  + ', '.join(f'{t} {n}' for t, n in r['messages'].items()) + '.', '']
    lines += ['## Figures', '']
    lines += [f'![{name}]({name})' for name in result.get('figures', [])]
    return '\n'.join(lines) + '\n'


def _sweep_sections(result):
    """Return the report's gain sweep, fixed gain and paired comparisons with the oracle."""
    gains = [f'{g:g}' for g in result['gains']]
    lines = ['## Gain sweep (RMS all, deg)', '',
             _md_table(['controller'] + [f'K={g}' for g in gains],
                       [[n] + [_cell('{:.2f}', s[g]) for g in gains]
                        for n, s in result['gain_sweep'].items()]), '',
             f"## At the fixed gain K={result['config']['flight']['gain']:g}", '',
             _md_table(['controller'] + [c[0] for c in COLUMNS[1:]],
                       [r[:1] + r[2:] for r in _rows(result['fixed_gain'])]), '']
    if result.get('paired_vs_oracle'):
        rows = []
        for n, p in result['paired_vs_oracle'].items():
            ci = p['ci95'] or [None, None]
            rci = p['ratio_ci95'] or [None, None]
            hci = p.get('ratio_hl_ci95') or [None, None]
            rows.append([n, _cell('{:+.2f}', p['mean']), _cell('{:+.2f}', ci[0]),
                         _cell('{:+.2f}', ci[1]), _cell('{:.2f}', p['ratio']),
                         _cell('{:.2f}', rci[0]), _cell('{:.2f}', rci[1]),
                         _cell('{:.2f}', p.get('ratio_hl')), _cell('{:.2f}', hci[0]),
                         _cell('{:.2f}', hci[1])])
        lines += ['## Paired per seed against the oracle (each at its best gain)', '',
                  "RMS all minus the oracle's, and their ratio, per seed: mean and 95 % "
                  'confidence interval (Student t over the seeds); the Hodges-Lehmann ratio '
                  'and its exact signed-rank 95 % interval (none below 6 seeds).', '',
                  _md_table(['controller', 'difference', 'CI low', 'CI high', 'ratio',
                             'CI low', 'CI high', 'HL ratio', 'CI low', 'CI high'], rows), '']
    return lines


def _seed_text(seeds):
    return (f'{seeds[0]}..{seeds[-1]}' if len(seeds) > 2 else
            ', '.join(str(s) for s in seeds))


def make_figures(out_dir: str, result: dict[str, Any], flights: dict[str, list[Any]]) -> list[str]:
    """Write the figures; return their file names."""
    names = []
    steered = [n for n in flights if n != 'none'] or list(flights)
    names.append(top_view(os.path.join(out_dir, 'top_view.png'), flights[steered[0]][0],
                          result))
    names.append(bearing_over_time(os.path.join(out_dir, 'bearing.png'),
                                   {n: fs[0] for n, fs in flights.items()},
                                   result['config']['scene']['hfov_deg']))
    names.append(in_view_across_seeds(os.path.join(out_dir, 'in_view.png'), result))
    return [os.path.basename(n) for n in names]


def top_view(path: str, flight: Any, result: dict[str, Any]) -> str:
    """Write the top view (top_view_figure) to path; return path."""
    plt = _pyplot()
    fig = top_view_figure(plt, flight, result)
    fig.savefig(path)
    plt.close(fig)
    return path


def top_view_figure(plt: Any, flight: Any, result: dict[str, Any]) -> Any:
    """Return the UGV's path (red where out of view), the UAV with heading arrows every 2 s."""
    ugv = flight.ugv_xy
    fig, ax = plt.subplots(figsize=(6.4, 6.0), dpi=DPI)
    t = flight.pose_t
    sc = ax.scatter(ugv[:, 0], ugv[:, 1], c=t, cmap='viridis', s=2, linewidths=0,
                    label='UGV path (colour: time)')
    out = ~np.interp(t, flight.frame_t, flight.in_view.astype(float)).astype(bool)
    ax.scatter(ugv[out, 0], ugv[out, 1], color='red', s=3, linewidths=0,
               label='UGV out of view')
    step = int(2.0 * (len(t) - 1) / max(t[-1], 1e-9))
    idx = np.arange(0, len(t), max(step, 1))
    psi = flight.uav_ypr[idx, 0] + math.radians(
        result['config']['scene']['camera_yaw_offset_deg'])
    ax.quiver(flight.uav_pos[idx, 0], flight.uav_pos[idx, 1], np.cos(psi), np.sin(psi),
              t[idx], cmap='viridis', angles='xy', scale_units='xy', scale=1.0, width=0.004)
    ax.plot(flight.uav_pos[:, 0], flight.uav_pos[:, 1], color='black', lw=0.8, label='UAV')
    ax.set_aspect('equal')
    ax.set_xlabel('world x (m)')
    ax.set_ylabel('world y (m)')
    ax.set_title(f'{flight.controller}: top view, camera heading every 2 s '
                 f'(seed {result["seeds"][0]})', fontsize=9)
    fig.colorbar(sc, ax=ax, label='time (s)')
    ax.legend(loc='upper right', fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def bearing_over_time(path: str, flights: dict[str, Any], hfov_deg: float) -> str:
    """Return True bearing of the UGV per controller (seed 0); grey where out of view."""
    plt = _pyplot()
    fig, axes = plt.subplots(len(flights), 1, figsize=(7.5, 1.6 + 1.4 * len(flights)),
                             dpi=DPI, sharex=True, squeeze=False)
    for ax, (name, f) in zip(axes[:, 0], flights.items()):
        b = np.where(f.in_view, f.bearing_deg, np.nan)
        ax.plot(f.frame_t, b, lw=0.7, color='tab:blue')
        ax.plot(f.frame_t, np.where(f.in_view, np.nan, np.clip(f.bearing_deg, -90, 90)),
                lw=0.7, color='lightgrey')
        for s in (-1, 1):
            ax.axhline(s * hfov_deg / 2.0, color='red', lw=0.6, ls='--')
        ax.set_ylim(-90, 90)
        ax.set_ylabel('deg')
        ax.set_title(f'{name}: {f.in_view.mean():.1%} in view', fontsize=8, loc='left')
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel('time (s); bearing positive = right; dashed: image edges; grey: '
                           'out of view (clipped to +-90)')
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def in_view_across_seeds(path: str, result: dict[str, Any]) -> str:
    """In-view fraction of every seed per controller (dots) and the pooled value (bar)."""
    plt = _pyplot()
    names = list(result['per_seed'])
    fig, ax = plt.subplots(figsize=(1.6 + 1.2 * len(names), 4.0), dpi=DPI)
    for i, n in enumerate(names):
        v = [r['in_view_fraction'] * 100 for r in result['per_seed'][n]]
        ax.bar(i, result['controllers'][n]['in_view_fraction'] * 100, color='lightsteelblue')
        ax.scatter(i + np.linspace(-0.2, 0.2, len(v)) if len(v) > 1 else [i], v, s=12,
                   color='black', zorder=3)
    ax.set_xticks(range(len(names)))
    ax.set_xticklabels(names, rotation=20)
    ax.set_ylim(0, 102)
    ax.set_ylabel('frames with the UGV in view (%)')
    ax.set_title(f'in view across {len(result["seeds"])} seed(s): dots = seeds, '
                 'bar = pooled', fontsize=9)
    ax.grid(alpha=0.3, axis='y')
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
