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

"""How a recording is read: RecordingConfig, from a YAML file and the command-line flags."""

from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
import math
import os
from typing import Any

from ..sync import LABEL_MODES
from ...core.camera import MAX_PITCH_DEG
from ...core.features import MAX_IMAGE_SIDE, valid_image_size
from ...errors import DataFileError


@dataclass
class RecordingConfig:
    """How to read a recording. Defaults are the topics of docs/conventions.md."""

    detections_topic: str = '/detections'
    roi_topic: str = '/detections/roi'
    camera_info_topic: str = '/camera/camera_info'
    uav_pose_topic: str = '/vicon/uav/uav'
    ugv_pose_topic: str = '/vicon/ugv/ugv'
    tf_static_topic: str = '/tf_static'  # the camera mount (tf2_msgs/TFMessage), optional
    image_size: tuple | None = None  # (W, H) px; overrides CameraInfo when given
    class_id: str = 'ugv'  # '' accepts any class
    min_score: float = 0.0
    max_gap: float = 0.05  # s, between a detection stamp and each bracketing pose
    label_mode: str = 'relative'
    camera_yaw_offset_deg: float = 0.0
    # Mounting down-tilt recorded with each CameraInfo camera; None: the recording's
    # /tf_static camera mount, or 0 when the recording has no /tf_static.
    camera_pitch_deg: float | None = None
    salvage: bool = False

    def validate(self) -> 'RecordingConfig':
        """Raise DataFileError for settings that cannot work."""
        if self.label_mode not in LABEL_MODES:
            raise DataFileError(f'label_mode must be one of {", ".join(LABEL_MODES)}, got '
                                f'{self.label_mode!r}')
        if not (isinstance(self.max_gap, (int, float)) and math.isfinite(self.max_gap)
                and self.max_gap > 0):
            raise DataFileError(f'max_gap must be a positive number of seconds, got '
                                f'{self.max_gap!r}')
        for name in ('min_score', 'camera_yaw_offset_deg', 'camera_pitch_deg'):
            v = getattr(self, name)
            if v is None and name == 'camera_pitch_deg':
                continue
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise DataFileError(f'{name} must be a finite number, got {v!r}')
        if self.camera_pitch_deg is not None and not abs(self.camera_pitch_deg) <= MAX_PITCH_DEG:
            raise DataFileError(f'camera_pitch_deg must be within +-{MAX_PITCH_DEG:g}, got '
                                f'{self.camera_pitch_deg!r}')
        if self.image_size is not None:
            try:
                w, h = (float(v) for v in self.image_size)
            except (TypeError, ValueError):
                raise DataFileError(f'image_size must be two numbers W H, got '
                                    f'{self.image_size!r}') from None
            if not (w > 0 and h > 0 and math.isfinite(w) and math.isfinite(h)):
                raise DataFileError(f'image_size must be positive, got {self.image_size!r}')
            if not valid_image_size(w, h):
                raise DataFileError(f'image_size must be at most {MAX_IMAGE_SIDE} px a side, '
                                    f'got {self.image_size!r}')
            self.image_size = (w, h)
        if self.uav_pose_topic == self.ugv_pose_topic:
            raise DataFileError(f'uav_pose_topic and ugv_pose_topic are the same topic '
                                f'{self.uav_pose_topic!r}')
        return self


CONFIG_FIELDS = frozenset(f.name for f in fields(RecordingConfig))
# Config-file keys may also be spelled like the command-line flags.
_ALIASES = {'camera_yaw_offset': 'camera_yaw_offset_deg', 'camera_pitch': 'camera_pitch_deg'}
_KEYS = {field: key for key, field in _ALIASES.items()}   # the spelling the docs use


def load_config_file(path: str | os.PathLike, extra: tuple = ()) -> dict:
    """
    Return {field: value} from a YAML file (flat, or under a top-level 'recording' key).

    `extra`: keys of options beyond RecordingConfig's fields (max_message_mib).
    """
    import yaml
    try:
        with open(path, encoding='utf-8') as handle:
            data = yaml.safe_load(handle)
    except OSError as exc:
        raise DataFileError(f'{path}: cannot read config: {exc.strerror or exc}') from None
    except yaml.YAMLError as exc:
        raise DataFileError(f'{path}: not valid YAML: {" ".join(str(exc).split())}') from None
    if data is None:
        return {}
    if isinstance(data, dict) and set(data) == {'recording'}:
        data = data['recording']
    if not isinstance(data, dict):
        raise DataFileError(f'{path}: the config must be a mapping of option: value')
    out = {}
    for key, value in data.items():
        name = _ALIASES.get(str(key).replace('-', '_'), str(key).replace('-', '_'))
        if name not in CONFIG_FIELDS and name not in extra:
            known = sorted({_KEYS.get(f, f) for f in CONFIG_FIELDS} | set(extra))
            raise DataFileError(f'{path}: unknown option {key!r}; known: {", ".join(known)}')
        out[name] = value
    return out


def recording_config(values: Mapping[str, Any]) -> RecordingConfig:
    """
    Return RecordingConfig from {option: value} (a config file's and the flags', merged), checked.

    Values may come as a YAML file spells them (numbers as strings, lists).
    """
    values = dict(values)
    if 'image_size' in values and values['image_size'] is not None:
        values['image_size'] = tuple(values['image_size'])
    for name in ('min_score', 'max_gap', 'camera_yaw_offset_deg', 'camera_pitch_deg'):
        if name in values and isinstance(values[name], str):
            try:
                values[name] = float(values[name])
            except ValueError:
                raise DataFileError(f'{name} must be a number, got {values[name]!r}') from None
    for name in ('class_id',):
        if name in values and values[name] is not None:
            values[name] = str(values[name])
    try:
        config = RecordingConfig(**values)
    except TypeError as exc:
        raise DataFileError(f'bad recording option: {exc}') from None
    return config.validate()


def config_dict(config: RecordingConfig) -> dict:
    """Return the settings as plain JSON values (the provenance and the summary hold them)."""
    d = asdict(config)
    if d['image_size'] is not None:
        d['image_size'] = list(d['image_size'])
    return d
