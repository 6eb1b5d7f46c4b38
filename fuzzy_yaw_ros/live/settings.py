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

"""The node's parameters (SETTINGS: the one table) and where the shipped params/ are found."""

from pathlib import Path
import sys
from typing import Any, NamedTuple, Optional, Tuple

from ..core.camera import MAX_PITCH_DEG
from ..core.selection import POLICIES
from ..detection_types import DETECTION_MSGTYPES, REGISTRY

PACKAGE = 'fuzzy_yaw_ros'
# The node's default: the camera-feature Sugeno model (needs a calibrated CameraInfo, works
# on any calibrated camera); the paper-exact image-normalised model is one parameter away.
DEFAULT_MODEL = 'sugeno_camera.json'
PAPER_MODEL = 'sugeno.json'
RELIABLE_INPUT_DEPTH = 1000  # absorbs a stall of ~1 s at 1 kHz without dropping
# camera_mount: where the camera features' mounting pitch comes from (live/mount.py)
MOUNT_CHOICES = ('auto', 'parameter', 'model')
ATTITUDE_SOURCES = ('none', 'imu', 'odom')  # attitude_source (live/mount.py)
# camera_mount parameter's lever arm (live.mount.parameter_offset): x, y, z.
MOUNT_OFFSET_SETTINGS = ('camera_offset_x_m', 'camera_offset_y_m', 'camera_offset_z_m')


class Setting(NamedTuple):
    """One node parameter: its default and what `ros2 param describe` shows."""

    default: object
    description: str
    startup_only: bool = False  # endpoints are made once: a set to another value is refused
    choices: Tuple[str, ...] = ()
    float_range: Optional[Tuple[float, float]] = None
    int_range: Optional[Tuple[int, int]] = None


DETECTION_TYPES = tuple(DETECTION_MSGTYPES)  # the detection_type choices (detection_types.py)
_TYPE_TEXTS = [t.description for t in REGISTRY.values()]
LOST_BEHAVIORS = ('silent', 'zero')
# How the predicting tracker takes a frame's boxes (live.prediction).
ASSOCIATIONS = ('restart', 'gated')
EXIT_BEHAVIORS = ('clamp', 'hold')
SMOOTHING = ('none', 'ema')
UNITS = ('rad', 'deg')
SIGNS = ('positive_left', 'positive_right')
INPUT_QOS = ('sensor_data', 'reliable')
EXECUTOR_CHOICES = ('drain', 'single')  # ros/executors.py, the default first
TIMEOUT_CLOCKS = ('steady', 'node')      # target_timeout_clock, the default first

# Topic names are not settings: remap them (`-r detections:=/camera/boxes`). The type, QoS
# and stamped-output settings shape the endpoints, which are made once: they are set at
# startup and read-only after (`ros2 param describe` says so; a params file sets them).
SETTINGS = {
    'model_path': Setting('', 'model JSON file; empty = the shipped params/sugeno_camera.json '
                          '(needs a calibrated camera_info; the paper-exact params/sugeno.json '
                          'needs only the image size). '
                          'Changing it reloads (the old model stays if the new one fails)'),
    'detection_type': Setting('detection2d_array', 'input message type: '
                              f'{", ".join(_TYPE_TEXTS[:-1])} or {_TYPE_TEXTS[-1]}',
                              startup_only=True, choices=DETECTION_TYPES),
    'input_qos': Setting('sensor_data', 'QoS of the inputs: sensor_data (best effort, depth 5) '
                         f'or reliable (depth {RELIABLE_INPUT_DEPTH}, for benches and replay)',
                         startup_only=True, choices=INPUT_QOS),
    'publish_stamped': Setting(True, 'also publish yaw_correction_stamped '
                               '(geometry_msgs/QuaternionStamped: the yaw as a rotation about z '
                               "of stamped_frame_id, REP-103, with the detection's capture "
                               'stamp)', startup_only=True),
    'stamped_frame_id': Setting('base_link', 'frame_id of yaw_correction_stamped: the frame '
                                'whose z is up and whose x is the direction the camera looks '
                                '(levelled), so that a tf2 transform of the quaternion gives '
                                'the heading to turn to'),
    'camera_mount': Setting('auto', "where a camera-feature model's mounting pitch comes "
                            "from: auto = the /tf_static mount of CameraInfo's frame_id "
                            "when published, else the model file's training pitch (warned "
                            "once); parameter = camera_pitch_deg; model = the model file's "
                            'training pitch', choices=MOUNT_CHOICES),
    'camera_pitch_deg': Setting(0.0, 'camera mounting down-tilt in degrees, positive = '
                                'looking down, used with camera_mount parameter',
                                float_range=(-MAX_PITCH_DEG, MAX_PITCH_DEG)),
    'camera_roll_deg': Setting(0.0, 'camera mounting roll about its optical axis in degrees '
                               '(the Z-Y-X roll of its x-forward frame on the body), used with '
                               'camera_mount parameter', float_range=(-180.0, 180.0)),
    'camera_yaw_deg': Setting(0.0, 'camera mounting yaw on the body in degrees, CCW positive '
                              "(the outputs stay relative to the camera's heading; with an "
                              'attitude source the tilt is levelled in that frame), used with '
                              'camera_mount parameter', float_range=(-180.0, 180.0)),
    **{f'camera_offset_{axis}_m': Setting(
        0.0, f"the camera's optical origin on the body, {text} (metres, FLU), used with "
        "camera_mount parameter: with attitude_source odom's height the bearing is then the "
        "body origin's, as with the /tf_static mount's offset (all three 0: none)",
        float_range=(-100.0, 100.0))
       for axis, text in (('x', 'forward'), ('y', 'left'), ('z', 'up'))},
    'attitude_source': Setting('none', "the airframe's roll and pitch for camera-feature models: "
                               'none (level), imu (sensor_msgs/Imu orientation) or odom '
                               '(nav_msgs/Odometry pose orientation, and its position.z as the '
                               "height above the floor: with the /tf_static mount's offset the "
                               "bearing is then the body origin's)", startup_only=True,
                               choices=ATTITUDE_SOURCES),
    'attitude_max_age': Setting(0.1, 'seconds: an attitude further than this from the '
                                "detection's stamp is not used (the frame is levelled with the "
                                'mount pitch only, counted attitude_stale); a frame newer than '
                                'the newest orientation (within this) waits for the next one, '
                                'at most this long, to interpolate at its stamp',
                                float_range=(0.001, 10.0)),
    'image_width': Setting(0, 'image width in px; 0 = from CameraInfo', int_range=(0, 100000)),
    'image_height': Setting(0, 'image height in px; 0 = from CameraInfo',
                            int_range=(0, 100000)),
    'target_class_id': Setting('ugv,car,truck', 'target class ids, comma-separated (a '
                               "detector's class_id, yolo's class_name); '' accepts any class. "
                               "The default takes this package's 'ugv' and a COCO detector's "
                               "'car' and 'truck'"),
    'min_score': Setting(0.0, 'minimum detection score', float_range=(0.0, 1.0)),
    'selection': Setting('highest_score', 'which detection is the target', choices=POLICIES),
    'target_timeout': Setting(0.5, 'seconds without an accepted detection before the target '
                              'counts as lost', float_range=(0.01, 60.0)),
    'target_timeout_clock': Setting(
        'steady', "the clock of target_timeout: steady (a jump of the node's clock neither fakes "
        "nor hides a loss) or node (the node's clock: with use_sim_time, a simulated or replayed "
        "flight's losses in its own time)", startup_only=True, choices=TIMEOUT_CLOCKS),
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
    # Prediction (live.prediction, docs/prediction.md): off = the capture-time bearing.
    'prediction': Setting(False, 'publish the bearing predicted for the publish time '
                          '(a tracker on the detections and the gyro of imu/odom) instead of '
                          'the one at capture; stamped outputs then carry the publish time and '
                          'yaw_correction_capture_stamp the capture stamp; also publishes '
                          'yaw_rate_command', startup_only=True),
    'prediction_lead_s': Setting(0.0, 'predict this many seconds beyond the publish time '
                                 "(the autopilot's own latency)", float_range=(0.0, 0.5)),
    'prediction_max_horizon_s': Setting(0.3, 'never extrapolate further than this many '
                                        'seconds past the capture stamp (counted)',
                                        float_range=(0.0, 2.0)),
    'prediction_accel_deg_s2': Setting(60.0, "tracker: the target bearing's acceleration "
                                       '(deg/s^2, process noise)', float_range=(0.1, 10000.0)),
    'prediction_rate_accel': Setting(3.0, "tracker: the bearing's acceleration per squared "
                                     'bearing rate (deg/s^2 per deg/s x rad/s; a target passing '
                                     'at constant velocity: 2 tan of its angle from the closest '
                                     'approach), added to prediction_accel_deg_s2 in quadrature; '
                                     '0 = a constant acceleration', float_range=(0.0, 100.0)),
    'prediction_publish_jerk_deg_s3': Setting(
        1500.0, 'tracker: the published bearing of a frame with a box (published within '
        '0.05 s of its capture) comes from a constant-acceleration filter fed the same boxes, '
        'with this white jerk (deg/s^3): it follows a fast turn the constant-velocity filter '
        "lags; gating, coasts and the rate (the command's feed-forward) stay that filter's; "
        '0 = its bearing too', float_range=(0.0, 100000.0)),
    'prediction_meas_deg': Setting(0.5, "tracker: one frame's bearing error (deg, 1 sigma)",
                                   float_range=(0.01, 45.0)),
    'prediction_meas_max_deg': Setting(
        3.0, 'tracker: the ceiling of the measurement error estimated from the innovations '
        '(deg, 1 sigma; prediction_meas_deg is its floor; equal to it or below: no estimate, '
        'prediction_meas_deg throughout)', float_range=(0.0, 45.0)),
    'prediction_association': Setting(
        'restart', "tracker: restart (the target choice's box, a frame beyond 6 sigmas "
        'restarts the tracker) or gated (the box nearest the track within '
        'prediction_gate_sigma; a new track needs prediction_confirm_frames frames; frames '
        'without a gated box coast on the prediction); gated also works with prediction off '
        '(capture-time outputs, the tracker choosing the box)', choices=ASSOCIATIONS,
        startup_only=True),
    'prediction_gate_sigma': Setting(4.0, 'gated: innovation sigmas a box may be off the '
                                     "track's prediction", float_range=(1.0, 100.0)),
    'prediction_confirm_frames': Setting(2, 'gated: consistent frames a new track needs '
                                         'before it is published', int_range=(1, 30)),
    'prediction_replace_frames': Setting(
        3, 'gated, prediction: consistent frames a new track needs to replace one that is '
        'still coasting (within prediction_coast_s of its last box; at least '
        'prediction_confirm_frames): two false positives in a row during an occlusion do '
        'not take over from the hidden target', int_range=(1, 30)),
    'prediction_coast_s': Setting(0.5, 'gated: publish the prediction for at most this many '
                                  'seconds after the last gated box (and never beyond '
                                  'target_timeout); 0 = no coasting', float_range=(0.0, 10.0)),
    'yaw_rate_gain': Setting(4.0, 'yaw_rate_command: 1/s per radian of predicted bearing',
                             float_range=(0.0, 100.0)),
    'yaw_rate_feedforward': Setting(1.0, "yaw_rate_command: weight of the target's bearing "
                                    'rate (1 = follow it fully)', float_range=(0.0, 2.0)),
    'max_yaw_rate_command_deg_s': Setting(90.0, 'yaw_rate_command clamp (deg/s)',
                                          float_range=(1.0, 10000.0)),
    'yaw_rate_lost_behavior': Setting('zero', 'yaw_rate_command on target loss: zero (one 0 '
                                      'command: stop turning) or silent (nothing: the '
                                      'autopilot holds the last)', choices=LOST_BEHAVIORS),
    'yaw_rate_exit_behavior': Setting(
        'clamp', 'gated, prediction: a target whose last box touched the image edge has left '
        'the image: clamp (coast, yaw_rate_command at max_yaw_rate_command_deg_s towards the '
        "side it left: the last box's command's sign) or hold (nothing published: the "
        "autopilot holds the last box's command)", choices=EXIT_BEHAVIORS),
    'yaw_rate_exit_min_deg_s': Setting(
        10.0, "yaw_rate_exit_behavior clamp: only when the last box's command was at least "
        'this fast (deg/s); a slower one says nothing of the side the target left by (a UGV '
        'passing under the UAV), and the exit coasts with the command law',
        float_range=(0.0, 10000.0)),
    'executor': Setting(
        'drain', 'how the node waits for its inputs: drain (one wait set, every ready message '
        'taken per wake-up: the lighter one) or single (rclpy SingleThreadedExecutor)',
        startup_only=True, choices=EXECUTOR_CHOICES),
}


def default_settings(**overrides: Any) -> dict[str, Any]:
    """Every setting at its default, with `overrides` applied (checked)."""
    settings = {name: s.default for name, s in SETTINGS.items()}
    for name, value in overrides.items():
        problem = check_setting(name, value)
        if problem:
            raise ValueError(f"setting '{name}': {problem}")
        settings[name] = value
    return settings


def check_setting(name: str, value: float | str) -> str | None:
    """Why `value` is not allowed for setting `name`, or None: its choices and range."""
    if name not in SETTINGS:
        return 'unknown setting'
    lo_hi = SETTINGS[name].float_range or SETTINGS[name].int_range
    if lo_hi and isinstance(value, (int, float)) and not lo_hi[0] <= value <= lo_hi[1]:
        return f'{value!r} is not within {lo_hi[0]:g} .. {lo_hi[1]:g}'   # NaN is not either
    choices = SETTINGS[name].choices
    if choices and value not in choices:
        return f'{value!r} is not one of {", ".join(choices)}'
    return None


def param_dirs() -> list[Path]:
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
    dirs.append(Path(__file__).resolve().parents[2] / 'params')
    return dirs


def default_model_path(name: str = DEFAULT_MODEL) -> Path:
    """Return the first existing params/<name>, else the first candidate (for the error)."""
    dirs = param_dirs()
    for d in dirs:
        if (d / name).is_file():
            return d / name
    return dirs[0] / name


# The node settings a flight may change (fly --node-param); topics and QoS do not apply.
FLIGHT_NODE_SETTINGS = ('target_class_id', 'min_score', 'selection', 'target_timeout',
                        'lost_target_behavior', 'max_abs_yaw_deg', 'smoothing', 'ema_alpha',
                        'max_yaw_rate_deg_s', 'output_units', 'output_sign',
                        'clock_jump_threshold', 'max_detection_age', 'camera_mount',
                        'camera_pitch_deg', 'camera_roll_deg', 'camera_yaw_deg',
                        *MOUNT_OFFSET_SETTINGS, 'attitude_max_age', 'prediction',
                        'prediction_lead_s',
                        'prediction_max_horizon_s', 'prediction_accel_deg_s2',
                        'prediction_rate_accel', 'prediction_publish_jerk_deg_s3',
                        'prediction_meas_deg', 'prediction_meas_max_deg',
                        'yaw_rate_feedforward',
                        'max_yaw_rate_command_deg_s', 'yaw_rate_lost_behavior',
                        'yaw_rate_exit_behavior', 'yaw_rate_exit_min_deg_s',
                        'prediction_association', 'prediction_gate_sigma',
                        'prediction_confirm_frames', 'prediction_replace_frames',
                        'prediction_coast_s')
