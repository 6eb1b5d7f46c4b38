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
Hand-made rosbag2 recordings for tests, written with rosbags' Writer.

Messages are built from the package's default typestore (Jazzy + vision_msgs
4.x) so tests can place poses and boxes exactly where they want them.
"""

import math

from fuzzy_yaw_ros.data.simulator import latched_qos  # noqa: F401 (for the tests)
from fuzzy_yaw_ros.data.typestore import default_typestore
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin

POSE = 'geometry_msgs/msg/PoseStamped'
TRANSFORM = 'geometry_msgs/msg/TransformStamped'
CAMERA_INFO = 'sensor_msgs/msg/CameraInfo'
ROI = 'sensor_msgs/msg/RegionOfInterest'
DETECTIONS = 'vision_msgs/msg/Detection2DArray'
TF = 'tf2_msgs/msg/TFMessage'
NS = 1_000_000_000
T0 = 1_700_000_000 * NS  # an epoch-like start stamp


def _t():
    return default_typestore().types


def stamp(ns):
    return _t()['builtin_interfaces/msg/Time'](sec=int(ns // NS), nanosec=int(ns % NS))


def header(ns, frame='world'):
    return _t()['std_msgs/msg/Header'](stamp=stamp(ns), frame_id=frame)


def quat_yaw(yaw_rad):
    return _t()['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=math.sin(yaw_rad / 2),
                                                w=math.cos(yaw_rad / 2))


def pose_stamped(ns, x, y, z=1.0, yaw_rad=0.0):
    T = _t()
    pose = T['geometry_msgs/msg/Pose'](position=T['geometry_msgs/msg/Point'](x=x, y=y, z=z),
                                       orientation=quat_yaw(yaw_rad))
    return T[POSE](header=header(ns), pose=pose)


def transform_stamped(ns, x, y, z=1.0, yaw_rad=0.0, child='body'):
    T = _t()
    tf = T['geometry_msgs/msg/Transform'](
        translation=T['geometry_msgs/msg/Vector3'](x=x, y=y, z=z), rotation=quat_yaw(yaw_rad))
    return T[TRANSFORM](header=header(ns), child_frame_id=child, transform=tf)


def camera_info(ns, width=640, height=480, frame='camera', k=None):
    """Return a CameraInfo; k: (fx, fy, cx, cy) for a calibrated one (default: K of zeros)."""
    import numpy as np
    T = _t()
    K = np.zeros(9) if k is None else np.array([k[0], 0, k[2], 0, k[1], k[3], 0, 0, 1.0])
    return T[CAMERA_INFO](header=header(ns, frame), height=height, width=width,
                          distortion_model='plumb_bob', d=np.zeros(5), k=K,
                          r=np.zeros(9), p=np.zeros(12), binning_x=0, binning_y=0,
                          roi=roi(0, 0, 0, 0))


def tf_message(ns, transforms):
    """Return a TFMessage of [(parent, child, (x, y, z), (qx, qy, qz, qw)), ...]."""
    T = _t()
    out = []
    for parent, child, xyz, q in transforms:
        tf = T['geometry_msgs/msg/Transform'](
            translation=T['geometry_msgs/msg/Vector3'](x=xyz[0], y=xyz[1], z=xyz[2]),
            rotation=T['geometry_msgs/msg/Quaternion'](x=q[0], y=q[1], z=q[2], w=q[3]))
        out.append(T[TRANSFORM](header=header(ns, parent), child_frame_id=child, transform=tf))
    return T[TF](transforms=out)


def roi(x, y, w, h):
    return _t()[ROI](x_offset=x, y_offset=y, height=h, width=w, do_rectify=False)


def detection_array(ns, dets):
    """dets: [(class_id, score, cx, cy, size_x, size_y), ...]; class_id None = no results."""
    import numpy as np
    T = _t()
    out = []
    for cls, score, cx, cy, sx, sy in dets:
        results = []
        if cls is not None:
            pose = T['geometry_msgs/msg/PoseWithCovariance'](
                pose=T['geometry_msgs/msg/Pose'](
                    position=T['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=0.0),
                    orientation=quat_yaw(0.0)),
                covariance=np.zeros(36))
            results.append(T['vision_msgs/msg/ObjectHypothesisWithPose'](
                hypothesis=T['vision_msgs/msg/ObjectHypothesis'](class_id=cls, score=score),
                pose=pose))
        center = T['vision_msgs/msg/Pose2D'](position=T['vision_msgs/msg/Point2D'](x=cx, y=cy),
                                             theta=0.0)
        out.append(T['vision_msgs/msg/Detection2D'](
            header=header(ns, 'camera'), results=results,
            bbox=T['vision_msgs/msg/BoundingBox2D'](center=center, size_x=sx, size_y=sy),
            id=''))
    return T[DETECTIONS](header=header(ns, 'camera'), detections=out)


def serialize(msg):
    return default_typestore().serialize_cdr(msg, msg.__msgtype__)


def write_bag(path, messages, storage='mcap', compression=None, types=None, qos=None):
    """
    Write [(topic, log_time_ns, msg), ...] (or (topic, log_ns, raw_bytes, msgtype)).

    storage: 'mcap' or 'sqlite3'; compression: None, 'file' or 'message' (zstd);
    qos: {topic: [Qos, ...]} offered profiles (default none recorded).
    """
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    store = default_typestore()
    writer = Writer(path, version=9, storage_plugin=plugin)
    if compression:
        mode = {'file': CompressionMode.FILE, 'message': CompressionMode.MESSAGE}[compression]
        writer.set_compression(mode, CompressionFormat.ZSTD)
    with writer:
        cons = {}
        for item in messages:
            topic, log_ns, msg = item[:3]
            msgtype = item[3] if len(item) > 3 else msg.__msgtype__
            if topic not in cons:
                cons[topic] = writer.add_connection(
                    topic, msgtype, typestore=store,
                    offered_qos_profiles=(qos or {}).get(topic, ()))
            data = (msg if isinstance(msg, (bytes, bytearray))
                    else store.serialize_cdr(msg, msgtype))
            writer.write(cons[topic], log_ns, data)
    return path


def scene(seconds=1.0, uav=(0.0, 0.0, 0.0), ugv=(3.0, -1.0), pose_hz=100, det_hz=30,
          boxes=(('ugv', 0.9, 400.0, 240.0, 80.0, 60.0),), pose_kind='pose',
          latency_ns=20_000_000, uav_topic='/vicon/uav/uav', ugv_topic='/vicon/ugv/ugv',
          camera=True, ugv_velocity=(0.0, 0.0)):
    """
    Messages of a static (or constant-velocity UGV) scene.

    uav: (x, y, yaw_rad); ugv: (x, y) at t=0. Detections carry their capture
    stamp; the bag receive time is the stamp plus latency_ns.
    """
    make = pose_stamped if pose_kind == 'pose' else transform_stamped
    msgs = []
    n_pose = int(seconds * pose_hz)
    for i in range(n_pose + 1):
        t = T0 + i * NS // pose_hz
        dt = (t - T0) / NS
        msgs.append((uav_topic, t + 2_000_000, make(t, uav[0], uav[1], 1.5, uav[2])))
        msgs.append((ugv_topic, t + 3_000_000,
                     make(t, ugv[0] + ugv_velocity[0] * dt, ugv[1] + ugv_velocity[1] * dt,
                          0.2, 0.0)))
    if camera:
        msgs.append(('/camera/camera_info', T0, camera_info(T0)))
    n_det = int(seconds * det_hz)
    for i in range(1, n_det):
        t = T0 + i * NS // det_hz
        msgs.append(('/detections', t + latency_ns, detection_array(t, list(boxes))))
    msgs.sort(key=lambda m: m[1])
    return msgs


from pathlib import Path  # noqa: E402, I100

# rosbag2's own test bags, carried in the repository (see real_bags/README.md).
REAL_BAGS = Path(__file__).resolve().parent / 'real_bags'
