# yaw_node parameters, every one with its default. Keyed /** so that they apply to the
# node under any name and namespace (one UAV per namespace):
#   ros2 run fuzzy_yaw_ros yaw_node --ros-args -r __ns:=/uav1 --params-file params/yaw_node.yaml
#
# Output convention: yaw_correction (std_msgs/msg/Float64) is by default REP-103,
# radians, positive = turn LEFT (CCW), i.e. -radians(theta) where theta is the
# model's bearing in degrees, positive = target to the RIGHT (docs/conventions.md).
#
# Endpoints (relative names: remap them, e.g. -r detections:=/camera/boxes; namespaces
# apply) and their QoS:
#   sub detections          vision_msgs/msg/Detection2DArray   sensor data QoS: best effort, keep last 5, volatile
#   sub detections/roi      sensor_msgs/msg/RegionOfInterest   sensor data QoS (only with detection_type: roi)
#   sub camera/camera_info  sensor_msgs/msg/CameraInfo         sensor data QoS
#   pub yaw_correction      std_msgs/msg/Float64               reliable, keep last 10, volatile
#   pub yaw_correction_stamped geometry_msgs/msg/QuaternionStamped  the yaw as a rotation
#                           about z of stamped_frame_id (REP-103 radians), stamped with the
#                           detection's capture stamp (publish_stamped); same QoS
#   pub /diagnostics        diagnostic_msgs/msg/DiagnosticArray reliable, keep last 10, 1 Hz
#   srv ~/reload_model      std_srvs/srv/Trigger               reload model_path from disk
# With input_qos: reliable the three inputs are reliable, keep last 1000 (benches, replay).
# Set at startup only (a later set to the same value succeeds, to another is refused):
# detection_type, input_qos, publish_stamped, executor.
/**:
  ros__parameters:
    # Model JSON file; '' = the shipped params/sugeno_camera.json, the camera-feature
    # model (needs a calibrated camera_info; any calibrated camera), found in the ament
    # share dir, then <sys.prefix>/share/fuzzy_yaw_ros/params, then the source checkout's
    # params/. The paper-exact params/sugeno.json needs only the image size.
    # Setting it at run time loads and validates the new file; on failure the
    # old model stays in service and the set is refused with the reason.
    model_path: ''
    # Input message type: detection2d_array (vision_msgs 4.x) or roi (sensor_msgs).
    detection_type: detection2d_array
    # sensor_data (best effort) or reliable (keep last 1000).
    input_qos: sensor_data
    # Also publish yaw_correction_stamped (geometry_msgs/msg/QuaternionStamped): the yaw
    # as a rotation about z of stamped_frame_id (always REP-103: yaw = 2 atan2(z, w)),
    # stamped with the detection's capture stamp, so consumers can synchronise, reject
    # stale values and tf2-transform it into odom/map (the heading to turn to).
    publish_stamped: true
    # The frame that rotation lives in: z up, x the direction the camera looks (levelled).
    stamped_frame_id: base_link
    # Camera mounting down-tilt in degrees (positive = looking down, -85..85) for
    # camera-feature models, which take K and D from CameraInfo (no calibrated K: no
    # output, no_output.no_intrinsics); 90 = the model file's training pitch.
    camera_pitch_deg: 90.0
    # Image size in pixels; 0 = take it from CameraInfo. Both > 0 override CameraInfo.
    image_width: 0
    image_height: 0
    # Target choice (core.selection): class id ('' = any class), minimum score,
    # policy highest_score | largest_area | nearest_previous.
    target_class_id: ugv
    min_score: 0.0
    selection: highest_score
    # Seconds without an accepted detection before the target counts as lost.
    target_timeout: 0.5
    # silent: publish nothing when lost; zero: publish 0.0 at the loss and for
    # every frame without a target while lost.
    lost_target_behavior: silent
    # Clamp |yaw| (model degrees) before conversion; 0 disables.
    max_abs_yaw_deg: 90.0
    # none | ema (new = alpha * raw + (1 - alpha) * previous).
    smoothing: none
    ema_alpha: 0.5
    # Limit the change of the output between detections (deg/s, detection
    # stamps; receive time for RegionOfInterest); 0 disables.
    max_yaw_rate_deg_s: 0.0
    # rad | deg, and positive_left (REP-103) | positive_right (model space).
    output_units: rad
    output_sign: positive_left
    # Detection stamps (0 = unset, no ordering): one older than the newest seen by
    # at most this many seconds is out of order and dropped; further back is a
    # clock jump of the source (accepted, smoothing/rate limit restart).
    clock_jump_threshold: 1.0
    # Drop detections whose stamp is older than this against the node clock
    # (seconds; use_sim_time applies); 0 disables.
    max_detection_age: 0.0
    # Prediction (docs/prediction.md): publish the bearing predicted for the publish
    # time (a constant-velocity tracker on the detections, the UAV's yaw between capture
    # and now from the gyro of `imu` sensor_msgs/Imu or `odom` nav_msgs/Odometry), and
    # yaw_rate_command (geometry_msgs/TwistStamped, twist.angular.z rad/s, REP-103).
    # The stamped outputs then carry the publish time; yaw_correction_capture_stamp
    # (sensor_msgs/TimeReference) maps it to the detection's capture stamp. Startup only.
    prediction: false
    # Predict this much beyond the publish time (the autopilot's latency), seconds.
    prediction_lead_s: 0.0
    # Never extrapolate further than this past the capture stamp (seconds; counted).
    prediction_max_horizon_s: 0.3
    # Tracker: the bearing's acceleration (deg/s^2) and one frame's error (deg).
    prediction_accel_deg_s2: 60.0
    prediction_meas_deg: 0.5
    # yaw_rate_command = clamp(-radians(gain * bearing + feedforward * bearing_rate)).
    yaw_rate_gain: 4.0
    yaw_rate_feedforward: 1.0
    max_yaw_rate_command_deg_s: 90.0
    # On target loss: zero (one 0 command: stop turning) or silent (nothing).
    yaw_rate_lost_behavior: zero
    # How the node waits for its inputs (startup only): drain = one wait set, every
    # ready message taken per wake-up (the lighter one, docs/performance.md); single =
    # rclpy's stock SingleThreadedExecutor.
    executor: drain
