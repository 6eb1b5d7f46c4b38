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
The camera mount a recording's /tf_static describes: its chain of frames and its pitch.

The chain climbs from CameraInfo's optical frame to the root (the UAV body); the optical axis
in the root gives pitch, yaw and roll, mount_offset the translations (docs/camera.md, the
pitch of a recording).
"""

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
import math
from typing import Any, NamedTuple

import numpy as np

from .sync import UNIT_QUATERNION_TOLERANCE
from ..errors import DataFileError

# A mount rolled or yawed by more than this (degrees) is worth a note in the summary.
MOUNT_NOTE_DEG = 1.0
# A roll or yaw this small (degrees) is a quaternion's rounding: 0 (a level, straight-ahead
# mount then gives a camera without roll or yaw, and CSVs without those columns).
ANGLE_ROUNDING_DEG = 1e-9


class StaticTransform(NamedTuple):
    """One geometry_msgs/TransformStamped of a /tf_static TFMessage: child -> parent."""

    parent: str
    child: str
    translation: tuple  # (x, y, z) m, of the child's origin in the parent frame
    rotation: tuple     # (x, y, z, w): child axes expressed in the parent frame


@dataclass(frozen=True)
class CameraMount:
    """Where the optical frame points in its root frame (degrees)."""

    frame: str
    chain: tuple  # frame names, root first, the optical frame last
    pitch_deg: float
    roll_deg: float
    yaw_deg: float

    def describe(self) -> str:
        """Return 'root <- ... <- frame'."""
        return ' <- '.join(self.chain)

    def as_dict(self) -> dict[str, Any]:
        """Return the JSON-ready record of the extraction summary."""
        return {'frame': self.frame, 'chain': list(self.chain), 'pitch_deg': self.pitch_deg,
                'roll_deg': self.roll_deg, 'yaw_deg': self.yaw_deg}


def frame_name(frame: str) -> str:
    """Drop a leading '/' (tf2 does: '/base_link' and 'base_link' are one frame)."""
    return frame[1:] if frame.startswith('/') else frame


def latest_transforms(transforms: Iterable[StaticTransform]) -> dict:
    """{child frame: the last transform of that child}, as tf2 keeps static transforms."""
    return {frame_name(t.child): t for t in transforms}


def _rotation(tf, topic):
    """Return the 3x3 matrix of a transform's rotation quaternion; DataFileError if not unit."""
    x, y, z, w = tf.rotation
    n2 = x * x + y * y + z * z + w * w
    if not (math.isfinite(n2) and abs(n2 - 1.0) <= UNIT_QUATERNION_TOLERANCE):
        raise DataFileError(f'{topic}: transform {tf.parent!r} -> {tf.child!r}: rotation '
                            f'({x:g}, {y:g}, {z:g}, {w:g}) is not a unit quaternion')
    s = 2.0 / n2
    return np.array([[1.0 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
                     [s * (x * y + z * w), 1.0 - s * (x * x + z * z), s * (y * z - x * w)],
                     [s * (x * z - y * w), s * (y * z + x * w), 1.0 - s * (x * x + y * y)]])


def camera_mount(transforms: Mapping[str, StaticTransform], frame: str,
                 topic: str = '/tf_static',
                 hint: str = '; give --camera-pitch DEG') -> CameraMount:
    """
    Return the CameraMount of optical frame `frame` from {child: transform}.

    DataFileError (one line, naming the frame, ending in `hint`) when the frame is
    empty or not a child in the transforms, when its chain has a cycle, or a
    rotation is not a unit quaternion.
    """
    frame = frame_name(frame)
    if not frame:
        raise DataFileError(f'the CameraInfo header.frame_id is empty, so {topic} cannot give '
                            f'the camera pitch{hint}')
    if frame not in transforms:
        known = sorted(transforms)
        listed = ', '.join(repr(f) for f in known[:8]) + (', ...' if len(known) > 8 else '')
        raise DataFileError(f'camera frame {frame!r} (CameraInfo header.frame_id) is not in '
                            f'{topic} (its {len(known)} child frames: {listed or "none"}){hint}')
    chain, rot, at = [frame], np.eye(3), frame
    while at in transforms:
        tf = transforms[at]
        rot = _rotation(tf, topic) @ rot
        at = frame_name(tf.parent)
        if at in chain:
            loop = ' <- '.join(reversed(chain[chain.index(at):] + [at]))
            raise DataFileError(f'{topic}: the chain of camera frame {frame!r} has a cycle: '
                                f'{loop}{hint}')
        chain.append(at)
    (xx, yx, zx), (xy, yy, zy), (xz, yz, zz) = rot   # columns: the optical axes in the root
    return CameraMount(frame, tuple(reversed(chain)),
                       pitch_deg=math.degrees(math.atan2(-zz, math.hypot(zx, zy))),
                       roll_deg=_snap(math.degrees(math.atan2(-xz, -yz))),
                       yaw_deg=_snap(math.degrees(math.atan2(zy, zx))))


def _snap(angle_deg: float) -> float:
    return 0.0 if abs(angle_deg) < ANGLE_ROUNDING_DEG else angle_deg


def mount_offset(transforms: Mapping[str, StaticTransform], mount: CameraMount,
                 topic: str = '/tf_static') -> tuple:
    """(x, y, z) m: the optical frame's origin in the root frame of `mount`'s chain."""
    point = np.zeros(3)
    for child in reversed(mount.chain[1:]):     # the optical frame first, up to the root
        tf = transforms[child]
        point = _rotation(tf, topic) @ point + np.asarray(tf.translation, dtype=float)
    return tuple(float(v) for v in point)
