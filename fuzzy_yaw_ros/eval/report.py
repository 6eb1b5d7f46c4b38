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

"""Benchmark output: terminal table, results.json and report.md, the paper's numbers beside."""

import json
import math
from typing import Any, Sequence

from .benchmark import model_label, model_structure
from .. import __version__

PAPER_SOURCE = ('Ahmari et al., "Interpretable Fuzzy Inference for UAV Target Tracking Using '
                'Bounding-Box Geometry" (the paper this package implements), sections 5-6 and '
                'Tables 1-4; its own VICON-labelled dataset, N = 6169')

# Table numbers follow the order of the captions in the paper's source:
# Table 1 Mamdani vs Takagi-Sugeno (tab:sugeno_metrics), Table 2 qualitative
# |error| (tab:qualitative_diff), Table 3 baselines (tab:baseline_comparison),
# Table 4 computational volume (tab:computational_volume).
# Accuracy: Table 3 (3 decimals) and, for the fuzzy models' Acc+-3 / Acc+-5,
# Table 1 with the section 5 text (3 decimals). Mean, std over five splits.
# None = not published.
PAPER_ACCURACY = {
    'linear': {'mae': (0.668, 0.009), 'rmse': (0.887, 0.008), 'maxae': (5.443, 0.242),
               'acc_1': (78.271, 0.948), 'acc_3': None, 'acc_5': None,
               'side_consistency': (90.124, 0.555)},
    'ridge': {'mae': (0.658, 0.009), 'rmse': (0.889, 0.010), 'maxae': (5.641, 0.265),
              'acc_1': (79.082, 0.895), 'acc_3': None, 'acc_5': None,
              'side_consistency': (90.113, 0.542)},
    'svr': {'mae': (0.135, 0.003), 'rmse': (0.224, 0.035), 'maxae': (3.045, 3.359),
            'acc_1': (99.427, 0.204), 'acc_3': None, 'acc_5': None,
            'side_consistency': (90.189, 0.549)},
    'rf': {'mae': (0.124, 0.003), 'rmse': (0.204, 0.006), 'maxae': (1.404, 0.181),
           'acc_1': (99.630, 0.127), 'acc_3': None, 'acc_5': None,
           'side_consistency': (90.232, 0.553)},
    'mlp': {'mae': (0.491, 0.012), 'rmse': (0.632, 0.025), 'maxae': (2.329, 0.305),
            'acc_1': (87.618, 2.556), 'acc_3': None, 'acc_5': None,
            'side_consistency': (90.773, 0.620)},
    'mamdani': {'mae': (4.041, 0.054), 'rmse': (4.866, 0.052), 'maxae': (9.332, 0.091),
                'acc_1': (17.299, 1.658), 'acc_3': (41.005, 1.036), 'acc_5': (64.279, 1.042),
                'side_consistency': (91.183, 0.712)},
    'sugeno': {'mae': (0.140, 0.003), 'rmse': (0.200, 0.008), 'maxae': (1.254, 0.121),
               'acc_1': (99.676, 0.270), 'acc_3': (100.000, 0.000),
               'acc_5': (100.000, 0.000), 'side_consistency': (90.254, 0.612)},
}
# Paper Table 4: computational volume and inference time (its own hardware).
PAPER_TIMING = {
    'linear': {'fit_s': (0.001, 0.001), 'infer_ms_per_sample': (0.000053, 0.000002)},
    'ridge': {'fit_s': (0.474, 1.028), 'infer_ms_per_sample': (0.000070, 0.000018)},
    'svr': {'fit_s': (2.977, 0.555), 'infer_ms_per_sample': (0.084327, 0.001127)},
    'rf': {'fit_s': (1.519, 0.070), 'infer_ms_per_sample': (0.013159, 0.002836)},
    'mlp': {'fit_s': (0.493, 0.031), 'infer_ms_per_sample': (0.000124, 0.000016)},
    'mamdani': {'fit_s': (0.001, 0.000), 'infer_ms_per_sample': (0.090467, 0.000571)},
    'sugeno': {'fit_s': (0.020, 0.001), 'infer_ms_per_sample': (0.000538, 0.000020)},
}
# Paper Table 2: absolute error of the qualitative examples of its Figure 6.
PAPER_QUALITATIVE = [
    {'frame': 1, 'abs_err_mamdani': 0.43, 'abs_err_sugeno': 0.11},
    {'frame': 2, 'abs_err_mamdani': 0.27, 'abs_err_sugeno': 0.05},
    {'frame': 3, 'abs_err_mamdani': 5.25, 'abs_err_sugeno': 0.02},
]
# Paper: the representative split of its Figures 2-5 (from the captions).
PAPER_REPRESENTATIVE = {
    'mamdani': {'mae': 4.086, 'rmse': 4.912, 'maxae': 9.195, 'acc_1': 18.3, 'acc_3': 40.2,
                'acc_5': 64.0},
    'sugeno': {'mae': 0.141, 'rmse': 0.197, 'maxae': 1.124, 'acc_1': 99.9, 'acc_3': 100.0,
               'acc_5': 100.0},
}

ACCURACY_COLUMNS = (('mae', 'MAE (deg)', 3), ('rmse', 'RMSE (deg)', 3),
                    ('maxae', 'MAXAE (deg)', 3), ('acc_1', 'Acc±1° (%)', 2),
                    ('acc_3', 'Acc±3° (%)', 2), ('acc_5', 'Acc±5° (%)', 2),
                    ('side_consistency', 'SC (%)', 2))
# (key, header, digits, scale): inference is stored in ms (the paper's unit), shown in µs.
TIMING_COLUMNS = (('fit_s', 'Fit time (s)', 3, 1.0),
                  ('infer_ms_per_sample', 'Inference/sample (µs)', 3, 1000.0))


def _scaled(entry, factor):
    """Return a {'mean', 'std'} or (mean, std) entry times `factor` (None stays None)."""
    if entry is None or factor == 1.0:
        return entry
    mean, std = (entry['mean'], entry['std']) if isinstance(entry, dict) else entry
    return (mean * factor, None if std is None else std * factor)


def _pm(entry, digits):
    """'0.140 ± 0.003' from {'mean', 'std'} or (mean, std); '—' for None."""
    if entry is None:
        return '—'
    mean, std = (entry['mean'], entry['std']) if isinstance(entry, dict) else entry
    if std is None or (isinstance(std, float) and math.isnan(std)):
        return f'{mean:.{digits}f}'
    return f'{mean:.{digits}f} ± {std:.{digits}f}'


def terminal_table(result: dict[str, Any]) -> str:
    """Plain-text table of the summary, one row per model."""
    models = list(result['summary'])
    cols = [c + (1.0,) for c in ACCURACY_COLUMNS] + list(TIMING_COLUMNS)
    header = ['Model'] + [c[1] for c in cols]
    body = [[model_label(m)] + [_pm(_scaled(result['summary'][m][key], f), d).replace('±', '+-')
                                for key, _, d, f in cols] for m in models]
    header = [h.replace('±', '+-').replace('°', '').replace('µ', 'u') for h in header]
    widths = [max(len(r[i]) for r in [header] + body) for i in range(len(header))]
    fmt = lambda r: '  '.join(v.ljust(w) if i == 0 else v.rjust(w)  # noqa: E731
                              for i, (v, w) in enumerate(zip(r, widths)))
    p = result['protocol']
    ddof = p['summary_std_ddof']
    lines = [f"{p['n_samples']} samples, {p['splits']} split(s) (seeds "
             f"{', '.join(map(str, p['split_seeds']))}), {p['n_train']} train / "
             f"{p['n_test']} test; mean +- std (ddof={ddof}) over splits",
             fmt(header), fmt(['-' * w for w in widths])]
    lines += [fmt(r) for r in body]
    return '\n'.join(lines)


def results_json(result: dict[str, Any], meta: dict[str, Any],
                 qualitative_rows: Sequence[dict[str, Any]] | None,
                 figures: dict[str, str]) -> str:
    """Return the machine-readable record: every split, the seeds, the source, the version."""
    doc = {
        'format': 'fuzzy_yaw_ros.benchmark', 'format_version': 1,
        'package_version': __version__,
        'convention': 'yaw in degrees, positive = target to the right of the camera axis',
        'data': meta,
        **result,
        'qualitative': qualitative_rows,
        'figures': figures,
        'paper': {'source': PAPER_SOURCE, 'accuracy': PAPER_ACCURACY, 'timing': PAPER_TIMING,
                  'qualitative': PAPER_QUALITATIVE, 'representative_split': PAPER_REPRESENTATIVE},
    }
    return json.dumps(doc, indent=2, allow_nan=False) + '\n'


def _md_table(header, rows, text_columns=1):
    """Markdown table; the first `text_columns` columns left-aligned, numbers right."""
    lines = ['| ' + ' | '.join(header) + ' |',
             '|' + '|'.join('---' if i < text_columns else '---:'
                            for i in range(len(header))) + '|']
    lines += ['| ' + ' | '.join(r) + ' |' for r in rows]
    return '\n'.join(lines)


def report_markdown(result: dict[str, Any], meta: dict[str, Any],
                    qualitative_rows: Sequence[dict[str, Any]] | None,
                    figures: dict[str, str]) -> str:
    """DIR/report.md: protocol, tables beside the paper's, per-split numbers, figures."""
    models = list(result['summary'])
    out = (_intro_section(result, meta) + _accuracy_section(result, models)
           + _cost_section(result, models) + _splits_section(result, models)
           + _hyper_section(result, models) + _figures_section(result, figures))
    if qualitative_rows:
        out += _qualitative_section(qualitative_rows, figures)
    out += ['---', f'Paper numbers: {PAPER_SOURCE}.', '']
    return '\n'.join(out)


def _intro_section(result, meta):
    """Return the title, the data and the protocol lines."""
    p = result['protocol']
    return ['# fuzzy-yaw benchmark report', '',
            f"Data: `{meta['source']}` — {p['n_samples']} labelled detections. "
            f'Package fuzzy_yaw_ros {__version__}.', '',
            f"Protocol: {p['splits']} randomized 70/30 split(s); split k uses seed "
            f"`{p['seed']} + k` (seeds {', '.join(map(str, p['split_seeds']))}), "
            f"{p['n_train']} train / {p['n_test']} test rows each. Every normalization, "
            'membership and scaler parameter is fitted on the train split only; side '
            "consistency uses the train split's median of c_x for every model. Values are "
            f"mean ± std over splits (std with ddof={p['summary_std_ddof']}).", '',
            '> **The data differ.** The "paper" rows are the numbers published in the paper, '
            'measured on its own VICON-labelled dataset (N = 6169) and hardware. The "this run" '
            'rows are measured here on the data named above. Only the pattern is comparable, '
            'not the values.', '']


def _accuracy_section(result, models):
    """Return the accuracy table, each model beside the paper's numbers."""
    summary = result['summary']
    header = ['Model', 'Numbers'] + [c[1] for c in ACCURACY_COLUMNS]
    rows = []
    for m in models:
        rows.append([f'**{model_label(m)}**', 'this run'] +
                    [_pm(summary[m][k], d) for k, _, d in ACCURACY_COLUMNS])
        paper = PAPER_ACCURACY.get(m, {})       # the paper has no pinhole baseline
        rows.append(['', 'paper'] + [_pm(paper.get(k), d) for k, _, d in ACCURACY_COLUMNS])
    return ['## Accuracy (paper Tables 1 and 3)', '', _md_table(header, rows, text_columns=2),
            '']


def _cost_section(result, models):
    """Return the fit and inference timing table beside the paper's."""
    p, summary = result['protocol'], result['summary']
    out = ['## Computational cost (paper Table 4)', '',
           'Fit: one wall-clock interval around `fit(X_train, y_train)`. Inference: the '
           'whole test split predicted in one batch call, repeated (at least 3 times and '
           f"{p['min_timing_s']:g} s), median run divided by the test size. Same timer and "
           'procedure for every model. Timings depend on the machine and on its load.', '']
    header = ['Model', 'Main structure', 'Fit (s) this run', 'Fit (s) paper',
              'Inference/sample (µs) this run', 'Inference/sample (µs) paper']
    rows = [[model_label(m), model_structure(m), _pm(summary[m]['fit_s'], 3),
             _pm(PAPER_TIMING.get(m, {}).get('fit_s'), 3),
             _pm(_scaled(summary[m]['infer_ms_per_sample'], 1000.0), 3),
             _pm(_scaled(PAPER_TIMING.get(m, {}).get('infer_ms_per_sample'), 1000.0), 3)]
            for m in models]
    return out + [_md_table(header, rows, text_columns=2), '']


def _splits_section(result, models):
    """Return the MAE of every split, and the Sugeno ranks."""
    rep = result['protocol']['representative_split']
    out = ['## Every split', '', 'MAE (deg) per split; the representative split '
           f'(used for the figures) is split {rep} (seed {result["splits"][rep]["seed"]}).', '']
    header = ['Model'] + [f"split {s['index']} (seed {s['seed']})" for s in result['splits']]
    rows = [[model_label(m)] + [f"{s['models'][m]['mae']:.4f}" for s in result['splits']]
            for m in models]
    out += [_md_table(header, rows), '']
    if 'sugeno' in models:
        ranks = [s['models']['sugeno']['rank'] for s in result['splits']]
        out += [f'Takagi–Sugeno least-squares rank per split: {", ".join(map(str, ranks))} '
                '(of 108; below 108 the minimum-norm solution is used).', '']
    return out


def _hyper_section(result, models):
    """Return the hyper-parameter table."""
    return ['## Hyper-parameters', '',
            'The paper gives none for the baselines; these are fixed (docs/benchmark.md).', '',
            _md_table(['Model', 'Setting'],
                      [[model_label(m), result['models'][m]['hyperparameters']]
                       for m in models], text_columns=2), '']


def _figures_section(result, figures):
    """Return the figures of the representative split, with its numbers and the paper's."""
    if not figures:
        return []
    out = ['## Figures (representative split)', '']
    split = result['splits'][result['protocol']['representative_split']]
    for m, fig_no in (('mamdani', '2 and 3'), ('sugeno', '4 and 5')):
        if f'{m}_scatter' not in figures:
            continue
        this = split['models'][m]
        paper = PAPER_REPRESENTATIVE[m]
        out += [f'### {model_label(m)} (paper Figures {fig_no})', '',
                f"This split: MAE {this['mae']:.3f}, RMSE {this['rmse']:.3f}, MAXAE "
                f"{this['maxae']:.3f} deg, Acc±1 {this['acc_1']:.1f}%, Acc±3 "
                f"{this['acc_3']:.1f}%, Acc±5 {this['acc_5']:.1f}%. Paper's "
                f"representative split: MAE {paper['mae']:.3f}, RMSE {paper['rmse']:.3f}, "
                f"MAXAE {paper['maxae']:.3f} deg, Acc±1 {paper['acc_1']:.1f}%, Acc±3 "
                f"{paper['acc_3']:.1f}%, Acc±5 {paper['acc_5']:.1f}%.", '',
                f"![{model_label(m)} predicted vs true]({figures[f'{m}_scatter']}) "
                f"![{model_label(m)} error histogram]({figures[f'{m}_errors']})", '']
    if 'memberships' in figures:
        out += ['### Fitted membership functions', '',
                f"![membership functions]({figures['memberships']})", '']
    return out


def _qualitative_section(qualitative_rows, figures):
    """Return the qualitative examples beside the paper's Table 2."""
    out = ['### Qualitative examples (paper Figure 6 and Table 2)', '',
           'Left / centre / right: the test detections whose true yaw is nearest the '
           "10th percentile, 0° and the 90th percentile of the split's test labels. No "
           'images are recorded, so each box is drawn on a grey canvas of its image size.',
           '', f"![qualitative examples]({figures['qualitative']})", '']
    header = ['Frame', 'Side', 'True (deg)', 'Mamdani (deg)', 'Abs. error Mamdani',
              'Sugeno (deg)', 'Abs. error Sugeno', 'Abs. error Mamdani (paper)',
              'Abs. error Sugeno (paper)']
    rows = [[str(r['frame']), r['side'], f"{r['true_deg']:+.2f}", f"{r['mamdani_deg']:+.2f}",
             f"{r['abs_err_mamdani']:.2f}", f"{r['sugeno_deg']:+.2f}",
             f"{r['abs_err_sugeno']:.2f}", f"{pp['abs_err_mamdani']:.2f}",
             f"{pp['abs_err_sugeno']:.2f}"]
            for r, pp in zip(qualitative_rows, PAPER_QUALITATIVE)]
    return out + [_md_table(header, rows, text_columns=2), '',
                  "The paper's frames are its own recordings; only the layout matches.", '']
