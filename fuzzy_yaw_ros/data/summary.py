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

"""What extract_samples read, used and dropped: typed records, --summary-json, stderr lines."""

from dataclasses import dataclass, field
from typing import Any

from .bag.text import lost_text
from ..core.features import MAX_IMAGE_SIDE


@dataclass(frozen=True)
class StreamSummary:
    """One topic of a recording as read: message count, header stamps and receive times (s)."""

    topic: str
    msgtype: str
    messages: int
    first_stamp: float | None
    last_stamp: float | None
    first_receive: float | None
    last_receive: float | None

    def as_dict(self) -> dict[str, Any]:
        """Return the JSON layout ('type' for msgtype)."""
        return {'topic': self.topic, 'type': self.msgtype, 'messages': self.messages,
                'first_stamp': self.first_stamp, 'last_stamp': self.last_stamp,
                'first_receive': self.first_receive, 'last_receive': self.last_receive}


@dataclass(frozen=True)
class CameraPitch:
    """Where the cameras' pitch came from: --camera-pitch, /tf_static mounts, or the default."""

    source: str
    deg: float | list   # one pitch, or the distinct pitches of several mounts
    mounts: list = field(default_factory=list)  # data.mount.CameraMount of each camera frame

    def as_dict(self) -> dict[str, Any]:
        """Return the JSON layout."""
        return {'source': self.source, 'deg': self.deg,
                'mounts': [m.as_dict() for m in self.mounts]}

    def text(self) -> str:
        """Say it in words: '25 deg from /tf_static (base_link <- camera_optical_frame)'."""
        if self.source == '--camera-pitch':
            return f'{self.deg:g} deg from --camera-pitch'
        if not self.mounts:
            return f'{self.deg:g} deg, {self.source}'
        return '; '.join(f'{m.pitch_deg:.6g} deg from {self.source} ({m.describe()})'
                         for m in self.mounts)


@dataclass(frozen=True)
class RecordingSummary:
    """One recording's extraction: what was read, used and dropped, and why."""

    bag: str
    storage: str
    compression: str
    topics: dict            # role ('detections', 'uav', ...) -> topic
    types: dict             # role -> message type
    messages_read: int
    messages_expected: int  # of those topics, by the bag's index
    detection_frames: int
    used: int
    dropped: dict           # reason -> detection frames
    pose_samples_dropped: dict  # 'topic reason' -> pose messages
    choices: dict           # target-choice counts
    streams: list           # StreamSummary per topic read
    notes: list
    read_error: str | None  # why reading stopped early (salvage), else None
    image_size_source: str
    detection_stamps: str
    camera_pitch: CameraPitch
    calibrated_cameras: int
    camera_info_rejected: int = 0  # CameraInfo sizes of 0 or beyond MAX_IMAGE_SIDE
    no_samples_reason: str | None = None  # set when nothing was used
    messages_indexed: bool = True  # messages_expected comes from an index (else: from the reading)

    def as_dict(self) -> dict[str, Any]:
        """Return the JSON layout (the last three keys only when they say something)."""
        d: dict[str, Any] = {
             'bag': self.bag, 'storage': self.storage, 'compression': self.compression,
             'topics': dict(self.topics), 'types': dict(self.types),
             'messages_read': self.messages_read, 'messages_expected': self.messages_expected,
             'detection_frames': self.detection_frames, 'used': self.used,
             'dropped': dict(self.dropped),
             'pose_samples_dropped': dict(self.pose_samples_dropped),
             'choices': dict(self.choices), 'streams': [s.as_dict() for s in self.streams],
             'notes': list(self.notes), 'read_error': self.read_error,
             'image_size_source': self.image_size_source,
             'detection_stamps': self.detection_stamps,
             'camera_pitch': self.camera_pitch.as_dict(),
             'calibrated_cameras': self.calibrated_cameras}
        if self.camera_info_rejected:
            d['camera_info_rejected'] = self.camera_info_rejected
        if self.no_samples_reason is not None:
            d['no_samples_reason'] = self.no_samples_reason
        if not self.messages_indexed:   # messages_expected is then what could be read
            d['messages_indexed'] = False
        return d


@dataclass(frozen=True)
class ExtractionSummary:
    """All recordings of one extract_samples call, with the totals and the settings used."""

    bags: list              # RecordingSummary per recording, in the order given
    used: int
    detection_frames: int
    dropped: dict           # reason -> detection frames, over all recordings
    config: dict            # the RecordingConfig, JSON-ready

    def as_dict(self) -> dict[str, Any]:
        """Return the layout `extract --summary-json` writes."""
        return {'bags': [b.as_dict() for b in self.bags], 'used': self.used,
                'detection_frames': self.detection_frames, 'dropped': dict(self.dropped),
                'config': self.config}


def format_summary(summary: ExtractionSummary) -> str:
    """Human-readable lines of an extract_samples summary."""
    lines = []
    for s in summary.bags:
        of = (f'of {s.messages_expected} indexed' if s.messages_indexed else
              '(no index survived to say how many there were)')
        lines.append(f'{s.bag} ({s.storage}, compression {s.compression}): '
                     f'{s.messages_read} messages read {of}')
        for st in s.streams:
            lines.append(f'  {st.topic} [{st.msgtype}]: {st.messages} msgs, stamps '
                         f'{_fmt_seconds(st.first_stamp)}..{_fmt_seconds(st.last_stamp)} s, '
                         f'received {_fmt_seconds(st.first_receive)}..'
                         f'{_fmt_seconds(st.last_receive)} s')
        lines.append(f'  detections: {s.detection_frames} frames read, {s.used} used, '
                     f'{sum(s.dropped.values())} dropped'
                     + (': ' + ', '.join(f'{k} {v}' for k, v in s.dropped.items())
                        if s.dropped else ''))
        lines.append(f'  detection stamps: {s.detection_stamps}; image size from '
                     f'{s.image_size_source}')
        if s.calibrated_cameras:
            lines.append('  camera pitch: ' + s.camera_pitch.text())
        if s.choices:
            lines.append('  target choice: ' + ', '.join(f'{k} {v}' for k, v in
                                                         s.choices.items())
                         + ' (class id, min score, then highest score)')
        if s.pose_samples_dropped:
            lines.append('  pose samples dropped: ' + ', '.join(
                f'{k} {v}' for k, v in s.pose_samples_dropped.items()))
        if s.camera_info_rejected:
            lines.append(f'  camera info: {s.camera_info_rejected} messages with an image '
                         f'size of 0 or beyond {MAX_IMAGE_SIDE} px a side ignored')
        for note in s.notes:
            lines.append(f'  note: {note}')
        lost = s.messages_expected - s.messages_read
        if lost > 0 and not s.read_error and s.messages_indexed:
            lines.append(f'  not read: {lost} of the {s.messages_expected} indexed messages '
                         f'of these topics')
        if s.read_error:
            lines.append(f'  salvage: reading stopped early ({s.read_error}); '
                         f'{s.messages_read} messages used, '
                         f'{lost_text(s.messages_read, s.messages_expected, s.messages_indexed)}')
    if len(summary.bags) > 1:
        lines.append(f'total: {summary.detection_frames} detection frames, '
                     f'{summary.used} samples')
    return '\n'.join(lines)


def _fmt_seconds(v):
    return '-' if v is None else f'{v:.3f}'
