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
Camera geometry: calibrated box -> scale-free, level-frame quantities.

A box's five points are undistorted (OpenCV when installed, else core.undistort) and levelled
by the mounting pitch onto a virtual level camera of unit focal length: bearing, area and
aspect ratio that depend on no image size, focal length, distortion or pitch. Conventions
and formulas: docs/camera.md.
"""

from dataclasses import dataclass
import math
from typing import Any

import numpy as np

from . import undistort
from .airframe import level_rays, lever_arm_bearing_deg
from .cuboid import cuboid_table, half_height
from .features import box_features
from ..errors import InputError

# CameraInfo distortion models we undistort, and how many coefficients each takes
# (plumb_bob k1 k2 p1 p2 k3; rational_polynomial adds k4 k5 k6; equidistant k1..k4).
DISTORTION_MODELS = {'plumb_bob': 5, 'rational_polynomial': 8, 'equidistant': 4}
PLUMB_BOB_NAMES = ('k1', 'k2', 'p1', 'p2', 'k3')
CAMERA_INPUTS = ('bearing', 'area', 'aspect_ratio')
CAMERA_FEATURE_NAMES = ('bearing', 'elevation', 'area', 'aspect_ratio', 'at_border',
                        'target_bearing')
# Where the model inputs and the border flag sit in camera_features' rows.
CAMERA_INPUT_COLUMNS = [CAMERA_FEATURE_NAMES.index(name) for name in CAMERA_INPUTS]
AT_BORDER = CAMERA_FEATURE_NAMES.index('at_border')
# The bearing of the target centre's ray: the box centre's less its bias (core.cuboid).
TARGET_BEARING = CAMERA_FEATURE_NAMES.index('target_bearing')
N_CAMERA_FEATURES = len(CAMERA_FEATURE_NAMES)
# A box this close to an image edge (fraction of the size) is probably cut by the border:
# its centre is not the target's, in a way that depends on where that camera's edges are.
BORDER_FRACTION = 0.005
MAX_PITCH_DEG = 85.0
# Why a box has no level-frame bearing (counted per reason; docs/camera.md#rays-without-a-bearing).
BEYOND_NADIR = 'beyond_nadir'       # a ray at or past straight down (up: zenith) once levelled
BEHIND_CAMERA = 'behind_camera'     # the lens model maps the pixel to no ray, or one behind it
LENS_FOLD = 'lens_fold'             # the undistorted box edges cross: the lens model folds it
RAY_REASONS = (BEYOND_NADIR, BEHIND_CAMERA, LENS_FOLD)
RAY_TEXT = {BEYOND_NADIR: 'a ray points at or beyond straight down (nadir; straight up for a '
                          'camera pitched up) once levelled, so it has no horizontal bearing',
            BEHIND_CAMERA: 'the lens model maps a point of the box to a ray behind the camera '
                           '(or to none)',
            LENS_FOLD: 'the lens model folds the box (its undistorted edges cross)'}
# Two cameras whose size or focal length differ by more than this are "different" for a
# model fitted on image-normalised (paper) features.
MISMATCH_TOLERANCE = 0.02
# Iterative undistortion: OpenCV's default (5 iterations) leaves ~0.1 px on a strong
# barrel lens; this stops once the point re-distorts to within 1e-8 px of the input.
_CRITERIA = (3, undistort.MAX_COUNT, undistort.EPS)   # TERM_CRITERIA_COUNT | _EPS
_cv2 = None   # the OpenCV module once looked for; False: not installed (numpy undistorts)
_cv2_iter = False   # OpenCV 4.x: the criterion goes to undistortPointsIter


@dataclass(frozen=True)
class CameraModel:
    """
    A calibrated camera: image size, intrinsics, distortion and its mount's rotation.

    pitch_deg (down positive), roll_deg (about the optical axis) and yaw_deg (CCW on the
    body) are the Z-Y-X angles of the camera's FLU frame in the body (data.mount).
    """

    width: float
    height: float
    fx: float
    fy: float
    cx: float
    cy: float
    d: tuple = ()
    distortion_model: str = 'plumb_bob'
    pitch_deg: float = 0.0
    roll_deg: float = 0.0
    yaw_deg: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, 'd', tuple(float(v) for v in self.d))
        for name in ('width', 'height', 'fx', 'fy', 'cx', 'cy', 'pitch_deg', 'roll_deg',
                     'yaw_deg'):
            object.__setattr__(self, name, float(getattr(self, name)))
        self.validate()
        # What OpenCV takes, made once: the node undistorts every box with them.
        object.__setattr__(self, '_cv_k', self.K)
        object.__setattr__(self, '_cv_d', np.asarray(self.coefficients, dtype=float))
        object.__setattr__(self, '_distorted', any(v != 0.0 for v in self.d))
        object.__setattr__(self, '_cuboid', None)   # core.cuboid's table, made on first use
        # The level-frame rotation and the border margins, for the one-box path.
        p = math.radians(self.pitch_deg)
        object.__setattr__(self, '_cos_sin', (math.cos(p), math.sin(p)))
        r = math.radians(self.roll_deg)
        object.__setattr__(self, '_roll', (math.cos(r), math.sin(r)) if r else None)
        object.__setattr__(self, '_border', (BORDER_FRACTION * self.width,
                                             BORDER_FRACTION * self.height,
                                             self.width - BORDER_FRACTION * self.width,
                                             self.height - BORDER_FRACTION * self.height))

    def validate(self):
        """Raise InputError naming the first bad field."""
        for name in ('width', 'height', 'fx', 'fy'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InputError(f'camera {name} must be a positive number, got {value!r}')
        for name in ('cx', 'cy'):
            if not math.isfinite(getattr(self, name)):
                raise InputError(f'camera {name} must be finite, got {getattr(self, name)!r}')
        if self.distortion_model not in DISTORTION_MODELS:
            raise InputError(f'camera distortion_model {self.distortion_model!r} is not one of '
                             f'{", ".join(DISTORTION_MODELS)}')
        n = DISTORTION_MODELS[self.distortion_model]
        if len(self.d) > n:
            raise InputError(f'camera D has {len(self.d)} coefficients, '
                             f'{self.distortion_model} takes at most {n}')
        if not all(math.isfinite(v) for v in self.d):
            raise InputError(f'camera D must be finite, got {list(self.d)}')
        if not abs(self.pitch_deg) <= MAX_PITCH_DEG:
            raise InputError(f'camera pitch must be within +-{MAX_PITCH_DEG:g} deg, '
                             f'got {self.pitch_deg!r}')
        for name in ('roll_deg', 'yaw_deg'):
            if not abs(getattr(self, name)) <= 180.0:
                raise InputError(f'camera {name[:-4]} must be within +-180 deg, '
                                 f'got {getattr(self, name)!r}')
        return self

    @property
    def coefficients(self):
        """D padded with zeros to the model's full length."""
        n = DISTORTION_MODELS[self.distortion_model]
        return self.d + (0.0,) * (n - len(self.d))

    @property
    def distorted(self):
        """Whether any distortion coefficient is non-zero (then the box is undistorted)."""
        return self._distorted   # made once: the node asks for every box

    @property
    def K(self):
        """Return the 3x3 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def with_pitch(self, pitch_deg):
        """Return the same camera mounted at another pitch (its roll and yaw kept)."""
        return self.with_mount(pitch_deg, self.roll_deg, self.yaw_deg)

    def with_mount(self, pitch_deg: float, roll_deg: float = 0.0,
                   yaw_deg: float = 0.0) -> 'CameraModel':
        """Return the same camera on another mount (pitch, roll, yaw in degrees)."""
        return CameraModel(self.width, self.height, self.fx, self.fy, self.cx, self.cy, self.d,
                           self.distortion_model, pitch_deg, roll_deg, yaw_deg)

    def to_dict(self):
        """JSON-ready record (model files, results); roll and yaw only when not 0."""
        out = {'width': self.width, 'height': self.height, 'fx': self.fx, 'fy': self.fy,
               'cx': self.cx, 'cy': self.cy, 'distortion_model': self.distortion_model,
               'd': list(self.d), 'pitch_deg': self.pitch_deg}
        out.update((k, getattr(self, k)) for k in ('roll_deg', 'yaw_deg') if getattr(self, k))
        return out

    @classmethod
    def from_dict(cls, d):
        """Inverse of to_dict; raise InputError on a bad record."""
        try:
            return cls(d['width'], d['height'], d['fx'], d['fy'], d['cx'], d['cy'],
                       tuple(d.get('d', ())), d.get('distortion_model', 'plumb_bob'),
                       d.get('pitch_deg', 0.0), d.get('roll_deg', 0.0), d.get('yaw_deg', 0.0))
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, InputError):
                raise
            raise InputError(f'camera record needs width, height, fx, fy, cx, cy: {exc}') \
                from None

    def describe(self):
        """'640x480 fx=554.3 fy=554.3 plumb_bob D=[...] pitch 25 deg' (logs, warnings)."""
        lens = f' {self.distortion_model} D={[float(f"{v:.4g}") for v in self.d]}' \
            if self.distorted else ''
        mount = ''.join(f' {k[:-4]} {getattr(self, k):g}' for k in ('roll_deg', 'yaw_deg')
                        if getattr(self, k))
        return (f'{self.width:g}x{self.height:g} fx={self.fx:.1f} fy={self.fy:.1f} '
                f'cx={self.cx:.1f} cy={self.cy:.1f}{lens} pitch {self.pitch_deg:g}{mount} deg')

    def differs_for_image_features(self, other, tolerance=MISMATCH_TOLERANCE):
        """
        Return True when image-normalised features of `other` mean something else.

        Size or focal length more than `tolerance` apart (relative), or a
        different lens distortion.
        """
        def far(a, b):
            return abs(a - b) > tolerance * max(abs(a), abs(b))
        return (far(self.width, other.width) or far(self.height, other.height)
                or far(self.fx, other.fx) or far(self.fy, other.fy)
                or self.coefficients != other.coefficients
                and (self.distorted or other.distorted))


def camera_from_info(width, height, k, d=(), distortion_model='plumb_bob', pitch_deg=0.0):
    """
    Return CameraModel from CameraInfo fields, or None when K says "uncalibrated".

    `k` is the row-major 3x3 K; a K of zeros (or fx/fy <= 0) is uncalibrated.
    An empty distortion model with no coefficients is a pinhole camera. Raises
    InputError for a K with skew or a non-unit last row, or a bad D.
    """
    k = [float(v) for v in k]
    if len(k) != 9:
        raise InputError(f'camera K must have 9 entries, got {len(k)}')
    if not all(math.isfinite(v) for v in k):
        raise InputError('camera K has non-finite entries')
    fx, fy = k[0], k[4]
    if fx <= 0 or fy <= 0:
        return None
    if k[1] != 0.0 or k[3] != 0.0 or k[6] != 0.0 or k[7] != 0.0 or k[8] != 1.0:
        raise InputError(f'camera K must be [fx 0 cx; 0 fy cy; 0 0 1], got {k}')
    model = distortion_model or 'plumb_bob'
    d = tuple(float(v) for v in d)
    if model == 'plumb_bob' and len(d) == 8:  # some drivers send 8 with a plumb_bob label
        if any(d[5:]):
            raise InputError(f'plumb_bob takes 5 coefficients, got {list(d)}')
        d = d[:5]
    return CameraModel(width, height, fx, fy, k[2], k[5], d, model, pitch_deg)


def undistort_points(points, camera):
    """
    (N, 2) pixel points -> (N, 2) normalised, undistorted image coordinates.

    A pinhole camera (all D zero) is two numpy lines; otherwise one OpenCV call
    for the whole batch, or core.undistort without OpenCV.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if not camera.distorted:
        return np.column_stack([(p[:, 0] - camera.cx) / camera.fx,
                                (p[:, 1] - camera.cy) / camera.fy])
    return _undistort(np.ascontiguousarray(p.reshape(-1, 1, 2)),
                      camera).reshape(-1, 2).astype(float, copy=False)


def opencv():
    """Return the cv2 module, or None when OpenCV is not installed (looked for once)."""
    global _cv2, _cv2_iter
    if _cv2 is None:
        try:
            import cv2
        except ImportError:
            _cv2 = False
        else:
            _cv2, _cv2_iter = cv2, hasattr(cv2, 'undistortPointsIter')
    return _cv2 or None


def _undistort(src, camera):
    """
    Undistort (N, 1, 2) float64 pixels: the one home of the call and the criterion.

    OpenCV 4.x takes the criterion in undistortPointsIter (4.6's undistortPoints refuses
    it), 5.x in undistortPoints (undistortPointsIter is gone); fisheye takes it in both.
    """
    cv2 = _cv2 or (opencv() if _cv2 is None else None)   # this runs for every box
    if cv2 is None:
        x, y = undistort.undistort_pixels(src[:, 0, 0], src[:, 0, 1], camera.fx, camera.fy,
                                          camera.cx, camera.cy, camera.d,
                                          camera.distortion_model)
        return np.column_stack([x, y])
    if camera.distortion_model == 'equidistant':
        return cv2.fisheye.undistortPoints(src, camera._cv_k, camera._cv_d, criteria=_CRITERIA)
    if _cv2_iter:
        return cv2.undistortPointsIter(src, camera._cv_k, camera._cv_d, None, None, _CRITERIA)
    # 5.x: criteria after dst, R and P, positional (a keyword costs ~0.35 us of every call)
    return cv2.undistortPoints(src, camera._cv_k, camera._cv_d, None, None, None, _CRITERIA)


def distort_points(normalised, camera):
    """(N, 2) normalised ideal coordinates -> (N, 2) pixels: undistort_points' inverse."""
    xy = np.asarray(normalised, dtype=float).reshape(-1, 2)
    u, v = undistort.distort_normalised(xy[:, 0], xy[:, 1], camera.fx, camera.fy, camera.cx,
                                        camera.cy, camera.d, camera.distortion_model)
    return np.column_stack([u, v])


def level_coordinates(xy, pitch_deg):
    """
    Normalised rays (N, 2) of a camera pitched down -> the virtual level camera's.

    Returns (x', y', forward): x' = x / f, y' = (y cos p + sin p) / f with
    f = cos p - y sin p the ray's level-frame forward component (<= 0 means the
    ray points backwards or straight down: no bearing).
    """
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    c, s = math.cos(math.radians(pitch_deg)), math.sin(math.radians(pitch_deg))
    forward = c - xy[:, 1] * s
    with np.errstate(divide='ignore', invalid='ignore'):
        return xy[:, 0] / forward, (xy[:, 1] * c + s) / forward, forward


def pinhole_bearing_deg(boxes, camera):
    """
    Calibrated pinhole bearing of each box centre, degrees, positive = right.

    atan2(x, cos p - y sin p) of the undistorted box-centre ray: needs no
    training, only the calibration and the mounting pitch.
    """
    return camera_features(boxes, camera)[:, 0]


def pinhole_bearing_one(u, v, camera):
    """Bearing (degrees, positive right) of one pixel; the plain-Python fast path."""
    if camera.distorted:
        x, y = undistort_points((u, v), camera)[0]
    else:
        x, y = (u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy
    if camera._roll is not None:
        x, y = _roll_one((x, y), camera)
    p = math.radians(camera.pitch_deg)
    return math.degrees(math.atan2(x, math.cos(p) - y * math.sin(p)))


def camera_features(boxes, camera, platform=None):
    """
    (N, 6) camera features (bearing, elevation, area, aspect_ratio, at_border, target_bearing).

    Boxes are (x1, y1, x2, y2) pixels in the (distorted) image of `camera`.
    Five points per box (the centre and the four edge midpoints) are undistorted
    in one call and rotated onto the virtual level camera: bearing = atan of the
    centre's x' (degrees, positive right), elevation = atan of its y' (degrees,
    positive down), area = w' h' and aspect_ratio = h' / w' from the midpoints;
    at_border is 1.0 for a box within BORDER_FRACTION of an image edge;
    target_bearing is the bearing of the target centre's pixel (the box centre
    less core.cuboid's bias), levelled as the bearing is. Raises
    InputError naming the first bad row, like box_features; a box without a
    level-frame bearing raises with its RAY_REASONS reason
    (camera_features_checked drops and counts those instead).
    """
    out, reasons = camera_features_checked(boxes, camera, platform)
    bad = np.flatnonzero(reasons != '')
    if len(bad):
        raise ray_error(np.asarray(boxes, dtype=float).reshape(-1, 4)[bad[0]], camera,
                        reasons[bad[0]], int(bad[0]))
    return out


def ray_error(box, camera, reason, row=0):
    """Return the InputError of a box without a level-frame bearing (reason: RAY_REASONS)."""
    x1, y1, x2, y2 = (float(v) for v in box)
    return InputError(f'box x1={x1:g} y1={y1:g} x2={x2:g} y2={y2:g} has no level-frame '
                      f'bearing with this camera ({camera.describe()}): {RAY_TEXT[reason]}',
                      row=row, reason=reason)


def camera_features_checked(boxes, camera, platform=None):
    """
    (features (N, 5), reasons (N,)): camera_features without raising for rays.

    platform: (N, 6) per-row airframe attitude, camera offset and height
    (core.airframe; NaN = unknown) or None: then the rays are levelled with the
    airframe's roll and pitch too, and the bearing is taken from the body origin.

    A row without a level-frame bearing is NaN and its reason is one of
    RAY_REASONS ('' for a good row): behind_camera when the lens model maps one
    of its five points to no ray or to one pointing away from the pixel's side
    of the image (a fisheye beyond 90 deg), beyond_nadir when a levelled ray
    points at or past straight down, lens_fold when the undistorted edges
    cross. Bad boxes (box_features' guards) still raise InputError.
    """
    b = np.asarray(boxes, dtype=float)
    if b.ndim == 1:
        b = b.reshape(1, -1)
    box_features(b, camera.width, camera.height)     # the same checks and messages
    x1, y1, x2, y2 = b.T
    xc, yc = (x1 + x2) / 2.0, (y1 + y2) / 2.0
    pts = np.stack([np.column_stack(p) for p in
                    ((xc, yc), (x1, yc), (x2, yc), (xc, y1), (xc, y2))], axis=1).reshape(-1, 2)
    rays = undistort_points(pts, camera)
    if platform is None:
        xl, yl, forward = level_coordinates(roll_rays(rays, camera), camera.pitch_deg)
        xl, yl, forward = (a.reshape(-1, 5) for a in (xl, yl, forward))
    else:
        forward, right, down = (a.reshape(-1, 5) for a in level_rays(
            roll_rays(rays, camera), camera.pitch_deg, platform, 5, camera.yaw_deg))
        with np.errstate(invalid='ignore', divide='ignore'):
            xl, yl = right / forward, down / forward
    out = np.empty((len(b), N_CAMERA_FEATURES))
    with np.errstate(invalid='ignore', over='ignore', divide='ignore'):
        out[:, 0] = (np.degrees(np.arctan(xl[:, 0])) if platform is None else
                     lever_arm_bearing_deg(forward[:, 0], right[:, 0], down[:, 0], platform,
                                           camera.yaw_deg))
        out[:, 1] = np.degrees(np.arctan(yl[:, 0]))
        w = xl[:, 2] - xl[:, 1]
        h = yl[:, 4] - yl[:, 3]
        out[:, 2] = w * h
        out[:, 3] = h / w
    mx, my = BORDER_FRACTION * camera.width, BORDER_FRACTION * camera.height
    out[:, 4] = ((x1 <= mx) | (y1 <= my) | (x2 >= camera.width - mx)
                 | (y2 >= camera.height - my))
    out[:, TARGET_BEARING] = _target_bearing(xc, yc, x2 - x1, rays, camera, platform,
                                             out[:, 0])
    reasons = np.full(len(b), '', dtype=object)
    fold = ~(np.isfinite(out).all(axis=1) & (w > 0) & (h > 0))
    reasons[fold] = LENS_FOLD
    reasons[~(forward > 0).all(axis=1)] = BEYOND_NADIR
    reasons[_behind(pts, rays, camera).reshape(-1, 5).any(axis=1)] = BEHIND_CAMERA
    out[reasons != ''] = np.nan
    return out, reasons


def _target_bearing(xc, yc, width, rays, camera, platform, bearing):
    """
    (N,) bearing of each target centre's ray, levelled as `bearing` (its fallback).

    The ray is the box centre's less core.cuboid's tabulated shift; with the platform its
    range for the lever arm comes from the cuboid's centre height (its fitted scale).
    """
    sx, sy, scale = cuboid_table(camera).batch(xc, yc, width)
    xy = roll_rays(rays.reshape(-1, 5, 2)[:, 0] - np.column_stack([sx, sy]), camera)
    with np.errstate(invalid='ignore', over='ignore', divide='ignore'):
        if platform is None:
            x, _, forward = level_coordinates(xy, camera.pitch_deg)
            out = np.degrees(np.arctan(x))
        else:
            forward, right, down = level_rays(xy, camera.pitch_deg, platform, 1, camera.yaw_deg)
            out = lever_arm_bearing_deg(forward, right, down, platform, camera.yaw_deg,
                                        half_height(scale))
    return np.where(np.isfinite(out) & (forward > 0), out, bearing)


def roll_rays(xy: np.ndarray, camera: Any) -> np.ndarray:
    """
    Normalised optical rays (N, 2) -> the same rays on the mount unrolled (no roll: `xy`).

    Rx(roll) on a ray (1, -x, -y) of the camera's FLU frame keeps its forward 1 and
    turns (x, y) by the roll: x' = x cos r - y sin r, y' = x sin r + y cos r.
    """
    if camera._roll is None:
        return xy
    c, s = camera._roll
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    return np.column_stack([xy[:, 0] * c - xy[:, 1] * s, xy[:, 0] * s + xy[:, 1] * c])


def _behind(pixels, rays, camera):
    """(N,) whether the undistorted ray of each pixel is missing or on the other side."""
    if not camera.distorted:
        return np.zeros(len(pixels), bool)
    side = np.column_stack([(pixels[:, 0] - camera.cx) / camera.fx,
                            (pixels[:, 1] - camera.cy) / camera.fy])
    return ~np.isfinite(rays).all(axis=1) | ((side * rays).sum(axis=1) < 0)


def _roll_one(xy: tuple, camera: Any) -> tuple:
    """roll_rays of (x, y) pairs flattened into one tuple of floats (the one-box paths)."""
    c, s = camera._roll
    out: list = []
    for x, y in zip(xy[::2], xy[1::2]):
        out += (x * c - y * s, x * s + y * c)
    return tuple(out)
