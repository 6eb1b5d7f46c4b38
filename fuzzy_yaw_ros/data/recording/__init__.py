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

extract_samples(bag_paths, config) reads each bag in one streaming pass and counts every
frame that does not become a sample (docs/trainer.md, reading recordings). Modules: config,
topics, extraction (the pass), camera_state, streams, rows, extract.
"""

from .config import CONFIG_FIELDS, load_config_file, recording_config, RecordingConfig
from .extract import extract_samples
from .streams import format_stamp_ns

__all__ = ['CONFIG_FIELDS', 'extract_samples', 'format_stamp_ns', 'load_config_file',
           'RecordingConfig', 'recording_config']
