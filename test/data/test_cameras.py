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

"""Cameras of joined parts (samples CSVs or recordings): one index over all of them."""

from fuzzy_yaw_ros.core.camera import CameraModel
from fuzzy_yaw_ros.data.cameras import join_cameras
import numpy as np

A = CameraModel(640, 480, 554.0, 554.0, 320.0, 240.0)
B = CameraModel(1280, 720, 900.0, 900.0, 640.0, 360.0)


def test_equal_cameras_of_two_parts_share_one_index_and_none_stays_minus_one():
    cameras, index = join_cameras([
        ([A], np.array([0, -1, 0])),
        ([B, CameraModel(640, 480, 554.0, 554.0, 320.0, 240.0)], np.array([1, 0, -1])),
        ((), np.full(2, -1)),
    ])
    assert cameras == [A, B]
    assert index.tolist() == [0, -1, 0, 0, 1, -1, -1, -1]


def test_parts_without_cameras_join_to_none():
    assert join_cameras([((), np.full(3, -1)), ((), np.full(1, -1))]) == (None, None)
