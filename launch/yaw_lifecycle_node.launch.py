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
Launch yaw_lifecycle_node, the managed node, configured and activated at start.

    ros2 launch fuzzy_yaw_ros yaw_lifecycle_node.launch.py namespace:=uav1 autostart:=false

yaw_node.launch.py with lifecycle:=true: the same arguments (autostart:=false leaves the
node unconfigured, for a lifecycle manager).
"""

import os


def generate_launch_description():
    """Include yaw_node.launch.py with lifecycle:=true."""
    from launch import LaunchDescription
    from launch.actions import IncludeLaunchDescription
    from launch.launch_description_sources import PythonLaunchDescriptionSource
    here = os.path.dirname(os.path.abspath(__file__))
    return LaunchDescription([IncludeLaunchDescription(
        PythonLaunchDescriptionSource(os.path.join(here, 'yaw_node.launch.py')),
        launch_arguments=[('lifecycle', 'true')])])
