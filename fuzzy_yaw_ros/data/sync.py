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
Motion-capture sync and yaw labels (docs/conventions.md, angles and signs).

PoseTrack keeps a sliding window of one pose stream; interpolate(t) gives position (linear)
and orientation (slerp) at t, or why it cannot (docs/trainer.md, reading recordings).
"""

from bisect import bisect_left
from collections.abc import Sequence
import math

from ..core.conventions import LABEL_MODES

Quaternion = tuple[float, float, float, float]   # (x, y, z, w)

# Why a detection got no label.
BEFORE_POSES = 'before_poses'
AFTER_POSES = 'after_poses'
POSE_GAP = 'pose_gap'
STALE_STAMP = 'stamp_older_than_pose_window'
INVALID_POSE = 'invalid_pose'
# |q|^2 of a real orientation: 1 up to the recorder's rounding (float32 is 1e-7).
UNIT_QUATERNION_TOLERANCE = 0.01


def wrap_to_180(deg: float) -> float:
    """Wrap degrees into [-180, 180)."""
    return (deg + 180.0) % 360.0 - 180.0


def yaw_of_quaternion(qx: float, qy: float, qz: float, qw: float) -> float:
    """Rotation about world z (radians, CCW-positive) of an orientation quaternion."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def slerp(q0: Sequence[float], q1: Sequence[float], f: float) -> Quaternion:
    """
    Spherical linear interpolation between quaternions (x, y, z, w), f in [0, 1].

    Written out per component (the trainer calls it per detection). The sums run
    left to right, as sum() does on Python 3.11 (3.12's sum() compensates), so the
    labels the shipped models were fitted on are reproduced to the bit.
    """
    ax, ay, az, aw = q0
    bx, by, bz, bw = q1
    dot = ax * bx + ay * by + az * bz + aw * bw
    if dot < 0.0:  # take the short way round
        bx, by, bz, bw = -bx, -by, -bz, -bw
        dot = -dot
    if not dot <= 0.9995:  # nearly parallel (or NaN): normalized lerp is exact enough
        x, y, z, w = ax + f * (bx - ax), ay + f * (by - ay), az + f * (bz - az), aw + f * (bw - aw)
    else:
        omega = math.acos(min(1.0, dot))
        s = math.sin(omega)
        w0 = math.sin((1.0 - f) * omega) / s
        w1 = math.sin(f * omega) / s
        x, y, z, w = w0 * ax + w1 * bx, w0 * ay + w1 * by, w0 * az + w1 * bz, w0 * aw + w1 * bw
    n = math.sqrt(x * x + y * y + z * z + w * w) or 1.0
    return (x / n, y / n, z / n, w / n)


def yaw_label(p_uav: Sequence[float], q_uav: Sequence[float], p_ugv: Sequence[float],
              mode: str = 'relative', camera_yaw_offset_deg: float = 0.0) -> float:
    """Return theta in degrees, positive = target right (docs/conventions.md)."""
    dx = p_ugv[0] - p_uav[0]
    dy = p_ugv[1] - p_uav[1]
    bearing = math.degrees(math.atan2(dy, dx))
    if mode == 'paper':
        return bearing
    if mode != 'relative':
        raise ValueError(f'unknown label mode {mode!r}; expected one of {LABEL_MODES}')
    return _relative(bearing, yaw_of_quaternion(*q_uav), camera_yaw_offset_deg)


def relative_bearing_deg(dx: float, dy: float, psi: float,
                         camera_yaw_offset_deg: float = 0.0) -> float:
    """Return the model-space label from a displacement and the UAV heading psi (radians, CCW)."""
    return _relative(math.degrees(math.atan2(dy, dx)), psi, camera_yaw_offset_deg)


def _relative(bearing_deg, psi, camera_yaw_offset_deg):
    return -wrap_to_180(bearing_deg - math.degrees(psi) - camera_yaw_offset_deg)


def is_pose(value: Sequence[float]) -> bool:
    """(x, y, z, qx, qy, qz, qw) with a finite position and a unit quaternion."""
    x, y, z, qx, qy, qz, qw = value
    norm2 = qx * qx + qy * qy + qz * qz + qw * qw
    return (abs(norm2 - 1.0) <= UNIT_QUATERNION_TOLERANCE
            and math.isfinite(x) and math.isfinite(y) and math.isfinite(z))


class PoseTrack:
    """
    One pose stream: monotonic header stamps (ns) and their (x, y, z, qx, qy, qz, qw).

    `stamps` and `values` are parallel lists; entries before `head` are
    pruned (kept until a bulk delete, so pruning stays cheap).
    """

    def __init__(self, topic: str, max_gap_ns: int, window_ns: int = 30_000_000_000):
        self.topic = topic
        self.max_gap_ns = max_gap_ns
        self.window_ns = window_ns
        self.stamps: list[int] = []
        self.values: list[tuple[float, ...]] = []
        self.head = 0  # samples before head are pruned
        self.first: int | None = None  # first stamp ever accepted
        self.deleted = 0  # samples deleted from the front of the lists

    @property
    def count(self) -> int:
        """Return samples accepted so far."""
        return self.deleted + len(self.stamps)

    @property
    def last(self) -> int | None:
        return self.stamps[-1] if len(self.stamps) > self.head else None

    @property
    def last_ever(self) -> int | None:
        return self.stamps[-1] if self.stamps else None

    def push(self, stamp: int, value: Sequence[float]) -> str | None:
        """Append a sample; return None, 'backwards' or 'duplicate' (not appended)."""
        last = self.last
        if last is not None and stamp <= last:
            return 'duplicate' if stamp == last else 'backwards'
        self.append(stamp, tuple(value))
        return None

    def append(self, stamp: int, value: tuple[float, ...]) -> None:
        """Append stamp (ns) and (x, y, z, qx, qy, qz, qw) known to be newer than the last."""
        if self.first is None:
            self.first = stamp
        self.stamps.append(stamp)
        self.values.append(value)

    def prune(self, keep_from: int) -> None:
        """Forget samples older than keep_from (ns), except the one just before it."""
        keep_from = min(keep_from, self.stamps[-1] - self.window_ns) if self.stamps else keep_from
        i = bisect_left(self.stamps, keep_from, self.head) - 1
        if i > self.head:
            self.head = i
            if self.head > 4096 and self.head * 2 > len(self.stamps):
                del self.stamps[:self.head]
                del self.values[:self.head]
                self.deleted += self.head
                self.head = 0

    def interpolate(self, t: int, orientation: bool = True) -> tuple:
        """
        ((x, y, z), (qx, qy, qz, qw)) at t (ns) or (None, reason).

        orientation=False skips the slerp (the orientation is then None).
        """
        first = self.first
        if first is None or t < first:
            return None, BEFORE_POSES
        stamps = self.stamps
        if t > stamps[-1]:
            return None, AFTER_POSES
        head = self.head
        if t < stamps[head]:
            return None, STALE_STAMP
        i = bisect_left(stamps, t, head)
        t1 = stamps[i]
        if t1 == t:
            v = self.values[i]
            if not is_pose(v):
                return None, INVALID_POSE
            return (v[0:3], v[3:7]), None
        t0 = stamps[i - 1]
        gap = self.max_gap_ns
        if t - t0 > gap or t1 - t > gap:
            return None, POSE_GAP
        values = self.values
        v0, v1 = values[i - 1], values[i]
        if not (is_pose(v0) and is_pose(v1)):
            return None, INVALID_POSE
        f = (t - t0) / (t1 - t0)
        pos = (v0[0] + f * (v1[0] - v0[0]), v0[1] + f * (v1[1] - v0[1]),
               v0[2] + f * (v1[2] - v0[2]))
        return (pos, slerp(v0[3:7], v1[3:7], f) if orientation else None), None
