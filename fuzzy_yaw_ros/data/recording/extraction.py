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

"""The streaming pass over one recording: poses into tracks, detections into labelled rows."""

from array import array
from collections import Counter
from collections.abc import Iterable
import heapq
import struct

from .camera_state import CameraState
from .rows import checked_rows, platform_rows, ray_keep
from .streams import format_stamp_ns, NS, PoseTopic, Stream
from ..bag import Bag, pose_layout
from ..bag.reader import ProgressBar
from ..bag.records import Record
from ..bag.text import one_line
from ..summary import RecordingSummary
from ..sync import PoseTrack, yaw_label
from ...core.airframe import roll_pitch_deg
from ...core.selection import select_target
from ...detection_types import BY_MSGTYPE
from ...errors import DataFileError

# Drop reasons beyond those of selection, sync and the box checks (rows.py).
NO_IMAGE_SIZE = 'no_image_size_yet'
UNDECODABLE = 'undecodable_message'
EMPTY_ROI = 'empty_roi'


class Extraction:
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
        self.streams = {t: Stream(t, m, self.tracks.get(t)) for t, m in roles.values()}
        self.det_topic, self.det_type = roles['detections']
        self.det_has_header = BY_MSGTYPE[self.det_type].has_header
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
        self.cams = CameraState(self.path, config, roles.get('tf_static', (None, None))[0])
        self.tf_topic = self.cams.tf_topic
        self.out_ns = array('q')
        self.out = array('d')  # x1 y1 x2 y2 W H yaw camera-index roll pitch z (rows.ROW)

    def run(self, batches: Iterable[list[Record]], bar: ProgressBar | None) -> None:
        """Consume lists of (topic, log_time_ns, rawdata) records in receive order."""
        # Plain tuples in PoseTopic's field order (they unpack faster than a NamedTuple).
        self._poses = {t: tuple(PoseTopic(track, self.streams[t], None, 0, None, track.stamps,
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
        poses = self._poses
        uav, ugv = self.uav, self.ugv
        pending = self.pending
        heappop = heapq.heappop
        struct_error = struct.error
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
                    self._camera_info(raw, t_log)
                elif topic == self.tf_topic:
                    self._tf_static(raw, t_log)
        finally:
            self._pushed = pushed

    def _camera_info(self, raw, t_log):
        try:
            info = self.decoders[self.cam_topic](raw)
        except Exception as exc:
            self._undecodable(self.cam_topic, exc)
            return
        self.cams.camera_info(info)
        self.streams[self.cam_topic].see(info.stamp_ns, t_log)

    def _tf_static(self, raw, t_log):
        try:
            transforms = self.decoders[self.tf_topic](raw)
        except Exception as exc:
            self._undecodable(self.tf_topic, exc)
            return
        self.cams.static_transforms_seen(transforms)
        self.streams[self.tf_topic].see(None, t_log)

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
                pose = PoseTopic._make(self._poses[topic])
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
        if not self.det_has_header:  # RegionOfInterest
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
        cams = self.cams
        size = cams.image_size
        if size is None:
            self.dropped[NO_IMAGE_SIZE] += 1
            return
        size = (size[0], size[1], cams.camera_idx)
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
        roll, pitch = roll_pitch_deg(*a[1])
        self.out_ns.append(stamp)
        self.out.extend((box[0], box[1], box[2], box[3], size[0], size[1], theta, size[2],
                         roll, pitch, a[0][2]))

    def finish(self) -> None:
        """Resolve what still waits (the streams have ended), then check and sort the rows."""
        while self.pending:
            stamp, _, box, size = heapq.heappop(self.pending)
            self._resolve(stamp, box, size)
        out, out_ns = self.out, self.out_ns
        self.out = self.out_ns = None
        self.rows, self.stamp_ns, self.features = checked_rows(out, out_ns, self.dropped)

    def finish_platform(self) -> None:
        """
        Set the platform columns and drop the rows without a level-frame bearing.

        After cams.mount_pitch(): the cameras' pitch and offset are final only then.
        """
        self.platform = platform_rows(self.rows, self.cams.offsets)
        keep = ray_keep(self.rows, self.platform, self.cams.cameras, self.dropped)
        if not keep.all():
            self.rows, self.stamp_ns = self.rows[keep], self.stamp_ns[keep]
            self.features, self.platform = self.features[keep], self.platform[keep]

    def summary(self, expected: int, notes: Iterable[str], bag: Bag) -> RecordingSummary:
        """Return the RecordingSummary of what was read (after finish())."""
        used = len(self.rows)
        streams = [st.summary() for st in self.streams.values()]  # (before _why_none)
        return RecordingSummary(
            bag=self.path, storage=bag.storage, compression=bag.compression,
            topics={role: topic for role, (topic, _) in self.roles.items()},
            types={role: msgtype for role, (_, msgtype) in self.roles.items()},
            messages_read=self.n_messages, messages_expected=expected,
            messages_indexed=bag.counts_indexed,
            detection_frames=self.n_frames, used=used,
            dropped=dict(sorted(self.dropped.items())),
            pose_samples_dropped=dict(sorted(self.pose_dropped.items())),
            choices=dict(self.choices), streams=streams, notes=list(notes),
            read_error=self.read_error,
            image_size_source=('--image-size' if self.config.image_size is not None
                               else self.roles['camera_info'][0]),
            detection_stamps=('header.stamp' if self.det_has_header else
                              f'bag receive time ({self.det_type.split("/")[-1]} has no header)'),
            camera_pitch=self.cams.pitch_summary(), calibrated_cameras=len(self.cams.cameras),
            camera_info_rejected=self.cams.camera_info_rejected,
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
