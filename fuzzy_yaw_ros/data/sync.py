"""Motion-capture sync and yaw labels (DESIGN.md section 1).

A `PoseTrack` holds a sliding window of one pose stream (header stamps, in
ns). `interpolate(t)` gives position (linear) and orientation (slerp) at t
from the two samples that bracket it, or the reason it cannot: before or
after the stream, or a bracketing sample more than `max_gap` away. Poses are
kept only for a window behind the newest one, so memory does not grow with
the recording's length.

Labels, model space (degrees, positive = target to the RIGHT):
    relative: theta = -wrap_to_180(degrees(atan2(dy, dx) - psi) - camera_yaw_offset_deg)
    paper:    theta = degrees(atan2(dy, dx))   (the paper's literal world bearing)
"""

import math
from bisect import bisect_left

LABEL_MODES = ('relative', 'paper')

# Why a detection got no label.
BEFORE_POSES = 'before_poses'
AFTER_POSES = 'after_poses'
POSE_GAP = 'pose_gap'
STALE_STAMP = 'stamp_older_than_pose_window'


def wrap_to_180(deg):
    """Wrap degrees into [-180, 180)."""
    return (deg + 180.0) % 360.0 - 180.0


def yaw_of_quaternion(qx, qy, qz, qw):
    """Rotation about world z (radians, CCW-positive) of an orientation quaternion."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def slerp(q0, q1, f):
    """Spherical linear interpolation between quaternions (x, y, z, w), f in [0, 1]."""
    dot = sum(a * b for a, b in zip(q0, q1))
    if dot < 0.0:  # take the short way round
        q1 = tuple(-c for c in q1)
        dot = -dot
    if not dot <= 0.9995:  # nearly parallel (or NaN): normalized lerp is exact enough
        q = [a + f * (b - a) for a, b in zip(q0, q1)]
    else:
        omega = math.acos(min(1.0, dot))
        s = math.sin(omega)
        w0 = math.sin((1.0 - f) * omega) / s
        w1 = math.sin(f * omega) / s
        q = [w0 * a + w1 * b for a, b in zip(q0, q1)]
    n = math.sqrt(sum(c * c for c in q)) or 1.0
    return tuple(c / n for c in q)


def yaw_label(p_uav, q_uav, p_ugv, mode='relative', camera_yaw_offset_deg=0.0):
    """theta in degrees, positive = target right (DESIGN.md section 1)."""
    dx = p_ugv[0] - p_uav[0]
    dy = p_ugv[1] - p_uav[1]
    bearing = math.degrees(math.atan2(dy, dx))
    if mode == 'paper':
        return bearing
    if mode != 'relative':
        raise ValueError(f'unknown label mode {mode!r}; expected one of {LABEL_MODES}')
    psi = yaw_of_quaternion(*q_uav)
    return -wrap_to_180(bearing - math.degrees(psi) - camera_yaw_offset_deg)


class PoseTrack:
    """One pose stream: monotonic header stamps (ns) and (stamp, x, y, z, qx, qy, qz, qw)."""

    def __init__(self, topic, max_gap_ns, window_ns=30_000_000_000):
        self.topic = topic
        self.max_gap_ns = max_gap_ns
        self.window_ns = window_ns
        self.stamps = []
        self.values = []
        self.head = 0  # samples before head are pruned
        self.first = None  # first stamp ever accepted
        self.count = 0

    @property
    def last(self):
        return self.stamps[-1] if len(self.stamps) > self.head else None

    @property
    def last_ever(self):
        return self.stamps[-1] if self.stamps else None

    def push(self, stamp, value):
        """Append a sample; return None, 'backwards' or 'duplicate' (not appended)."""
        last = self.last
        if last is not None and stamp <= last:
            return 'duplicate' if stamp == last else 'backwards'
        self.append((stamp,) + tuple(value))
        return None

    def append(self, sample):
        """Append (stamp, x, y, z, qx, qy, qz, qw) known to be newer than the last one."""
        if self.first is None:
            self.first = sample[0]
        self.stamps.append(sample[0])
        self.values.append(sample)
        self.count += 1

    def prune(self, keep_from):
        """Forget samples older than keep_from (ns), except the one just before it."""
        keep_from = min(keep_from, self.stamps[-1] - self.window_ns) if self.stamps else keep_from
        i = bisect_left(self.stamps, keep_from, self.head) - 1
        if i > self.head:
            self.head = i
            if self.head > 4096 and self.head * 2 > len(self.stamps):
                del self.stamps[:self.head]
                del self.values[:self.head]
                self.head = 0

    def interpolate(self, t, orientation=True):
        """((x, y, z), (qx, qy, qz, qw)) at t (ns) or (None, reason).

        orientation=False skips the slerp (the orientation is then None).
        """
        if self.first is None or t < self.first:
            return None, BEFORE_POSES
        last = self.stamps[-1]
        if t > last:
            return None, AFTER_POSES
        if t < self.stamps[self.head]:
            return None, STALE_STAMP
        i = bisect_left(self.stamps, t, self.head)
        if self.stamps[i] == t:
            v = self.values[i]
            return (v[1:4], v[4:8]), None
        t0, t1 = self.stamps[i - 1], self.stamps[i]
        if t - t0 > self.max_gap_ns or t1 - t > self.max_gap_ns:
            return None, POSE_GAP
        v0, v1 = self.values[i - 1], self.values[i]
        f = (t - t0) / (t1 - t0)
        pos = (v0[1] + f * (v1[1] - v0[1]), v0[2] + f * (v1[2] - v0[2]),
               v0[3] + f * (v1[3] - v0[3]))
        return (pos, slerp(v0[4:8], v1[4:8], f) if orientation else None), None
