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
yaw_lifecycle_node, live and in-process: transitions gate the model and the output.

Configure loads and validates the model, activate subscribes and publishes,
deactivate stops output, cleanup releases.
"""

import math

from fuzzy_yaw_ros.ros.yaw_lifecycle_node import YawLifecycleNode
import pytest
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from ros_fixtures import diag_values, H, offline_yaw_deg, W, YawProbe

BOX = (300, 180, 380, 300)
SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE


def lifecycle_node(ros, model_path):
    return ros.add(YawLifecycleNode(context=ros.context, parameter_overrides=[
        Parameter('model_path', value=str(model_path)), Parameter('detection_type', value='roi'),
        Parameter('input_qos', value='reliable'), Parameter('image_width', value=W),
        Parameter('image_height', value=H)]))


def test_transitions_gate_the_output(ros, model_files):
    node = lifecycle_node(ros, model_files['sugeno'])
    probe = YawProbe(ros)
    assert node.pipeline is None and node.count_subscribers('/detections/roi') == 0
    assert node.trigger_configure() == SUCCESS
    assert node.pipeline.model.kind == 'sugeno'
    assert node.count_subscribers('/detections/roi') == 0     # configured, not yet active
    assert diag_values(node)['input_type'] == 'sensor_msgs/msg/RegionOfInterest'
    assert node.diagnostics_status().message == 'inactive (lifecycle)'

    assert node.trigger_activate() == SUCCESS
    probe.wait_matched(probe.roi_pub)
    probe.roi(*BOX)
    (yaw,) = probe.expect(1)
    assert yaw == pytest.approx(-math.radians(offline_yaw_deg(model_files['sugeno'], BOX)),
                                abs=1e-9)

    assert node.trigger_deactivate() == SUCCESS
    assert ros.spin_until(lambda: probe.roi_pub.get_subscription_count() == 0)
    probe.roi(*BOX)
    ros.spin_for_idle(0.2)
    assert len(probe.yaws) == 1 and node.pipeline.counters.messages_in == 1

    assert node.trigger_activate() == SUCCESS                 # and back: output resumes
    probe.wait_matched(probe.roi_pub)
    probe.roi(*BOX)
    assert probe.expect(2)[1] == yaw
    assert node.trigger_deactivate() == SUCCESS
    assert node.trigger_cleanup() == SUCCESS
    assert node.pipeline is None and node.count_publishers('/yaw_correction') == 0


def test_a_bad_model_fails_configure_and_a_good_one_then_configures(ros, model_files, tmp_path):
    node = lifecycle_node(ros, tmp_path / 'missing.json')
    assert node.trigger_configure() == FAILURE
    assert node.pipeline is None and node.count_publishers('/yaw_correction') == 0
    assert node.set_parameters([Parameter('model_path',
                                          value=str(model_files['mamdani']))])[0].successful
    assert node.trigger_configure() == SUCCESS
    assert node.pipeline.model.kind == 'mamdani'
