# tf2_msgs/msg/TFMessage (ROS 2 Jazzy geometry2 0.36, identical layout)
geometry_msgs/TransformStamped[] transforms
