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
Recordings -> labelled samples: topics, target choice, sync, labels, summary.

`extract_samples(bag_paths, config)` reads each bag in one streaming pass
over the topics it needs (docs/conventions.md, topics), in receive-time order:
CameraInfo updates the current image size and camera, /tf_static gives the
camera mount (data/mount.py: the pitch when --camera-pitch is not given), each
pose goes into a sliding window (sync.PoseTrack), and each detection frame
yields at most one target (core.selection.select_target: class id, minimum
score, highest score) that waits until both pose streams have passed its
header stamp, then gets interpolated poses and a label (sync.yaw_label). Every frame that does not
become a sample is counted with its reason; nothing is dropped silently.

Each bag is its own recording: poses of one bag never label detections of
another. Samples are returned sorted by detection stamp within each bag, bags
in the order given.
"""

from array import array
from collections import Counter
from collections.abc import Callable, Iterable, Mapping
from dataclasses import asdict, dataclass, fields, replace
import heapq
import math
import os
from pathlib import Path
import struct
from typing import Any, Literal, NamedTuple

import numpy as np

from .bag import (CAMERA_INFO, decoder_for, DETECTION_ARRAY, open_bag, pose_layout, POSE_STAMPED,
                  ROI, same_layout, TF_MESSAGE, TRANSFORM_STAMPED)
from .bag.text import one_line
from .csv_io import Samples
from .digest import sha256_of
from .limits import DEFAULT_MAX_MESSAGE_BYTES
from .mount import camera_mount, frame_name, MOUNT_NOTE_DEG
from .summary import CameraPitch, ExtractionSummary, RecordingSummary, StreamSummary
from .sync import LABEL_MODES, PoseTrack, yaw_label
from ..core import conventions
from ..core.camera import camera_from_info, MAX_PITCH_DEG
from ..core.features import box_features, MAX_IMAGE_SIDE, outside_image, valid_image_size
from ..core.selection import select_target
from ..errors import BagReadError, DataFileError, InputError
from ..progress import terminal_progress

POSE_TYPES = (POSE_STAMPED, TRANSFORM_STAMPED)
DETECTION_TYPES = (DETECTION_ARRAY, ROI)
NS = 1_000_000_000

# Drop reasons beyond those of selection and sync.
NO_IMAGE_SIZE = 'no_image_size_yet'
DEGENERATE_BOX = 'degenerate_box'
OUTSIDE_IMAGE = 'box_outside_image'
UNDECODABLE = 'undecodable_message'
EMPTY_ROI = 'empty_roi'

_BLOCK = 16384  # samples per block when checking boxes and computing features
# The columns of a sample row: the doubles _Extraction._resolve appends per labelled frame.
_BOX, _WIDTH, _HEIGHT, _SIZE, _YAW, _CAMERA = slice(0, 4), 4, 5, slice(4, 6), 6, 7
_ROW = 8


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

    def validate(self):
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


def load_config_file(path: str | os.PathLike) -> dict:
    """{field: value} from a YAML file (flat, or under a top-level 'recording' key)."""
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
        if name not in CONFIG_FIELDS:
            raise DataFileError(f'{path}: unknown option {key!r}; known: '
                                f'{", ".join(sorted(CONFIG_FIELDS))}')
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


def format_stamp_ns(ns: int | None) -> str:
    """'1717243200.100' (seconds) for a stamp in ns, '-' when there is none."""
    return '-' if ns is None else f'{ns / NS:.3f}'


class _Stream:
    """First/last header stamps and receive times of one topic."""

    __slots__ = ('topic', 'msgtype', 'n', 'first', 'last', 'first_log', 'last_log', 'track')

    def __init__(self, topic, msgtype, track=None):
        self.topic, self.msgtype, self.track = topic, msgtype, track
        self.n = 0
        self.first = self.last = self.first_log = self.last_log = None

    def see(self, stamp, log):
        self.n += 1
        if self.first_log is None:
            self.first_log = log
        self.last_log = log
        if stamp is not None:
            if self.first is None or stamp < self.first:
                self.first = stamp
            if self.last is None or stamp > self.last:
                self.last = stamp

    def summary(self):
        if self.track is not None:  # pose streams keep their stamps in the track
            self.first, self.last = self.track.first, self.track.last_ever
        return StreamSummary(self.topic, self.msgtype, self.n, _seconds(self.first),
                             _seconds(self.last), _seconds(self.first_log),
                             _seconds(self.last_log))


def _seconds(ns):
    return None if ns is None else ns / NS


class _PoseTopic(NamedTuple):
    """
    What the per-message loop needs of one pose topic, unpacked in one step.

    The loop holds it as a plain tuple in this field order (see _Extraction.run).

    unpack, k, lengths: a fixed layout (bag.pose_layout) learnt from the
    stream's own messages, which reads a pose in one call; until it is learnt
    (unpack None), and for messages that do not fit it, the decoder reads
    (_Extraction._decode_pose). PoseTrack deletes from the front of its lists
    in place, so the bound appends stay valid.
    """

    track: PoseTrack
    stream: _Stream
    unpack: Callable[[bytes], tuple] | None  # -> (endianness, sec, nsec, *lengths, pose)
    k: int                                   # where the pose values start in that tuple
    lengths: tuple | None                    # the string lengths the layout holds for
    stamps: list                             # track.stamps
    add_stamp: Callable[[int], None]         # track.stamps.append
    add_value: Callable[[tuple], None]       # track.values.append


def _resolve_topics(bag, config):
    """{role: (topic, msgtype)} for this bag or DataFileError listing what it has."""
    topics = {t.name: t for t in bag.topics()}
    roles, missing, wrong = {}, [], []
    for name in (config.detections_topic, config.roi_topic):
        if name and name in topics:
            if topics[name].msgtype in DETECTION_TYPES:
                roles['detections'] = (name, topics[name].msgtype)
                break
            wrong.append(f'{name} has type {topics[name].msgtype}, expected {DETECTION_ARRAY} '
                         f'or {ROI}')
    else:
        if not wrong:
            missing.append(f'{config.detections_topic} ({DETECTION_ARRAY}) or '
                           f'{config.roi_topic} ({ROI})')
    for role, name in (('uav', config.uav_pose_topic), ('ugv', config.ugv_pose_topic)):
        if name not in topics:
            missing.append(f'{name} ({POSE_STAMPED} or {TRANSFORM_STAMPED})')
        elif topics[name].msgtype not in POSE_TYPES:
            wrong.append(f'{name} has type {topics[name].msgtype}, expected {POSE_STAMPED} '
                         f'or {TRANSFORM_STAMPED}')
        else:
            roles[role] = (name, topics[name].msgtype)
    cam = config.camera_info_topic
    if config.image_size is None:
        if cam not in topics:
            missing.append(f'{cam} ({CAMERA_INFO}) or --image-size W H')
        elif topics[cam].msgtype != CAMERA_INFO:
            wrong.append(f'{cam} has type {topics[cam].msgtype}, expected {CAMERA_INFO}')
        else:
            roles['camera_info'] = (cam, CAMERA_INFO)
    tf = config.tf_static_topic
    if 'camera_info' in roles and tf and tf in topics:  # optional: the camera mount
        if topics[tf].msgtype == TF_MESSAGE:
            roles['tf_static'] = (tf, TF_MESSAGE)
        elif config.camera_pitch_deg is None:
            wrong.append(f'{tf} has type {topics[tf].msgtype}, expected {TF_MESSAGE} '
                         f'(or give --camera-pitch DEG)')
    problems = []
    if missing:
        problems.append('required topic missing: ' + '; '.join(missing))
    if wrong:
        problems.append('wrong topic type: ' + '; '.join(wrong))
    if problems:  # (names and types from a damaged bag may hold line breaks)
        text = f'{"; ".join(problems)}; the bag has: {bag.describe_topics()}'
        raise DataFileError(f'{bag.name}: ' + text.replace('\r', '\\r').replace('\n', '\\n'))
    return roles


def _extract_one(path, config, progress, max_message_bytes):
    """Return samples arrays and summary dict of one recording."""
    with open_bag(path, salvage=config.salvage, max_message_bytes=max_message_bytes) as bag:
        roles = _resolve_topics(bag, config)
        topic_list = [t for t, _ in roles.values()]
        store, notes = bag.typestore_for(topic_list)
        decoders = {t: decoder_for(store, m) for t, m in roles.values()}
        expected = sum(t.count for t in bag.topics() if t.name in topic_list)
        result = _Extraction(path, config, roles, decoders,
                             fast_layout={t: same_layout(store, m) for t, m in roles.values()})
        bar = progress(total=expected or None, desc=Path(path).name, unit='msg') \
            if progress else None
        try:
            result.run(bag.record_batches(topic_list), bar)
        except BagReadError as exc:
            if not config.salvage:
                raise DataFileError(f'{exc} (after {result.n_messages} messages; use --salvage '
                                    f'to keep the readable part)') from None
            result.read_error = str(exc)
        finally:
            if bar is not None:
                bar.close()
        result.read_error = bag.salvage_loss() or result.read_error
        result.finish()
        result.mount_pitch()
        summary = result.summary(expected, notes + bag.notes + result.mount_notes, bag)
    return result, summary


class _Extraction:
    """The streaming state of one recording."""

    def __init__(self, path, config, roles, decoders, fast_layout=None):
        self.path = str(path)
        self.config = config
        self.roles = roles
        self.decoders = decoders
        # topic -> the bag defines its type as the default store does, so its
        # messages may be read with a fixed layout (bag.pose_layout)
        self.fast_layout = fast_layout or {}
        max_gap_ns = int(round(config.max_gap * NS))
        self.tracks = {roles[r][0]: PoseTrack(roles[r][0], max_gap_ns) for r in ('uav', 'ugv')}
        self.uav = self.tracks[roles['uav'][0]]
        self.ugv = self.tracks[roles['ugv'][0]]
        self.streams = {t: _Stream(t, m, self.tracks.get(t)) for t, m in roles.values()}
        self.det_topic, self.det_type = roles['detections']
        self.det_stream = self.streams[self.det_topic]
        self.det_decode = decoders[self.det_topic]
        self.class_id, self.min_score = config.class_id, config.min_score
        self.label_mode = config.label_mode
        self.camera_yaw_offset_deg = config.camera_yaw_offset_deg
        self.cam_topic = roles.get('camera_info', (None, None))[0]
        self.dropped = Counter()
        self.pose_dropped = Counter()
        self.choices = Counter()
        self.pending = []
        self.seq = 0
        self.n_messages = 0
        self.n_frames = 0
        self.read_error = None
        self.image_size = config.image_size
        self.camera_info_rejected = 0  # sizes of 0 or beyond MAX_IMAGE_SIDE
        self.cameras = []          # distinct calibrated cameras of the CameraInfo stream
        self.camera_frames = []    # the optical frame of each (when /tf_static is read)
        self._camera_keys = {}     # CameraInfo fields -> index into cameras (-1: uncalibrated)
        self.tf_topic = roles.get('tf_static', (None, None))[0]
        self.static_transforms = {}   # child frame -> its latest /tf_static transform
        self.mounts = []              # CameraMount of each camera frame, when resolved
        self.mount_notes = []
        self.camera_idx = -1
        self.out_ns = array('q')
        self.out = array('d')  # x1 y1 x2 y2 W H yaw camera-index per sample (_ROW)

    def run(self, batches, bar):
        """Consume lists of (topic, log_time_ns, rawdata) records in receive order."""
        # Plain tuples in _PoseTopic's field order: unpacking a tuple subclass takes
        # CPython's slow path (about 30 ns more per pose message).
        self._poses = {t: tuple(_PoseTopic(track, self.streams[t], None, 0, None, track.stamps,
                                           track.stamps.append, track.values.append))
                       for t, track in self.tracks.items()}
        self._pushed = 0
        n = 0  # messages of the batches done
        try:
            for batch in batches:
                self._consume(batch)
                n += len(batch)
                if bar is not None:
                    bar.update(len(batch))
        finally:
            # A batch cut short by an exception is not counted: such exceptions
            # (DataFileError from the loop) end the extraction anyway.
            self.n_messages += n

    def _consume(self, batch):
        """Return the per-message loop (hot: poses are read inline, in one struct call)."""
        det_topic, cam_topic = self.det_topic, self.cam_topic
        decoders, streams, poses = self.decoders, self.streams, self._poses
        uav, ugv = self.uav, self.ugv
        pending = self.pending
        heappop = heapq.heappop
        struct_error = struct.error
        size_from_camera_info = self.config.image_size is None
        pushed = self._pushed
        try:
            for topic, t_log, raw in batch:
                pose = poses.get(topic)
                if pose is not None:
                    track, stream, unpack, k, lengths, stamps, add_stamp, add_value = pose
                    v = None
                    if unpack is not None:
                        try:
                            v = unpack(raw)
                        except struct_error:
                            pass
                    if v is not None and v[0] == 1 and v[3:k] == lengths:
                        stamp = v[1] * NS + v[2]
                        value = v[k:]
                    else:
                        # The decoder; the first sample a track accepts always comes
                        # this way (no layout is known before), so `first` is set here.
                        decoded = self._decode_pose(topic, raw)
                        if decoded is None:
                            continue
                        stamp, value = decoded
                        if track.first is None:
                            track.first = stamp
                    stream.n += 1
                    stream.last_log = t_log
                    if stream.first_log is None:
                        stream.first_log = t_log
                    if stamps and stamp <= stamps[-1]:
                        self._pose_problem(track, 'duplicate' if stamp == stamps[-1]
                                           else 'backwards', stamp)
                        continue
                    add_stamp(stamp)
                    add_value(value)
                    if pending:
                        lu, lg = uav.last, ugv.last
                        if lu is not None and lg is not None:
                            ready = lu if lu < lg else lg
                            while pending and pending[0][0] <= ready:
                                waited, _, box, size = heappop(pending)
                                self._resolve(waited, box, size)
                    pushed += 1
                    if pushed >= 1024:
                        pushed = 0
                        keep = pending[0][0] if pending else float('inf')
                        uav.prune(keep)
                        ugv.prune(keep)
                elif topic == det_topic:
                    self._detection(raw, t_log)
                elif topic == cam_topic:
                    try:
                        info = decoders[topic](raw)
                    except Exception as exc:
                        self._undecodable(topic, exc)
                        continue
                    if size_from_camera_info:
                        w, h = info.width, info.height
                        if valid_image_size(w, h):
                            self.image_size = (w, h)
                        else:  # detections wait for a usable size (no_image_size_yet)
                            self.image_size = None
                            self.camera_info_rejected += 1
                    key = info[1:]
                    idx = self._camera_keys.get(key)
                    if idx is None:
                        idx = self._new_camera(info)
                    self.camera_idx = idx
                    streams[topic].see(info.stamp_ns, t_log)
                elif topic == self.tf_topic:
                    self._tf_static(raw, t_log)
        finally:
            self._pushed = pushed

    def _new_camera(self, info):
        """
        Index of the camera a CameraInfo describes (-1 when uncalibrated or unusable).

        Without --camera-pitch the pitch is 0 until mount_pitch() sets each
        camera's from /tf_static: cameras are then told apart by frame too.
        """
        idx = -1
        try:
            cam = camera_from_info(info.width, info.height, info.k, info.d,
                                   info.distortion_model, self.config.camera_pitch_deg or 0.0)
        except InputError:
            cam = None
        if cam is not None:
            frame = frame_name(info.frame_id) if self.tf_topic else ''
            for idx, known in enumerate(zip(self.cameras, self.camera_frames)):
                if known == (cam, frame):
                    break
            else:
                self.cameras.append(cam)
                self.camera_frames.append(frame)
                idx = len(self.cameras) - 1
        self._camera_keys[info[1:]] = idx
        return idx

    def _tf_static(self, raw, t_log):
        """Keep each child frame's latest static transform (tf2 replaces, never merges)."""
        try:
            transforms = self.decoders[self.tf_topic](raw)
        except Exception as exc:
            self._undecodable(self.tf_topic, exc)
            return
        for tf in transforms:
            self.static_transforms[frame_name(tf.child)] = tf
        self.streams[self.tf_topic].see(None, t_log)

    def mount_pitch(self):
        """
        Set each camera's pitch from its /tf_static mount, unless --camera-pitch gave it.

        Runs once the whole recording is read (/tf_static may come after the
        first CameraInfo). A given pitch that the mount contradicts gets a note.
        """
        if self.tf_topic is None or not self.cameras:
            return
        given = self.config.camera_pitch_deg
        mounts = {}
        for i, (cam, frame) in enumerate(zip(self.cameras, self.camera_frames)):
            if frame not in mounts:
                try:
                    mounts[frame] = camera_mount(self.static_transforms, frame, self.tf_topic)
                except DataFileError as exc:
                    if given is not None:
                        continue     # the given pitch stands; the mount is not needed
                    raise DataFileError(f'{self.path}: {exc}') from None
            mount = mounts[frame]
            if given is not None:
                continue
            try:
                self.cameras[i] = replace(cam, pitch_deg=mount.pitch_deg)
            except InputError as exc:
                raise DataFileError(f'{self.path}: {self.tf_topic}: camera frame {frame!r} '
                                    f'({mount.describe()}): {exc}') from None
        self.mounts = list(mounts.values())
        for m in self.mounts:
            where = f'{self.tf_topic}: camera frame {m.frame!r}'
            if given is not None and abs(m.pitch_deg - given) > 1e-6:
                self.mount_notes.append(f'{where} is pitched {m.pitch_deg:.6g} deg; '
                                        f'--camera-pitch {given:g} wins')
            if abs(m.roll_deg) > MOUNT_NOTE_DEG:
                self.mount_notes.append(f'{where} is rolled {m.roll_deg:+.2f} deg about its '
                                        f'optical axis; the camera features assume 0')
            yaw_off = m.yaw_deg - self.camera_yaw_offset_deg
            if abs((yaw_off + 180.0) % 360.0 - 180.0) > MOUNT_NOTE_DEG:
                self.mount_notes.append(f'{where} is yawed {m.yaw_deg:+.2f} deg (CCW) on '
                                        f'{m.chain[0]!r}; labels use --camera-yaw-offset '
                                        f'{self.camera_yaw_offset_deg:g}')

    def pitch_summary(self):
        """Return CameraPitch: where the cameras' pitch came from."""
        given = self.config.camera_pitch_deg
        if given is not None:
            source, deg = '--camera-pitch', given
        elif self.tf_topic is not None and self.mounts:
            source = self.tf_topic
            pitches = sorted({m.pitch_deg for m in self.mounts})
            deg = pitches[0] if len(pitches) == 1 else pitches
        else:
            source, deg = 'default (no --camera-pitch, no /tf_static camera mount)', 0.0
        return CameraPitch(source, deg, list(self.mounts))

    def _decode_pose(self, topic, raw):
        """
        (stamp, (x, y, z, qx, qy, qz, qw)) through the decoder, or None if undecodable.

        Learns the message's fixed layout for the fast path when the bag
        defines the type as the default store does.
        """
        try:
            v = self.decoders[topic](raw)
        except Exception as exc:
            self._undecodable(topic, exc)
            return None
        if self.fast_layout.get(topic):
            layout = pose_layout(self.streams[topic].msgtype, raw)
            if layout is not None:  # the loop takes it from the next message on
                unpack, k, lengths = layout
                pose = _PoseTopic._make(self._poses[topic])
                self._poses[topic] = tuple(pose._replace(unpack=unpack, k=k, lengths=lengths))
        return v[0], v[1:]

    def _undecodable(self, topic, exc):
        stream = self.streams[topic]
        stream.n += 1
        if not self.config.salvage:
            raise DataFileError(f'{self.path}: topic {topic}: message {stream.n} cannot be '
                                f'decoded as {stream.msgtype}: {one_line(exc)} '
                                f'(use --salvage to skip it)')
        self.dropped[f'{UNDECODABLE} on {topic}'] += 1

    def _pose_problem(self, track, problem, stamp):
        if problem == 'backwards' and not self.config.salvage:
            raise DataFileError(
                f'{self.path}: pose stream {track.topic} jumps backwards in time at message '
                f'{self.streams[track.topic].n}: stamp {stamp / NS:.9f} s after '
                f'{track.last / NS:.9f} s (use --salvage to drop such samples)')
        self.pose_dropped[f'{track.topic} {problem}'] += 1

    def _detection(self, raw, t_log):
        self.n_frames += 1
        stream = self.det_stream
        try:
            decoded = self.det_decode(raw)
        except Exception as exc:
            self._undecodable(self.det_topic, exc)
            return
        if self.det_type == ROI:
            x, y, w, h = decoded
            stamp = t_log  # RegionOfInterest has no header: bag receive time
            stream.see(t_log, t_log)
            if w == 0 or h == 0:
                self.dropped[EMPTY_ROI] += 1
                return
            box = (float(x), float(y), float(x + w), float(y + h))
        else:
            stamp, cands = decoded
            stream.see(stamp, t_log)
            if len(cands) > 1:
                self.choices['frames_with_several_candidates'] += 1
            idx, reason = select_target(cands, self.class_id, self.min_score)
            if idx is None:
                self.dropped[reason] += 1
                return
            box = cands[idx][2]
        size = self.image_size
        if size is None:
            self.dropped[NO_IMAGE_SIZE] += 1
            return
        size = (size[0], size[1], self.camera_idx)
        self.seq += 1
        uav, ugv = self.uav.stamps, self.ugv.stamps  # a track's last stamp is its list's
        if uav and ugv and stamp <= uav[-1] and stamp <= ugv[-1]:
            self._resolve(stamp, box, size)
        else:
            # seq: arrival order, so equal stamps never compare boxes
            heapq.heappush(self.pending, (stamp, self.seq, box, size))

    def _resolve(self, stamp, box, size):
        a, reason = self.uav.interpolate(stamp)
        if a is None:
            self.dropped[reason] += 1
            return
        g, reason = self.ugv.interpolate(stamp, False)  # labels need its xy only
        if g is None:
            self.dropped[reason] += 1
            return
        theta = yaw_label(a[0], a[1], g[0], self.label_mode, self.camera_yaw_offset_deg)
        self.out_ns.append(stamp)
        self.out.extend((box[0], box[1], box[2], box[3], size[0], size[1], theta, size[2]))

    def finish(self):
        """
        Resolve what still waits (the streams have ended) and check the boxes.

        Memory: the samples are the buffers filled while reading, viewed as
        arrays; sorting permutes them in place a column at a time, the box
        checks and features go in blocks and dropped rows are compacted in
        place, so beyond the samples only a block's worth is ever allocated.
        """
        while self.pending:
            stamp, _, box, size = heapq.heappop(self.pending)
            self._resolve(stamp, box, size)
        n = len(self.out_ns)
        rows = np.frombuffer(self.out, dtype=float).reshape(-1, _ROW) if n else \
            np.empty((0, _ROW))
        stamp_ns = np.frombuffer(self.out_ns, dtype=np.int64) if n else \
            np.empty(0, dtype=np.int64)
        self.out = self.out_ns = None  # (the views keep the buffers)
        if n > 1 and not (stamp_ns[1:] >= stamp_ns[:-1]).all():
            # Some detections waited for their poses. Frames with equal stamps are
            # always labelled in arrival order (a waiting frame is labelled as soon
            # as both pose streams pass its stamp, before any later frame of that
            # stamp), so a stable sort by stamp gives the (stamp, arrival) order.
            order = np.argsort(stamp_ns, kind='stable')
            for c in range(rows.shape[1]):
                rows[:, c] = rows[order, c]
            stamp_ns[:] = stamp_ns[order]
            del order
        features = np.empty((n, 4))
        kept = 0
        counts = dict.fromkeys(('non_finite_box_or_label', DEGENERATE_BOX, OUTSIDE_IMAGE), 0)
        for i in range(0, n, _BLOCK):
            block = rows[i:i + _BLOCK]
            keep = self._check_boxes(block, counts)
            good = block if keep.all() else block[keep]
            m = len(good)
            if not m:
                continue
            try:
                features[kept:kept + m] = box_features(good[:, _BOX], good[:, _WIDTH],
                                                       good[:, _HEIGHT])
            except InputError:  # raise it naming the row as one call over all samples does
                upto = np.concatenate([rows[:kept], good])
                box_features(upto[:, _BOX], upto[:, _WIDTH], upto[:, _HEIGHT])
                raise
            if kept != i or m < len(block):  # rows were dropped: compact in place
                rows[kept:kept + m] = good
                stamp_ns[kept:kept + m] = stamp_ns[i:i + _BLOCK][keep]
            kept += m
        for reason, count in counts.items():
            if count:
                self.dropped[reason] += count
        self.rows, self.stamp_ns = rows[:kept], stamp_ns[:kept]
        self.features = features[:kept] if kept else np.empty((0, 4))

    @staticmethod
    def _check_boxes(rows, counts):
        """Mask of the rows to keep; counts the dropped ones by reason."""
        x1, y1, x2, y2 = rows[:, _BOX].T
        w, h = rows[:, _SIZE].T
        finite = np.isfinite(rows).all(axis=1)
        degenerate = finite & ((x2 <= x1) | (y2 <= y1))
        outside = finite & ~degenerate & outside_image(x1, y1, x2, y2, w, h)
        counts['non_finite_box_or_label'] += int((~finite).sum())
        counts[DEGENERATE_BOX] += int(degenerate.sum())
        counts[OUTSIDE_IMAGE] += int(outside.sum())
        return finite & ~degenerate & ~outside

    def summary(self, expected, notes, bag):
        used = len(self.rows)
        streams = [st.summary() for st in self.streams.values()]  # (before _why_none)
        return RecordingSummary(
            bag=self.path, storage=bag.storage, compression=bag.compression,
            topics={role: topic for role, (topic, _) in self.roles.items()},
            types={role: msgtype for role, (_, msgtype) in self.roles.items()},
            messages_read=self.n_messages, messages_expected=expected,
            detection_frames=self.n_frames, used=used,
            dropped=dict(sorted(self.dropped.items())),
            pose_samples_dropped=dict(sorted(self.pose_dropped.items())),
            choices=dict(self.choices), streams=streams, notes=list(notes),
            read_error=self.read_error,
            image_size_source=('--image-size' if self.config.image_size is not None
                               else self.roles['camera_info'][0]),
            detection_stamps=('bag receive time (RegionOfInterest has no header)'
                              if self.det_type == ROI else 'header.stamp'),
            camera_pitch=self.pitch_summary(), calibrated_cameras=len(self.cameras),
            camera_info_rejected=self.camera_info_rejected,
            no_samples_reason=None if used else self._why_none(
                self.streams[self.det_topic]))

    def _why_none(self, det):
        if det.n == 0:
            return f'no messages on {self.det_topic}'
        sync_only = set(self.dropped) <= {'before_poses', 'after_poses'}
        if self.n_frames and self.dropped and sync_only and (self.uav.count and self.ugv.count):
            return (f'no overlap between detections (stamps {format_stamp_ns(det.first)}..'
                    f'{format_stamp_ns(det.last)} s) and poses ({self.uav.topic} '
                    f'{format_stamp_ns(self.streams[self.uav.topic].first)}..'
                    f'{format_stamp_ns(self.streams[self.uav.topic].last)} s, {self.ugv.topic} '
                    f'{format_stamp_ns(self.streams[self.ugv.topic].first)}..'
                    f'{format_stamp_ns(self.streams[self.ugv.topic].last)} s)')
        for track in (self.uav, self.ugv):
            if not track.count:
                return f'no pose samples on {track.topic}'
        counts = ', '.join(f'{k} {v}' for k, v in sorted(self.dropped.items()))
        return f'no detection could be labelled ({det.n} frames: {counts or "none dropped"})'


def extract_samples(bag_paths: Iterable[str | os.PathLike], config: RecordingConfig | None = None,
                    progress: Callable[..., Any] | Literal[False] | None = None,
                    max_message_bytes: int = DEFAULT_MAX_MESSAGE_BYTES,
                    ) -> tuple[Samples, ExtractionSummary]:
    """
    Return (Samples, ExtractionSummary) from recordings; DataFileError when nothing usable.

    progress: None = a tqdm bar when stderr is a terminal, False = none, or a
    factory called like tqdm(total=..., desc=..., unit=...). max_message_bytes:
    how far a compressed message may inflate (data.limits).
    Samples gain `.provenance` (bags, topics, settings, counts) and
    `.stamp_ns` (int64 detection header stamps, for matching replayed outputs).
    """
    config = (config or RecordingConfig()).validate()
    if not bag_paths:
        raise DataFileError('no recordings given')
    if progress is None:
        progress = terminal_progress()
    elif progress is False:
        progress = None
    parts, summaries = [], []
    for path in bag_paths:
        part, summary = _extract_one(path, config, progress, max_message_bytes)
        if not len(part.rows):
            raise DataFileError(f'{path}: {summary.no_samples_reason}')
        parts.append(part)
        summaries.append(summary)

    def joined(name):  # one recording: no copy
        arrays = [getattr(p, name) for p in parts]
        return arrays[0] if len(arrays) == 1 else np.concatenate(arrays)

    rows, feats, stamp_ns = joined('rows'), joined('features'), joined('stamp_ns')
    cameras, camera_index = _joined_cameras(parts)
    samples = Samples(features=feats, yaw_deg=rows[:, _YAW], boxes=rows[:, _BOX],
                      image_size=rows[:, _SIZE], stamp=stamp_ns / NS,
                      source=', '.join(map(str, bag_paths)), cameras=cameras,
                      camera_index=camera_index)
    summary = ExtractionSummary(
        bags=summaries, used=int(len(samples)),
        detection_frames=sum(s.detection_frames for s in summaries),
        dropped=dict(sum((Counter(s.dropped) for s in summaries), Counter())),
        config=_config_dict(config))
    samples.stamp_ns = stamp_ns
    samples.label_mode = config.label_mode
    samples.provenance = {
        'recordings': [str(p) for p in bag_paths],
        'recordings_sha256': {str(p): sha256_of(p) for p in bag_paths},
        'recording_config': _config_dict(config),
        'label_convention': conventions.TEXT[config.label_mode],
        'recording_counts': {s.bag: {'detection_frames': s.detection_frames,
                                     'used': s.used, 'dropped': s.dropped}
                             for s in summaries},
    }
    return samples, summary


def _joined_cameras(parts):
    """(cameras, camera_index) over recordings: equal cameras share one index."""
    cameras, index = [], []
    for part in parts:
        local = part.rows[:, _CAMERA].astype(int)
        remap = np.full(len(part.cameras) + 1, -1, dtype=int)
        for k, cam in enumerate(part.cameras):
            if cam not in cameras:
                cameras.append(cam)
            remap[k] = cameras.index(cam)
        index.append(remap[local])        # local -1 picks the trailing -1
    if not cameras:
        return None, None
    return cameras, np.concatenate(index)


def _config_dict(config):
    d = asdict(config)
    if d['image_size'] is not None:
        d['image_size'] = list(d['image_size'])
    return d
