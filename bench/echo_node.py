"""A trivial rclpy node that answers every RegionOfInterest with a Float64.

bench/node_latency.py measures it first: the latency floor of Python rclpy
and loopback DDS on this machine, against which yaw_node's own cost shows.
"""

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import RegionOfInterest
from std_msgs.msg import Float64


def main():
    rclpy.init()
    node = rclpy.create_node('echo_floor')
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(Float64, 'yaw_correction', qos)
    node.create_subscription(RegionOfInterest, 'detections/roi',
                             lambda _msg: pub.publish(Float64(data=0.0)), qos)
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == '__main__':
    main()
