"""ROS 2 side: the live `yaw_node` and `fuzzy-yaw replay`. The only modules that
import rclpy (and only when they run, never at package import)."""
