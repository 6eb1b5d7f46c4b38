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
The platform in the camera features: airframe attitude, camera lever arm and height.

Six optional numbers per detection (the CSV's platform columns, NaN = unknown; docs/camera.md,
the platform). level_rays levels camera rays by the mount pitch, then roll and pitch;
lever_arm_bearing_deg takes the bearing from the body origin (the labels' reference). Without
height or offset, or for a ray at or above the horizon, the bearing stays the camera's.
"""

import math

import numpy as np

PLATFORM_COLUMNS = ('uav_roll_deg', 'uav_pitch_deg', 'camera_x_m', 'camera_y_m', 'camera_z_m',
                    'uav_z_m')
ROLL, PITCH, CAM_X, CAM_Y, CAM_Z, UAV_Z = range(6)
# Where the centre ray of a box meets its target: a ground vehicle's centre, about 0.1 m
# up (the sample's UGV: 0.125 m). Used only for the range of the lever-arm correction.
TARGET_CENTRE_HEIGHT_M = 0.125
MIN_DOWN = 1e-3          # a centre ray flatter than this meets the plane too far away
_isfinite = math.isfinite


def roll_pitch_deg(x: float, y: float, z: float, w: float) -> tuple[float, float]:
    """(roll, pitch) degrees: Z-Y-X Euler angles of an orientation (positive pitch = nose down)."""
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    s = s if s < 1.0 else 1.0           # max(-1, min(1, s)) without the two builtin calls
    pitch = math.asin(s if s > -1.0 else -1.0)      # (the same value, NaN included)
    return math.degrees(roll), math.degrees(pitch)


def unknown_platform(n: int) -> np.ndarray:
    """Return (n, 6) NaN: no platform known (today's CSVs)."""
    return np.full((n, len(PLATFORM_COLUMNS)), np.nan)


def airframe_rotation(roll_deg: np.ndarray | float, pitch_deg: np.ndarray | float,
                      mount_yaw_deg: float = 0.0) -> np.ndarray:
    """
    (N, 3, 3) R = Ry(pitch) Rx(roll): body -> heading-level frame (NaN angles are 0).

    mount_yaw_deg: a camera yawed (CCW) on the body gets Rz(-yaw) R Rz(yaw), the same
    tilt in the frame of the camera's heading (its x the camera's levelled direction).
    """
    r = np.radians(np.nan_to_num(np.asarray(roll_deg, dtype=float), nan=0.0))
    p = np.radians(np.nan_to_num(np.asarray(pitch_deg, dtype=float), nan=0.0))
    cr, sr, cp, sp = np.cos(r), np.sin(r), np.cos(p), np.sin(p)
    out = np.zeros(r.shape + (3, 3))
    out[..., 0, 0] = cp
    out[..., 0, 1] = sp * sr
    out[..., 0, 2] = sp * cr
    out[..., 1, 1] = cr
    out[..., 1, 2] = -sr
    out[..., 2, 0] = -sp
    out[..., 2, 1] = cp * sr
    out[..., 2, 2] = cp * cr
    if mount_yaw_deg:
        z = _rz(mount_yaw_deg)
        out = z.T @ out @ z
    return out


def _rz(yaw_deg: float) -> np.ndarray:
    """Return the 3x3 Rz(yaw): a CCW turn about the vertical."""
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def level_rays(xy: np.ndarray, mount_pitch_deg: float, platform: np.ndarray | None = None,
               points_per_row: int = 1, mount_yaw_deg: float = 0.0
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return (forward, right, down) components (N,) of normalised optical rays `xy` (N, 2).

    The heading-level frame: mount pitch (down positive), then the airframe's
    roll and pitch of each row of `platform` ((M, 6), M = N / points_per_row),
    in the frame of the camera's heading (mount_yaw_deg; airframe_rotation). A
    mount roll is turned out of `xy` before (core.camera.roll_rays).
    """
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    c, s = math.cos(math.radians(mount_pitch_deg)), math.sin(math.radians(mount_pitch_deg))
    # optical (x right, y down, z forward) -> camera FLU (1, -x, -y), then Ry(mount pitch)
    fwd = c - xy[:, 1] * s
    left = -xy[:, 0]
    up = -(s + xy[:, 1] * c)
    if platform is None:
        return fwd, -left, -up
    p = np.asarray(platform, dtype=float).reshape(-1, len(PLATFORM_COLUMNS))
    rot = np.repeat(airframe_rotation(p[:, ROLL], p[:, PITCH], mount_yaw_deg), points_per_row,
                    axis=0)
    v = np.einsum('nij,nj->ni', rot, np.column_stack([fwd, left, up]))
    return v[:, 0], -v[:, 1], -v[:, 2]


def levelling_coefficients(mount_pitch_deg: float, roll_deg: float, pitch_deg: float,
                           mount_yaw_deg: float) -> tuple:
    """
    ((f0, fx, fy), (r0, rx, ry), (d0, dx, dy)): level_rays of one ray, affine in (x, y).

    forward = f0 + fx x + fy y (right, down alike) for the optical ray (x, y): the
    3x3 product of level_rays (Rz(-yaw) Ry(pitch) Rx(roll) Rz(yaw) Ry(mount pitch))
    on the FLU ray (1, -x, -y), for the one-box path of a camera yawed on the body.
    """
    m = (airframe_rotation(roll_deg, pitch_deg, mount_yaw_deg)
         @ airframe_rotation(0.0, mount_pitch_deg)).tolist()
    return ((m[0][0], -m[0][1], -m[0][2]), (-m[1][0], m[1][1], m[1][2]),
            (-m[2][0], m[2][1], m[2][2]))


def lever_arm_bearing_deg(forward: np.ndarray, right: np.ndarray, down: np.ndarray,
                          platform: np.ndarray, mount_yaw_deg: float = 0.0,
                          half_height: np.ndarray | None = None) -> np.ndarray:
    """
    Return the bearing (degrees, positive right) of each centre ray from the body origin.

    forward/right/down: the heading-level centre rays (N,), in the frame of the
    camera's heading (mount_yaw_deg CCW on the body); platform (N, 6). Rows
    without the height or the offset, or whose ray does not point down, keep the
    camera's own bearing atan2(right, forward). half_height: (N,) the target's
    half-height per unit range along the ray (core.cuboid), standing on the floor:
    its centre at range t = camera height / (d + half_height), d the unit ray's
    down component; NaN or None: its centre TARGET_CENTRE_HEIGHT_M up.
    """
    own = np.degrees(np.arctan2(right, forward))
    p = np.asarray(platform, dtype=float).reshape(-1, len(PLATFORM_COLUMNS))
    offset = p[:, [CAM_X, CAM_Y, CAM_Z]]
    known = np.isfinite(offset).all(axis=1) & np.isfinite(p[:, UAV_Z]) & (down > MIN_DOWN)
    if not known.any():
        return own
    rot = airframe_rotation(p[:, ROLL], p[:, PITCH])
    arm = np.einsum('nij,nj->ni', rot, np.nan_to_num(offset))       # FLU, heading-level
    if mount_yaw_deg:
        arm = arm @ _rz(mount_yaw_deg)          # Rz(-yaw) arm: in the camera heading's frame
    height = p[:, UAV_Z] + arm[:, 2]
    with np.errstate(invalid='ignore', divide='ignore'):
        t = (height - TARGET_CENTRE_HEIGHT_M) / down
        if half_height is not None:
            norm = np.sqrt(forward * forward + right * right + down * down)
            t = np.where(np.isfinite(half_height), height / (down + half_height * norm), t)
        t = np.where(known, t, 0.0)
    ahead = arm[:, 0] + t * forward
    to_right = -arm[:, 1] + t * right
    ok = known & (t > 0)
    return np.where(ok, np.degrees(np.arctan2(to_right, ahead)), own)


def lever_arm_bearing_one(forward: float, right: float, down: float, roll_deg: float,
                          pitch_deg: float, offset: tuple | None, uav_z: float,
                          mount_yaw_deg: float = 0.0, half_height: float = math.nan) -> float:
    """
    lever_arm_bearing_deg of one centre ray (plain floats): the live node's path.

    offset: the camera's (x, y, z) in the body, or None; uav_z: the height (NaN = unknown);
    half_height: the target's per unit range (NaN: the fixed centre height).
    """
    if (offset is None or not math.isfinite(uav_z) or not down > MIN_DOWN
            or not all(math.isfinite(v) for v in offset)):
        return math.degrees(math.atan2(right, forward))
    r, p = math.radians(roll_deg), math.radians(pitch_deg)
    cr, sr, cp, sp = math.cos(r), math.sin(r), math.cos(p), math.sin(p)
    ox, oy, oz = offset
    ax = cp * ox + sp * sr * oy + sp * cr * oz        # airframe_rotation @ offset
    ay = cr * oy - sr * oz
    az = -sp * ox + cp * sr * oy + cp * cr * oz
    if mount_yaw_deg:     # Rz(-yaw): the arm in the frame of the camera's heading
        c, s = math.cos(math.radians(mount_yaw_deg)), math.sin(math.radians(mount_yaw_deg))
        ax, ay = c * ax + s * ay, c * ay - s * ax
    if _isfinite(half_height):      # the target's own centre height (core.cuboid)
        norm = math.sqrt(forward * forward + right * right + down * down)
        t = (uav_z + az) / (down + half_height * norm)
    else:
        t = (uav_z + az - TARGET_CENTRE_HEIGHT_M) / down
    if not t > 0:
        return math.degrees(math.atan2(right, forward))
    return math.degrees(math.atan2(-ay + t * right, ax + t * forward))
