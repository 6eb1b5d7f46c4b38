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
A trivial rclpy node that answers every RegionOfInterest with a Float64.

bench/node_latency.py measures it first: the latency floor of Python rclpy
and loopback DDS on this machine, against which yaw_node's own cost shows.
--executor drain|single: the executor yaw_node would use (ros/executors.py),
so the floor of each is measured (bench/soak.py --echo).
"""

import argparse

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import RegionOfInterest
from std_msgs.msg import Float64


def main():
    parser = argparse.ArgumentParser(description='trivial RegionOfInterest -> Float64 echo')
    parser.add_argument('--executor', choices=('drain', 'single'), default='single')
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node('echo_floor')
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(Float64, 'yaw_correction', qos)
    node.create_subscription(RegionOfInterest, 'detections/roi',
                             lambda _msg: pub.publish(Float64(data=0.0)), qos)
    from fuzzy_yaw_ros.ros.executors import EXECUTORS
    executor = EXECUTORS[args.executor]()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass    # Ctrl-C, or SIGINT/SIGTERM through rclpy's handler (it shut the context down)
    except RuntimeError:
        if executor.context.ok():
            raise
        # the handler shut the context down under the callback's publish (the stock executor)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
