"""`yaw_node`: bounding boxes in, yaw correction out, with the offline core.

Per detection message: candidates -> box guards -> target selection
(core.selection) -> features (core.features) -> model.predict_one (core) ->
clamp / optional smoothing -> output convention -> `yaw_correction`.

Output convention (docs/conventions.md): by default REP-103, radians,
positive = turn LEFT, i.e. -radians(theta) where theta is the model's degrees
positive-right. Parameters `output_units` (rad|deg) and `output_sign`
(positive_left|positive_right) select the model space instead.

Endpoints and QoS (relative names, so namespaces and remapping work):
  sub detections          vision_msgs/msg/Detection2DArray  sensor data (best effort, depth 5)
  sub detections/roi      sensor_msgs/msg/RegionOfInterest  sensor data (used if detection_type=roi)
  sub camera/camera_info  sensor_msgs/msg/CameraInfo        sensor data
  pub yaw_correction      std_msgs/msg/Float64              reliable, volatile, depth 10
  pub /diagnostics        diagnostic_msgs/msg/DiagnosticArray reliable, depth 10, 1 Hz
  srv ~/reload_model      std_srvs/srv/Trigger
`input_qos: reliable` makes the three inputs reliable, depth 1000 (benches, replay).

Defined behaviour under faults (tested in test/test_node_faults.py, README "Reliability"):
- detection stamps: 0 = unset (no ordering). A stamp older than the newest one seen by at
  most `clock_jump_threshold` is an out-of-order frame: dropped (no_output.out_of_order).
  A larger step back is the source's clock jumping: counted (stamp_jumps), accepted, and
  smoothing / rate limit / nearest_previous restart from it. `max_detection_age` > 0 drops
  frames older than that against the node clock (no_output.too_old).
- the node clock (ROS time, sim time included) jumping is counted (clock_jumps); the target
  timeout and the timers run on the steady clock, so no clock jump fakes or hides a loss.
- CameraInfo: a new size applies from the next frame (image_size_changes); a zero size is
  ignored and counted (camera_info_rejected), the last good size stays.
- detection publishers leaving and coming back are logged (detection_publishers); with no
  input the target is lost after `target_timeout`, and tracking resumes on the next frame.
- a model reload that fails keeps the model in service and says so (log, service reply,
  diagnostics last_reload_error); a valid file of the other kind switches cleanly.
"""

import collections
import math
import sys
import time
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, RegionOfInterest
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

import fuzzy_yaw_ros
from ..core import load_model
from ..core.features import box_features_one
from ..core.selection import POLICIES, select_target
from ..errors import FuzzyYawError, InputError

PACKAGE = 'fuzzy_yaw_ros'
DEFAULT_MODEL = 'sugeno.json'
DETECTION_TYPES = ('detection2d_array', 'roi')
LOST_BEHAVIORS = ('silent', 'zero')
SMOOTHING = ('none', 'ema')
UNITS = ('rad', 'deg')
SIGNS = ('positive_left', 'positive_right')
INPUT_QOS = ('sensor_data', 'reliable')
RELIABLE_INPUT_DEPTH = 1000  # absorbs a stall of ~1 s at 1 kHz without dropping
LATENCY_WINDOW = 1000

# Boxes rejected by the guards are counted per box under core.features' reason codes.
# Why a frame gave no output besides core.selection's reasons (counted per frame).
NO_IMAGE_SIZE = 'no_image_size'
ALL_BOXES_INVALID = 'all_boxes_invalid'
NON_FINITE_OUTPUT = 'non_finite_output'
OUT_OF_ORDER = 'out_of_order'
TOO_OLD = 'too_old'
STAMP_JUMP = 'stamp_jump'  # not a drop: StampOrder's word for "accept, filters restart"
# Frames that say nothing about the target now: no 0.0 for them in lost_target_behavior=zero.
NOT_A_FRAME_NOW = (NO_IMAGE_SIZE, OUT_OF_ORDER, TOO_OLD)
CLOCK_JUMP_S = 1.0  # node clock jumps at least this big (either way) are counted
LOG_THROTTLE_S = 5.0  # repeated per-frame warnings: at most one per this many seconds


class StartupError(FuzzyYawError):
    """The node cannot start (model file, parameters, missing message package)."""


# ----------------------------------------------------------------- pure helpers

def param_dirs():
    """Where the shipped params/ can be, in lookup order.

    1. the ament index share dir (colcon install, or pip non-editable whose
       data_files put it in <prefix>/share/fuzzy_yaw_ros), 2. sys.prefix/share
       (pip without AMENT_PREFIX_PATH), 3. the source checkout (pip -e).
    """
    dirs = []
    try:
        from ament_index_python.packages import get_package_share_directory
        dirs.append(Path(get_package_share_directory(PACKAGE)) / 'params')
    except (ImportError, LookupError, ValueError):
        pass
    dirs.append(Path(sys.prefix) / 'share' / PACKAGE / 'params')
    dirs.append(Path(fuzzy_yaw_ros.__file__).resolve().parents[1] / 'params')
    return dirs


def default_model_path(name=DEFAULT_MODEL):
    """The first existing params/<name>; the first candidate if none exists (for the error)."""
    dirs = param_dirs()
    for d in dirs:
        if (d / name).is_file():
            return d / name
    return dirs[0] / name


def candidates_from_detections(msg):
    """[(class_id, score, (x1, y1, x2, y2))] from a vision_msgs 4.x Detection2DArray.

    One candidate per hypothesis, as the recording reader makes them
    (data.bag_reader), so node and trainer choose the same target; a detection
    without results is one candidate of class '' and score 0.
    """
    out = []
    for det in msg.detections:
        b = det.bbox
        cx, cy = b.center.position.x, b.center.position.y
        hw, hh = b.size_x / 2.0, b.size_y / 2.0
        box = (cx - hw, cy - hh, cx + hw, cy + hh)
        if det.results:
            out.extend((r.hypothesis.class_id, float(r.hypothesis.score), box)
                       for r in det.results)
        else:
            out.append(('', 0.0, box))
    return out


def candidates_from_roi(msg, class_id):
    """One candidate from a RegionOfInterest: it carries no class, so it is the target's."""
    x1, y1 = float(msg.x_offset), float(msg.y_offset)
    return [(class_id, 1.0, (x1, y1, x1 + msg.width, y1 + msg.height))]


def decide_target(candidates, width, height, class_id, min_score, policy,
                  previous_center=None):
    """The node's per-frame decision, also used by replay for the expected outputs.

    Returns (features or None, frame_reason or None, box_rejections, box):
    features = (c_x, c_y, area, aspect_ratio) of the chosen box; box_rejections
    lists the guard reason of every rejected candidate.
    """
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
        return None, ALL_BOXES_INVALID, rejected, None
    index, reason = select_target(valid, class_id, min_score, policy, previous_center)
    if index is None:
        return None, reason, rejected, None
    return feats[index], None, rejected, valid[index][2]


class StampOrder:
    """The detection-stamp rule of the module doc, alone so replay predicts the node."""

    def __init__(self):
        self.newest_ns = None

    def check(self, stamp_ns, jump_threshold_s):
        """None (in order or unset), OUT_OF_ORDER (drop) or STAMP_JUMP (accept, restart)."""
        if stamp_ns == 0:
            return None
        newest = self.newest_ns
        if newest is not None and stamp_ns < newest \
                and (newest - stamp_ns) * 1e-9 <= jump_threshold_s:
            return OUT_OF_ORDER
        self.newest_ns = stamp_ns
        return STAMP_JUMP if newest is not None and stamp_ns < newest else None


def to_output(theta_deg, units='rad', sign='positive_left'):
    """Model degrees positive-right -> the configured output convention."""
    value = -theta_deg if sign == 'positive_left' else theta_deg
    return math.radians(value) if units == 'rad' else value


def from_output(value, units='rad', sign='positive_left'):
    """Inverse of to_output: back to model degrees positive-right."""
    deg = math.degrees(value) if units == 'rad' else value
    return -deg if sign == 'positive_left' else deg


def _percentile(sorted_values, q):
    if not sorted_values:
        return float('nan')
    k = min(len(sorted_values) - 1, max(0, int(math.ceil(q * len(sorted_values))) - 1))
    return sorted_values[k]


# ----------------------------------------------------------------- the node

def _descriptor(description, read_only=False, float_range=None, int_range=None, choices=None):
    if choices:
        description += ' (one of: ' + ', '.join(choices) + ')'
    d = ParameterDescriptor(description=description, read_only=read_only)
    if float_range:
        d.floating_point_range = [FloatingPointRange(from_value=float(float_range[0]),
                                                     to_value=float(float_range[1]), step=0.0)]
    if int_range:
        d.integer_range = [IntegerRange(from_value=int_range[0], to_value=int_range[1], step=1)]
    return d


# name: (default, descriptor kwargs). Topic/type/QoS settings are read-only:
# the endpoints are created once.
PARAMETERS = {
    'model_path': ('', dict(description='model JSON file; empty = the shipped '
                            'params/sugeno.json. Changing it reloads (the old model stays '
                            'if the new one fails)')),
    'detection_type': ('detection2d_array', dict(
        description='input message type', read_only=True, choices=DETECTION_TYPES)),
    'detections_topic': ('detections', dict(
        description='Detection2DArray topic (relative)', read_only=True)),
    'roi_topic': ('detections/roi', dict(
        description='RegionOfInterest topic (relative)', read_only=True)),
    'camera_info_topic': ('camera/camera_info', dict(
        description='CameraInfo topic for the image size (relative)', read_only=True)),
    'yaw_topic': ('yaw_correction', dict(description='output topic (relative)',
                                         read_only=True)),
    'input_qos': ('sensor_data', dict(
        description='QoS of the inputs: sensor_data (best effort, depth 5) or reliable '
        f'(depth {RELIABLE_INPUT_DEPTH}, for benches and replay)', read_only=True,
        choices=INPUT_QOS)),
    'image_width': (0, dict(description='image width in px; 0 = from CameraInfo',
                            int_range=(0, 100000))),
    'image_height': (0, dict(description='image height in px; 0 = from CameraInfo',
                             int_range=(0, 100000))),
    'target_class_id': ('ugv', dict(description="target class id; '' accepts any class")),
    'min_score': (0.0, dict(description='minimum detection score', float_range=(0.0, 1.0))),
    'selection': ('highest_score', dict(description='which detection is the target',
                                        choices=POLICIES)),
    'target_timeout': (0.5, dict(description='seconds without an accepted detection '
                                 'before the target counts as lost',
                                 float_range=(0.01, 60.0))),
    'lost_target_behavior': ('silent', dict(
        description='on target loss: silent (publish nothing) or zero (publish 0.0 once at '
        'the loss and for each frame without a target while lost)', choices=LOST_BEHAVIORS)),
    'max_abs_yaw_deg': (90.0, dict(description='clamp |yaw| to this many degrees (model '
                                   'space); 0 disables', float_range=(0.0, 180.0))),
    'smoothing': ('none', dict(description='output smoothing', choices=SMOOTHING)),
    'ema_alpha': (0.5, dict(description='EMA weight of the new value (smoothing=ema)',
                            float_range=(0.01, 1.0))),
    'max_yaw_rate_deg_s': (0.0, dict(description='limit the output change rate (deg/s, '
                                     'detection stamps); 0 disables',
                                     float_range=(0.0, 10000.0))),
    'output_units': ('rad', dict(description='units of yaw_correction', choices=UNITS)),
    'output_sign': ('positive_left', dict(
        description='sign of yaw_correction: positive_left (REP-103, CCW) or positive_right '
        '(the model space)', choices=SIGNS)),
    'clock_jump_threshold': (1.0, dict(
        description='seconds: a detection stamp older than the newest one by more than this '
        'is a clock jump of the source (accepted, filters restart); by less, an out-of-order '
        'frame (dropped)', float_range=(0.001, 86400.0))),
    'max_detection_age': (0.0, dict(
        description='seconds: drop detections whose stamp is older than this against the '
        'node clock (use_sim_time applies); 0 disables', float_range=(0.0, 3600.0))),
}
CHOICES = {'detection_type': DETECTION_TYPES, 'input_qos': INPUT_QOS, 'selection': POLICIES,
           'lost_target_behavior': LOST_BEHAVIORS, 'smoothing': SMOOTHING,
           'output_units': UNITS, 'output_sign': SIGNS}


class YawNode(Node):
    """The live node. Construct with rclpy kwargs (context, parameter_overrides, ...)."""

    def __init__(self, node_name='yaw_node', **kwargs):
        super().__init__(node_name, **kwargs)
        try:
            self._setup()
        except BaseException:
            self.destroy_node()
            raise

    def _setup(self):
        try:
            for name, (default, desc) in PARAMETERS.items():
                self.declare_parameter(name, default, _descriptor(**desc))
        except Exception as exc:  # bad override type or range: rclpy's own exception types
            raise StartupError(f'parameter: {exc}') from None
        self._p = {name: self.get_parameter(name).value for name in PARAMETERS}
        for name, value in self._p.items():
            problem = self._check(name, value)
            if problem:
                raise StartupError(f"parameter '{name}': {problem}")
        self._model = self._load(self._p['model_path'])
        self._reset_counters()
        self._width_info = self._height_info = 0
        self._size_warned = False
        self._last_reload_error = ''
        self._previous_center = None
        self._smoothed = None
        self._last_output_stamp = None
        self._last_accept_time = None   # steady clock, seconds
        self._stamp_order = StampOrder()
        self._lost = True

        qos = qos_profile_sensor_data
        if self._p['input_qos'] == 'reliable':
            qos = QoSProfile(depth=RELIABLE_INPUT_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        events = SubscriptionEventCallbacks(matched=self._on_publishers_changed)
        if self._p['detection_type'] == 'roi':
            self._sub = self.create_subscription(RegionOfInterest, self._p['roi_topic'],
                                                 self._on_roi, qos, event_callbacks=events)
        else:
            try:
                from vision_msgs.msg import Detection2DArray
            except ImportError as exc:
                raise StartupError(f'detection_type detection2d_array needs the vision_msgs '
                                   f'package ({exc}); install it or set detection_type:=roi'
                                   ) from None
            self._sub = self.create_subscription(Detection2DArray, self._p['detections_topic'],
                                                 self._on_detections, qos,
                                                 event_callbacks=events)
        self._info_sub = self.create_subscription(CameraInfo, self._p['camera_info_topic'],
                                                  self._on_camera_info, qos)
        self._pub = self.create_publisher(Float64, self._p['yaw_topic'], 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._srv = self.create_service(Trigger, '~/reload_model', self._on_reload)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._diag_timer = self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self._lost_timer = self.create_timer(0.05, self._check_lost, clock=steady)
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=Duration(seconds=CLOCK_JUMP_S),
                          min_backward=Duration(seconds=-CLOCK_JUMP_S)),
            post_callback=self._on_clock_jump)
        self.get_logger().info(
            f'{self._model.kind} model {self._model.path}; publishing '
            f'{self.resolve_topic_name(self._p["yaw_topic"])} in {self._convention()}')

    # -- parameters and model
    def _convention(self):
        units = 'radians' if self._p['output_units'] == 'rad' else 'degrees'
        side = ('positive = turn left (REP-103)' if self._p['output_sign'] == 'positive_left'
                else 'positive = target right (model space)')
        return f'{units}, {side}'

    @staticmethod
    def _check(name, value):
        if name in CHOICES and value not in CHOICES[name]:
            return f'{value!r} is not one of {", ".join(CHOICES[name])}'
        return None

    def _load(self, path):
        resolved = Path(path) if path else default_model_path()
        try:
            model = load_model(resolved)
        except FuzzyYawError as exc:
            raise StartupError(str(exc)) from None
        return model

    def _on_set_parameters(self, params):
        new = dict(self._p)
        for p in params:
            if p.name not in PARAMETERS:
                continue
            problem = self._check(p.name, p.value)
            if problem:
                return SetParametersResult(successful=False, reason=f'{p.name}: {problem}')
            new[p.name] = p.value
        model = self._model
        if new['model_path'] != self._p['model_path']:
            try:
                model = self._load(new['model_path'])
            except StartupError as exc:
                self._reload_failed(str(exc))
                return SetParametersResult(successful=False, reason=str(exc))
        if model is not self._model:
            self._use_model(model)
        if new['smoothing'] != self._p['smoothing']:
            self._smoothed = None
        self._p = new
        return SetParametersResult(successful=True)

    def _use_model(self, model):
        self._model = model
        self._last_reload_error = ''
        self._smoothed = None
        self.get_logger().info(f'loaded {model.kind} model {model.path}')

    def _reload_failed(self, reason):
        self._last_reload_error = reason
        self.get_logger().error(f'model reload failed, keeping {self._model.path}: {reason}')

    def _on_reload(self, request, response):
        try:
            model = self._load(self._p['model_path'])
        except StartupError as exc:
            self._reload_failed(str(exc))
            response.success = False
            response.message = f'reload failed, keeping {self._model.path}: {exc}'
            return response
        self._use_model(model)
        response.success = True
        response.message = f'loaded {model.kind} model {model.path}'
        return response

    # -- inputs
    def _on_camera_info(self, msg):
        self._n_info += 1
        width, height = int(msg.width), int(msg.height)
        if width <= 0 or height <= 0:
            self._n_info_rejected += 1
            return
        old = (self._width_info, self._height_info)
        if old == (width, height):
            return
        if old[0] > 0:
            self._n_size_changes += 1
            self.get_logger().info(f'image size changed {old[0]}x{old[1]} -> {width}x{height}; '
                                   f'it applies from the next detection')
        self._width_info, self._height_info = width, height

    def _on_publishers_changed(self, status):
        if status.current_count_change < 0 and status.current_count == 0:
            self.get_logger().warning('no detection publisher left; the target will count '
                                      f'as lost after {self._p["target_timeout"]} s')
        elif status.current_count_change > 0:
            self.get_logger().info(f'detection publishers: {status.current_count}')

    def _on_clock_jump(self, jump):
        self._n_clock_jumps += 1
        self.get_logger().warning(f'node clock jumped by {jump.delta.nanoseconds * 1e-9:+.3f} s'
                                  ' (target timeout unaffected: it uses the steady clock)')

    def _image_size(self):
        w, h = self._p['image_width'], self._p['image_height']
        if w > 0 and h > 0:
            return w, h
        if self._width_info > 0 and self._height_info > 0:
            return self._width_info, self._height_info
        return None

    def _on_detections(self, msg):
        t0 = time.perf_counter()
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self._process(candidates_from_detections(msg), stamp_ns, t0)

    def _on_roi(self, msg):
        t0 = time.perf_counter()
        self._process(candidates_from_roi(msg, self._p['target_class_id']), 0, t0)

    def _stale(self, stamp_ns):
        """OUT_OF_ORDER / TOO_OLD for a frame to drop, else None (see the module doc)."""
        order = self._stamp_order.check(stamp_ns, self._p['clock_jump_threshold'])
        if order == OUT_OF_ORDER:
            return OUT_OF_ORDER
        if order == STAMP_JUMP:
            self._n_stamp_jumps += 1
            self._restart_filters()
            self.get_logger().warning('detection stamps jumped back more than '
                                      f'{self._p["clock_jump_threshold"]} s: taken as a clock '
                                      'jump of the source; filters restart',
                                      throttle_duration_sec=LOG_THROTTLE_S)
        max_age = self._p['max_detection_age']
        if stamp_ns and max_age > 0 and \
                (self.get_clock().now().nanoseconds - stamp_ns) * 1e-9 > max_age:
            return TOO_OLD
        return None

    def _restart_filters(self):
        self._previous_center = None
        self._smoothed = None
        self._last_output_stamp = None

    def _process(self, candidates, stamp_ns, t0):
        self._n_in += 1
        self._period_in += 1
        stale = self._stale(stamp_ns)
        if stale:
            self._no_output(stale)
            return
        stamp = stamp_ns * 1e-9
        size = self._image_size()
        if size is None:
            self._no_output(NO_IMAGE_SIZE)
            if not self._size_warned:
                self._size_warned = True
                self.get_logger().warning(
                    f'no image size yet: waiting for {self.resolve_topic_name(self._p["camera_info_topic"])} '
                    f'or parameters image_width/image_height; publishing nothing until then')
            return
        p = self._p
        feats, reason, rejected, box = decide_target(
            candidates, size[0], size[1], p['target_class_id'], p['min_score'],
            p['selection'], self._previous_center)
        for r in rejected:
            self._rejected[r] += 1
        if feats is None:
            self._no_output(reason)
            return
        c_x, _, area, ar = (float(v) for v in feats)
        theta = self._model.predict_one(c_x, area, ar)
        if not math.isfinite(theta):
            self._no_output(NON_FINITE_OUTPUT)
            return
        box_lo_hi = self._model_box
        if not all(lo <= v <= hi for v, (lo, hi) in zip((c_x, area, ar), box_lo_hi)):
            self._n_out_of_range += 1
        theta = self._shape(theta, stamp)
        self._previous_center = ((box[0] + box[2]) / 2.0, (box[1] + box[3]) / 2.0)
        self._last_accept_time = time.monotonic()
        self._lost = False
        self._n_accepted += 1
        self._publish(to_output(theta, p['output_units'], p['output_sign']))
        self._latency.append(time.perf_counter() - t0)

    def _publish(self, value):
        self._n_published += 1
        self._pub.publish(Float64(data=value))

    @property
    def _model_box(self):
        if getattr(self, '_box_for', None) is not self._model:
            self._box_for = self._model
            self._box_cache = [tuple(map(float, row)) for row in self._model.training_box()]
        return self._box_cache

    def _shape(self, theta, stamp):
        """Clamp, then optional EMA and rate limit (all in model degrees)."""
        p = self._p
        limit = p['max_abs_yaw_deg']
        if limit > 0:
            theta = max(-limit, min(limit, theta))
        if p['smoothing'] == 'ema' and self._smoothed is not None:
            theta = p['ema_alpha'] * theta + (1.0 - p['ema_alpha']) * self._smoothed
        rate = p['max_yaw_rate_deg_s']
        if stamp <= 0.0:
            stamp = self.get_clock().now().nanoseconds * 1e-9
        if rate > 0 and self._smoothed is not None and self._last_output_stamp is not None:
            step = rate * max(0.0, stamp - self._last_output_stamp)
            theta = max(self._smoothed - step, min(self._smoothed + step, theta))
        self._smoothed = theta
        self._last_output_stamp = stamp
        return theta

    def _no_output(self, reason):
        self._frames_without_target[reason] += 1
        if (self._lost and self._p['lost_target_behavior'] == 'zero'
                and reason not in NOT_A_FRAME_NOW):
            self._publish(0.0)

    def _check_lost(self):
        if self._lost or self._last_accept_time is None:
            return
        age = time.monotonic() - self._last_accept_time
        if age > self._p['target_timeout']:
            self._lost = True
            self._n_lost += 1
            self._restart_filters()
            self.get_logger().info(f'target lost (no accepted detection for {age:.2f} s)')
            if self._p['lost_target_behavior'] == 'zero':
                self._publish(0.0)

    # -- diagnostics
    def _reset_counters(self):
        self._n_in = 0
        self._period_in = 0
        self._period_start = time.monotonic()
        self._n_accepted = 0
        self._n_published = 0
        self._n_out_of_range = 0
        self._n_lost = 0
        self._n_info = 0
        self._n_info_rejected = 0
        self._n_size_changes = 0
        self._n_stamp_jumps = 0
        self._n_clock_jumps = 0
        self._rejected = collections.Counter()
        self._frames_without_target = collections.Counter()
        self._latency = collections.deque(maxlen=LATENCY_WINDOW)

    def diagnostics_status(self):
        """The node's DiagnosticStatus (also what tests inspect)."""
        now = time.monotonic()
        rate = self._period_in / max(1e-9, now - self._period_start)
        self._period_in, self._period_start = 0, now
        lat = sorted(self._latency)
        level, summary = DiagnosticStatus.OK, 'tracking target'
        if self._image_size() is None:
            level, summary = DiagnosticStatus.WARN, 'waiting for the image size'
        elif self._lost:
            level, summary = DiagnosticStatus.WARN, 'target lost'
        if self._last_reload_error:
            level, summary = DiagnosticStatus.WARN, 'model reload failed (old model in service)'
        values = {
            'model_kind': self._model.kind,
            'model_path': str(self._model.path),
            'model_provenance': str(self._model.provenance),
            'output_convention': self._convention(),
            'detection_type': self._p['detection_type'],
            'image_size': '%dx%d' % self._image_size() if self._image_size() else 'unknown',
            'input_rate_hz': f'{rate:.2f}',
            'messages_in': str(self._n_in),
            'accepted': str(self._n_accepted),
            'published': str(self._n_published),
            'out_of_training_range': str(self._n_out_of_range),
            'out_of_training_range_fraction':
                f'{self._n_out_of_range / self._n_accepted:.4f}' if self._n_accepted else '0',
            'latency_p50_us': f'{_percentile(lat, 0.5) * 1e6:.1f}',
            'latency_p99_us': f'{_percentile(lat, 0.99) * 1e6:.1f}',
            'latency_max_us': f'{(lat[-1] if lat else float("nan")) * 1e6:.1f}',
            'target_lost': str(self._lost).lower(),
            'target_lost_events': str(self._n_lost),
            'last_reload_error': self._last_reload_error,
            'camera_info_in': str(self._n_info),
            'camera_info_rejected': str(self._n_info_rejected),
            'image_size_changes': str(self._n_size_changes),
            'stamp_jumps': str(self._n_stamp_jumps),
            'clock_jumps': str(self._n_clock_jumps),
            'detection_publishers': str(self._sub.get_publisher_count()),
        }
        for reason, n in sorted(self._rejected.items()):
            values[f'rejected_box.{reason}'] = str(n)
        for reason, n in sorted(self._frames_without_target.items()):
            values[f'no_output.{reason}'] = str(n)
        return DiagnosticStatus(level=level, name=f'{self.get_name()}: fuzzy yaw',
                                message=summary, hardware_id=self.get_fully_qualified_name(),
                                values=[KeyValue(key=k, value=v) for k, v in values.items()])

    def _publish_diagnostics(self):
        msg = DiagnosticArray(status=[self.diagnostics_status()])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(msg)


def main(args=None):
    rclpy.init(args=args)
    node = None
    try:
        node = YawNode()
        rclpy.spin(node)
    except StartupError as exc:
        print(f'yaw_node: error: {exc}', file=sys.stderr)
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
