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
Launch yaw_node (or, with lifecycle:=true, yaw_lifecycle_node) for one UAV.

    ros2 launch fuzzy_yaw_ros yaw_node.launch.py namespace:=uav1 \
        params_file:=/path/to/uav1.yaml detections_topic:=/uav1/camera/detections

Every argument has a default. The parameters come from `params_file` (default: the shipped
params/yaw_node.yaml, keyed /** so that it applies under any namespace), then from the
parameter arguments actually given (model_path, detection_type, input_qos, publish_stamped,
use_sim_time): an argument left at its default '' passes nothing, so the file's value (or
the node's default) stands; a `ros2 param dump` of a running node serves as params_file.
`log_level` sets the node's logger level; with `lifecycle:=true` the managed node runs and
`autostart` (default true) configures and activates it at once.

The module imports launch only inside generate_launch_description, so that
node_parameters, the rule above, can be checked without it.
"""

# (argument, default, description); the topic arguments remap the node's relative names.
ARGUMENTS = [
    ('namespace', '', 'namespace of the node, e.g. uav1 (one UAV per namespace)'),
    ('params_file', '', "parameters file; '' = the shipped params/yaw_node.yaml"),
    ('model_path', '', "model JSON file; '' = the params file's (default: the shipped "
                       'params/sugeno_camera.json)'),
    ('detection_type', '', "detection2d_array, roi or yolo; '' = the params file's"),
    ('input_qos', '', "sensor_data or reliable; '' = the params file's"),
    ('publish_stamped', '', "true or false: also publish yaw_correction_stamped; '' = the "
                            "params file's"),
    ('use_sim_time', '', "true: the node clock follows /clock; '' = the params file's"),
    ('log_level', 'info', 'logger level: debug, info, warn, error or fatal'),
    ('lifecycle', 'false', 'true: run yaw_lifecycle_node, the managed node'),
    ('autostart', 'true', 'with lifecycle:=true: configure and activate at start'),
    ('detections_topic', 'detections', 'Detection2DArray (or yolo DetectionArray) input'),
    ('roi_topic', 'detections/roi', 'RegionOfInterest input (detection_type roi)'),
    ('camera_info_topic', 'camera/camera_info', 'CameraInfo input (the image size)'),
    ('yaw_topic', 'yaw_correction', 'std_msgs/Float64 output'),
    ('yaw_stamped_topic', 'yaw_correction_stamped', 'geometry_msgs/QuaternionStamped output'),
]
REMAPS = [('detections', 'detections_topic'), ('detections/roi', 'roi_topic'),
          ('camera/camera_info', 'camera_info_topic'), ('yaw_correction', 'yaw_topic'),
          ('yaw_correction_stamped', 'yaw_stamped_topic')]
# Parameter arguments: passed to the node only when given (not '').
PARAMETER_ARGUMENTS = ('model_path', 'detection_type', 'input_qos', 'publish_stamped',
                       'use_sim_time')
BOOLEANS = ('publish_stamped', 'use_sim_time', 'lifecycle', 'autostart')


def typed(name, text):
    """Return a launch argument's text as its parameter's type (true/false for the booleans)."""
    if name not in BOOLEANS:
        return text
    if text.strip().lower() in ('true', '1', 'yes', 'on'):
        return True
    if text.strip().lower() in ('false', '0', 'no', 'off'):
        return False
    raise ValueError(f'launch argument {name}:={text!r} must be true or false')


def node_parameters(params_file, given):
    """Return the node's parameters: the file, then the parameter arguments that were given."""
    overrides = {name: typed(name, given[name]) for name in PARAMETER_ARGUMENTS
                 if given.get(name, '') != ''}
    return [params_file] + ([overrides] if overrides else [])


def _launch_setup(context):
    from ament_index_python.packages import get_package_share_directory
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node
    values = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    params_file = values['params_file'] or (
        f"{get_package_share_directory('fuzzy_yaw_ros')}/params/yaw_node.yaml")
    parameters = node_parameters(params_file, values)
    lifecycle = typed('lifecycle', values['lifecycle'])
    if lifecycle:
        parameters.append({'autostart': typed('autostart', values['autostart'])})
    return [Node(
        package='fuzzy_yaw_ros',
        executable='yaw_lifecycle_node' if lifecycle else 'yaw_node',
        name='yaw_node',
        namespace=values['namespace'],
        parameters=parameters,
        remappings=[(name, values[arg]) for name, arg in REMAPS],
        ros_arguments=['--log-level', values['log_level']],
        output='screen',
    )]


def generate_launch_description():
    """Declare the arguments and the node."""
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=description)
         for name, default, description in ARGUMENTS]
        + [OpaqueFunction(function=_launch_setup)])
