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

"""The paper's figures (2-6) for a benchmark run as PNGs (matplotlib imported when run)."""

import os
from typing import Any, Sequence

import numpy as np

from ..core.features import MODEL_INPUTS
from ..core.kinds import MODEL_KINDS
from ..core.membership import three_terms, triangle
from ..core.rules import OUTPUT_LABELS, TERMS

DPI = 110
FALLBACK_IMAGE_SIZE = (640, 480)   # features-only CSVs carry no image size
PANEL_WIDTH = 560                  # px per detection in the qualitative panel


def _pyplot():
    import matplotlib
    matplotlib.use('Agg', force=True)
    import matplotlib.pyplot as plt
    return plt


def scatter_pred_vs_true(path: str, y_true: np.ndarray, y_pred: np.ndarray, label: str,
                         metrics: dict[str, float]) -> None:
    """Draw Figs 2/4: prediction vs truth, identity line, +-1/+-3 deg bands, colour = |error|."""
    plt = _pyplot()
    err = np.abs(y_pred - y_true)
    lo = float(min(y_true.min(), y_pred.min())) - 1.0
    hi = float(max(y_true.max(), y_pred.max())) + 1.0
    line = np.array([lo, hi])
    fig, ax = plt.subplots(figsize=(6.4, 5.6), dpi=DPI)
    sc = ax.scatter(y_true, y_pred, c=err, cmap='viridis', s=9, alpha=0.8, linewidths=0)
    ax.plot(line, line, color='black', lw=1.4, label=r'ideal $\hat\theta=\theta$')
    for off, style, name in ((1.0, '--', r'$\pm1^\circ$'), (3.0, ':', r'$\pm3^\circ$')):
        ax.plot(line, line + off, style, color='grey', lw=1.0, label=name)
        ax.plot(line, line - off, style, color='grey', lw=1.0)
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_aspect('equal')
    ax.set_xlabel('true yaw (deg, positive = right)')
    ax.set_ylabel('predicted yaw (deg)')
    ax.set_title(f"{label}: MAE {metrics['mae']:.3f}, RMSE {metrics['rmse']:.3f}, "
                 f"MAXAE {metrics['maxae']:.3f} deg, Acc$\\pm$1 {metrics['acc_1']:.1f}%",
                 fontsize=9)
    fig.colorbar(sc, ax=ax, label='|error| (deg)')
    ax.legend(loc='upper left', fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def error_histogram(path: str, y_true: np.ndarray, y_pred: np.ndarray, label: str,
                    metrics: dict[str, float]) -> None:
    """Figs 3/5: histogram of signed errors, zero line and +-MAE lines."""
    plt = _pyplot()
    e = y_pred - y_true
    mae = metrics['mae']
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=DPI)
    ax.hist(e, bins=50, color='tab:blue', alpha=0.75, edgecolor='white', linewidth=0.4)
    ax.axvline(0.0, color='black', lw=1.4, label='zero error')
    ax.axvline(mae, color='grey', ls='--', lw=1.1, label=f'$\\pm$MAE ({mae:.3f} deg)')
    ax.axvline(-mae, color='grey', ls='--', lw=1.1)
    ax.set_xlabel('error  predicted - true (deg)')
    ax.set_ylabel('test samples')
    ax.set_title(f"{label}: MAE {mae:.3f} deg, Acc$\\pm$3 {metrics['acc_3']:.1f}%, "
                 f"Acc$\\pm$5 {metrics['acc_5']:.1f}%", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def membership_functions(path: str, mamdani: Any, sugeno: Any, X_train: np.ndarray) -> None:
    """
    Return both models' fitted input partitions (raw feature scale) and Mamdani output sets.

    Either model may be None (not run).
    """
    plt = _pyplot()
    rows = [m for m in (mamdani, sugeno) if m is not None]
    fig, axes = plt.subplots(len(rows), 4, figsize=(14, 3.2 * len(rows)), dpi=DPI,
                             squeeze=False)
    for r, model in enumerate(rows):
        for j, name in enumerate(MODEL_INPUTS):
            ax = axes[r, j]
            data = X_train[:, j]
            span = data.max() - data.min() or 1.0
            x = np.linspace(data.min() - 0.05 * span, data.max() + 0.05 * span, 600)
            if model.kind == 'mamdani':
                cols = np.column_stack([x if k == j else np.full_like(x, model.norm_[k, 0])
                                        for k in range(3)])
                mu = three_terms(model.normalize(cols)[:, j], 0.0, 0.5, 1.0)
                marks = model.norm_[j]
            else:
                mu = three_terms(x, *model.breakpoints_[j])
                marks = model.breakpoints_[j]
            twin = ax.twinx()
            twin.hist(data, bins=40, color='lightgrey', alpha=0.7)
            twin.set_yticks([])
            ax.set_zorder(twin.get_zorder() + 1)
            ax.patch.set_visible(False)
            for t, term in enumerate(TERMS[name]):
                ax.plot(x, mu[t], lw=1.6, label=term)
            for m in marks:
                ax.axvline(m, color='black', lw=0.6, ls=':')
            ax.set_ylim(-0.03, 1.05)
            ax.set_xlabel(name)
            ax.set_title(f'{model.label}: {name}', fontsize=9)
            ax.legend(fontsize=7, loc='center right')
        ax = axes[r, 3]
        if model.kind == 'mamdani':
            for label, abc in zip(OUTPUT_LABELS, model.sets_):
                ax.plot(model.grid_, triangle(model.grid_, *abc), lw=1.6, label=label)
            ax.set_xlabel('yaw (deg)')
            ax.set_title('Mamdani: output sets', fontsize=9)
            ax.set_ylim(-0.03, 1.05)
            ax.legend(fontsize=7)
        else:
            ax.axis('off')
            ax.text(0.02, 0.6, 'Takagi-Sugeno: rule-local linear consequents\n'
                    'z_i = p_i c_x + q_i a + s_i r + t_i\n'
                    f'least-squares rank {model.rank_}/108\n'
                    '(dotted lines: train q05 / q50 / q95)', fontsize=9, va='center')
    fig.text(0.005, 0.005, 'grey: train-split histogram of the input', fontsize=7,
             color='grey')
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def pick_qualitative(y_test: np.ndarray) -> list[int]:
    """
    Return indices (into the test split) of a left, a centre and a right case.

    Left / right: the test labels nearest the 10th / 90th percentile; centre:
    the label nearest 0 deg. The paper does not say how it chose its frames.
    """
    y_test = np.asarray(y_test, dtype=float)
    targets = (np.percentile(y_test, 10), 0.0, np.percentile(y_test, 90))
    return [int(np.argmin(np.abs(y_test - t))) for t in targets]


def box_in_frame(samples: Any, i: int) -> Any:
    """
    (box x1,y1,x2,y2, (W, H)) for drawing.

    The recorded box, or one rebuilt from (c_x, c_y, area, aspect_ratio) on a nominal frame for
    features-only data.
    """
    if samples.boxes is not None and samples.image_size is not None:
        return samples.boxes[i].astype(float), tuple(float(v) for v in samples.image_size[i])
    W, H = FALLBACK_IMAGE_SIZE
    c_x, c_y, area, ar = samples.features[i]
    w = np.sqrt(area * W * H / ar)
    h = ar * w
    xc = c_x * W
    yc = (c_y if np.isfinite(c_y) else 0.5) * H
    return np.array([xc - w / 2, yc - h / 2, xc + w / 2, yc + h / 2]), (float(W), float(H))


def qualitative_panel(path: str, test_samples: Any, y_test: np.ndarray, pred_mamdani: np.ndarray,
                      pred_sugeno: np.ndarray, picks: Sequence[int]) -> list[dict[str, Any]]:
    """
    Fig 6.

    Three test detections, each drawn in its image frame (grey canvas, no images are recorded) with
    true, Mamdani and Sugeno yaw written on it and in a header above it. Returns the rows of the
    paper's Table 2 layout.
    """
    import cv2

    tiles, rows = [], []
    for frame, (side, i) in enumerate(zip(('left', 'centre', 'right'), picks), start=1):
        box, (W, H) = box_in_frame(test_samples, i)
        scale = PANEL_WIDTH / W
        h_px = max(int(round(H * scale)), 150)
        frame_img = np.full((h_px, PANEL_WIDTH, 3), 96, np.uint8)
        cv2.line(frame_img, (PANEL_WIDTH // 2, 0), (PANEL_WIDTH // 2, h_px - 1),
                 (150, 150, 150), 1)
        p1 = (int(round(box[0] * scale)), int(round(box[1] * scale)))
        p2 = (int(round(box[2] * scale)), int(round(box[3] * scale)))
        cv2.rectangle(frame_img, p1, p2, (40, 220, 40), 2)
        cx = int(round(0.5 * (box[0] + box[2]) * scale))
        cv2.drawMarker(frame_img, (cx, int(round(0.5 * (box[1] + box[3]) * scale))),
                       (40, 220, 40), cv2.MARKER_CROSS, 10, 1)
        truth = float(y_test[i])
        pm, ps = float(pred_mamdani[i]), float(pred_sugeno[i])
        # The yaw values on the frame next to the box (T/M/S): above it, or
        # below it when the box touches the top edge.
        tag_y = p1[1] - 7 if p1[1] >= 20 else min(p2[1] + 17, h_px - 4)
        cv2.putText(frame_img, f'T {truth:+.1f}  M {pm:+.1f}  S {ps:+.1f}',
                    (min(max(p1[0], 2), PANEL_WIDTH - 200), tag_y),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.45, (40, 220, 40), 1, cv2.LINE_AA)
        lines = [(f'Frame {frame} ({side}), {int(W)}x{int(H)} px', (230, 230, 230)),
                 (f'true     {truth:+7.2f} deg', (255, 255, 255)),
                 (f'Mamdani  {pm:+7.2f} deg  |d| {abs(pm - truth):.2f}', (90, 190, 255)),
                 (f'Sugeno   {ps:+7.2f} deg  |d| {abs(ps - truth):.2f}', (255, 200, 120))]
        header = np.full((24 * len(lines) + 10, PANEL_WIDTH, 3), 50, np.uint8)
        for k, (text, colour) in enumerate(lines):
            cv2.putText(header, text, (10, 22 + 24 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.55,
                        colour, 1, cv2.LINE_AA)
        tile = np.vstack([header, frame_img])
        tiles.append(tile)
        rows.append({'frame': frame, 'side': side, 'test_row': int(i), 'true_deg': truth,
                     'mamdani_deg': pm, 'sugeno_deg': ps, 'abs_err_mamdani': abs(pm - truth),
                     'abs_err_sugeno': abs(ps - truth)})
    height = max(t.shape[0] for t in tiles)
    gap = np.full((height, 8, 3), 255, np.uint8)
    padded = [np.vstack([t, np.full((height - t.shape[0], t.shape[1], 3), 255, np.uint8)])
              for t in tiles]
    panel = np.hstack([padded[0], gap, padded[1], gap, padded[2]])
    ok, png = cv2.imencode('.png', panel)
    if not ok:
        raise RuntimeError('OpenCV could not encode the qualitative panel')
    with open(path, 'wb') as handle:
        handle.write(png.tobytes())
    return rows


def make_figures(out_dir: str, result: dict[str, Any], extras: dict[str, Any],
                 samples: Any) -> Any:
    """
    All figures for the representative split into out_dir.

    Returns ({figure key: file name}, qualitative rows (paper Table 2) or None).
    """
    names = {}
    test_idx, train_idx = extras['test_idx'], extras['train_idx']
    y = samples.yaw_deg
    y_test = y[test_idx]
    split = result['splits'][extras['index']]
    for name, pred in extras['pred'].items():
        if name not in ('mamdani', 'sugeno'):
            continue
        label = MODEL_KINDS[name].label
        metrics = split['models'][name]
        names[f'{name}_scatter'] = f'fig_{name}_scatter.png'
        scatter_pred_vs_true(os.path.join(out_dir, names[f'{name}_scatter']), y_test, pred,
                             label, metrics)
        names[f'{name}_errors'] = f'fig_{name}_errors.png'
        error_histogram(os.path.join(out_dir, names[f'{name}_errors']), y_test, pred, label,
                        metrics)
    fitted = extras['fitted']
    if 'mamdani' in fitted or 'sugeno' in fitted:
        names['memberships'] = 'fig_memberships.png'
        membership_functions(os.path.join(out_dir, names['memberships']),
                             fitted.get('mamdani'), fitted.get('sugeno'),
                             samples.X[train_idx])
    qualitative_rows = None
    if 'mamdani' in fitted and 'sugeno' in fitted:
        names['qualitative'] = 'fig_qualitative.png'
        qualitative_rows = qualitative_panel(
            os.path.join(out_dir, names['qualitative']), samples.subset(test_idx), y_test,
            extras['pred']['mamdani'], extras['pred']['sugeno'], pick_qualitative(y_test))
    return names, qualitative_rows
