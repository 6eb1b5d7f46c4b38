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

Everything `yaw_node` decides, without rclpy, so node, replay and tests run the same code:
candidates -> stamps -> image size -> box guards, target -> predict_one -> clamp, EMA, rate
limit -> output convention, and the target-loss rule (on a steady clock), every step counted.
"""

import functools
import math
import time
from typing import Any, NamedTuple, Optional

from .candidates import ALL_BOXES_INVALID, decide_target, TargetDecision
from .diagnostics import Counters, pipeline_status, WIDE_INTERVAL_DEG
from .mount import (AttitudeState, MOUNT_DISAGREES_DEG, MountState, parameter_offset,
                    TF_STATIC_TOPIC)
from .output import to_output
from .prediction import at_border, PredictedOutput, Predictor
from .settings import default_settings, MOUNT_OFFSET_SETTINGS
from .stamps import OUT_OF_ORDER, STAMP_JUMP, StampOrder, TOO_OLD
from ..core.camera import camera_from_info
from ..core.camera_one import attitude_features_one, camera_features_one
from ..core.conventions import TO_RIGHT
from ..core.cuboid import cuboid_table
from ..core.features import valid_image_size
from ..core.training_range import outside_one
from ..core.uncertainty import std_from_half_width
from ..data.cameras import (is_camera_model, mismatch_text, model_cameras, own_camera,
                            size_mismatch_text, training_mount)
from ..errors import InputError

# Why a frame gave no output besides core.selection's and live.candidates' reasons
# (counted per frame); boxes rejected by the guards are counted per box under
# core.features' reason codes.
NO_IMAGE_SIZE = 'no_image_size'
NO_INTRINSICS = 'no_intrinsics'   # a camera-feature model without a calibrated CameraInfo
NON_FINITE_OUTPUT = 'non_finite_output'
# prediction_association gated: no box on a confirmed track (all off its gate, or a new track
# not yet confirmed); a frame published from the track's prediction alone has this reason.
OFF_TRACK = 'off_track'
COASTING = 'coasting'
# Frames that say nothing about the target now: no 0.0 for them in lost_target_behavior=zero.
NOT_A_FRAME_NOW = (NO_IMAGE_SIZE, NO_INTRINSICS, OUT_OF_ORDER, TOO_OLD)


class FrameResult(NamedTuple):
    """What the node does with one detection frame."""

    value: Optional[float]   # publish this (output convention); None = publish nothing
    reason: Optional[str]    # why there is no yaw for the frame (None when tracking)
    stamp_jump: bool         # the source's clock jumped back: filters restarted
    decision: Optional[TargetDecision]


_result = functools.partial(tuple.__new__, FrameResult)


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
        self.last_std = None        # std of the last published yaw (output units), or None
        self._info_key = None
        self.info_camera = None     # the calibrated CameraInfo camera (no pitch), or None
        self.camera = None          # info_camera at the pitch in force
        self.mismatch = None        # paper model on a camera it was not fitted on: why
        self._notice = None         # a one-shot line for the node's log
        self._noticed = set()
        self.mounts = MountState()  # /tf_static's camera mount (live.mount)
        self._mount_warned = set()
        self.attitude = AttitudeState(self.settings['attitude_source'])
        self.frame_platform = None  # (roll, pitch, offset or None, height) of the last frame
        self._refresh_camera()
        # Prediction (live.prediction) is set at startup; last_output is what the frame's
        # published value was predicted from (None with prediction off). The gated
        # association runs the tracker with prediction off too (capture-time outputs).
        self.predicting = self.settings['prediction']
        tracking = self.predicting or self.settings['prediction_association'] == 'gated'
        self.predictor = Predictor(self.settings) if tracking else None
        self.last_output = None
        self._stamp_ns = 0
        self.restart_filters()

    # -- configuration
    def apply(self, settings: dict[str, Any]) -> None:
        """Use new (already checked) settings; a smoothing change restarts the filter."""
        if settings['smoothing'] != self.settings['smoothing']:
            self._smoothed = None
        pitch_changed = any(settings[k] != self.settings[k]
                            for k in ('camera_mount', 'camera_pitch_deg', 'camera_roll_deg',
                                      'camera_yaw_deg', *MOUNT_OFFSET_SETTINGS))
        self.settings = dict(settings)
        if pitch_changed:
            self._refresh_camera()
        if self.predictor is not None:
            self.predictor.apply(self.settings)

    def use_model(self, model: Any) -> None:
        """Serve `model` from the next frame (smoothing restarts from it)."""
        self.model = model
        self.last_reload_error = ''
        self._smoothed = None
        self.last_std = None        # the new model's own, from its first frame
        self._refresh_camera()

    def reload_failed(self, reason: str) -> None:
        """Remember why a reload failed while the old model stays in service."""
        self.last_reload_error = reason

    def restart_filters(self):
        """Forget the previous target and output: smoothing and rate limit start afresh."""
        self._previous_center = None
        self._smoothed = None
        self._last_output_stamp = None
        if self.predictor is not None:
            self.predictor.restart()

    # -- inputs
    def camera_info(self, width, height, k=None, d=(), distortion_model='', frame_id=''):
        """
        Take a CameraInfo (size, K/D when given, header.frame_id: the camera's TF frame).

        Return the previous good size when it changed, else None. A new camera is checked against
        the model's.
        """
        c = self.counters
        c.camera_info_in += 1
        if frame_id != self.mounts.frame and self.mounts.set_frame(frame_id):
            self._refresh_camera()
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

    def take_notice(self) -> str | None:
        """Return the one-shot log line about the camera (a mismatch), or None."""
        text, self._notice = self._notice, None
        return text

    def feature_camera(self) -> tuple[Any, ...]:
        """(camera in force or None, whether the model was fitted on it): frame()'s camera."""
        return self.camera, self._own

    def tf_static(self, transforms: list) -> None:
        """Take one /tf_static message's transforms (data.mount.StaticTransform)."""
        if self.mounts.add(transforms):
            self._refresh_camera()

    def pitch_in_force(self) -> tuple:
        """(pitch_deg, where it comes from), as the setting camera_mount says (live.mount)."""
        pitch, _, _, source = self.mount_in_force()
        return pitch, source

    def mount_in_force(self) -> tuple:
        """(pitch, roll, yaw degrees, where they come from): pitch_in_force's mount."""
        mode, s = self.settings['camera_mount'], self.settings
        if mode == 'parameter':
            return (float(s['camera_pitch_deg']), float(s['camera_roll_deg']),
                    float(s['camera_yaw_deg']), 'parameter camera_pitch_deg')
        mount = self.mounts.mount
        if mode == 'auto' and mount is not None:
            return (mount.pitch_deg, mount.roll_deg, mount.yaw_deg,
                    f'{TF_STATIC_TOPIC} {mount.describe()}')
        return training_mount(self.model)

    def mount_warning(self) -> Optional[str]:
        """
        Return a warning about the camera pitch in force, once per cause, or None.

        A camera model on the model file's pitch because /tf_static has no mount of
        the camera frame (camera_mount auto), or on a pitch that /tf_static's mount
        contradicts (camera_mount parameter or model).
        """
        if not (self.camera_mode and self.info_camera is not None and self.counters.messages_in):
            return None
        pitch, source = self.pitch_in_force()
        mode, mount = self.settings['camera_mount'], self.mounts.mount
        key = (mode, mount is None)
        if key in self._mount_warned:
            return None
        if mode == 'auto' and mount is None:
            text = (f'camera pitch: running on a default, {pitch:g} deg ({source}): no camera '
                    f'mount on {TF_STATIC_TOPIC} ({self.mounts.problem}); publish it, or set '
                    'camera_mount:=parameter and camera_pitch_deg')
        elif (mode != 'auto' and mount is not None
              and abs(mount.pitch_deg - pitch) > MOUNT_DISAGREES_DEG):
            text = (f'camera pitch {pitch:g} deg ({source}), but {TF_STATIC_TOPIC} says '
                    f'{mount.pitch_deg:.2f} deg ({mount.describe()}); camera_mount:=auto uses it')
        elif mode != 'auto' and mount is not None and _turned(self.mount_in_force(), mount):
            _, roll, yaw, _ = self.mount_in_force()
            text = (f'camera roll {roll:g} yaw {yaw:g} deg ({source}), but {TF_STATIC_TOPIC} '
                    f'says roll {mount.roll_deg:.2f} yaw {mount.yaw_deg:.2f} deg '
                    f'({mount.describe()}); camera_mount:=auto uses them')
        else:
            return None
        self._mount_warned.add(key)
        return text

    def _refresh_camera(self):
        """Recompute the camera in force and the paper-model mismatch."""
        self.camera_mode = is_camera_model(self.model)
        cam = self.info_camera
        self.camera = cam.with_mount(*self.mount_in_force()[:3]) if cam is not None else None
        if self.camera_mode and self.camera is not None:
            cuboid_table(self.camera)     # the target ray's table, once the camera is known
        # The camera's offset on the body (the lever arm), with the /tf_static mount in force.
        use_mount = self.settings['camera_mount'] == 'auto' and self.mounts.mount is not None
        self.lever_arm = self.mounts.offset if use_mount else parameter_offset(self.settings)
        self.camera_problem = ''
        self._own = self.camera_mode and cam is not None and own_camera(self.model, cam)
        mismatch = None
        if not self.camera_mode and model_cameras(self.model):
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
        if self.predictor is not None:
            self.last_output, self._stamp_ns = None, stamp_ns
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
        camera_mode = self.camera_mode
        if camera_mode and self.camera is None:
            return self._no_output(NO_INTRINSICS, jumped)
        decision = decide_target(candidates, size[0], size[1], s['target_class_id'],
                                 s['min_score'], s['selection'], self._previous_center)
        for r in decision.rejected:
            c.rejected[r] += 1
        c.clipped += decision.clipped
        if decision.features is None:
            return self._coast(decision.reason, jumped, decision, stamp_ns)
        try:
            theta, c_x, area, ar = self._model_bearing(decision, camera_mode, stamp_ns)
        except InputError as err:
            c.rejected[err.reason] += 1
            return self._coast(ALL_BOXES_INVALID, jumped, decision, stamp_ns)
        if not math.isfinite(theta):
            return self._coast(NON_FINITE_OUTPUT, jumped, decision, stamp_ns)
        gated = self.predictor is not None and self.predictor.gated
        if gated:
            picked = self._associate(candidates, size, decision, (theta, c_x, area, ar),
                                     camera_mode, stamp_ns)
            if picked is None:
                return self._coast(OFF_TRACK, jumped, decision, stamp_ns)
            decision, (theta, c_x, area, ar) = picked
        if outside_one(c_x, area, ar, self._model_box()):
            c.out_of_range += 1
        interval = self._interval
        if interval is not None:     # the model's 90 % interval (core.uncertainty), or on a
            other = self._other_cache    # camera it was not fitted on, that camera's
            half = (other.half_width_one(*decision.box, self.camera) if other and not self._own
                    else interval.half_width_one(c_x, area, ar))      # (core.camera_interval)
            c.wide_interval += 2.0 * half > WIDE_INTERVAL_DEG
            self.last_std = abs(to_output(std_from_half_width(half), s['output_units']))
        if not self.predicting:
            theta = self._shape(theta, stamp_ns * 1e-9)
        else:
            now_ns = self.now_ns()
            theta = (self.predictor.published(stamp_ns, now_ns) if gated
                     else self.predictor.bearing(theta, stamp_ns, now_ns,
                                                 at_border(decision.box, size[0], size[1])))
            theta = self._shape(theta, now_ns * 1e-9)
            self.last_output = self.predictor.output(theta, stamp_ns, now_ns)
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
        if self.predicting:
            self.last_output = self.predictor.lost_output(self.now_ns())
        if self.settings['lost_target_behavior'] == 'zero':
            self.counters.published += 1
            return age, 0.0
        return age, None

    # -- internals
    def _associate(self, candidates, size, decision, first, camera_mode, stamp_ns):
        """
        prediction_association gated: (decision, model bearing) of the box the track takes.

        Every candidate the target choice could take is a hypothesis: its model bearing goes
        to the predictor, which picks the one on the track (live.prediction). None: none.
        """
        s = self.settings
        picks = [(decision, first)]
        for cand in candidates if len(candidates) > 1 else ():
            d = decide_target([cand], size[0], size[1], s['target_class_id'], s['min_score'],
                              'highest_score')
            if d.features is None or d.box == decision.box:
                continue
            try:
                b = self._model_bearing(d, camera_mode, stamp_ns)
            except InputError:
                continue
            if math.isfinite(b[0]):
                picks.append((d, b))
        k = self.predictor.associate([b[0] for _, b in picks], stamp_ns, self.now_ns(),
                                     [at_border(d.box, *size) for d, _ in picks])
        return None if k is None else picks[k]

    def _coast(self, reason, jumped, decision, stamp_ns):
        """Answer a frame without a box for the track: its prediction while it coasts, or none."""
        if self.predictor is None or not self.predictor.gated:
            return self._no_output(reason, jumped, decision)
        now_ns = self.now_ns()
        theta = self.predictor.coast(stamp_ns, now_ns, self.predicting)
        if theta is None:
            return self._no_output(reason, jumped, decision)
        self.counters.no_output[reason] += 1
        if self.predicting:
            theta = self._shape(theta, now_ns * 1e-9)
            self.last_output = self.predictor.output(theta, stamp_ns, now_ns)
        else:
            theta = self._shape(theta, stamp_ns * 1e-9)
        self.counters.published += 1
        s = self.settings
        return _result((to_output(theta, s['output_units'], s['output_sign']), COASTING, jumped,
                        decision))

    def _no_output(self, reason, jumped, decision=None):
        self.counters.no_output[reason] += 1
        value = None
        if (self.lost and self.settings['lost_target_behavior'] == 'zero'
                and reason not in NOT_A_FRAME_NOW):
            value = 0.0
            self.counters.published += 1
            if self.predicting:
                self.last_output = PredictedOutput(self.now_ns(), self._stamp_ns, None,
                                                   math.nan, math.nan)
        return _result((value, reason, jumped, decision))

    def _model_bearing(self, decision, camera_mode, stamp_ns):
        """(theta model degrees positive-right, c_x, area, aspect ratio) of the chosen box."""
        f = decision.features
        if camera_mode:
            f = self._camera_features(decision.box, stamp_ns)   # InputError: a bad box
            c_x, area, ar = f[0], f[2], f[3]
            theta = self.model.predict_one(c_x, area, ar, f[4], self._own, f[5])
        else:
            c_x, area, ar = float(f[0]), float(f[2]), float(f[3])
            theta = self.model.predict_one(c_x, area, ar)
        # A model fitted on the paper's labels predicts positive-left: turn it to model space.
        return theta * TO_RIGHT[self.model.label_mode], c_x, area, ar

    def _camera_features(self, box, stamp_ns):
        """
        Return the chosen box's camera features, levelled with the attitude when known.

        With odom's height and the /tf_static mount's offset too, the bearing is the body
        origin's (core.airframe.lever_arm_bearing_one), as extract's platform columns give it.
        """
        self.frame_platform = None
        if self.attitude.source == 'none':
            return camera_features_one(*box, self.camera)
        att = self.attitude.at(stamp_ns or self.now_ns(), self.settings['attitude_max_age'])
        if att is None:
            return camera_features_one(*box, self.camera)
        roll, pitch, height = att
        self.frame_platform = (roll, pitch, self.lever_arm, height)   # (replay's reference)
        return attitude_features_one(*box, self.camera, roll, pitch, self.lever_arm, height)

    def _model_box(self):
        if self._box_for is not self.model:
            self._box_for = self.model
            self._box_cache = [tuple(map(float, row)) for row in self.model.training_box()]
            self._interval_cache = getattr(self.model, 'interval_', None)
            self._other_cache = getattr(self.model, 'camera_interval_', None)
        return self._box_cache

    @property
    def _interval(self):
        """Return the model's ConformalInterval or None (looked up once per model)."""
        self._model_box()
        return self._interval_cache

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
        return pipeline_status(self, detection_publishers)


def _turned(in_force: tuple, mount: Any) -> bool:
    """Whether the roll or yaw in force differs from the mount's by more than the tolerance."""
    return any(abs((a - b + 180.0) % 360.0 - 180.0) > MOUNT_DISAGREES_DEG
               for a, b in zip(in_force[1:3], (mount.roll_deg, mount.yaw_deg)))
