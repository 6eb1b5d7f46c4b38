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


"""The simulator's bag writer: a Simulation as an MCAP or sqlite3 rosbag2, written atomically."""

from collections.abc import Callable
from dataclasses import asdict
import json
import math
import os
from pathlib import Path
import shutil
import tempfile
from typing import Any, TYPE_CHECKING

import numpy as np

from .csv_io import write_rows_csv
from .sim_scene import quat_zyx
from ..atomic import replace_directory
from ..errors import SettingsError
from ..msgtypes import (CAMERA_INFO, DETECTION_ARRAY, IMU, POSE_STAMPED, ROI, TF_MESSAGE,
                        TRANSFORM_STAMPED)

if TYPE_CHECKING:
    from rosbags.interfaces import Qos

WORLD_FRAME = 'world'
CAMERA_FRAME = 'camera_optical_frame'
BODY_FRAME = 'base_link'             # the UAV body, root of the /tf_static camera mount
CAMERA_LINK_FRAME = 'camera_link'    # the camera body: x forward, y left, z up
# camera_link -> optical frame (x right, y down, z forward): the REP-103 '_optical'
# rotation, rpy (-90, 0, -90) deg, as (x, y, z, w).
OPTICAL_QUATERNION = (-0.5, 0.5, -0.5, 0.5)
CUSTOM_DATA_KEY = 'fuzzy_yaw_ros.simulator'
# Settings added after the shipped sample was made: in custom_data only when not the default.
RECORDED_WHEN_SET = {'distortion_model': 'plumb_bob'}


def _epoch_ns(epoch):
    whole = math.floor(epoch)
    return int(whole) * 10**9 + int(round((epoch - whole) * 1e9))


def _ns(seconds, epoch):
    """Absolute nanoseconds of `seconds` since the session start (an exact integer)."""
    return _epoch_ns(epoch) + int(round(float(seconds) * 1e9))


def _stamp_text(ns):
    return f'{ns // 10**9}.{ns % 10**9:09d}'


class _Messages:
    """Builds the ROS messages of a Simulation with rosbags' typestore types."""

    def __init__(self, store, cfg):
        self.t = store.types
        self.cfg = cfg

    def header(self, ns, frame_id):
        return self.t['std_msgs/msg/Header'](
            stamp=self.t['builtin_interfaces/msg/Time'](sec=ns // 10**9, nanosec=ns % 10**9),
            frame_id=frame_id)

    def transform(self, ns, parent, child, xyz, q):
        """Return a TransformStamped: child's pose in parent, q = (x, y, z, w)."""
        t = self.t
        return t['geometry_msgs/msg/TransformStamped'](
            header=self.header(ns, parent), child_frame_id=child,
            transform=t['geometry_msgs/msg/Transform'](
                translation=t['geometry_msgs/msg/Vector3'](x=xyz[0], y=xyz[1], z=xyz[2]),
                rotation=t['geometry_msgs/msg/Quaternion'](x=q[0], y=q[1], z=q[2], w=q[3])))

    def pose(self, ns, pos, ypr, child):
        q = quat_zyx(*ypr)
        t = self.t
        if self.cfg.pose_type == 'transform':
            return self.transform(ns, WORLD_FRAME, child, pos, q)
        return t['geometry_msgs/msg/PoseStamped'](
            header=self.header(ns, WORLD_FRAME),
            pose=t['geometry_msgs/msg/Pose'](
                position=t['geometry_msgs/msg/Point'](x=pos[0], y=pos[1], z=pos[2]),
                orientation=t['geometry_msgs/msg/Quaternion'](x=q[0], y=q[1], z=q[2], w=q[3])))

    def detections(self, ns, dets):
        t = self.t
        header = self.header(ns, CAMERA_FRAME)
        zero_pose = t['geometry_msgs/msg/PoseWithCovariance'](
            pose=t['geometry_msgs/msg/Pose'](
                position=t['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=0.0),
                orientation=t['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0)),
            covariance=np.zeros(36))
        out = []
        for class_id, score, (x1, y1, x2, y2) in dets:
            hyp = t['vision_msgs/msg/ObjectHypothesisWithPose'](
                hypothesis=t['vision_msgs/msg/ObjectHypothesis'](class_id=class_id, score=score),
                pose=zero_pose)
            bbox = t['vision_msgs/msg/BoundingBox2D'](
                center=t['vision_msgs/msg/Pose2D'](
                    position=t['vision_msgs/msg/Point2D'](x=(x1 + x2) / 2.0, y=(y1 + y2) / 2.0),
                    theta=0.0),
                size_x=x2 - x1, size_y=y2 - y1)
            out.append(t['vision_msgs/msg/Detection2D'](header=header, results=[hyp], bbox=bbox,
                                                        id=''))
        return t['vision_msgs/msg/Detection2DArray'](header=header, detections=out)

    def roi(self, box):
        x1, y1, x2, y2 = box
        xo, yo = int(math.floor(x1)), int(math.floor(y1))
        return self.t['sensor_msgs/msg/RegionOfInterest'](
            x_offset=xo, y_offset=yo, width=int(math.ceil(x2)) - xo,
            height=int(math.ceil(y2)) - yo, do_rectify=False)

    def tf_static(self, ns):
        """Return the camera mount: base_link <- camera_link <- camera_optical_frame."""
        cfg = self.cfg
        mount = quat_zyx(math.radians(cfg.camera_yaw_offset_deg),
                         math.radians(cfg.camera_pitch_deg), 0.0)
        return self.t[TF_MESSAGE](transforms=[
            self.transform(ns, BODY_FRAME, CAMERA_LINK_FRAME, cfg.camera_offset_m, mount),
            self.transform(ns, CAMERA_LINK_FRAME, CAMERA_FRAME, (0.0, 0.0, 0.0),
                           OPTICAL_QUATERNION)])

    def imu(self, ns, ypr, rate_z):
        """Return a sensor_msgs/Imu: the body's attitude and its yaw rate (x, y rates 0)."""
        t = self.t
        q = quat_zyx(*ypr)
        vec = t['geometry_msgs/msg/Vector3']
        no_estimate = np.zeros(9)
        no_estimate[0] = -1.0     # REP-145: no linear acceleration
        return t['sensor_msgs/msg/Imu'](
            header=self.header(ns, BODY_FRAME),
            orientation=t['geometry_msgs/msg/Quaternion'](x=q[0], y=q[1], z=q[2], w=q[3]),
            orientation_covariance=np.zeros(9), angular_velocity=vec(x=0.0, y=0.0, z=rate_z),
            angular_velocity_covariance=np.zeros(9),
            linear_acceleration=vec(x=0.0, y=0.0, z=0.0),
            linear_acceleration_covariance=no_estimate)

    def camera_info(self, ns):
        cfg = self.cfg
        k = cfg.camera_matrix
        p = np.hstack([k, np.zeros((3, 1))])
        return self.t['sensor_msgs/msg/CameraInfo'](
            header=self.header(ns, CAMERA_FRAME), height=int(cfg.image_size[1]),
            width=int(cfg.image_size[0]), distortion_model=cfg.distortion_model,
            d=np.asarray(cfg.distortion, dtype=float), k=k.ravel(), r=np.eye(3).ravel(),
            p=p.ravel(), binning_x=0, binning_y=0,
            roi=self.t['sensor_msgs/msg/RegionOfInterest'](x_offset=0, y_offset=0, height=0,
                                                           width=0, do_rectify=False))


TOPIC_KEYS = ('uav_pose', 'ugv_pose', 'camera_info', 'detections', 'roi', 'imu')
IMU_TOPIC = '/imu'    # the Imu topic of a Simulation with gyro_z (unless topics names one)


def _epoch_ns_array(seconds, epoch):
    return _epoch_ns(epoch) + np.round(np.asarray(seconds, dtype=float) * 1e9).astype(np.int64)


def _events(sim):
    """
    (receive ns, topic index into TOPIC_KEYS, item index) arrays, in receive order.

    Kept as integer arrays (messages are built while writing) so that long
    sessions need little memory.
    """
    cfg, e0 = sim.config, sim.config.start_epoch
    n_pose, n_frames = len(sim.pose_t), len(sim.frame_t)
    frames = np.arange(n_frames)
    has_ugv = np.isfinite(sim.ugv_box[:, 0])
    recv, kind, index = [], [], []

    def add(times_ns, key, idx):
        recv.append(np.asarray(times_ns, dtype=np.int64))
        kind.append(np.full(len(idx), TOPIC_KEYS.index(key), dtype=np.int8))
        index.append(np.asarray(idx, dtype=np.int64))

    add(_epoch_ns_array(sim.uav_recv, e0), 'uav_pose', np.arange(n_pose))
    add(_epoch_ns_array(sim.ugv_recv, e0), 'ugv_pose', np.arange(n_pose))
    det_recv = _epoch_ns_array(sim.frame_recv, e0)
    if cfg.detection_array:
        keep = frames if cfg.empty_frames else frames[[bool(d) for d in sim.detections]]
        add(det_recv[keep], 'detections', keep)
    if cfg.roi:
        add(det_recv[has_ugv] + 100_000, 'roi', frames[has_ugv])
    if cfg.camera_info_every:
        keep = frames[frames % cfg.camera_info_every == 0]
        add(_epoch_ns_array(sim.info_recv, e0)[keep], 'camera_info', keep)
    if sim.gyro_z is not None:   # the gyro, received as sampled
        add(_epoch_ns_array(sim.pose_t, e0), 'imu', np.arange(n_pose))
    recv, kind, index = (np.concatenate(a) for a in (recv, kind, index))
    order = np.lexsort((index, kind, recv))
    return recv[order], kind[order], index[order]


def _message(sim, build, key, i):
    """Return the message of `key` number `i` (a pose sample or a camera frame)."""
    e0 = sim.config.start_epoch
    if key in ('uav_pose', 'ugv_pose'):
        pos, ypr = sim.uav_meas if key == 'uav_pose' else sim.ugv_meas
        child = 'vicon/uav/uav' if key == 'uav_pose' else 'vicon/ugv/ugv'
        return build.pose(_ns(sim.pose_t[i], e0), pos[i], ypr[i], child)
    if key == 'imu':
        return build.imu(_ns(sim.pose_t[i], e0), sim.uav_truth[1][i], float(sim.gyro_z[i]))
    stamp = _ns(sim.frame_stamp[i], e0)
    if key == 'detections':
        return build.detections(stamp, sim.detections[i])
    if key == 'roi':
        return build.roi(sim.ugv_box[i])
    return build.camera_info(stamp)


def _topic(cfg, key):
    return cfg.topics.get(key, IMU_TOPIC) if key == 'imu' else cfg.topics[key]


def _compression(storage, compression):
    from rosbags.rosbag2 import CompressionMode

    if compression == 'auto':
        compression = 'storage' if storage == 'mcap' else 'none'
    if compression == 'storage' and storage != 'mcap':
        raise SettingsError("compression 'storage' (zstd chunks) needs storage 'mcap'; "
                            "use 'message' or 'file' for sqlite3")
    return compression, {'none': CompressionMode.NONE, 'storage': CompressionMode.STORAGE,
                         'message': CompressionMode.MESSAGE, 'file': CompressionMode.FILE}[
                             compression]


def write_bag(sim: Any, out: str | os.PathLike, storage: str = 'mcap',
              compression: str = 'auto', force: bool = False,
              progress: Callable[..., Any] | None = None,
              tf_static: str | None = None) -> dict[str, int]:
    """
    Write `sim` (a simulator.Simulation) as a rosbag2 directory at `out`, atomically.

    Returns {topic: count}.

    progress: a bar factory (fuzzy_yaw_ros.progress) or None. tf_static: a topic
    on which to record the camera mount first (one TFMessage, transient-local
    as tf2's static broadcaster offers it); None writes none.
    """
    from rosbags.rosbag2 import CompressionFormat, StoragePlugin, Writer

    from .typestore import default_typestore

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SettingsError(f'{out}: exists and is not a directory')
    if out.is_dir() and any(out.iterdir()) and not force:
        raise SettingsError(f'{out}: directory exists and is not empty (--force replaces it)')
    compression, mode = _compression(storage, compression)
    cfg = sim.config
    store = default_typestore()
    build = _Messages(store, cfg)
    pose_type = TRANSFORM_STAMPED if cfg.pose_type == 'transform' else POSE_STAMPED
    types = {'detections': DETECTION_ARRAY, 'roi': ROI, 'camera_info': CAMERA_INFO,
             'uav_pose': pose_type, 'ugv_pose': pose_type, 'imu': IMU}
    recv, kind, index = _events(sim)

    parent = out.absolute().parent
    parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f'.{out.name}.', suffix='.tmp', dir=parent))
    try:
        bag = staging / out.name
        writer = Writer(bag, version=Writer.VERSION_LATEST,
                        storage_plugin=StoragePlugin[storage.upper()])
        if compression != 'none':
            writer.set_compression(mode, CompressionFormat.ZSTD)
        writer.set_custom_data(CUSTOM_DATA_KEY, json.dumps(config_record(cfg), sort_keys=True))
        counts: dict[str, int] = {}
        with writer:
            connections = {}
            present = set(kind.tolist())
            for code, key in enumerate(TOPIC_KEYS):
                if code in present:
                    connections[key] = writer.add_connection(_topic(cfg, key), types[key],
                                                             typestore=store)
            if tf_static:
                con = writer.add_connection(tf_static, TF_MESSAGE,
                                            typestore=store, offered_qos_profiles=[latched_qos()])
                start = _epoch_ns(cfg.start_epoch)
                writer.write(con, min([start] + recv[:1].tolist()), store.serialize_cdr(
                    build.tf_static(start), TF_MESSAGE))
                counts[tf_static] = 1
            bar = progress(total=len(recv), desc='writing', unit='msg') if progress else None
            for recv_ns, code, i in zip(recv.tolist(), kind.tolist(), index.tolist()):
                key = TOPIC_KEYS[code]
                writer.write(connections[key], recv_ns,
                             store.serialize_cdr(_message(sim, build, key, i), types[key]))
                topic = _topic(cfg, key)
                counts[topic] = counts.get(topic, 0) + 1
                if bar is not None:
                    bar.update(1)
            if bar is not None:
                bar.close()
        if storage == 'mcap':  # rosbags writes CRCs of 0: a flipped byte would go unseen
            from .bag.mcap_crc import add_crcs
            for f in bag.glob('*.mcap'):
                add_crcs(f)
        replace_directory(bag, out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return counts


def latched_qos() -> 'Qos':
    """Return the QoS of tf2's static broadcaster: reliable, transient local, depth 1."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)
    never = QosTime(sec=0, nsec=0)
    return Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
               never, never, QosLiveliness.AUTOMATIC, never, False)


def config_record(cfg: Any) -> dict:
    """JSON-ready settings, with what a user needs to label the bag spelled out."""
    record = asdict(cfg)
    for name, default in RECORDED_WHEN_SET.items():   # older bags stay the same bytes
        if record[name] == default:
            del record[name]
    record['hfov_deg'] = cfg.hfov_deg
    record['label_hint'] = (f'relative labels: --camera-yaw-offset {cfg.camera_yaw_offset_deg:g}'
                            f' (camera mounting yaw, CCW-positive)')
    record['clock_note'] = ('detection and CameraInfo stamps = capture time on the VICON clock'
                            + (f' + {cfg.camera_clock_offset_ms:g} ms offset'
                               if cfg.camera_clock_offset_ms else ' (no offset)'))
    return record


def write_truth_csv(sim: Any, path: str | os.PathLike) -> int:
    """Per published UGV detection: the box and the bearing from the noise-free state."""
    w, h = sim.config.image_size
    rows = []
    for k in np.flatnonzero(np.isfinite(sim.ugv_box[:, 0])):
        x1, y1, x2, y2 = sim.ugv_box[k]
        rows.append({'stamp': _stamp_text(_ns(sim.frame_stamp[k], sim.config.start_epoch)),
                     'x1': repr(float(x1)), 'y1': repr(float(y1)), 'x2': repr(float(x2)),
                     'y2': repr(float(y2)), 'image_width': str(w), 'image_height': str(h),
                     'yaw_deg': repr(float(sim.truth_bearing_deg[k])),
                     'visible_fraction': repr(float(sim.visible_fraction[k]))})
    write_rows_csv(path, ['stamp', 'x1', 'y1', 'x2', 'y2', 'image_width', 'image_height',
                          'yaw_deg', 'visible_fraction'], rows)
    return len(rows)
