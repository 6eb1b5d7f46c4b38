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
What a replay sends, and what the node should answer.

Reads the recording once: the messages to publish in log-time order
(PlannedMessage), the frames the node must answer with the box it will choose
(PlannedFrame, predicted by the node's own live pipeline run with the node's own
parameters: prediction and the gated association included, on the clock the node
will have), and the references the answers are compared with (the core batch
model; the motion-capture labels). How replay runs and why: docs/replay.md.
"""

import collections
import math
import sys
from typing import Any, NamedTuple, Optional

import numpy as np

from ..core import box_features
from ..core.camera import camera_features, CameraModel
from ..core.conventions import TO_RIGHT
from ..core.features import model_inputs
from ..data.bag import (CAMERA_INFO, decode_camera_info, decode_region_of_interest,
                        deserializer_for, fast_decoder, iter_raw_messages, open_bag,
                        package_and_name, ROI, TF_MESSAGE)
from ..data.bag.decoders import FAST_TYPES
from ..data.bag.extractors import generic_tf_message
from ..data.bag.text import one_line
from ..data.cameras import is_camera_model
from ..data.limits import DEFAULT_MAX_MESSAGE_BYTES
from ..data.recording.topics import POSE_TYPES
from ..detection_types import BY_MSGTYPE, candidates_from_roi, detection_stamp_ns, msgtypes_text
from ..errors import BagReadError, DataFileError
from ..live import default_settings, from_output, LivePipeline, SETTINGS
from ..live.mount import MAX_HELD_FRAMES
from ..live.pipeline import COASTING
from ..msgtypes import DETECTION_ARRAY, HOW_TO_GET, IMU

# The node input a planned message feeds (PlannedMessage.node_input).
CAMERA_INFO_IN = 'camera_info'   # raw CameraInfo, as recorded
DETECTIONS_IN = 'detections'     # raw detections, as recorded
ROI_IN = 'detections/roi'        # the frame's target box as a RegionOfInterest
TF_STATIC_IN = 'tf_static'       # the recording's /tf_static (raw TFMessage), sent first
ODOM_IN = 'odom'                 # the UAV's motion-capture pose, sent as nav_msgs/Odometry
IMU_IN = 'imu'                   # raw Imu, as recorded (replay --prediction: the gyro)
# yaw_node's target-timeout timer period on its clock (ros/yaw_node.py: every 0.05 s).
LOST_CHECK_NS = 50_000_000


class PlannedMessage(NamedTuple):
    """One message to publish, at its recording (log) time."""

    log_ns: int
    node_input: str  # the node's input it feeds: CAMERA_INFO_IN, DETECTIONS_IN or ROI_IN
    payload: object  # the raw CDR bytes, or the (x1, y1, x2, y2) box of a RegionOfInterest


class PlannedFrame(NamedTuple):
    """A detection frame the node must answer, and what the offline reference needs."""

    stamp_ns: int
    box: Optional[tuple]        # the target box the node chose, (x1, y1, x2, y2) px; None: coasted
    image_size: tuple           # (W, H) in force
    message_index: int          # its message in the plan
    camera: Optional[CameraModel]   # the calibrated camera in force (pitch applied), if any
    own_camera: bool            # whether the model was fitted on that camera
    # (roll, pitch, camera offset or None, height) the node levels the frame with, or None
    platform: Optional[tuple] = None
    value: float = math.nan     # the answer the node's pipeline gave (model degrees, + = right)
    coasted: bool = False       # gated: answered from the track's prediction, without a box


class Plan(NamedTuple):
    """What replay sends (PlannedMessages, in recording order) and what the node answers."""

    messages: list[PlannedMessage]
    frames: list[PlannedFrame]   # every frame the node answers, in order
    tf_mount: bool = False       # whether the pipeline levelled the frames with /tf_static's mount


def recorded_topics(bags: Any, config: Any, max_bytes: int = DEFAULT_MAX_MESSAGE_BYTES
                    ) -> tuple[str, str, Optional[str]]:
    """Find (detection topic, its type, camera info topic or None) present in all bags."""
    found: dict[str, str] = {}
    for path in bags:
        with open_bag(path, salvage=config.salvage, max_message_bytes=max_bytes) as bag:
            for t in bag.topics():
                found.setdefault(t.name, t.msgtype)
    det: Optional[tuple[str, str]] = None
    for name in (config.detections_topic, config.roi_topic):
        if found.get(name, '') in NODE_DETECTION_TYPE:
            det = (name, found[name])
            break
    if det is None:
        raise DataFileError(f'{", ".join(map(str, bags))}: no {config.detections_topic} '
                            f'({msgtypes_text(True)}) or {config.roi_topic} '
                            f'({msgtypes_text(False)}) topic')
    cam = (config.camera_info_topic if found.get(config.camera_info_topic) == CAMERA_INFO
           else None)
    if cam is None and not config.image_size:
        raise DataFileError(f'{", ".join(map(str, bags))}: no {config.camera_info_topic} '
                            f'({CAMERA_INFO}); give --image-size W H')
    return det[0], det[1], cam


def recorded_imu_topic(bags: Any, config: Any, max_bytes: int = DEFAULT_MAX_MESSAGE_BYTES
                       ) -> Optional[str]:
    """Return the recording's sensor_msgs/Imu topic (/imu first, else the first by name)."""
    found: set[str] = set()
    for path in bags:
        with open_bag(path, salvage=config.salvage, max_message_bytes=max_bytes) as bag:
            found.update(t.name for t in bag.topics() if t.msgtype == IMU)
    return '/imu' if '/imu' in found else min(found, default=None)


# Recorded detection type -> the node's detection_type.
NODE_DETECTION_TYPE = {msgtype: t.name for msgtype, t in BY_MSGTYPE.items()}


# A RegionOfInterest has no stamp: the UAV's poses cannot be matched to its frames.
ROI_WITHOUT_POSES = ("note: a RegionOfInterest has no stamp to find the UAV's motion capture at: "
                     'its poses are not sent, and the camera model answers without the '
                     "airframe's attitude and height (live and offline alike; evaluate, on the "
                     'recording, has them)')


def roi_notice(det_type: str, roi_given: bool) -> str:
    """Return the line that says why replay sends RegionOfInterest boxes, and what instead."""
    if roi_given:
        return ("note: sending each frame's target box as sensor_msgs/msg/RegionOfInterest "
                '(integer pixels) because --roi was given')
    if det_type == ROI:
        return ('note: the recording has sensor_msgs/msg/RegionOfInterest boxes: sending '
                "each frame's target box as recorded (integer pixels)")
    package, name = package_and_name(det_type)
    return (f"note: {package} is not importable here, so replay sends each frame's target "
            f'box as sensor_msgs/msg/RegionOfInterest (integer pixels) instead of the recorded '
            f'{package}/msg/{name}; to send {name}: {HOW_TO_GET[package]}')


def platform_topics(bags: Any, config: Any, model: Any, send_roi: bool,
                    max_bytes: int = DEFAULT_MAX_MESSAGE_BYTES
                    ) -> tuple[Optional[str], Optional[tuple[str, str]]]:
    """
    (/tf_static topic or None, (UAV pose topic, type) or None) that replay sends the node.

    A camera model's: the mount and the motion-capture attitude and height are what its
    features were extracted with (a RegionOfInterest has no stamp to find them at).
    """
    if not is_camera_model(model):
        return None, None
    found: dict[str, str] = {}
    for path in bags:
        with open_bag(path, salvage=config.salvage, max_message_bytes=max_bytes) as bag:
            for t in bag.topics():
                found.setdefault(t.name, t.msgtype)
    tf = config.tf_static_topic if found.get(config.tf_static_topic) == TF_MESSAGE else None
    pose = config.uav_pose_topic
    return tf, (pose, found[pose]) if found.get(pose) in POSE_TYPES and not send_roi else None


def plan_messages(bags: Any, det_topic: str, det_type: str, cam_topic: Optional[str],
                  image_size: Any, send_roi: bool, settings: dict[str, Any], model: Any,
                  salvage: bool = False, max_bytes: int = DEFAULT_MAX_MESSAGE_BYTES,
                  losses: Optional[list[str]] = None,
                  platform: tuple[Optional[str], Optional[tuple[str, str]]] = (None, None),
                  imu_topic: Optional[str] = None,
                  node_params: Optional[dict[str, Any]] = None) -> Plan:
    """
    Plan the messages to send and, per detection frame, what the node should answer.

    Returns a Plan: messages are PlannedMessages in recording order; frames are a
    PlannedFrame for every frame the node answers (a target, or a gated track
    coasting), in order: the node answers exactly these, in this order; tf_mount,
    whether a /tf_static camera mount was in force (the node must have it too).
    The answer is predicted by the node's own live pipeline run with the node's
    parameters (`node_params`, default node_settings'), on the recording's clock
    when the node runs on it (use_sim_time: its tracker and target timeout then
    follow the log times), the gyro of `imu_topic` included.

    salvage: as extract --salvage, damaged recordings are read up to the damage
    and messages that cannot be decoded are not sent; each loss is appended to
    `losses` as one line. Without it, either is a one-line error. platform:
    platform_topics' (/tf_static first, the UAV poses in their place). imu_topic: a
    sensor_msgs/Imu topic whose messages go out too (IMU_IN, raw as recorded).
    """
    tf_topic, pose = platform
    if node_params is None:
        node_params = node_settings(settings, image_size, send_roi, det_type, pose is not None)
    answers = _Answers(model, node_params, pose is not None)
    pipeline = answers.pipeline
    messages: list[PlannedMessage] = []
    if tf_topic:    # static: the node has it before anything else
        messages += _tf_static(bags, tf_topic, pipeline.tf_static, salvage, max_bytes, losses)
    topics = [det_topic] + ([cam_topic] if cam_topic else []) + ([pose[0]] if pose else [])
    topics += [imu_topic] if imu_topic else []
    decode = _decoder(bags, det_type, det_topic, pose, settings, salvage, max_bytes,
                      imu_topic if pipeline.predicting else None)

    undecodable: collections.Counter[str] = collections.Counter()
    for topic, msgtype, log_ns, raw in _read(bags, topics, salvage, max_bytes, losses):
        if msgtype == IMU and not pipeline.predicting:   # the node does not read it
            messages.append(PlannedMessage(log_ns, IMU_IN, bytes(raw)))
            continue
        try:
            decoded = decode(msgtype, log_ns, raw)
        except Exception as exc:  # the decoders raise struct.error, DecodeError and more
            if not salvage:
                raise DataFileError(f'{topic}: the message at log time {log_ns} ns cannot be '
                                    f'decoded as {msgtype}: {one_line(exc)} (use --salvage '
                                    'to skip it)') from None
            undecodable[topic] += 1
            continue
        if msgtype == IMU:     # (stamp_ns, angular velocity z): the node's gyro
            answers.gyro('imu', *decoded)
            messages.append(PlannedMessage(log_ns, IMU_IN, bytes(raw)))
        elif pose and topic == pose[0]:      # (stamp_ns, x, y, z, qx, qy, qz, qw)
            answers.pose(decoded)
            messages.append(PlannedMessage(log_ns, ODOM_IN, decoded))
        elif msgtype == CAMERA_INFO:
            _camera_info(pipeline, decoded)
            messages.append(PlannedMessage(log_ns, CAMERA_INFO_IN, bytes(raw)))
        elif send_roi:
            box = _roi_box(decoded[1], settings)
            if box is not None:    # else nothing to send as a RegionOfInterest for this frame
                messages.append(PlannedMessage(log_ns, ROI_IN, box))
                x1, y1, x2, y2 = box
                answers.detection(candidates_from_roi(x1, y1, x2 - x1, y2 - y1,
                                                      settings['class_id']), decoded[0], 0,
                                  len(messages) - 1, log_ns)
        else:
            messages.append(PlannedMessage(log_ns, DETECTIONS_IN, bytes(raw)))
            answers.detection(decoded[1], decoded[0], decoded[0], len(messages) - 1, log_ns)
    answers.release(math.inf)
    if losses is not None:
        losses += [f'{n} message(s) on {topic} could not be decoded and were not sent'
                   for topic, n in sorted(undecodable.items())]
    return Plan(messages, answers.frames,
                bool(tf_topic) and pipeline.settings['camera_mount'] == 'auto'
                and pipeline.mounts.mount is not None)


def _camera_info(pipeline, info):
    """Give the pipeline a decoded CameraInfo, as the node's callback does."""
    pipeline.camera_info(info.width, info.height, info.k, info.d, info.distortion_model,
                         info.frame_id)
    notice = pipeline.take_notice()   # a paper model on another camera: one line
    if notice:
        print(notice, file=sys.stderr)


def _decoder(bags, det_type, det_topic, pose, settings, salvage, max_bytes, imu_topic=None):
    """Return decode(msgtype, log_ns, raw): CameraInfo fields, a pose, a gyro, or detections."""
    decode_pose = fast_decoder(pose[1]) if pose else None
    imu = deserializer_for(bags, [imu_topic], salvage, max_bytes) if imu_topic else None
    if det_type in FAST_TYPES:  # a fixed layout: the fast CDR decoder
        decode_detections = fast_decoder(det_type)
    else:  # the bag's own definition decodes it, the registry's conversion reads it
        deserialize = deserializer_for(bags, [det_topic], salvage, max_bytes)
        to_candidates = BY_MSGTYPE[det_type].candidates

        def decode_detections(raw):
            msg = deserialize(raw, det_type)
            return detection_stamp_ns(msg), to_candidates(msg)

    def decode(msgtype, log_ns, raw):
        """Decode one message: CameraInfo fields, a pose, or (stamp_ns, candidates)."""
        if msgtype == CAMERA_INFO:
            return decode_camera_info(raw)
        if msgtype in POSE_TYPES:
            return decode_pose(raw)
        if msgtype == IMU:
            msg = imu(raw, IMU)
            stamp = msg.header.stamp
            return stamp.sec * 1_000_000_000 + stamp.nanosec, msg.angular_velocity.z
        if msgtype == ROI:   # no header: the log time stands in for the stamp
            return log_ns, candidates_from_roi(*decode_region_of_interest(raw),
                                               settings['class_id'])
        return decode_detections(raw)
    return decode


class _Answers:
    """
    The frames the node answers, from its pipeline, held for the attitude as it holds them.

    On the recording's clock (use_sim_time), the pipeline's clock is the one replay gives the
    node: each detection's log time, from before it is sent until it is answered; the target
    timeout is checked as the node's timer does, when that clock passes LOST_CHECK_NS steps.
    """

    def __init__(self, model: Any, node_params: dict[str, Any], hold: bool) -> None:
        settings = pipeline_settings(node_params)
        self.sim = bool(node_params.get('use_sim_time'))
        self.now_ns, self.next_check = 0, LOST_CHECK_NS   # the timer starts at sim time 0
        clocks = ({'now_ns': lambda: self.now_ns, 'monotonic': lambda: self.now_ns * 1e-9}
                  if self.sim else {})
        self.pipeline = LivePipeline(model, settings, **clocks)
        self.hold = hold
        self.frames: list[PlannedFrame] = []
        self.held: collections.deque = collections.deque()

    def pose(self, v: tuple) -> None:
        """Take one motion-capture pose, v = (stamp_ns, x, y, z, qx, qy, qz, qw), as odom."""
        if self.pipeline.predicting:    # replay's Odometry has no twist: a zero yaw rate
            self.gyro('odom', v[0], 0.0)
        if self.pipeline.attitude.take(v[0], *v[4:8], v[3]):
            self.release(v[0])

    def gyro(self, source: str, stamp_ns: int, rate: float) -> None:
        """Take one gyro sample (rad/s, + = left), as the node's imu or odom input."""
        self.pipeline.predictor.gyro(source, stamp_ns, rate)

    def detection(self, cands: Any, stamp: int, pipeline_stamp: int, index: int,
                  log_ns: int = 0) -> None:
        """Take a detection frame (message `index`); as ros/mount_io, wait for its attitude."""
        p = self.pipeline
        if self.sim:    # the node answers a held frame before replay moves its clock on
            self.release(math.inf)
            self._tick(log_ns)
        if (self.hold and pipeline_stamp and p.camera_mode
                and p.attitude.waits_for(pipeline_stamp, p.settings['attitude_max_age'])):
            self.held.append((cands, stamp, pipeline_stamp, index))
            if len(self.held) > MAX_HELD_FRAMES:
                self._answer(*self.held.popleft())
            return
        self.release(math.inf)
        self._answer(cands, stamp, pipeline_stamp, index)

    def _tick(self, log_ns):
        """Set the clock to a log time; the node's target-timeout timer fires as it is due."""
        self.now_ns = log_ns
        if log_ns >= self.next_check:
            self.pipeline.check_lost()
            self.next_check = (log_ns // LOST_CHECK_NS + 1) * LOST_CHECK_NS

    def release(self, upto_ns: float) -> None:
        """Answer the held frames stamped up to `upto_ns`."""
        while self.held and self.held[0][2] <= upto_ns:
            self._answer(*self.held.popleft())

    def _answer(self, cands, stamp, pipeline_stamp, index):
        p = self.pipeline
        result = p.frame(cands, pipeline_stamp)
        if result.value is None or result.reason not in (None, COASTING):
            return
        s, coasted = p.settings, result.reason == COASTING
        self.frames.append(PlannedFrame(
            stamp, None if coasted else result.decision.box, p.image_size(), index,
            *p.feature_camera(), None if coasted else p.frame_platform,
            from_output(result.value, s['output_units'], s['output_sign']), coasted))


def mount_parameters(bags: Any, tf_topic: str, cam_topic: Optional[str], salvage: bool = False,
                     max_bytes: int = DEFAULT_MAX_MESSAGE_BYTES) -> dict[str, Any]:
    """
    Return the node parameters that give it the recording's /tf_static camera mount, or {}.

    For a node that cannot take /tf_static (no tf2_msgs): camera_mount parameter with the
    angles and offset of the mount of the first CameraInfo's frame_id, as the node would
    resolve them from /tf_static; {} when no mount resolves (the node then says why).
    """
    from ..live.mount import MountState
    from ..live.settings import MOUNT_OFFSET_SETTINGS
    state = MountState()
    _tf_static(bags, tf_topic, state.add, salvage, max_bytes, None)
    for _, _, _, raw in (_read(bags, [cam_topic], salvage, max_bytes, None) if cam_topic
                         else ()):
        state.set_frame(decode_camera_info(raw).frame_id)
        break
    m = state.mount
    if m is None:
        return {}
    params = {'camera_mount': 'parameter', 'camera_pitch_deg': float(m.pitch_deg),
              'camera_roll_deg': float(m.roll_deg), 'camera_yaw_deg': float(m.yaw_deg)}
    params.update(zip(MOUNT_OFFSET_SETTINGS, map(float, state.offset or ())))
    return params


def _tf_static(bags, topic, take, salvage, max_bytes, losses):
    """Return the PlannedMessages of the recording's /tf_static, each given to `take` too."""
    deserialize = deserializer_for(bags, [topic], salvage, max_bytes)
    out = []
    for _, _, log_ns, raw in _read(bags, [topic], salvage, max_bytes, losses):
        try:
            transforms = generic_tf_message(deserialize(raw, TF_MESSAGE))
        except Exception as exc:  # as the other decoders: dropped with --salvage
            if not salvage:
                raise DataFileError(f'{topic}: the message at log time {log_ns} ns cannot be '
                                    f'decoded as {TF_MESSAGE}: {one_line(exc)} (use --salvage '
                                    'to skip it)') from None
            continue
        take(list(transforms))
        out.append(PlannedMessage(log_ns, TF_STATIC_IN, bytes(raw)))
    return out


def _read(bags, topics, salvage, max_bytes, losses):
    """Yield the recorded messages; a read error without salvage names --salvage."""
    try:
        yield from iter_raw_messages(bags, topics, salvage, max_bytes, losses)
    except BagReadError as exc:
        raise DataFileError(f'{exc} (use --salvage to replay the readable part)') from None


def node_settings(settings: dict[str, Any], image_size: Any, send_roi: bool,
                  det_type: str = DETECTION_ARRAY, odom: bool = False,
                  overrides: Optional[dict[str, Any]] = None) -> dict[str, Any]:
    """
    Return the yaw_node parameters of a replay: no clamp, no smoothing, reliable inputs.

    odom: the attitude and height come from `odom` (the UAV's motion capture). overrides:
    other node settings (replay --node-param, --prediction). Whenever the node's tracker
    runs (prediction, or prediction_association gated), the node runs on the recording's
    clock (use_sim_time, its target timeout on it too), so that the plan knows its answers.
    """
    params = {'detection_type': 'roi' if send_roi else NODE_DETECTION_TYPE[det_type],
              'input_qos': 'reliable', 'publish_stamped': True, 'max_abs_yaw_deg': 0.0,
              'smoothing': 'none', 'lost_target_behavior': 'silent',
              'target_class_id': settings['class_id'], 'min_score': settings['min_score']}
    if image_size:
        params.update(image_width=int(image_size[0]), image_height=int(image_size[1]))
    if odom:   # a frame may wait up to 1 s of wall time for its pose (none is lost here)
        params.update(attitude_source='odom', attitude_max_age=1.0)
    params.update(overrides or {})
    s = pipeline_settings(params)
    if s['prediction'] or s['prediction_association'] == 'gated':
        params.update(use_sim_time=True, target_timeout_clock='node')
    return params


def pipeline_settings(node_params: dict[str, Any]) -> dict[str, Any]:
    """Return the live settings of yaw_node parameters (ROS's own, use_sim_time, left out)."""
    return default_settings(**{k: v for k, v in node_params.items() if k in SETTINGS})


def _roi_box(cands, settings):
    from ..core.selection import select_target
    idx, _ = select_target(cands, settings['class_id'], settings['min_score'])
    if idx is None:
        return None
    x1, y1, x2, y2 = cands[idx][2]
    if not all(map(math.isfinite, (x1, y1, x2, y2))):
        return None
    x, y = max(0, round(x1)), max(0, round(y1))
    return (x, y, max(x, round(x2)), max(y, round(y2)))


def offline_predictions(model: Any, frames: Any) -> tuple[np.ndarray, np.ndarray]:
    """
    (yaw in model degrees, side input) of the core batch path on the planned frames.

    Paper models take the image-normalised features; camera models one
    camera_features batch per camera in force, as the node saw them.
    """
    keep = [k for k, f in enumerate(frames) if f.box is not None]   # not coasted
    if len(keep) < len(frames):     # a coasted frame has no box: NaN
        pred, side = np.full(len(frames), np.nan), np.full(len(frames), np.nan)
        if keep:
            pred[keep], side[keep] = offline_predictions(model, [frames[k] for k in keep])
        return pred, side
    boxes = np.array([f.box for f in frames], dtype=float)
    if not is_camera_model(model):
        sizes = np.array([f.image_size for f in frames], dtype=float)
        feats = box_features(boxes, sizes[:, 0], sizes[:, 1])
        side, pred = feats[:, 0], model.predict(model_inputs(feats))
    else:
        side, pred = np.empty(len(frames)), np.empty(len(frames))
        platform = _platform_rows(frames)
        for cam in {f.camera for f in frames}:   # one batch per distinct camera
            rows = np.array([f.camera == cam for f in frames])
            own = frames[int(np.flatnonzero(rows)[0])].own_camera
            F = camera_features(boxes[rows], cam, None if platform is None else platform[rows])
            side[rows], pred[rows] = F[:, 0], model.predict(F, own_camera=own)
    return pred * TO_RIGHT[model.label_mode], side


def _platform_rows(frames):
    """(N, 6) platform columns (core.airframe) the node levelled each frame with, or None."""
    if all(f.platform is None for f in frames):
        return None
    nan3 = (math.nan,) * 3
    return np.array([(math.nan,) * 6 if f.platform is None else
                     (f.platform[0], f.platform[1], *(f.platform[2] or nan3), f.platform[3])
                     for f in frames], dtype=float)


def recorded_labels(bags: Any, config: Any, frames: list[PlannedFrame],
                    max_bytes: int = DEFAULT_MAX_MESSAGE_BYTES
                    ) -> Optional[tuple[np.ndarray, np.ndarray]]:
    """(output indices, labels) matched by detection stamp, or None without mocap."""
    from ..data.recording import extract_samples
    samples: Any
    try:
        samples, _ = extract_samples(bags, config, progress=False,
                                     max_message_bytes=max_bytes)
    except DataFileError as exc:
        print(f'note: no motion-capture metrics: {exc}')
        return None
    by_stamp = {int(s): i for i, s in enumerate(samples.stamp_ns)}
    idx, y = [], []
    for k, frame in enumerate(frames):
        j = by_stamp.get(int(frame.stamp_ns))
        if j is not None:
            idx.append(k)
            y.append(samples.yaw_deg[j])
    return np.array(idx, dtype=int), np.array(y, dtype=float) * TO_RIGHT[samples.label_mode]
