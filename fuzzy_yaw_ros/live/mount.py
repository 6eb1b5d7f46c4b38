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

from bisect import bisect_left
import math
from typing import Any, Iterable, Optional

from .settings import ATTITUDE_SOURCES, MOUNT_CHOICES  # noqa: F401 (the settings' choices)
from .settings import MOUNT_OFFSET_SETTINGS
from ..core.airframe import roll_pitch_deg
from ..data.mount import camera_mount, CameraMount, frame_name, mount_offset, StaticTransform
from ..data.sync import slerp, UNIT_QUATERNION_TOLERANCE
from ..errors import DataFileError

TF_STATIC_TOPIC = '/tf_static'
# A /tf_static mount that differs from the pitch in force by more than this is warned about.
MOUNT_DISAGREES_DEG = 1.0
# Orientations an AttitudeState keeps at least (an imu at 200 Hz: 2.5 s; a replay sends the
# poses up to ~2 s ahead of the frame the node is at).
ATTITUDE_HISTORY = 512
# Frames the node holds at most while they wait for the orientation after their stamp.
MAX_HELD_FRAMES = 8
_HINT = ''  # camera_mount's text: the node says what it uses instead


def valid_transform(t: StaticTransform) -> bool:
    """Whether a transform has a finite translation and a unit rotation quaternion."""
    n2 = sum(v * v for v in t.rotation)
    return (all(math.isfinite(v) for v in t.translation) and math.isfinite(n2)
            and abs(n2 - 1.0) <= UNIT_QUATERNION_TOLERANCE)


def parameter_offset(settings: dict[str, Any]) -> Optional[tuple]:
    """Return camera_mount parameter's offset of the camera on the body (m), or None (all 0)."""
    if settings['camera_mount'] != 'parameter':
        return None
    xyz = tuple(float(settings[k]) for k in MOUNT_OFFSET_SETTINGS)
    return xyz if any(xyz) else None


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
        """Take one /tf_static message; return whether the camera's mount or offset changed."""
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
        before = (self.mount, self.offset)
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
        return (self.mount, self.offset) != before

    def describe(self) -> str:
        """One line for the diagnostics: the chain and its angles, or why there is none."""
        m = self.mount
        if m is None:
            return self.problem
        x, y, z = self.offset or (math.nan,) * 3
        return (f'{TF_STATIC_TOPIC} {m.describe()}: pitch {m.pitch_deg:.2f} roll '
                f'{m.roll_deg:.2f} yaw {m.yaw_deg:.2f} deg, offset ({x:.3f}, {y:.3f}, '
                f'{z:.3f}) m')


class AttitudeState:
    """The airframe's recent orientations (and heights) from one source (imu or odom)."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.stamp_ns = 0
        self._roll_pitch: Optional[tuple] = None  # of the latest orientation, once asked
        self.height = math.nan      # the latest odom pose.position.z (the imu has none)
        self._stamps: list = []     # increasing header stamps (ns) of the kept samples
        self._samples: list = []    # (quaternion, height) of each
        self.received = 0
        self.rejected = 0
        self.used = 0
        self.stale = 0

    def take(self, stamp_ns: int, x: float, y: float, z: float, w: float,
             height: float = math.nan) -> bool:
        """
        Take one orientation (stamp ns, quaternion) and height; False if it was rejected.

        Rejected (counted): not a unit quaternion, or a stamp not after the last one.
        """
        self.received += 1
        d = x * x + y * y + z * z + w * w - 1.0    # NaN and inf fail both comparisons
        stamps = self._stamps
        if (not -UNIT_QUATERNION_TOLERANCE <= d <= UNIT_QUATERNION_TOLERANCE
                or (stamps and stamp_ns <= stamps[-1])):
            self.rejected += 1
            return False
        height = height if math.isfinite(height) else math.nan
        if len(stamps) >= 2 * ATTITUDE_HISTORY:
            del stamps[:ATTITUDE_HISTORY], self._samples[:ATTITUDE_HISTORY]
        stamps.append(stamp_ns)
        self._samples.append(((x, y, z, w), height))
        self.stamp_ns, self._roll_pitch = stamp_ns, None   # worked out when asked
        self.height = height
        return True

    @property
    def roll_pitch(self) -> Optional[tuple]:
        """
        (roll, pitch) degrees of the latest orientation, or None before the first.

        Worked out when a frame or the diagnostics first ask, not for every sample: an imu
        at 200 Hz beside 30 Hz detections has most of its samples never asked for.
        """
        if self._roll_pitch is None and self._samples:
            self._roll_pitch = roll_pitch_deg(*self._samples[-1][0])
        return self._roll_pitch

    def waits_for(self, stamp_ns: int, max_age_s: float) -> bool:
        """Whether a frame stamped `stamp_ns` is newer than the newest orientation, within age."""
        stamps = self._stamps
        return bool(stamps) and stamps[-1] < stamp_ns <= stamps[-1] + max_age_s * 1e9

    def reject(self) -> None:
        """Count a message that carries no orientation."""
        self.received += 1
        self.rejected += 1

    def at(self, stamp_ns: int, max_age_s: float) -> Optional[tuple]:
        """
        Return (roll, pitch, height) at `stamp_ns`, or None (counted stale).

        As extract labels motion capture: the sample of that stamp, else the slerp
        of the two around it when both are within max_age_s, else the nearer one
        within max_age_s (the latest, while the next has not arrived).
        """
        stamps, samples = self._stamps, self._samples
        if stamps and stamps[-1] == stamp_ns:     # the newest: its angles worked out once
            newest = self._roll_pitch
            if newest is None:
                newest = self._roll_pitch = roll_pitch_deg(*samples[-1][0])
            self.used += 1
            return newest + (self.height,)
        i = bisect_left(stamps, stamp_ns)
        n, limit = len(stamps), max_age_s * 1e9
        if i < n and stamps[i] == stamp_ns:
            q, height = samples[i]
        elif 0 < i < n and stamp_ns - stamps[i - 1] <= limit and stamps[i] - stamp_ns <= limit:
            t0, t1 = stamps[i - 1], stamps[i]
            (q0, h0), (q1, h1) = samples[i - 1], samples[i]
            f = (stamp_ns - t0) / (t1 - t0)
            q, height = slerp(q0, q1, f), h0 + f * (h1 - h0)
        else:
            near = [k for k in (i - 1, i) if 0 <= k < n and abs(stamps[k] - stamp_ns) <= limit]
            if not near:
                self.stale += 1
                return None
            q, height = samples[min(near, key=lambda k: abs(stamps[k] - stamp_ns))]
        self.used += 1
        return roll_pitch_deg(*q) + (height,)

    def describe(self) -> str:
        """One line for the diagnostics."""
        if self.source == 'none':
            return 'none (level airframe)'
        if self.roll_pitch is None:
            return f'{self.source}: none received'
        roll, pitch = self.roll_pitch
        text = f'{self.source}: roll {roll:.2f} pitch {pitch:.2f} deg'
        return text + (f', height {self.height:.3f} m' if math.isfinite(self.height) else '')
