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
detection_type yolo: yolo_ros's yolo_msgs/DetectionArray in, live and in-process.

Also the warning when the input topic carries another message type.
"""

import math

from fuzzy_yaw_ros import live
from fuzzy_yaw_ros.ros import yaw_node as yn
import pytest
from rclpy.parameter import Parameter
from ros_fixtures import (detection_array, diag_values, H, offline_yaw_deg, reliable_qos,
                          RosHarness, W)

UGV_BOX = (300.0, 180.0, 380.0, 300.0)
PERSON_BOX = (100.0, 200.0, 160.0, 260.0)


def yolo_array(detections, stamp=(0, 0), frame_id=''):
    """Make a yolo_msgs DetectionArray from (class_name, score, (x1, y1, x2, y2)) tuples."""
    from yolo_msgs.msg import Detection, DetectionArray
    msg = DetectionArray()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame_id
    for class_id, (name, score, (x1, y1, x2, y2)) in enumerate(detections):
        det = Detection(class_id=class_id, class_name=name, score=score)
        det.bbox.center.position.x = (x1 + x2) / 2.0
        det.bbox.center.position.y = (y1 + y2) / 2.0
        det.bbox.size.x = x2 - x1
        det.bbox.size.y = y2 - y1
        msg.detections.append(det)
    return msg


def yolo_node(ros, model_path, name='yaw_node', **params):
    overrides = [Parameter('model_path', value=str(model_path)),
                 Parameter('detection_type', value='yolo'),
                 Parameter('input_qos', value='reliable'),
                 Parameter('image_width', value=W), Parameter('image_height', value=H)]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(yn.YawNode(name, context=ros.context, parameter_overrides=overrides))


def test_candidates_of_a_yolo_array_use_class_name_and_the_centre_size_box(yolo_msgs_install):
    cands = live.candidates_from_yolo(yolo_array([('ugv', 0.6, UGV_BOX),
                                                  ('person', 0.9, PERSON_BOX)]))
    assert cands == [('ugv', 0.6, UGV_BOX), ('person', 0.9, PERSON_BOX)]
    assert cands[1].class_id == 'person' and cands[1].box == PERSON_BOX


def test_yolo_detection_array_yaw_equals_offline_prediction(ros, model_files,
                                                            yolo_msgs_install):
    from geometry_msgs.msg import QuaternionStamped
    from std_msgs.msg import Float64
    from yolo_msgs.msg import DetectionArray
    node = yolo_node(ros, model_files['sugeno'])
    peer = ros.node()
    pub = peer.create_publisher(DetectionArray, 'detections', reliable_qos())
    yaws, stamped = [], []
    sub = peer.create_subscription(Float64, 'yaw_correction', lambda m: yaws.append(m.data),
                                   reliable_qos())
    peer.create_subscription(QuaternionStamped, 'yaw_correction_stamped', stamped.append, 10)
    assert ros.spin_until(lambda: pub.get_subscription_count() and sub.get_publisher_count())
    # the person scores higher, but target_class_id 'ugv' is matched against class_name
    pub.publish(yolo_array([('person', 0.9, PERSON_BOX), ('ugv', 0.6, UGV_BOX)],
                           stamp=(42, 7), frame_id='camera'))
    pub.publish(yolo_array([('person', 0.9, PERSON_BOX)]))
    assert ros.spin_until(lambda: node.pipeline.counters.messages_in == 2 and stamped)
    assert yaws == pytest.approx([-math.radians(offline_yaw_deg(model_files['sugeno'],
                                                                UGV_BOX))], abs=1e-9)
    assert (stamped[0].header.stamp.sec, stamped[0].header.stamp.nanosec) == (42, 7)
    d = diag_values(node)
    assert d['input_type'] == 'yolo_msgs/msg/DetectionArray'
    assert d['no_output.wrong_class'] == '1' and d['accepted'] == '1'


def test_a_publisher_of_another_type_on_the_input_topic_is_reported(
        ros, model_files, yolo_msgs_install, vision_msgs_install, capfd):
    from vision_msgs.msg import Detection2DArray
    node = yolo_node(ros, model_files['sugeno'])
    other = RosHarness()  # a participant of its own: one participant holds one type per topic
    try:
        pub = other.node('vision_publisher').create_publisher(Detection2DArray, 'detections',
                                                              reliable_qos())
        assert ros.spin_until(lambda: node.count_publishers('/detections') == 1, timeout=10)
        pub.publish(detection_array([UGV_BOX]))
        ros.spin_for_idle(0.2)
        assert node.pipeline.counters.messages_in == 0   # never arrives: another type
        node._check_input_types()
        node._check_input_types()                         # warned once, not at every tick
    finally:
        other.close()
    d = diag_values(node)
    assert d['other_input_types'] == 'vision_msgs/msg/Detection2DArray'
    assert d['detection_publishers'] == '0'
    warnings = [line for line in capfd.readouterr().err.splitlines()
                if 'has a publisher of vision_msgs/msg/Detection2DArray' in line]
    assert len(warnings) == 1, warnings
    assert 'takes yolo_msgs/msg/DetectionArray' in warnings[0]
    assert 'set detection_type:=detection2d_array' in warnings[0]
