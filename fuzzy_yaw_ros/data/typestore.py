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

"""Definitions for bags that store none: Jazzy's from rosbags, vision_msgs 4.x from data/msg/."""

from functools import lru_cache
from pathlib import Path

from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from rosbags.typesys.store import Typestore

MSG_DIR = Path(__file__).with_name('msg')
VISION_MSGS = ('Point2D', 'Pose2D', 'BoundingBox2D', 'ObjectHypothesis',
               'ObjectHypothesisWithPose', 'Detection2D', 'Detection2DArray')


def vision_msgs_definitions() -> dict[str, str]:
    """{'vision_msgs/msg/Point2D': text, ...} from the shipped .msg files."""
    return {f'vision_msgs/msg/{name}': (MSG_DIR / f'{name}.msg').read_text()
            for name in VISION_MSGS}


@lru_cache(maxsize=None)
def default_typestore() -> Typestore:
    """Jazzy standard types plus vision_msgs 4.x (cached; do not mutate)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict = {}
    for name, text in vision_msgs_definitions().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store
