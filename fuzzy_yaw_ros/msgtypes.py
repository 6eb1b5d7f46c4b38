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

"""Names of the ROS message types the package uses; imports nothing, so the node can use it."""

import importlib
import math
from typing import Any

POSE_STAMPED = 'geometry_msgs/msg/PoseStamped'
TRANSFORM_STAMPED = 'geometry_msgs/msg/TransformStamped'
CAMERA_INFO = 'sensor_msgs/msg/CameraInfo'
ROI = 'sensor_msgs/msg/RegionOfInterest'
DETECTION_ARRAY = 'vision_msgs/msg/Detection2DArray'
YOLO_ARRAY = 'yolo_msgs/msg/DetectionArray'  # yolo_ros; decoded from the bag's definition
TF_MESSAGE = 'tf2_msgs/msg/TFMessage'  # /tf_static: the camera mount (data/mount.py)
IMU = 'sensor_msgs/msg/Imu'  # the UAV's gyro (prediction) and attitude; fly --record writes one
# yaw_node's yaw_correction_stamped: the yaw as a rotation about z of the header's frame
# (stamped_frame_id, z up), with the detection's capture stamp (docs/conventions.md).
YAW_STAMPED = 'geometry_msgs/msg/QuaternionStamped'
OUTPUT_DEPTH = 10  # the history of the node's reliable outputs: replay keeps fewer in flight


def yaw_quaternion(yaw_rad: float) -> tuple[float, float]:
    """Return (z, w) of the rotation by `yaw_rad` about z (x = y = 0): YAW_STAMPED's value."""
    half = 0.5 * yaw_rad
    return math.sin(half), math.cos(half)


def quaternion_yaw(z: float, w: float) -> float:
    """Return the yaw (radians, positive = CCW about z) of a yaw-only quaternion (z, w)."""
    return 2.0 * math.atan2(z, w)


def package_and_name(msgtype: str) -> tuple[str, str]:
    """Split 'vision_msgs/msg/Detection2DArray' into ('vision_msgs', 'Detection2DArray')."""
    package, _, name = msgtype.split('/')
    return package, name


def message_class(msgtype: str) -> Any:
    """Import the rclpy class of `msgtype` ('pkg/msg/Name'); None if its package is absent."""
    package, name = package_and_name(msgtype)
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except ImportError:
        return None


# How to make a message package importable (none is on the Python package index).
HOW_TO_GET = {
    'vision_msgs': "install ROS 2 Jazzy's ros-jazzy-vision-msgs from the ROS apt repository "
                   '(or build vision_msgs in a colcon workspace) and source its setup.bash '
                   "first; in this repository's pip venv, `source .cache/vision_msgs/env.sh` "
                   '(the test-only build that scripts/test.sh and scripts/demo.sh make); '
                   'vision_msgs is not on the Python package index',
    'yolo_msgs': "build yolo_ros's yolo_msgs in a colcon workspace and source its "
                 'install/setup.bash first',
}
