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

"""One recording's sample rows: their layout (ROW doubles per frame), order, box checks."""

from array import array
from collections import Counter

import numpy as np

from ...core.camera import camera_features_checked
from ...core.features import box_features, outside_image
from ...errors import InputError

BOX, WIDTH, HEIGHT, SIZE, YAW, CAMERA = slice(0, 4), 4, 5, slice(4, 6), 6, 7
ATTITUDE, UAV_Z = slice(8, 10), 10   # the UAV's roll, pitch (deg) and height (m): motion capture
ROW = 11  # x1 y1 x2 y2 W H yaw camera-index roll pitch uav-z
BLOCK = 16384  # samples per block when checking boxes and computing features

# Drop reasons of the box checks.
NON_FINITE = 'non_finite_box_or_label'
DEGENERATE_BOX = 'degenerate_box'
OUTSIDE_IMAGE = 'box_outside_image'


def checked_rows(out: array, out_ns: array, dropped: Counter,
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return (rows, stamp_ns, features) of the kept rows, sorted by stamp; counts drops.

    out, out_ns: the flat row and stamp buffers filled while reading.
    Memory: the samples are those buffers, viewed as arrays; sorting permutes
    them in place a column at a time, the box checks and features go in blocks
    and dropped rows are compacted in place, so beyond the samples only a
    block's worth is ever allocated.
    """
    n = len(out_ns)
    rows = np.frombuffer(out, dtype=float).reshape(-1, ROW) if n else np.empty((0, ROW))
    stamp_ns = np.frombuffer(out_ns, dtype=np.int64) if n else np.empty(0, dtype=np.int64)
    del out, out_ns  # (the views keep the buffers)
    if n > 1 and not (stamp_ns[1:] >= stamp_ns[:-1]).all():
        # Some detections waited for their poses. Frames with equal stamps are
        # always labelled in arrival order (a waiting frame is labelled as soon
        # as both pose streams pass its stamp, before any later frame of that
        # stamp), so a stable sort by stamp gives the (stamp, arrival) order.
        order = np.argsort(stamp_ns, kind='stable')
        for c in range(rows.shape[1]):
            rows[:, c] = rows[order, c]
        stamp_ns[:] = stamp_ns[order]
        del order
    features = np.empty((n, 4))
    kept = 0
    counts = dict.fromkeys((NON_FINITE, DEGENERATE_BOX, OUTSIDE_IMAGE), 0)
    for i in range(0, n, BLOCK):
        block = rows[i:i + BLOCK]
        keep = check_boxes(block, counts)
        good = block if keep.all() else block[keep]
        m = len(good)
        if not m:
            continue
        try:
            features[kept:kept + m] = box_features(good[:, BOX], good[:, WIDTH], good[:, HEIGHT])
        except InputError:  # raise it naming the row as one call over all samples does
            upto = np.concatenate([rows[:kept], good])
            box_features(upto[:, BOX], upto[:, WIDTH], upto[:, HEIGHT])
            raise
        if kept != i or m < len(block):  # rows were dropped: compact in place
            rows[kept:kept + m] = good
            stamp_ns[kept:kept + m] = stamp_ns[i:i + BLOCK][keep]
        kept += m
    for reason, count in counts.items():
        if count:
            dropped[reason] += count
    return rows[:kept], stamp_ns[:kept], features[:kept] if kept else np.empty((0, 4))


def check_boxes(rows: np.ndarray, counts: dict) -> np.ndarray:
    """Mask of the rows to keep; counts the dropped ones by reason."""
    x1, y1, x2, y2 = rows[:, BOX].T
    w, h = rows[:, SIZE].T
    finite = np.isfinite(rows).all(axis=1)
    degenerate = finite & ((x2 <= x1) | (y2 <= y1))
    outside = finite & ~degenerate & outside_image(x1, y1, x2, y2, w, h)
    counts[NON_FINITE] += int((~finite).sum())
    counts[DEGENERATE_BOX] += int(degenerate.sum())
    counts[OUTSIDE_IMAGE] += int(outside.sum())
    return finite & ~degenerate & ~outside


def platform_rows(rows: np.ndarray, offsets: list) -> np.ndarray:
    """
    Return the (N, 6) platform columns (core.airframe) of the rows.

    Attitude and height come from each row (motion capture at its stamp); the camera's
    offset on the body from offsets[camera index] (NaN for an uncalibrated row).
    """
    table = np.vstack([np.asarray(offsets, dtype=float).reshape(-1, 3), np.full((1, 3), np.nan)])
    return np.column_stack([rows[:, ATTITUDE], table[rows[:, CAMERA].astype(int)],
                            rows[:, UAV_Z]])


def ray_keep(rows: np.ndarray, platform: np.ndarray, cameras: list, dropped: Counter,
             ) -> np.ndarray:
    """
    Mask of the rows whose box has a level-frame bearing with their camera and platform.

    The others (core.camera.RAY_REASONS: beyond nadir, behind the camera, a folded box)
    are counted in `dropped` by reason. Rows of no calibrated camera are kept; so are
    those of a camera whose image size their box does not fit (fit says so later).
    """
    keep = np.ones(len(rows), dtype=bool)
    index = rows[:, CAMERA]
    for k, cam in enumerate(cameras):
        at = np.flatnonzero(index == k)
        for i in range(0, len(at), BLOCK):
            part = at[i:i + BLOCK]
            try:
                _, reasons = camera_features_checked(rows[part, BOX], cam, platform[part])
            except InputError:
                continue
            bad = reasons != ''
            keep[part[bad]] = False
            for reason, count in Counter(reasons[bad].tolist()).items():
                dropped[reason] += count
    return keep
