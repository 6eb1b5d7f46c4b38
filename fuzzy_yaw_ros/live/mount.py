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
The camera mount and the airframe's attitude the live node is told.

MountState keeps /tf_static's latest transform per child frame and resolves the camera
frame's chain (data.mount); AttitudeState the latest imu or odom roll and pitch. Bad
transforms and orientations are rejected and counted (docs/node.md, the camera mount).
"""

import math
from typing import Iterable, Optional

from .settings import ATTITUDE_SOURCES, MOUNT_CHOICES  # noqa: F401 (the settings' choices)
from ..data.mount import camera_mount, CameraMount, frame_name, mount_offset, StaticTransform
from ..data.sync import UNIT_QUATERNION_TOLERANCE
from ..errors import DataFileError

TF_STATIC_TOPIC = '/tf_static'
# A /tf_static mount that differs from the pitch in force by more than this is warned about.
MOUNT_DISAGREES_DEG = 1.0
_HINT = ''  # camera_mount's text: the node says what it uses instead


def valid_transform(t: StaticTransform) -> bool:
    """Whether a transform has a finite translation and a unit rotation quaternion."""
    n2 = sum(v * v for v in t.rotation)
    return (all(math.isfinite(v) for v in t.translation) and math.isfinite(n2)
            and abs(n2 - 1.0) <= UNIT_QUATERNION_TOLERANCE)


class MountState:
    """The static transforms received so far and the camera frame's mount in them."""

    def __init__(self) -> None:
        self.transforms: dict = {}
        self.frame = ''
        self.mount: Optional[CameraMount] = None
        self.offset: Optional[tuple] = None     # optical origin in the body (m)
        self.problem = f'no {TF_STATIC_TOPIC} received'
        self.messages = 0
        self.rejected = 0
        self._bad: dict = {}    # child frame -> parent of its last rejected transform

    def add(self, transforms: Iterable[StaticTransform]) -> bool:
        """Take one /tf_static message; return whether the camera's mount changed."""
        self.messages += 1
        for t in transforms:
            child = frame_name(t.child)
            if valid_transform(t):
                self.transforms[child] = t
                self._bad.pop(child, None)
            else:
                self.rejected += 1
                self._bad[child] = t.parent
        return self._resolve()

    def set_frame(self, frame: str) -> bool:
        """Take CameraInfo's header.frame_id; return whether the camera's mount changed."""
        if frame == self.frame:
            return False
        self.frame = frame
        return self._resolve()

    def _resolve(self) -> bool:
        before = self.mount
        if not self.transforms:
            return False
        try:
            self.mount = camera_mount(self.transforms, self.frame, TF_STATIC_TOPIC, _HINT)
            self.offset = mount_offset(self.transforms, self.mount, TF_STATIC_TOPIC)
            self.problem = ''
            root = self.mount.chain[0]
            if root in self._bad:      # the chain would end early at a rejected link
                self.mount, self.offset = None, None
                self.problem = (f'{TF_STATIC_TOPIC}: transform {self._bad[root]!r} -> {root!r} '
                                'rejected (non-finite, or not a unit rotation), so the chain of '
                                f'camera frame {self.frame!r} is broken')
        except DataFileError as exc:
            self.mount, self.offset, self.problem = None, None, str(exc)
        return self.mount != before

    def describe(self) -> str:
        """One line for the diagnostics: the chain and its angles, or why there is none."""
        m = self.mount
        if m is None:
            return self.problem
        x, y, z = self.offset or (math.nan,) * 3
        return (f'{TF_STATIC_TOPIC} {m.describe()}: pitch {m.pitch_deg:.2f} roll '
                f'{m.roll_deg:.2f} yaw {m.yaw_deg:.2f} deg, offset ({x:.3f}, {y:.3f}, '
                f'{z:.3f}) m')


def roll_pitch_deg(x: float, y: float, z: float, w: float) -> tuple:
    """(roll, pitch) degrees: Z-Y-X Euler angles of an orientation (positive pitch = nose down)."""
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    return math.degrees(roll), math.degrees(pitch)


class AttitudeState:
    """The airframe's latest roll and pitch from one source (imu or odom)."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.stamp_ns = 0
        self.roll_pitch: Optional[tuple] = None
        self.received = 0
        self.rejected = 0
        self.used = 0
        self.stale = 0

    def take(self, stamp_ns: int, x: float, y: float, z: float, w: float) -> bool:
        """Take one orientation (header stamp ns, quaternion); False if it was rejected."""
        self.received += 1
        n2 = x * x + y * y + z * z + w * w
        if not (math.isfinite(n2) and abs(n2 - 1.0) <= UNIT_QUATERNION_TOLERANCE):
            self.rejected += 1
            return False
        self.stamp_ns, self.roll_pitch = stamp_ns, roll_pitch_deg(x, y, z, w)
        return True

    def reject(self) -> None:
        """Count a message that carries no orientation."""
        self.received += 1
        self.rejected += 1

    def at(self, stamp_ns: int, max_age_s: float) -> Optional[tuple]:
        """Return (roll, pitch) for a frame stamped `stamp_ns`, or None (counted) when stale."""
        if self.roll_pitch is None or abs(stamp_ns - self.stamp_ns) * 1e-9 > max_age_s:
            self.stale += 1
            return None
        self.used += 1
        return self.roll_pitch

    def describe(self) -> str:
        """One line for the diagnostics."""
        if self.source == 'none':
            return 'none (level airframe)'
        if self.roll_pitch is None:
            return f'{self.source}: none received'
        roll, pitch = self.roll_pitch
        return f'{self.source}: roll {roll:.2f} pitch {pitch:.2f} deg'
