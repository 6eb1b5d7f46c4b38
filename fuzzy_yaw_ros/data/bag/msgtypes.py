"""Names of the message types the reader decodes (ROS 2 Jazzy, vision_msgs 4.x, yolo_msgs)."""

POSE_STAMPED = 'geometry_msgs/msg/PoseStamped'
TRANSFORM_STAMPED = 'geometry_msgs/msg/TransformStamped'
CAMERA_INFO = 'sensor_msgs/msg/CameraInfo'
ROI = 'sensor_msgs/msg/RegionOfInterest'
DETECTION_ARRAY = 'vision_msgs/msg/Detection2DArray'
YOLO_ARRAY = 'yolo_msgs/msg/DetectionArray'  # yolo_ros; decoded from the bag's definition
