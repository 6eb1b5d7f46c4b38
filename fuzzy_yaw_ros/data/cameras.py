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
Which camera saw each sample: CSV camera columns, grouping, counts, warnings.

Samples hold the distinct cameras once (`cameras`) and one index per row (`camera_index`,
-1 = unknown). The columns: docs/conventions.md, the samples CSV.
"""

from collections.abc import Callable, Iterable, Sequence
from typing import Any, Protocol, TextIO

import numpy as np

from ..core.camera import (camera_features, camera_features_checked, CameraModel,
                           MISMATCH_TOLERANCE, N_CAMERA_FEATURES, PLUMB_BOB_NAMES,
                           RAY_REASONS)
from ..errors import DataFileError, InputError

INTRINSIC_COLUMNS = ('fx', 'fy', 'cx', 'cy')
PITCH_COLUMN = 'camera_pitch_deg'
CAMERA_COLUMNS = INTRINSIC_COLUMNS + PLUMB_BOB_NAMES + (PITCH_COLUMN,)
# The mount's roll and yaw (degrees): written only when a camera has one (not 0).
MOUNT_COLUMNS = ('camera_roll_deg', 'camera_yaw_deg')
LENS_COLUMN = 'distortion_model'
LENS_COLUMNS = (LENS_COLUMN, 'k4', 'k5', 'k6')
# Which CSV columns hold each lens model's D, in CameraInfo order.
LENS_D_COLUMNS = {'plumb_bob': PLUMB_BOB_NAMES,
                  'rational_polynomial': PLUMB_BOB_NAMES + ('k4', 'k5', 'k6'),
                  'equidistant': ('k1', 'k2', 'k3', 'k4')}


class CameraSamples(Protocol):
    """What these functions read of csv_io.Samples (a Protocol: csv_io imports this module)."""

    source: str

    def __len__(self) -> int:
        """Return the number of rows."""

    @property
    def cameras(self) -> list[CameraModel] | None:
        """Return the distinct cameras, or None when unknown."""

    @property
    def camera_index(self) -> np.ndarray | None:
        """Return the (N,) index into cameras per row (-1 = unknown)."""

    @property
    def boxes(self) -> np.ndarray | None:
        """Return the (N, 4) boxes in pixels, or None."""

    @property
    def X(self) -> np.ndarray:
        """Return the (N, 3) paper model inputs."""

    def subset(self, idx: np.ndarray) -> Any:
        """Take the samples at the indices `idx`."""


def camera_columns(cameras: Iterable[CameraModel] | None) -> tuple[str, ...]:
    """Return the CSV camera columns for `cameras` (lens and mount columns only when needed)."""
    other = any(c.distortion_model != 'plumb_bob' for c in cameras or ())
    mounted = any(c.roll_deg or c.yaw_deg for c in cameras or ())
    return CAMERA_COLUMNS + (LENS_COLUMNS if other else ()) + (MOUNT_COLUMNS if mounted else ())


def _lens_models(path, names, lines, rows):
    """Return each row's lens from the distortion_model column (plumb_bob when empty)."""
    if LENS_COLUMN not in names or rows is None:
        return ['plumb_bob'] * len(lines)
    out = []
    for line, row in zip(lines, rows):
        lens = (row.get(LENS_COLUMN) or '').strip() or 'plumb_bob'
        if lens not in LENS_D_COLUMNS:
            raise DataFileError(f'{path}: line {line}, column {LENS_COLUMN}: {lens[:40]!r} is '
                                f'not one of {", ".join(LENS_D_COLUMNS)}')
        out.append(lens)
    return out


def read_camera_columns(path: object, names: Sequence[str], lines: Sequence[int],
                        image_size: np.ndarray | None, column: Callable[..., np.ndarray],
                        rows: Sequence[dict[str, str]] | None = None
                        ) -> tuple[list[CameraModel], np.ndarray] | tuple[None, None]:
    """
    (cameras, camera_index) from a CSV's optional camera columns, or (None, None).

    `column(name, optional=True)` is the CSV reader's parser (NaN when empty);
    `rows`: the CSV's rows (dicts of text), for the distortion_model column.
    """
    if not any(c in names for c in CAMERA_COLUMNS):
        return None, None
    missing = [c for c in INTRINSIC_COLUMNS if c not in names]
    if missing:
        raise DataFileError(f'{path}: line 1: camera columns need all of fx,fy,cx,cy '
                            f'(missing {",".join(missing)})')
    if image_size is None:
        raise DataFileError(f'{path}: line 1: camera columns need the image_width and '
                            f'image_height columns')
    every = CAMERA_COLUMNS + LENS_COLUMNS[1:] + MOUNT_COLUMNS
    values = np.column_stack([column(c, optional=True) if c in names
                              else np.zeros(len(lines)) for c in every])
    lenses = _lens_models(path, names, lines, rows)
    known = ~np.isnan(values[:, :4])
    partial = known.any(axis=1) & ~known.all(axis=1)
    if partial.any():
        i = int(np.flatnonzero(partial)[0])
        name = INTRINSIC_COLUMNS[int(np.flatnonzero(~known[i])[0])]
        raise DataFileError(f'{path}: line {lines[i]}, column {name}: empty value '
                            f'(fx,fy,cx,cy: all four or none)')
    values[:, 4:] = np.nan_to_num(values[:, 4:], nan=0.0)
    cameras, index, seen = [], np.full(len(lines), -1, dtype=int), {}
    where = {c: j for j, c in enumerate(every)}
    for i in np.flatnonzero(known.all(axis=1)).tolist():
        key = (float(image_size[i, 0]), float(image_size[i, 1]), lenses[i],
               *map(float, values[i]))
        if key not in seen:
            w, h, lens = key[:3]
            fx, fy, cx, cy = values[i, :4]
            d = tuple(float(values[i, where[c]]) for c in LENS_D_COLUMNS[lens])
            try:
                cameras.append(CameraModel(w, h, fx, fy, cx, cy, d, lens,
                                           values[i, where[PITCH_COLUMN]],
                                           *(values[i, where[c]] for c in MOUNT_COLUMNS)))
            except InputError as exc:
                raise DataFileError(f'{path}: line {lines[i]}: {exc}') from None
            seen[key] = len(cameras) - 1
        index[i] = seen[key]
    return cameras, index


def join_cameras(parts: Iterable[tuple[Sequence[CameraModel], Any]]
                 ) -> tuple[list[CameraModel] | None, np.ndarray | None]:
    """
    Return (cameras, camera_index) of joined parts: equal cameras share one index.

    Each part is (its cameras, its rows' index into them, -1 for none).
    """
    cameras: list[CameraModel] = []
    index = []
    for part_cameras, local in parts:
        remap = np.full(len(part_cameras) + 1, -1, dtype=int)
        for k, cam in enumerate(part_cameras):
            if cam not in cameras:
                cameras.append(cam)
            remap[k] = cameras.index(cam)
        index.append(remap[np.asarray(local, dtype=int)])  # local -1 picks the trailing -1
    if not cameras:
        return None, None
    return cameras, np.concatenate(index)


def camera_row_fields(camera: CameraModel | None) -> dict[str, str]:
    """
    Return the CSV camera columns of one camera (strings); empty for None.

    The lens columns (LENS_COLUMNS) are included; a writer that does not list
    them (every camera plumb_bob: camera_columns) leaves them out.
    """
    if camera is None:
        return dict.fromkeys(CAMERA_COLUMNS + LENS_COLUMNS + MOUNT_COLUMNS, '')
    row = dict.fromkeys(PLUMB_BOB_NAMES + LENS_COLUMNS[1:], 0.0)
    row.update(zip(LENS_D_COLUMNS[camera.distortion_model], camera.coefficients))
    row.update(fx=camera.fx, fy=camera.fy, cx=camera.cx, cy=camera.cy)
    row[PITCH_COLUMN] = camera.pitch_deg
    row.update(zip(MOUNT_COLUMNS, (camera.roll_deg, camera.yaw_deg)))
    out = {c: repr(float(row[c])) for c in CAMERA_COLUMNS + LENS_COLUMNS[1:] + MOUNT_COLUMNS}
    out[LENS_COLUMN] = camera.distortion_model
    return out


def sample_cameras(samples: CameraSamples) -> list[tuple[CameraModel, int]]:
    """[(CameraModel, count)] of the rows with a known camera, in first-seen order."""
    if samples.cameras is None:
        return []
    assert samples.camera_index is not None  # csv_io.Samples: cameras come with their index
    counts = np.bincount(samples.camera_index[samples.camera_index >= 0],
                         minlength=len(samples.cameras))
    return [(cam, int(n)) for cam, n in zip(samples.cameras, counts) if n]


def platforms_record(samples: CameraSamples) -> list[dict[str, Any]] | None:
    """
    Return the model file's record of the training platforms, or None without any.

    Per camera: how many rows know their attitude, the attitude's spread, the
    mount offset and the height range (core.airframe columns).
    """
    platform = getattr(samples, 'platform', None)
    if platform is None or samples.cameras is None:
        return None
    out = []
    for k, cam in enumerate(samples.cameras):
        p = platform[samples.camera_index == k]
        if not len(p):
            continue

        def stat(j, fn):
            v = p[:, j][np.isfinite(p[:, j])]
            return float(fn(v)) if len(v) else None
        out.append({'camera': cam.describe(), 'n_samples': int(len(p)),
                    'with_attitude': int(np.isfinite(p[:, :2]).all(axis=1).sum()),
                    'roll_std_deg': stat(0, np.std), 'pitch_std_deg': stat(1, np.std),
                    'camera_offset_m': [stat(j, np.median) for j in (2, 3, 4)],
                    'uav_z_m': [stat(5, np.min), stat(5, np.median), stat(5, np.max)]})
    return out


def platform_known(samples: CameraSamples) -> bool:
    """
    Whether most rows know their platform: attitude, camera offset and height (core.airframe).

    Then the camera features level with it and take the bearing from the body origin, so a
    camera model's residual is what that camera's geometry missed (camera_sugeno's
    platform_geometry_); without it the residual also learns the lever arm.
    """
    platform = getattr(samples, 'platform', None)
    return platform is not None and bool(np.isfinite(platform).all(axis=1).mean() >= 0.5)


def require_cameras(samples: CameraSamples, what: str = '--features camera') -> None:
    """Raise DataFileError unless every row has a camera and a box."""
    source = samples.source or 'the samples'
    if samples.cameras is None or not len(samples.cameras):
        raise DataFileError(f'{source}: {what} needs the camera intrinsics (CSV columns '
                            f'fx,fy,cx,cy or a calibrated CameraInfo in the recording); '
                            f'none were found')
    assert samples.camera_index is not None  # csv_io.Samples: cameras come with their index
    missing = samples.camera_index < 0
    if missing.any():
        raise DataFileError(f'{source}: row {int(np.flatnonzero(missing)[0]) + 1}: {what} '
                            f'needs the camera intrinsics, this row has none '
                            f'({int(missing.sum())} of {len(samples)} rows lack them)')
    if samples.boxes is None:
        raise DataFileError(f'{source}: {what} needs the box columns x1,y1,x2,y2')


def samples_camera_features(samples: CameraSamples,
                            what: str = 'this camera-feature model') -> np.ndarray:
    """(N, 5) camera features of the samples: one undistortion batch per camera."""
    require_cameras(samples, what)
    assert samples.cameras is not None and samples.camera_index is not None \
        and samples.boxes is not None  # require_cameras raised otherwise
    out = np.empty((len(samples), N_CAMERA_FEATURES))
    for k, cam in enumerate(samples.cameras):
        rows = np.flatnonzero(samples.camera_index == k)
        if len(rows):
            try:
                out[rows] = camera_features(samples.boxes[rows], cam,
                                            _platform_rows(samples, rows))
            except InputError as exc:
                raise DataFileError(f'{samples.source}: row {int(rows[exc.row]) + 1}: '
                                    f'{exc}') from None
    return out


def _platform_rows(samples, rows):
    """Return the platform rows (core.airframe) of `rows`, or None when none is known."""
    platform = getattr(samples, 'platform', None)
    return None if platform is None else platform[rows]


def usable_camera_samples(samples: CameraSamples, what: str = 'this camera-feature model'
                          ) -> tuple[Any, np.ndarray, dict[str, int]]:
    """
    Return (samples, camera features, {reason: dropped}) without the boxes lacking a bearing.

    A box whose ray is beyond nadir or behind the camera (core.camera
    RAY_REASONS) cannot be a camera-feature sample; it is dropped and counted,
    not an error for the whole run. Raises DataFileError only when none is left.
    """
    require_cameras(samples, what)
    assert samples.cameras is not None and samples.camera_index is not None \
        and samples.boxes is not None  # require_cameras raised otherwise
    F = np.empty((len(samples), N_CAMERA_FEATURES))
    reasons = np.full(len(samples), '', dtype=object)
    for k, cam in enumerate(samples.cameras):
        rows = np.flatnonzero(samples.camera_index == k)
        if len(rows):
            try:
                F[rows], reasons[rows] = camera_features_checked(
                    samples.boxes[rows], cam, _platform_rows(samples, rows))
            except InputError as exc:
                raise DataFileError(f'{samples.source}: row {int(rows[exc.row]) + 1}: '
                                    f'{exc}') from None
    bad = reasons != ''
    counts = {r: int((reasons == r).sum()) for r in RAY_REASONS if (reasons == r).any()}
    if not bad.any():
        return samples, F, counts
    if bad.all():
        raise DataFileError(f'{samples.source}: no box has a level-frame bearing with its '
                            f'camera ({dropped_rays_text(counts, len(samples))})')
    keep = np.flatnonzero(~bad)
    return samples.subset(keep), F[keep], counts


def dropped_rays_text(counts: dict[str, int], total: int) -> str | None:
    """Return 'dropped 26 of 2064 boxes without a level-frame bearing: ...', or None."""
    if not counts:
        return None
    parts = ', '.join(f'{reason} {n}' for reason, n in counts.items())
    return (f'dropped {sum(counts.values())} of {total} boxes without a level-frame bearing: '
            f'{parts} (docs/camera.md#rays-without-a-bearing)')


def distinct_cameras_text(cameras: Iterable[tuple[CameraModel, int]]) -> str:
    """'640x480 fx=... (1200 samples); 1280x720 ... (900 samples)'."""
    return '; '.join(f'{cam.describe()} ({n} samples)' for cam, n in cameras)


def mismatch_text(model_cameras: Sequence[CameraModel],
                  cameras: Iterable[CameraModel]) -> str | None:
    """
    Return a one-line warning when image-normalised features meet another camera, or None.

    `model_cameras`: CameraModels a paper-feature model was fitted on;
    `cameras`: the cameras of the data it is applied to.
    """
    if not model_cameras:
        return None
    foreign = [c for c in cameras
               if all(m.differs_for_image_features(c) for m in model_cameras)]
    if not foreign:
        return None
    return (f'warning: this paper-feature model was fitted on '
            f'{"; ".join(m.describe() for m in model_cameras)}, the data come from '
            f'{"; ".join(c.describe() for c in foreign)}: image-normalised features do not '
            f'transfer between cameras (fit a --features camera model instead)')


def model_cameras(model: object) -> list[CameraModel]:
    """Return the CameraModels a model was fitted on (from its file), possibly empty."""
    return [cam for cam, _ in getattr(model, 'cameras_', ())]


def is_camera_model(model: object) -> bool:
    """Whether the model takes the camera feature set."""
    return getattr(model, 'feature_set', 'paper') == 'camera'   # (any model-like object)


def training_mount(model: object) -> tuple[float, float, float, str]:
    """(pitch, roll, yaw degrees, where they come from) of a model file: training_pitch's."""
    cams = model_cameras(model)
    pitch, source = training_pitch(model)
    return (pitch, cams[0].roll_deg, cams[0].yaw_deg, source) if cams else (
        pitch, 0.0, 0.0, source)


def training_pitch(model: object) -> tuple[float, str]:
    """(pitch_deg, where it comes from) of a model file: its training camera's mount, else 0."""
    cams = model_cameras(model)
    if cams:
        return cams[0].pitch_deg, "the model file's training camera"
    return 0.0, 'default (the model file records no camera)'


def unrecorded_pitch_text(model: object, cameras: Sequence[CameraModel]) -> str | None:
    """
    Return a one-line warning when a tilted camera model meets data at pitch 0, or None.

    Pitch 0 on every camera is what data without a recorded mount get, so a
    camera model fitted at another pitch would silently be evaluated level.
    """
    fitted = training_pitch(model)[0]
    if not cameras or fitted == 0.0 or any(c.pitch_deg != 0.0 for c in cameras):
        return None
    return (f"warning: the data's camera pitch is 0 deg (none recorded? give --camera-pitch "
            f'DEG for a tilted camera); this camera model was fitted at {fitted:g} deg')


def own_camera(model: object, camera: CameraModel) -> bool:
    """Whether `camera` is one the model was fitted on (within the 2 % tolerance)."""
    return any(not m.differs_for_image_features(camera) for m in model_cameras(model))


def sample_inputs(model: object, samples: CameraSamples) -> np.ndarray:
    """Return the rows `model` takes: the paper features, or the camera features."""
    return samples_camera_features(samples) if is_camera_model(model) else samples.X


def predict_samples(model: Any, samples: CameraSamples,
                    inputs: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """
    (yaw_pred, side_input) of any model on samples.

    side_input is what side consistency compares with the train median: c_x
    for paper models, the pinhole bearing for camera models. Camera models get
    one feature batch per camera and the border correction only on their own
    training cameras. `inputs`: sample_inputs(model, samples), when the caller
    already has them (the undistortion is not done twice).
    """
    if not is_camera_model(model):
        return model.predict(samples.X), samples.X[:, 0]
    F = sample_inputs(model, samples) if inputs is None else inputs
    # A camera model's inputs needed the cameras (samples_camera_features requires them).
    assert samples.cameras is not None and samples.camera_index is not None
    pred = np.empty(len(samples))
    for k, cam in enumerate(samples.cameras):
        rows = samples.camera_index == k
        if rows.any():
            pred[rows] = model.predict(F[rows], own_camera=own_camera(model, cam))
    return pred, F[:, 0]


def warn_if_foreign_camera(model: object, samples: CameraSamples, stream: TextIO) -> str | None:
    """Print the one-line warning when the model meets another camera (or mount), if any."""
    cameras = [c for c, _ in sample_cameras(samples)]
    if is_camera_model(model):
        text = unrecorded_pitch_text(model, cameras)
    else:
        text = mismatch_text(model_cameras(model), cameras)
    if text:
        print(text, file=stream)
    return text


def describe_size(size: Sequence[float] | np.ndarray | None) -> str:
    """'640x480' (or 'unknown')."""
    return '%gx%g' % tuple(size) if size and size[0] > 0 else 'unknown'


def size_mismatch_text(model_cameras: Sequence[CameraModel],
                       size: Sequence[float] | np.ndarray) -> str | None:
    """Return the mismatch line for an uncalibrated camera, judged on its image size alone."""
    def far(a: float, b: float) -> bool:
        return abs(a - b) > MISMATCH_TOLERANCE * max(a, b)
    if all(far(m.width, size[0]) or far(m.height, size[1]) for m in model_cameras):
        return (f'warning: this paper-feature model was fitted on '
                f'{"; ".join(m.describe() for m in model_cameras)}, the camera is '
                f'{describe_size(size)} (uncalibrated): image-normalised features do not '
                f'transfer between cameras')
    return None
