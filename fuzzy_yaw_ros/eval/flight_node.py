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
The controllers of a flight: the node's own pipeline in this process, and its stand-ins.

A model file runs through fuzzy_yaw_ros.live as the node runs it; the references are oracle,
oracle_ff, noisy:SIGMA, ibvs, pinhole and none (docs/flight.md, controllers).
"""

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .flight_scene import scene_camera
from ..core.camera import pinhole_bearing_one
from ..core.features import box_features_one
from ..core.selection import Candidate
from ..errors import SettingsError
from ..live import command_law, from_output, LivePipeline

LOST_CHECK_S = 0.05        # the node's target-timeout timer period


class _ModelStandIn:
    """What the node's pipeline asks of a model besides predict_one."""

    provenance: dict = {}
    label_mode = 'relative'  # its bearings are in model space (core.conventions)
    train_out_of_range_fraction_ = None   # no training set: its own share is unknown

    @staticmethod
    def training_box():
        """No training range: nothing counts as out of it."""
        return [(-math.inf, math.inf)] * 3


class _ChosenBox(_ModelStandIn):
    """
    A stand-in that needs the chosen box itself, not only its paper features.

    The pipeline hands a model only (c_x, area, aspect_ratio); the flight gives
    the stand-in the frame's boxes and it finds the one with those features.
    """

    def __init__(self, camera):
        self.camera = camera
        self.boxes = []

    def _chosen(self, c_x, area, aspect_ratio):
        w, h = self.camera.width, self.camera.height
        for box in self.boxes:
            f = box_features_one(*box, w, h)
            if float(f[0]) == c_x and float(f[2]) == area and float(f[3]) == aspect_ratio:
                return box
        return None


def _pinhole_bearing(box, camera):
    if box is None:
        return float('nan')
    return pinhole_bearing_one((box[0] + box[2]) / 2.0, (box[1] + box[3]) / 2.0, camera)


class OracleModel(_ChosenBox):
    """
    The node with a perfect bearing estimator at capture time.

    For the UGV's own box it answers the motion-capture bearing of the frame;
    for a box the node took for the target that is not the UGV (a false
    positive) it answers where that box is (its pinhole bearing), as a
    perfect estimator on that box would. Target choice, timing, clamp and
    shaping stay the node's.
    """

    kind = 'oracle'
    path = 'motion capture'

    def __init__(self, camera):
        super().__init__(camera)
        self.bearing_deg = float('nan')
        self.ugv_box = None

    def predict_one(self, c_x: float, area: float, aspect_ratio: float) -> float:
        """Return the frame's true bearing if the chosen box is the UGV's."""
        box = self._chosen(c_x, area, aspect_ratio)
        if box is not None and box == self.ugv_box:
            return self.bearing_deg
        return _pinhole_bearing(box, self.camera)


class NoisyOracle(OracleModel):
    """The oracle plus N(0, sigma deg) on every answer (its own seeded draws)."""

    kind = 'noisy'

    def __init__(self, camera, sigma_deg, seed):
        super().__init__(camera)
        self.sigma_deg = sigma_deg
        self.rng = np.random.default_rng([seed, 7919])   # the same draws at every gain
        self.path = f'motion capture + N(0, {sigma_deg:g} deg)'

    def predict_one(self, c_x: Any, area: Any, aspect_ratio: Any) -> Any:
        """Return the oracle's answer plus the frame's noise."""
        noise = self.rng.normal(0.0, self.sigma_deg)
        return super().predict_one(c_x, area, aspect_ratio) + noise


class IbvsModel(_ModelStandIn):
    """
    The image-based law (c_x - 0.5) * hfov: no model, no calibration.

    The floor a fitted model must beat: the normalised box centre scaled by the horizontal
    field of view, blind to the lens, the pitch and the box's shape.
    """

    kind = 'ibvs'
    path = '(c_x - 0.5) * hfov'

    def __init__(self, hfov_deg):
        self.hfov_deg = hfov_deg

    def predict_one(self, c_x: Any, area: Any, aspect_ratio: Any) -> Any:
        """Return the image-based bearing."""
        return (c_x - 0.5) * self.hfov_deg


class PinholeModel(_ModelStandIn):
    """
    The calibrated pinhole bearing instead of a model (no training).

    A camera-feature stand-in: the node's camera mode computes the chosen
    box's level-frame bearing from CameraInfo's K and D and the mounting
    pitch, and this answers it unchanged.
    """

    kind = 'pinhole'
    path = 'calibrated pinhole bearing'
    feature_set = 'camera'

    def predict_one(self, bearing: float, area: float, aspect_ratio: float, at_border: float = 0.0,
                    own_camera: bool = True, target_bearing: float | None = None) -> float:
        """Return the pinhole bearing itself."""
        return bearing


def through_message(box: tuple[float, ...]) -> tuple[float, ...]:
    """Return the box as the node reads it back from a Detection2D (centre and size)."""
    x1, y1, x2, y2 = box
    cx, cy, hw, hh = (x1 + x2) / 2.0, (y1 + y2) / 2.0, (x2 - x1) / 2.0, (y2 - y1) / 2.0
    return (cx - hw, cy - hh, cx + hw, cy + hh)


class InProcessNode:
    """
    The node's own pipeline (fuzzy_yaw_ros.live) run on the flight's clock.

    Detection frames and CameraInfo go in at their arrival times; the target
    timeout is checked every LOST_CHECK_S as the node's timer does; each
    published value reaches the autopilot `delay_s` later.
    """

    def __init__(self, name, model, settings, delay_s, start_epoch, feedforward=False):
        self.name, self.model, self.delay_s = name, model, delay_s
        self.feedforward = feedforward     # oracle_ff: the law on the true bearing rate
        self._candidate, self._from_output = Candidate, from_output
        self._t = 0.0
        self._epoch_ns = int(round(start_epoch * 1e9))
        self.pipeline = LivePipeline(model, settings, now_ns=self._now_ns,
                                     monotonic=lambda: self._t)
        self.settings = self.pipeline.settings
        self._next_check = LOST_CHECK_S
        self._pending = []
        self._bearing = {}
        self._estimates = {}
        self.published = []     # (publish time, frame, value in model degrees): frame answers

    def _now_ns(self):
        return self._epoch_ns + int(round(self._t * 1e9))

    def _until(self, t):
        while self._next_check <= t:
            self._t = self._next_check
            lost = self.pipeline.check_lost()
            out = self.pipeline.last_output if lost is not None else None
            command = out.command if out is not None else None
            if lost is not None and (lost[1] is not None or command is not None):
                self._pending.append((self._t + self.delay_s, lost[1], command))
            self._next_check += LOST_CHECK_S
        self._t = t

    def captured(self, k: int, bearing_deg: float, ugv_box: tuple[float, ...] | None,
                 rate_deg_s: float = 0.0) -> None:
        """Note frame k's true bearing, UGV box and bearing rate (only oracles use them)."""
        if isinstance(self.model, OracleModel):
            self._bearing[k] = (bearing_deg,
                                None if ugv_box is None else through_message(ugv_box),
                                rate_deg_s)

    def gyro(self, t: float, stamp_ns: int, rate: float) -> None:
        """Hand the node the UAV's yaw rate (rad/s, positive = left) at t: its imu input."""
        if self.pipeline.predicting:     # (the node subscribes to imu with prediction only)
            self._until(t)
            self.pipeline.predictor.gyro('imu', stamp_ns, rate)

    def camera_info(self, t: float, camera: Any) -> None:
        """Return the CameraInfo of `camera` (a core.camera CameraModel) arrives at time t."""
        self._until(t)
        self.pipeline.camera_info(camera.width, camera.height, camera.K.ravel().tolist(),
                                  camera.d, camera.distortion_model)

    def detections(self, t: float, k: int,
                   dets: Sequence[Any],
                   stamp_ns: int) -> None:
        """Frame k's detections arrive at time t."""
        self._until(t)
        rate = 0.0
        if isinstance(self.model, OracleModel):
            self.model.bearing_deg, self.model.ugv_box, rate = self._bearing.pop(k)
        cands = [self._candidate(c, s, through_message(b)) for c, s, b in dets]
        if isinstance(self.model, OracleModel):
            self.model.boxes = [c.box for c in cands]
        result = self.pipeline.frame(cands, stamp_ns)
        out = self.pipeline.last_output
        command = out.command if out is not None else None
        if result.value is not None:
            if result.reason is None:          # a yaw for this frame, not a lost-target 0
                theta = -math.degrees(self.yaw_left_rad(result.value))
                self._estimates[k] = theta
                self.published.append((t, k, theta))
                if self.feedforward:
                    command = command_law(theta, rate, self.settings)
            self._pending.append((t + self.delay_s, result.value, command))

    def answers(self, t: float) -> list[Any]:
        """
        Return what the node published up to time t: (arrival time, value, command).

        value: the yaw correction or None; command: the yaw-rate command (rad/s, positive =
        left) or None (the autopilot then applies its gain to the correction).
        """
        self._until(t)
        out, self._pending = self._pending, []
        return out

    def yaw_left_rad(self, value: float) -> float:
        """Return a published value as a turn in radians, positive = left (CCW)."""
        s = self.settings
        return -math.radians(self._from_output(value, s['output_units'], s['output_sign']))

    def estimates(self, n_frames: int) -> np.ndarray:
        """(n_frames,) the yaw (model degrees) the node answered per frame, NaN if none."""
        out = np.full(n_frames, np.nan)
        for k, v in self._estimates.items():
            out[k] = v
        return out

    def counters(self) -> dict[str, Any]:
        """Return what the node counted (its diagnostics' numbers)."""
        c = self.pipeline.counters
        return {'messages_in': c.messages_in, 'accepted': c.accepted,
                'published': c.published, 'lost_events': c.lost_events,
                'out_of_training_range': c.out_of_range,
                'no_output': dict(sorted(c.no_output.items()))}


# --- controllers ----------------------------------------------------------------------

BUILTIN_CONTROLLERS = ('oracle', 'oracle_ff', 'ibvs', 'pinhole', 'none')
NOISY = 'noisy'            # noisy:SIGMA


@dataclass(frozen=True)
class Controller:
    """A named way to turn: a model file, or one of BUILTIN_CONTROLLERS."""

    name: str
    law: str                  # how it turns: 'model', a BUILTIN_CONTROLLERS name or NOISY
    model_path: str = ''
    sigma_deg: float = 0.0    # noisy:SIGMA


def controllers_from(model_paths: Sequence[str], builtin: Sequence[str]) -> list[Controller]:
    """Return controllers of the --model files (named by file stem) and the built-in names."""
    out, names = [], set()
    for path in model_paths:
        stem = Path(path).stem or 'model'
        name, n = stem, 2
        while name in names or name in BUILTIN_CONTROLLERS:
            name, n = f'{stem}_{n}', n + 1
        names.add(name)
        out.append(Controller(name, 'model', str(path)))
    for name in builtin:
        if name in names:
            raise SettingsError(f'--controllers: {name} given twice')
        names.add(name)
        out.append(_builtin(name))
    if not out:
        raise SettingsError('nothing to fly: give --model and/or --controllers')
    return out


def _builtin(name):
    law, sep, sigma = name.partition(':')
    if law == NOISY and sep:
        try:
            value = float(sigma)
        except ValueError:
            value = -1.0
        if not (math.isfinite(value) and value > 0):
            raise SettingsError(f'--controllers {name}: noisy:SIGMA needs SIGMA > 0 (degrees)')
        return Controller(name, NOISY, sigma_deg=value)
    if name not in BUILTIN_CONTROLLERS or sep:
        raise SettingsError(f'--controllers: unknown controller {name!r} (one of '
                            f'{", ".join(BUILTIN_CONTROLLERS)}, noisy:SIGMA)')
    return Controller(name, name)


def in_process_node(controller: Controller, model: Any, scn: Any,
                    settings: dict[str, Any]) -> InProcessNode | None:
    """
    Return the InProcessNode of a controller, or None for `none`.

    `settings` are the node's; unless camera_mount is parameter, the node gets the
    flight's mounting pitch as camera_pitch_deg (it is told where its camera is, as
    /tf_static would).
    """
    law = controller.law
    if law == 'none':
        return None
    camera = scene_camera(scn.sim)
    if law in ('oracle', 'oracle_ff'):
        model = OracleModel(camera)
    elif law == NOISY:
        model = NoisyOracle(camera, controller.sigma_deg, scn.sim.seed)
    elif law == 'ibvs':
        model = IbvsModel(math.degrees(2.0 * math.atan(camera.width / (2.0 * camera.K[0, 0]))))
    elif law == 'pinhole':
        model = PinholeModel()
    settings = node_settings_for(scn.sim, settings, scn.flight)
    if law != 'model':
        settings['prediction'] = False     # the references answer at capture time
    return InProcessNode(controller.name, model, settings, scn.flight.node_delay_ms / 1e3,
                         scn.sim.start_epoch, feedforward=law == 'oracle_ff')


def node_settings_for(sim: Any, settings: Any, flight: Any = None) -> dict[str, Any]:
    """
    Return the node's settings for a flight.

    The flight's camera pitch unless one was given; with `flight`, the yaw-rate command law
    takes the flight's gain and clamp (the autopilot's P gain when the node commands).
    """
    settings = dict(settings)
    if settings.get('camera_mount') != 'parameter':
        settings['camera_mount'] = 'parameter'
        settings['camera_pitch_deg'] = float(sim.camera_pitch_deg)
    if flight is not None:
        settings['yaw_rate_gain'] = float(flight.gain)
        settings['max_yaw_rate_command_deg_s'] = float(flight.max_yaw_rate_deg_s)
    return settings
