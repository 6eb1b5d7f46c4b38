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

"""The cameras of one recording: size and intrinsics from CameraInfo, mounts from /tf_static."""

from collections.abc import Iterable
from dataclasses import replace
import math

from ..bag.records import CameraInfoFields, StaticTransform
from ..mount import camera_mount, frame_name, MOUNT_NOTE_DEG, mount_offset
from ..summary import CameraPitch
from ...core.camera import camera_from_info
from ...core.features import valid_image_size
from ...errors import DataFileError, InputError


class CameraState:
    """
    What the CameraInfo and /tf_static streams of one recording have said so far.

    image_size: the (W, H) detections are labelled with (None: none usable yet);
    camera_idx: the index into cameras of the latest CameraInfo (-1: uncalibrated).
    """

    def __init__(self, path, config, tf_topic):
        self.path = path
        self.config = config
        self.camera_yaw_offset_deg = config.camera_yaw_offset_deg
        self.size_from_camera_info = config.image_size is None
        self.image_size = config.image_size
        self.camera_info_rejected = 0  # sizes of 0 or beyond MAX_IMAGE_SIDE
        self.cameras = []          # distinct calibrated cameras of the CameraInfo stream
        self.camera_frames = []    # the optical frame of each (when /tf_static is read)
        self._camera_keys = {}     # CameraInfo fields -> index into cameras (-1: uncalibrated)
        self.tf_topic = tf_topic
        self.static_transforms = {}   # child frame -> its latest /tf_static transform
        self.mounts = []              # CameraMount of each camera frame, when resolved
        self.offsets = []             # each camera's (x, y, z) on the body (NaN: no mount)
        self.mount_notes = []
        self.camera_idx = -1

    def camera_info(self, info: CameraInfoFields) -> None:
        """Take a decoded CameraInfo: the image size and the current camera."""
        if self.size_from_camera_info:
            w, h = info.width, info.height
            if valid_image_size(w, h):
                self.image_size = (w, h)
            else:  # detections wait for a usable size (no_image_size_yet)
                self.image_size = None
                self.camera_info_rejected += 1
        idx = self._camera_keys.get(info[1:])
        if idx is None:
            idx = self._new_camera(info)
        self.camera_idx = idx

    def static_transforms_seen(self, transforms: Iterable[StaticTransform]) -> None:
        """Keep each child frame's latest static transform (tf2 replaces, never merges)."""
        for tf in transforms:
            self.static_transforms[frame_name(tf.child)] = tf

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

    def mount_pitch(self) -> None:
        """
        Set each camera's pitch from its /tf_static mount, unless --camera-pitch gave it.

        The mount's roll and yaw are the camera's too (the features level with them);
        each camera's offset on the body (offsets) is its mount's translation. Runs
        once the whole recording is read (/tf_static may come after the first
        CameraInfo). A given pitch that the mount contradicts gets a note.
        """
        self.offsets = [(math.nan,) * 3] * len(self.cameras)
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
            self.offsets[i] = mount_offset(self.static_transforms, mount, self.tf_topic)
            try:
                self.cameras[i] = replace(cam, pitch_deg=mount.pitch_deg if given is None
                                          else cam.pitch_deg, roll_deg=mount.roll_deg,
                                          yaw_deg=mount.yaw_deg)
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
                                        f'optical axis; the camera features turn it out')
            yaw_off = m.yaw_deg - self.camera_yaw_offset_deg
            if abs((yaw_off + 180.0) % 360.0 - 180.0) > MOUNT_NOTE_DEG:
                self.mount_notes.append(f'{where} is yawed {m.yaw_deg:+.2f} deg (CCW) on '
                                        f'{m.chain[0]!r}; labels use --camera-yaw-offset '
                                        f'{self.camera_yaw_offset_deg:g}')

    def pitch_summary(self) -> CameraPitch:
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
