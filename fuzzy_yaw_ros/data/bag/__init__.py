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
Reading rosbag2 recordings: raw messages, their topics, and fast decoders.

reader.open_bag(path) -> Bag is the facade; storage.py is the seam with one backend per
format; decoders and extractors turn bytes or deserialized messages into the same records
(docs/architecture.md, storage formats). Type names are re-exported from msgtypes.
"""

from .decoders import (decode_camera_info, decode_pose_stamped, decode_region_of_interest,
                       decode_transform_stamped, decoder_for, Detection2DArrayDecoder,
                       fast_decoder, pose_layout, same_layout)
from .extractors import GENERIC_EXTRACTORS
from .reader import Bag, deserializer_for, iter_raw_messages, open_bag, scan_topics
from .records import (BagScan, CameraInfoFields, RawMessage, StaticTransform, TopicInfo,
                      TopicScan)
from ...msgtypes import (CAMERA_INFO, DETECTION_ARRAY, package_and_name, POSE_STAMPED, ROI,
                         TF_MESSAGE, TRANSFORM_STAMPED, YOLO_ARRAY)

__all__ = [
    'Bag', 'BagScan', 'CAMERA_INFO', 'CameraInfoFields', 'DETECTION_ARRAY',
    'Detection2DArrayDecoder', 'GENERIC_EXTRACTORS', 'POSE_STAMPED', 'RawMessage', 'ROI',
    'StaticTransform', 'TF_MESSAGE', 'TRANSFORM_STAMPED', 'TopicInfo', 'TopicScan',
    'decode_camera_info', 'decode_pose_stamped', 'decode_region_of_interest',
    'decode_transform_stamped', 'decoder_for', 'deserializer_for', 'fast_decoder',
    'iter_raw_messages', 'open_bag', 'package_and_name', 'pose_layout', 'same_layout',
    'scan_topics', 'YOLO_ARRAY',
]
