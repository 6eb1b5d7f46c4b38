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
Launch yaw_node for one UAV: namespace, parameters file, model and topic remaps.

    ros2 launch fuzzy_yaw_ros yaw_node.launch.py namespace:=uav1 \
        detections_topic:=/uav1/camera/detections model_path:=/path/to/sugeno.json

Every argument has a default, so `ros2 launch fuzzy_yaw_ros yaw_node.launch.py`
alone starts the node as `ros2 run` does, with the shipped params/yaw_node.yaml
(keyed /**, so it applies under any namespace).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

# (argument, default, description); the topic arguments remap the node's relative names.
ARGUMENTS = [
    ('namespace', '', 'namespace of the node, e.g. uav1 (one UAV per namespace)'),
    ('params_file', PathJoinSubstitution([FindPackageShare('fuzzy_yaw_ros'), 'params',
                                          'yaw_node.yaml']),
     'parameters file (default: the shipped params/yaw_node.yaml)'),
    ('model_path', '', "model JSON file; '' = the shipped params/sugeno_camera.json"),
    ('detection_type', 'detection2d_array', 'input type: detection2d_array, roi or yolo'),
    ('detections_topic', 'detections', 'Detection2DArray (or yolo DetectionArray) input'),
    ('roi_topic', 'detections/roi', 'RegionOfInterest input (detection_type roi)'),
    ('camera_info_topic', 'camera/camera_info', 'CameraInfo input (the image size)'),
    ('yaw_topic', 'yaw_correction', 'std_msgs/Float64 output'),
    ('yaw_stamped_topic', 'yaw_correction_stamped', 'geometry_msgs/QuaternionStamped output'),
]
REMAPS = [('detections', 'detections_topic'), ('detections/roi', 'roi_topic'),
          ('camera/camera_info', 'camera_info_topic'), ('yaw_correction', 'yaw_topic'),
          ('yaw_correction_stamped', 'yaw_stamped_topic')]


def generate_launch_description():
    """Declare the arguments and the node."""
    node = Node(
        package='fuzzy_yaw_ros',
        executable='yaw_node',
        name='yaw_node',
        namespace=LaunchConfiguration('namespace'),
        parameters=[
            LaunchConfiguration('params_file'),
            {'model_path': ParameterValue(LaunchConfiguration('model_path'), value_type=str),
             'detection_type': LaunchConfiguration('detection_type')},
        ],
        remappings=[(name, LaunchConfiguration(arg)) for name, arg in REMAPS],
        output='screen',
    )
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=description)
         for name, default, description in ARGUMENTS] + [node])
