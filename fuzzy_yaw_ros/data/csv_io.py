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
The CSV sample contract (docs/conventions.md, the samples CSV): one detection per row.

Reads raw box or feature columns (both must agree when present), the optional camera and
platform columns; every problem names file, line and column; writes are atomic.
"""

from collections.abc import Iterable, Mapping, Sequence
import csv
from dataclasses import dataclass, field
import io
import math
import os

import numpy as np

from .cameras import (CAMERA_COLUMNS, camera_columns, camera_row_fields, LENS_COLUMNS,
                      read_camera_columns)
from ..atomic import atomic_open
from ..core.airframe import PLATFORM_COLUMNS
from ..core.features import (box_features, MAX_ASPECT_RATIO, MODEL_INPUTS, model_inputs,
                             OUTSIDE_TOLERANCE)
from ..errors import DataFileError, InputError

COLUMNS = ('stamp', 'x1', 'y1', 'x2', 'y2', 'image_width', 'image_height',
           'c_x', 'c_y', 'area', 'aspect_ratio', 'yaw_deg')
BOX_COLUMNS = ('x1', 'y1', 'x2', 'y2', 'image_width', 'image_height')
LABEL = 'yaw_deg'
_AGREE_TOL = 1e-6


@dataclass
class Samples:
    """
    Detections with features (and labels when known), in file order.

    features: (N, 4) c_x, c_y, area, aspect_ratio (c_y is NaN when unknown).
    boxes: (N, 4) pixels or None; image_size: (N, 2) or None; stamp: (N,) s or None.
    rows/fieldnames: the original CSV text, so outputs can repeat input rows.
    """

    features: np.ndarray
    yaw_deg: np.ndarray | None = None
    boxes: np.ndarray | None = None
    image_size: np.ndarray | None = None
    stamp: np.ndarray | None = None
    source: str = ''
    rows: list[dict[str, str]] | None = field(default=None, repr=False)
    fieldnames: list[str] | None = None
    # where recordings-derived samples came from (bags, topics, counts)
    provenance: dict | None = None
    stamp_ns: np.ndarray | None = None  # recordings: detection header stamps (int64 ns)
    cameras: list | None = None  # distinct CameraModels (data/cameras.py), or None when unknown
    camera_index: np.ndarray | None = None  # (N,) index into cameras per row, -1 = unknown
    label_mode: str = 'relative'  # the labels' convention (core.conventions)
    # (N, 6) airframe attitude, camera offset and height per row (core.airframe.PLATFORM_COLUMNS,
    # NaN = unknown), or None when the source has none of them
    platform: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.features)

    @property
    def X(self) -> np.ndarray:
        """(N, 3) model inputs c_x, area, aspect_ratio."""
        return model_inputs(self.features)

    def subset(self, idx: Sequence[int] | np.ndarray) -> 'Samples':
        """Take the samples at the indices `idx` (a split), every field alike."""
        def take(a):
            return None if a is None else a[idx]
        rows = None if self.rows is None else [self.rows[i] for i in idx]
        return Samples(self.features[idx], take(self.yaw_deg), take(self.boxes),
                       take(self.image_size), take(self.stamp), self.source, rows,
                       self.fieldnames, self.provenance, take(self.stamp_ns), self.cameras,
                       take(self.camera_index), self.label_mode, take(self.platform))

    def to_rows(self) -> list[dict[str, str]]:
        """Full-contract rows (strings) for writing."""
        n = len(self)
        out = []
        camera_index = self.camera_index
        for i in range(n):
            row = {'stamp': _fmt(self.stamp, i)}
            for j, name in enumerate(('x1', 'y1', 'x2', 'y2')):
                row[name] = '' if self.boxes is None else repr(float(self.boxes[i, j]))
            for j, name in enumerate(('image_width', 'image_height')):
                row[name] = '' if self.image_size is None else _num(self.image_size[i, j])
            for j, name in enumerate(('c_x', 'c_y', 'area', 'aspect_ratio')):
                v = self.features[i, j]
                row[name] = '' if math.isnan(v) else repr(float(v))
            row['yaw_deg'] = _fmt(self.yaw_deg, i)
            if self.cameras is not None:
                assert camera_index is not None  # (set together with cameras)
                k = camera_index[i]
                row.update(camera_row_fields(self.cameras[k] if k >= 0 else None))
            if self.platform is not None:
                for j, name in enumerate(PLATFORM_COLUMNS):
                    row[name] = _fmt(self.platform[:, j], i)
            out.append(row)
        return out


def _num(v):
    v = float(v)
    return str(int(v)) if v.is_integer() else repr(v)


def _fmt(arr, i):
    return '' if arr is None or math.isnan(arr[i]) else repr(float(arr[i]))


def _header_text(fieldnames):
    """Say what the header line held, and which separator it seems to use if not commas."""
    line = ','.join(fieldnames)
    text = f'the header read: {line[:120]!r}'
    for sep, name in ((';', 'semicolon'), ('\t', 'tab')):
        if len(fieldnames) == 1 and sep in line:
            return text + f' ({name}-separated? the samples CSV is comma-separated)'
    return text


def read_samples_csv(path: str | os.PathLike, require_labels: bool = True) -> Samples:
    """Read a samples CSV; raise DataFileError naming file, line and column."""
    fieldnames, rows, lines = _read_rows(path)
    names = [f.strip() for f in fieldnames]
    has_box, has_feat = _check_header(path, names, require_labels, rows)
    for line, r in zip(lines, rows):
        if None in r:  # more fields than names: shifted columns, or a decimal comma
            raise DataFileError(f'{path}: line {line}: {len(fieldnames) + len(r[None])} fields, '
                                f'the header has {len(fieldnames)}')
    rows = [{k.strip(): v for k, v in r.items()} for r in rows]
    if has_box and has_feat and not any((r[c] or '').strip() for r in rows for c in BOX_COLUMNS):
        has_box = False  # written by write_samples_csv from samples known by features only
    column = _column_reader(path, rows, lines)
    boxes = image_size = None
    if has_box:
        boxes, image_size, feats = _box_features(path, lines, column, has_feat)
    else:
        feats = _given_features(path, names, lines, column, len(rows))
    yaw = column(LABEL) if LABEL in names and require_labels else (
        column(LABEL, optional=True) if LABEL in names else None)
    stamp = column('stamp', optional=True) if 'stamp' in names else None
    cameras, camera_index = read_camera_columns(path, names, lines, image_size, column, rows)
    platform = (np.column_stack([column(c, optional=True) if c in names
                                 else np.full(len(rows), np.nan) for c in PLATFORM_COLUMNS])
                if any(c in names for c in PLATFORM_COLUMNS) else None)
    return Samples(feats, yaw, boxes, image_size, stamp, str(path), rows, names,
                   cameras=cameras, camera_index=camera_index, platform=platform)


def _read_rows(path):
    """(fieldnames, rows, the line each row ends on) of a CSV file; blank lines are skipped."""
    try:
        # utf-8-sig: a byte-order mark (spreadsheets write one) is not part of the first name.
        with open(path, newline='', encoding='utf-8-sig') as handle:
            reader = csv.DictReader(handle)
            fieldnames = reader.fieldnames
            if not fieldnames:
                raise DataFileError(f'{path}: no header line (empty file or empty first line)')
            rows, lines = [], []
            for row in reader:
                rows.append(row)
                lines.append(reader.line_num)
    except OSError as exc:
        raise DataFileError(f'{path}: cannot read: {exc.strerror or exc}') from None
    except UnicodeDecodeError:
        raise DataFileError(f'{path}: not a UTF-8 text CSV file') from None
    except csv.Error as exc:
        raise DataFileError(f'{path}: malformed CSV: {exc}') from None
    return fieldnames, rows, lines


def _check_header(path, names, require_labels, rows):
    """(has the box columns, has the feature columns), or DataFileError naming what lacks."""
    twice = [c for c in COLUMNS + CAMERA_COLUMNS + LENS_COLUMNS + PLATFORM_COLUMNS
             if names.count(c) > 1]
    if twice:
        raise DataFileError(f'{path}: line 1: column(s) named twice: {",".join(twice)}')
    has_box = all(c in names for c in BOX_COLUMNS)
    has_feat = all(c in names for c in MODEL_INPUTS)
    if not (has_box or has_feat):
        missing = [c for c in BOX_COLUMNS if c not in names]
        missing_f = [c for c in MODEL_INPUTS if c not in names]
        raise DataFileError(f'{path}: missing column(s): need {",".join(BOX_COLUMNS)} '
                            f'(missing {",".join(missing)}) or {",".join(MODEL_INPUTS)} '
                            f'(missing {",".join(missing_f)}); {_header_text(names)}')
    if require_labels and LABEL not in names:
        raise DataFileError(f'{path}: missing column: {LABEL}')
    if not rows:
        raise DataFileError(f'{path}: no data rows')
    return has_box, has_feat


def _column_reader(path, rows, lines):
    """Return column(name, optional=False): one column's finite numbers (NaN: empty, optional)."""
    def column(name, optional=False):
        values = np.empty(len(rows))
        for i, r in enumerate(rows):
            text = r.get(name)
            if text is None or text.strip() == '':
                if optional:
                    values[i] = np.nan
                    continue
                raise DataFileError(f'{path}: line {lines[i]}, column {name}: empty value')
            try:
                v = float(text)
            except ValueError:
                raise DataFileError(f'{path}: line {lines[i]}, column {name}: not a number: '
                                    f'{text.strip()[:40]!r}') from None
            if not math.isfinite(v):
                raise DataFileError(f'{path}: line {lines[i]}, column {name}: '
                                    f'non-finite value {text.strip()!r}')
            values[i] = v
        return values
    return column


def _box_features(path, lines, column, has_feat):
    """(boxes, image_size, features) from the box columns; given features must agree."""
    boxes = np.column_stack([column(c) for c in ('x1', 'y1', 'x2', 'y2')])
    image_size = np.column_stack([column('image_width'), column('image_height')])
    if (np.abs(boxes) <= 1.0).all() and (image_size > 2).all():
        raise DataFileError(f'{path}: every box lies within 0..1 (x1, y1, x2, y2): '
                            'normalised coordinates? the columns are pixels: multiply '
                            'by image_width and image_height')
    try:
        feats = box_features(boxes, image_size[:, 0], image_size[:, 1])
    except InputError as exc:
        col = f', column {exc.column}' if exc.column else ''
        raise DataFileError(f'{path}: line {lines[exc.row]}{col}: {exc}') from None
    if has_feat:
        for j, name in ((0, 'c_x'), (2, 'area'), (3, 'aspect_ratio')):
            given = column(name)
            tol = _AGREE_TOL * np.maximum(1.0, np.abs(feats[:, j]))
            bad = np.abs(given - feats[:, j]) > tol
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                raise DataFileError(f'{path}: line {lines[i]}, column {name}: '
                                    f'{float(given[i])!r} does not match the box '
                                    f'({float(feats[i, j])!r})')
    return boxes, image_size, feats


def _given_features(path, names, lines, column, n):
    """Return the features of a CSV without boxes, checked to be what some box can give."""
    feats = np.column_stack([column('c_x'), column('c_y', optional=True) if 'c_y' in names
                             else np.full(n, np.nan),
                             column('area'), column('aspect_ratio')])
    for j, name in ((2, 'area'), (3, 'aspect_ratio')):
        bad = feats[:, j] <= 0
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise DataFileError(f'{path}: line {lines[i]}, column {name}: must be positive '
                                f'(degenerate box), got {float(feats[i, j])!r}')
    # What box_features can give: the models' outputs stay finite on these.
    reach = 1 + 2 * OUTSIDE_TOLERANCE
    for j, name, low, high in ((0, 'c_x', -OUTSIDE_TOLERANCE, 1 + OUTSIDE_TOLERANCE),
                               (2, 'area', 0.0, reach * reach),
                               (3, 'aspect_ratio', 1 / MAX_ASPECT_RATIO, MAX_ASPECT_RATIO)):
        bad = (feats[:, j] < low) | (feats[:, j] > high)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise DataFileError(f'{path}: line {lines[i]}, column {name}: '
                                f'{float(feats[i, j])!r} is outside {low:g}..{high:g} '
                                f'(no box in the image gives it)')
    return feats


def write_samples_csv(path: str | os.PathLike, samples: Samples) -> None:
    """Write the full CSV contract atomically (with the camera columns when known)."""
    with atomic_open(path, 'w', newline='') as handle:
        _write_samples(handle, samples)


def samples_csv_text(samples: Samples) -> str:
    """Return what write_samples_csv writes, as text (formatted where it was extracted)."""
    handle = io.StringIO(newline='')
    _write_samples(handle, samples)
    return handle.getvalue()


def _write_samples(handle, samples):
    names = list(COLUMNS) + (list(camera_columns(samples.cameras))
                             if samples.cameras is not None else [])
    names += list(PLATFORM_COLUMNS) if samples.platform is not None else []
    writer = csv.DictWriter(handle, fieldnames=names, lineterminator='\n', extrasaction='ignore')
    writer.writeheader()
    writer.writerows(samples.to_rows())


def write_rows_csv(path: str | os.PathLike, fieldnames: Iterable[str],
                   rows: Iterable[Mapping[str, str]]) -> None:
    """Write rows (dicts of strings) atomically, e.g. input rows plus predictions."""
    with atomic_open(path, 'w', newline='') as handle:
        writer = csv.DictWriter(handle, fieldnames=list(fieldnames), lineterminator='\n',
                                extrasaction='ignore')
        writer.writeheader()
        writer.writerows(rows)
