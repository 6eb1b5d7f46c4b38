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
header stamp, then gets interpolated poses and a label (sync.yaw_label).
Every frame that does not become a sample is counted with its reason;
nothing is dropped silently.

Each bag is its own recording: poses of one bag never label detections of
another. Samples are returned sorted by detection stamp within each bag, bags
in the order given.

Modules: config (RecordingConfig), topics (roles of the bag's topics),
extraction (the streaming pass), camera_state (CameraInfo, /tf_static),
streams (per-topic bookkeeping), rows (the sample row layout, box checks),
extract (extract_samples over several recordings).
"""

from .config import CONFIG_FIELDS, load_config_file, recording_config, RecordingConfig
from .extract import extract_samples
from .streams import format_stamp_ns

__all__ = ['CONFIG_FIELDS', 'extract_samples', 'format_stamp_ns', 'load_config_file',
           'RecordingConfig', 'recording_config']
