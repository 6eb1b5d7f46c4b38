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
The live pipeline: one detection frame in, one yaw (or a counted reason) out.

Everything `yaw_node` decides lives here, without rclpy, so that the node,
`fuzzy-yaw replay` (which predicts what the node will answer) and the tests
run the very same code:

  candidates -> stamp order / age -> image size -> box guards and target choice
  (core.features, core.selection) -> model.predict_one -> clamp, EMA, rate limit
  -> output convention,  and the target-loss rule, with every counter the node
  reports in its diagnostics.

Output convention (docs/conventions.md): by default REP-103, radians, positive = turn LEFT, i.e.
-radians(theta) where theta is the model's degrees positive-right (a model fitted
on the paper's positive-left labels is turned around first); `output_units`
(rad|deg) and `output_sign` (positive_left|positive_right) select the model
space instead.

Stamp rules: 0 = unset (no ordering). A stamp older than the newest one seen by
at most `clock_jump_threshold` is an out-of-order frame (dropped,
no_output.out_of_order); a larger step back is the source's clock jumping
(counted in stamp_jumps, accepted, smoothing / rate limit / nearest_previous
restart). `max_detection_age` > 0 drops frames older than that against the
node clock (no_output.too_old). The target timeout runs on a steady clock.

The node's parameters are the pipeline's settings: SETTINGS is their one table
(default, description, choices, range, read-only).
"""

import collections
import functools
import json
import math
from pathlib import Path
import sys
import time
from typing import NamedTuple, Optional, Tuple

from .core.camera import camera_features_one, camera_from_info, MAX_PITCH_DEG
from .core.conventions import TO_RIGHT
from .core.features import box_features_one, valid_image_size
from .core.selection import POLICIES, select_target
from .core.training_range import outside_one
from .data.cameras import (describe_size, is_camera_model, mismatch_text, model_cameras,
                           own_camera, size_mismatch_text, training_pitch)
from .errors import InputError
from .msgtypes import DETECTION_ARRAY, ROI, YOLO_ARRAY

PACKAGE = 'fuzzy_yaw_ros'
# The node's default: the camera-feature Sugeno model (needs a calibrated CameraInfo, works
# on any calibrated camera); the paper-exact image-normalised model is one parameter away.
DEFAULT_MODEL = 'sugeno_camera.json'
PAPER_MODEL = 'sugeno.json'
RELIABLE_INPUT_DEPTH = 1000  # absorbs a stall of ~1 s at 1 kHz without dropping
LATENCY_WINDOW = 1000

# Boxes rejected by the guards are counted per box under core.features' reason codes.
# Why a frame gave no output besides core.selection's reasons (counted per frame).
NO_IMAGE_SIZE = 'no_image_size'
NO_INTRINSICS = 'no_intrinsics'   # a camera-feature model without a calibrated CameraInfo
PITCH_FROM_MODEL = 90.0  # camera_pitch_deg: use the model file's training pitch
ALL_BOXES_INVALID = 'all_boxes_invalid'
NON_FINITE_OUTPUT = 'non_finite_output'
OUT_OF_ORDER = 'out_of_order'
TOO_OLD = 'too_old'
STAMP_JUMP = 'stamp_jump'  # not a drop: StampOrder's word for "accept, filters restart"
# Frames that say nothing about the target now: no 0.0 for them in lost_target_behavior=zero.
NOT_A_FRAME_NOW = (NO_IMAGE_SIZE, NO_INTRINSICS, OUT_OF_ORDER, TOO_OLD)


# ----------------------------------------------------------------- records

class Candidate(NamedTuple):
    """One detection hypothesis: what core.selection chooses among."""

    class_id: str
    score: float
    box: Tuple[float, float, float, float]  # x1, y1, x2, y2 in pixels


class TargetDecision(NamedTuple):
    """What one frame's candidates gave: the target's features, or why there is none."""

    features: Optional[Tuple[float, float, float, float]]  # c_x, c_y, area, aspect_ratio
    reason: Optional[str]       # why no target (None when there is one)
    rejected: list              # the guard reason of every rejected candidate
    box: Optional[Tuple[float, float, float, float]]       # the chosen box


class FrameResult(NamedTuple):
    """What the node does with one detection frame."""

    value: Optional[float]   # publish this (output convention); None = publish nothing
    reason: Optional[str]    # why there is no yaw for the frame (None when tracking)
    stamp_jump: bool         # the source's clock jumped back: filters restarted
    decision: Optional[TargetDecision]


class Setting(NamedTuple):
    """One node parameter: its default and what `ros2 param describe` shows."""

    default: object
    description: str
    startup_only: bool = False  # endpoints are made once: a set to another value is refused
    choices: Tuple[str, ...] = ()
    float_range: Optional[Tuple[float, float]] = None
    int_range: Optional[Tuple[int, int]] = None


# Per-frame constructors from one tuple: NamedTuple's own __new__ is a Python-level call
# that costs about as much as the rest of a record's use on the node's path.
_candidate = functools.partial(tuple.__new__, Candidate)
_decision = functools.partial(tuple.__new__, TargetDecision)
_result = functools.partial(tuple.__new__, FrameResult)

# detection_type -> the message type the node subscribes to.
DETECTION_MSGTYPES = {'detection2d_array': DETECTION_ARRAY, 'roi': ROI, 'yolo': YOLO_ARRAY}
DETECTION_TYPES = tuple(DETECTION_MSGTYPES)
LOST_BEHAVIORS = ('silent', 'zero')
SMOOTHING = ('none', 'ema')
UNITS = ('rad', 'deg')
SIGNS = ('positive_left', 'positive_right')
INPUT_QOS = ('sensor_data', 'reliable')

# Topic names are not settings: remap them (`-r detections:=/camera/boxes`). The type, QoS
# and stamped-output settings shape the endpoints, which are made once: they are set at
# startup, and a later set to the same value succeeds (so `ros2 param load` of a dump works).
SETTINGS = {
    'model_path': Setting('', 'model JSON file; empty = the shipped params/sugeno_camera.json '
                          '(needs a calibrated camera_info; the paper-exact params/sugeno.json '
                          'needs only the image size). '
                          'Changing it reloads (the old model stays if the new one fails)'),
    'detection_type': Setting('detection2d_array', 'input message type: vision_msgs '
                              'Detection2DArray, sensor_msgs RegionOfInterest or yolo_ros '
                              'yolo_msgs DetectionArray', startup_only=True,
                              choices=DETECTION_TYPES),
    'input_qos': Setting('sensor_data', 'QoS of the inputs: sensor_data (best effort, depth 5) '
                         f'or reliable (depth {RELIABLE_INPUT_DEPTH}, for benches and replay)',
                         startup_only=True, choices=INPUT_QOS),
    'publish_stamped': Setting(True, 'also publish yaw_correction_stamped '
                               '(geometry_msgs/Vector3Stamped: the yaw about z with the '
                               "detection's header)", startup_only=True),
    'camera_pitch_deg': Setting(PITCH_FROM_MODEL, 'camera mounting down-tilt in degrees, '
                                'positive = looking down (-85..85), for camera-feature models '
                                '(which take K and D from CameraInfo); '
                                f"{PITCH_FROM_MODEL:g} = the model file's training pitch",
                                float_range=(-PITCH_FROM_MODEL, PITCH_FROM_MODEL)),
    'image_width': Setting(0, 'image width in px; 0 = from CameraInfo', int_range=(0, 100000)),
    'image_height': Setting(0, 'image height in px; 0 = from CameraInfo',
                            int_range=(0, 100000)),
    'target_class_id': Setting('ugv', "target class id; '' accepts any class"),
    'min_score': Setting(0.0, 'minimum detection score', float_range=(0.0, 1.0)),
    'selection': Setting('highest_score', 'which detection is the target', choices=POLICIES),
    'target_timeout': Setting(0.5, 'seconds without an accepted detection before the target '
                              'counts as lost', float_range=(0.01, 60.0)),
    'lost_target_behavior': Setting('silent', 'on target loss: silent (publish nothing) or zero '
                                    '(publish 0.0 once at the loss and for each frame without '
                                    'a target while lost)', choices=LOST_BEHAVIORS),
    'max_abs_yaw_deg': Setting(90.0, 'clamp |yaw| to this many degrees (model space); '
                               '0 disables', float_range=(0.0, 180.0)),
    'smoothing': Setting('none', 'output smoothing', choices=SMOOTHING),
    'ema_alpha': Setting(0.5, 'EMA weight of the new value (smoothing=ema)',
                         float_range=(0.01, 1.0)),
    'max_yaw_rate_deg_s': Setting(0.0, 'limit the output change rate (deg/s, detection '
                                  'stamps); 0 disables', float_range=(0.0, 10000.0)),
    'output_units': Setting('rad', 'units of yaw_correction', choices=UNITS),
    'output_sign': Setting('positive_left', 'sign of yaw_correction: positive_left (REP-103, '
                           'CCW) or positive_right (the model space)', choices=SIGNS),
    'clock_jump_threshold': Setting(
        1.0, 'seconds: a detection stamp older than the newest one by more than this is a '
        'clock jump of the source (accepted, filters restart); by less, an out-of-order '
        'frame (dropped)', float_range=(0.001, 86400.0)),
    'max_detection_age': Setting(
        0.0, 'seconds: drop detections whose stamp is older than this against the node '
        'clock (use_sim_time applies); 0 disables', float_range=(0.0, 3600.0)),
}


def default_settings(**overrides):
    """Every setting at its default, with `overrides` applied (checked)."""
    settings = {name: s.default for name, s in SETTINGS.items()}
    for name, value in overrides.items():
        problem = check_setting(name, value)
        if problem:
            raise ValueError(f"setting '{name}': {problem}")
        settings[name] = value
    return settings


def check_setting(name, value):
    """Why `value` is not allowed for setting `name`, or None (choices; rclpy checks ranges)."""
    if name not in SETTINGS:
        return 'unknown setting'
    if name == 'camera_pitch_deg' and not (value == PITCH_FROM_MODEL
                                           or abs(value) <= MAX_PITCH_DEG):
        return (f'{value!r} is neither within +-{MAX_PITCH_DEG:g} degrees nor '
                f"{PITCH_FROM_MODEL:g} (the model file's pitch)")
    choices = SETTINGS[name].choices
    if choices and value not in choices:
        return f'{value!r} is not one of {", ".join(choices)}'
    return None


# ----------------------------------------------------------------- pure helpers

def param_dirs():
    """
    Where the shipped params/ can be, in lookup order.

    1. the ament index share dir (colcon install, or pip non-editable whose
       data_files put it in <prefix>/share/fuzzy_yaw_ros), 2. sys.prefix/share
       (pip without AMENT_PREFIX_PATH), 3. the source checkout (pip -e).
    """
    dirs = []
    try:
        from ament_index_python.packages import get_package_share_directory
        dirs.append(Path(get_package_share_directory(PACKAGE)) / 'params')
    except (ImportError, LookupError, ValueError, OSError):  # OSError: AMENT_PREFIX_PATH unset
        pass
    dirs.append(Path(sys.prefix) / 'share' / PACKAGE / 'params')
    dirs.append(Path(__file__).resolve().parents[1] / 'params')
    return dirs


def default_model_path(name=DEFAULT_MODEL):
    """Return the first existing params/<name>, else the first candidate (for the error)."""
    dirs = param_dirs()
    for d in dirs:
        if (d / name).is_file():
            return d / name
    return dirs[0] / name


def candidates_from_detections(msg):
    """
    Make the candidates of a vision_msgs 4.x Detection2DArray message object.

    One candidate per hypothesis, as the recording reader makes them, so node
    and trainer choose the same target; a detection without results is one
    candidate of class '' and score 0.
    """
    out = []
    for det in msg.detections:
        b = det.bbox
        cx, cy = b.center.position.x, b.center.position.y
        hw, hh = b.size_x / 2.0, b.size_y / 2.0
        box = (cx - hw, cy - hh, cx + hw, cy + hh)
        if det.results:
            out.extend(_candidate((r.hypothesis.class_id, float(r.hypothesis.score), box))
                       for r in det.results)
        else:
            out.append(_candidate(('', 0.0, box)))
    return out


def candidates_from_yolo(msg):
    """
    Make the candidates of a yolo_ros yolo_msgs DetectionArray message object.

    One candidate per detection; its class_name is the class id that
    target_class_id is matched against (yolo's class_id is a model index).
    """
    out = []
    for det in msg.detections:
        b = det.bbox
        cx, cy = b.center.position.x, b.center.position.y
        hw, hh = b.size.x / 2.0, b.size.y / 2.0
        out.append(_candidate((det.class_name, float(det.score),
                               (cx - hw, cy - hh, cx + hw, cy + hh))))
    return out


def candidates_from_roi(x_offset, y_offset, width, height, class_id):
    """One candidate from a RegionOfInterest: it carries no class, so it is the target's."""
    x1, y1 = float(x_offset), float(y_offset)
    return [_candidate((class_id, 1.0, (x1, y1, x1 + width, y1 + height)))]


def decide_target(candidates, width, height, class_id, min_score, policy,
                  previous_center=None):
    """Guard every candidate's box, then choose the target (core.selection)."""
    valid, feats, rejected = [], [], []
    for cand in candidates:
        try:
            f = box_features_one(*cand[2], width, height)
        except InputError as err:
            rejected.append(err.reason)
            continue
        valid.append(cand)
        feats.append(f)
    if candidates and not valid:
        return _decision((None, ALL_BOXES_INVALID, rejected, None))
    index, reason = select_target(valid, class_id, min_score, policy, previous_center)
    if index is None:
        return _decision((None, reason, rejected, None))
    return _decision((feats[index], None, rejected, valid[index][2]))


class StampOrder:
    """The detection-stamp rule of the module doc."""

    def __init__(self):
        self.newest_ns = None

    def check(self, stamp_ns, jump_threshold_s):
        """Return None (in order or unset), OUT_OF_ORDER (drop) or STAMP_JUMP (accept)."""
        if stamp_ns == 0:
            return None
        newest = self.newest_ns
        if newest is not None and stamp_ns < newest \
                and (newest - stamp_ns) * 1e-9 <= jump_threshold_s:
            return OUT_OF_ORDER
        self.newest_ns = stamp_ns
        return STAMP_JUMP if newest is not None and stamp_ns < newest else None


def to_output(theta_deg, units='rad', sign='positive_left'):
    """Convert model degrees positive-right to the configured output convention."""
    value = -theta_deg if sign == 'positive_left' else theta_deg
    return math.radians(value) if units == 'rad' else value


def from_output(value, units='rad', sign='positive_left'):
    """Invert to_output: back to model degrees positive-right."""
    deg = math.degrees(value) if units == 'rad' else value
    return -deg if sign == 'positive_left' else deg


def convention_text(units, sign):
    """Say the output convention in words, as the node logs and reports it."""
    words = 'radians' if units == 'rad' else 'degrees'
    side = ('positive = turn left (REP-103)' if sign == 'positive_left'
            else 'positive = target right (model space)')
    return f'{words}, {side}'


@functools.lru_cache(maxsize=1)
def _have_opencv():
    """Whether OpenCV is installed (only lenses with distortion need it)."""
    import importlib.util
    return importlib.util.find_spec('cv2') is not None


def _fraction_text(fraction):
    """Return a diagnostics fraction with four decimals, or 'unknown'."""
    return 'unknown' if fraction is None else f'{fraction:.4f}'


def _percentile(sorted_values, q):
    if not sorted_values:
        return float('nan')
    k = min(len(sorted_values) - 1, max(0, int(math.ceil(q * len(sorted_values))) - 1))
    return sorted_values[k]


# ----------------------------------------------------------------- the pipeline

class Counters:
    """What the pipeline counted since it started (the node's diagnostics)."""

    def __init__(self, monotonic):
        self.messages_in = 0
        self.period_in = 0
        self.period_start = monotonic()
        self.accepted = 0
        self.published = 0
        self.out_of_range = 0
        self.lost_events = 0
        self.camera_info_in = 0
        self.camera_info_rejected = 0
        self.camera_mismatch = 0    # CameraInfo messages of a camera a paper model was not fit on
        self.image_size_changes = 0
        self.stamp_jumps = 0
        self.clock_jumps = 0
        self.rejected = collections.Counter()
        self.no_output = collections.Counter()
        self.latency = collections.deque(maxlen=LATENCY_WINDOW)


class LivePipeline:
    """
    The node's per-frame logic and state; the node only moves messages.

    `now_ns()` is the node clock (ROS time: max_detection_age, and the rate
    limit for unstamped frames); `monotonic()` is the steady clock of the
    target timeout. Both are injected so that replay and tests run it alone.
    """

    def __init__(self, model, settings=None, now_ns=time.time_ns, monotonic=time.monotonic):
        self.model = model
        self.settings = dict(settings) if settings is not None else default_settings()
        self.now_ns = now_ns
        self.monotonic = monotonic
        self.counters = Counters(monotonic)
        self.info_size = (0, 0)
        self.lost = True
        self.last_reload_error = ''
        self._stamp_order = StampOrder()
        self._last_accept_time = None   # steady clock, seconds
        self._box_for = None
        self._box_cache = None
        self._info_key = None
        self.info_camera = None     # the calibrated CameraInfo camera (no pitch), or None
        self.camera = None          # info_camera at the pitch in force
        self.mismatch = None        # paper model on a camera it was not fitted on: why
        self._notice = None         # a one-shot line for the node's log
        self._noticed = set()
        self._refresh_camera()
        self.restart_filters()

    # -- configuration
    def apply(self, settings):
        """Use new (already checked) settings; a smoothing change restarts the filter."""
        if settings['smoothing'] != self.settings['smoothing']:
            self._smoothed = None
        pitch_changed = settings['camera_pitch_deg'] != self.settings['camera_pitch_deg']
        self.settings = dict(settings)
        if pitch_changed:
            self._refresh_camera()

    def use_model(self, model):
        """Serve `model` from the next frame (smoothing restarts from it)."""
        self.model = model
        self.last_reload_error = ''
        self._smoothed = None
        self._refresh_camera()

    def reload_failed(self, reason):
        """Remember why a reload failed while the old model stays in service."""
        self.last_reload_error = reason

    def restart_filters(self):
        """Forget the previous target and output: smoothing and rate limit start afresh."""
        self._previous_center = None
        self._smoothed = None
        self._last_output_stamp = None

    # -- inputs
    def camera_info(self, width, height, k=None, d=(), distortion_model=''):
        """
        Take a CameraInfo (size, and K/D when given).

        Return the previous good size when it changed, else None. A new camera is checked against
        the model's.
        """
        c = self.counters
        c.camera_info_in += 1
        width, height = int(width), int(height)
        if not valid_image_size(width, height):  # 0, or beyond MAX_IMAGE_SIDE
            c.camera_info_rejected += 1
            return None
        if k is not None:
            key = (width, height, tuple(k), tuple(d), distortion_model)
            if key != self._info_key:
                self._info_key = key
                try:
                    self.info_camera = camera_from_info(width, height, key[2], key[3],
                                                        distortion_model)
                except InputError:
                    self.info_camera = None      # a K or D we cannot use: uncalibrated
                self._refresh_camera()
        old = self.info_size
        self.info_size = (width, height)
        if k is None and old != (width, height):
            self._refresh_camera()
        if self.mismatch:
            c.camera_mismatch += 1
        if old == (width, height):
            return None
        if old[0] > 0:
            c.image_size_changes += 1
            return old
        return None

    def take_notice(self):
        """Return the one-shot log line about the camera (a mismatch), or None."""
        text, self._notice = self._notice, None
        return text

    def feature_camera(self):
        """(camera in force or None, whether the model was fitted on it): frame()'s camera."""
        return self.camera, self._own

    def pitch_in_force(self):
        """(pitch_deg, where it comes from): the parameter, else the model's training pitch."""
        p = self.settings['camera_pitch_deg']
        if p != PITCH_FROM_MODEL:
            return float(p), 'parameter camera_pitch_deg'
        return training_pitch(self.model)

    def _refresh_camera(self):
        """Recompute the camera in force and the paper-model mismatch."""
        self._camera_mode = is_camera_model(self.model)
        cam = self.info_camera
        self.camera = cam.with_pitch(self.pitch_in_force()[0]) if cam is not None else None
        self.camera_problem = ''
        if self._camera_mode and cam is not None and cam.distorted and not _have_opencv():
            self.camera_problem = ('the lens has distortion and undistortion needs OpenCV '
                                   '(python3-opencv), which is not installed')
            self.camera = None
        self._own = self._camera_mode and cam is not None and own_camera(self.model, cam)
        mismatch = None
        if not self._camera_mode and model_cameras(self.model):
            if cam is not None:
                mismatch = mismatch_text(model_cameras(self.model), [cam])
            elif self.info_size[0] > 0:
                mismatch = size_mismatch_text(model_cameras(self.model), self.info_size)
        self.mismatch = mismatch
        if mismatch and mismatch not in self._noticed:
            self._noticed.add(mismatch)
            self._notice = mismatch

    def image_size(self):
        """Return (W, H) in force: the parameters if both > 0, else CameraInfo's, else None."""
        s = self.settings
        w, h = s['image_width'], s['image_height']
        if w > 0 and h > 0:
            return w, h
        if self.info_size[0] > 0 and self.info_size[1] > 0:
            return self.info_size
        return None

    def frame(self, candidates, stamp_ns):
        """Process one detection frame: its candidates and header stamp (ns, 0 = unset)."""
        c = self.counters
        c.messages_in += 1
        c.period_in += 1
        s = self.settings
        order = self._stamp_order.check(stamp_ns, s['clock_jump_threshold'])
        if order == OUT_OF_ORDER:
            return self._no_output(OUT_OF_ORDER, False)
        jumped = order == STAMP_JUMP
        if jumped:
            c.stamp_jumps += 1
            self.restart_filters()
        max_age = s['max_detection_age']
        if stamp_ns and max_age > 0 and (self.now_ns() - stamp_ns) * 1e-9 > max_age:
            return self._no_output(TOO_OLD, jumped)
        size = self.image_size()
        if size is None:
            return self._no_output(NO_IMAGE_SIZE, jumped)
        camera_mode = self._camera_mode
        if camera_mode and self.camera is None:
            return self._no_output(NO_INTRINSICS, jumped)
        decision = decide_target(candidates, size[0], size[1], s['target_class_id'],
                                 s['min_score'], s['selection'], self._previous_center)
        for r in decision.rejected:
            c.rejected[r] += 1
        if decision.features is None:
            return self._no_output(decision.reason, jumped, decision)
        f = decision.features
        if camera_mode:
            try:
                f = camera_features_one(*decision.box, self.camera)
            except InputError as err:
                c.rejected[err.reason] += 1
                return self._no_output(ALL_BOXES_INVALID, jumped, decision)
            c_x, area, ar = f[0], f[2], f[3]
            theta = self.model.predict_one(c_x, area, ar, f[4], self._own)
        else:
            c_x, area, ar = float(f[0]), float(f[2]), float(f[3])
            theta = self.model.predict_one(c_x, area, ar)
        # A model fitted on the paper's labels predicts positive-left: turn it to model space.
        theta *= TO_RIGHT[self.model.label_mode]
        if not math.isfinite(theta):
            return self._no_output(NON_FINITE_OUTPUT, jumped, decision)
        if outside_one(c_x, area, ar, self._model_box()):
            c.out_of_range += 1
        theta = self._shape(theta, stamp_ns * 1e-9)
        box = decision.box
        self._previous_center = ((box[0] + box[2]) / 2.0, (box[1] + box[3]) / 2.0)
        self._last_accept_time = self.monotonic()
        self.lost = False
        c.accepted += 1
        c.published += 1
        value = to_output(theta, s['output_units'], s['output_sign'])
        return _result((value, None, jumped, decision))

    def check_lost(self):
        """Apply the target timeout; (age_s, value or None) when the target just got lost."""
        if self.lost or self._last_accept_time is None:
            return None
        age = self.monotonic() - self._last_accept_time
        if age <= self.settings['target_timeout']:
            return None
        self.lost = True
        self.counters.lost_events += 1
        self.restart_filters()
        if self.settings['lost_target_behavior'] == 'zero':
            self.counters.published += 1
            return age, 0.0
        return age, None

    # -- internals
    def _no_output(self, reason, jumped, decision=None):
        self.counters.no_output[reason] += 1
        value = None
        if (self.lost and self.settings['lost_target_behavior'] == 'zero'
                and reason not in NOT_A_FRAME_NOW):
            value = 0.0
            self.counters.published += 1
        return _result((value, reason, jumped, decision))

    def _model_box(self):
        if self._box_for is not self.model:
            self._box_for = self.model
            self._box_cache = [tuple(map(float, row)) for row in self.model.training_box()]
        return self._box_cache

    def _shape(self, theta, stamp):
        """Clamp, then optional EMA and rate limit (all in model degrees)."""
        s = self.settings
        limit = s['max_abs_yaw_deg']
        if limit > 0:
            theta = max(-limit, min(limit, theta))
        if s['smoothing'] == 'ema' and self._smoothed is not None:
            theta = s['ema_alpha'] * theta + (1.0 - s['ema_alpha']) * self._smoothed
        rate = s['max_yaw_rate_deg_s']
        if stamp <= 0.0:
            stamp = self.now_ns() * 1e-9
        if rate > 0 and self._smoothed is not None and self._last_output_stamp is not None:
            step = rate * max(0.0, stamp - self._last_output_stamp)
            theta = max(self._smoothed - step, min(self._smoothed + step, theta))
        self._smoothed = theta
        self._last_output_stamp = stamp
        return theta

    # -- reporting
    def status(self, detection_publishers):
        """Return (level 'ok' | 'warn', summary, {key: text}): the node's diagnostics."""
        c = self.counters
        now = self.monotonic()
        rate = c.period_in / max(1e-9, now - c.period_start)
        c.period_in, c.period_start = 0, now
        lat = sorted(c.latency)
        size = self.image_size()
        level, summary = 'ok', 'tracking target'
        if size is None:
            level, summary = 'warn', 'waiting for the image size'
        elif self._camera_mode and self.camera is None:
            level, summary = 'warn', (self.camera_problem or 'waiting for a calibrated '
                                      'CameraInfo (K) for the camera model')
        elif self.lost:
            level, summary = 'warn', 'target lost'
        if self.mismatch:
            level, summary = 'warn', self.mismatch
        if self.last_reload_error:
            level, summary = 'warn', 'model reload failed (old model in service)'
        s = self.settings
        pitch, pitch_source = self.pitch_in_force()
        values = {
            'model_kind': self.model.kind,
            'feature_set': 'camera' if self._camera_mode else 'paper',
            'model_cameras': '; '.join(m.describe() for m in model_cameras(self.model)) or 'none',
            'camera': (self.camera.describe() if self.camera is not None else
                       describe_size(self.info_size) + ' (no calibrated K)'),
            'camera_pitch_deg': f'{pitch:g} ({pitch_source})',
            'camera_mismatch': str(c.camera_mismatch),
            'model_path': str(self.model.path),
            'model_provenance': json.dumps(self.model.provenance, separators=(',', ':'),
                                           sort_keys=True, default=str),
            'output_convention': convention_text(s['output_units'], s['output_sign']),
            'detection_type': s['detection_type'],
            'image_size': '%dx%d' % size if size else 'unknown',
            'input_rate_hz': f'{rate:.2f}',
            'messages_in': str(c.messages_in),
            'accepted': str(c.accepted),
            'published': str(c.published),
            'out_of_training_range': str(c.out_of_range),
            'out_of_training_range_fraction':
                f'{c.out_of_range / c.accepted:.4f}' if c.accepted else '0',
            # What is normal: the training set's own share outside the same box.
            'out_of_training_range_fraction_train': _fraction_text(
                self.model.train_out_of_range_fraction_),
            'latency_p50_us': f'{_percentile(lat, 0.5) * 1e6:.1f}',
            'latency_p99_us': f'{_percentile(lat, 0.99) * 1e6:.1f}',
            'latency_max_us': f'{(lat[-1] if lat else float("nan")) * 1e6:.1f}',
            'target_lost': str(self.lost).lower(),
            'target_lost_events': str(c.lost_events),
            'last_reload_error': self.last_reload_error,
            'camera_info_in': str(c.camera_info_in),
            'camera_info_rejected': str(c.camera_info_rejected),
            'image_size_changes': str(c.image_size_changes),
            'stamp_jumps': str(c.stamp_jumps),
            'clock_jumps': str(c.clock_jumps),
            'detection_publishers': str(detection_publishers),
        }
        for reason, n in sorted(c.rejected.items()):
            values[f'rejected_box.{reason}'] = str(n)
        for reason, n in sorted(c.no_output.items()):
            values[f'no_output.{reason}'] = str(n)
        return level, summary, values
