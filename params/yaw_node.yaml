# yaw_node parameters, every one with its default. Generated from the settings table
# (fuzzy_yaw_ros/live/settings.py): python -m fuzzy_yaw_ros.node_interface --write.
# Keyed /** so that they apply to the node under any name and namespace (one UAV per
# namespace):
#   ros2 run fuzzy_yaw_ros yaw_node --ros-args -r __ns:=/uav1 --params-file params/yaw_node.yaml
#
# Output convention: yaw_correction (std_msgs/msg/Float64) is by default REP-103,
# radians, positive = turn LEFT (CCW), i.e. -radians(theta) where theta is the
# model's bearing in degrees, positive = target to the RIGHT (docs/conventions.md).
#
# Endpoints (relative names: remap them, e.g. -r detections:=/camera/boxes;
# namespaces apply), docs/node.md:
#   sub detections: vision_msgs/msg/Detection2DArray or yolo_msgs/msg/DetectionArray; sensor data: best effort, keep last 5, volatile
#   sub detections/roi: sensor_msgs/msg/RegionOfInterest; sensor data: best effort, keep last 5, volatile
#   sub camera/camera_info: sensor_msgs/msg/CameraInfo; sensor data: best effort, keep last 5, volatile
#   sub /tf_static: tf2_msgs/msg/TFMessage; reliable, transient local, keep last 100
#   pub yaw_correction: std_msgs/msg/Float64; reliable, keep last 10, volatile
#   pub yaw_correction_std: std_msgs/msg/Float64; reliable, keep last 10, volatile
#   pub yaw_correction_stamped: geometry_msgs/msg/QuaternionStamped; reliable, keep last 10, volatile
#   sub imu: sensor_msgs/msg/Imu; sensor data: best effort, keep last 5, volatile
#   sub odom: nav_msgs/msg/Odometry; sensor data: best effort, keep last 5, volatile
#   pub yaw_rate_command: geometry_msgs/msg/TwistStamped; reliable, keep last 10
#   pub yaw_correction_capture_stamp: sensor_msgs/msg/TimeReference; reliable, keep last 10
#   pub /diagnostics: diagnostic_msgs/msg/DiagnosticArray; reliable, keep last 10
#   srv ~/reload_model: std_srvs/srv/Trigger
# With input_qos: reliable the inputs are reliable, keep last 1000.
# Set at startup only (read-only after: give them here, or as launch arguments):
# detection_type, input_qos, publish_stamped, attitude_source, target_timeout_clock, prediction, prediction_association, executor.
/**:
  ros__parameters:
    # Model JSON file; empty = the shipped params/sugeno_camera.json (needs a calibrated
    # camera_info; the paper-exact params/sugeno.json needs only the image size).
    # Changing it reloads (the old model stays if the new one fails).
    model_path: ''
    # Input message type: vision_msgs Detection2DArray, sensor_msgs RegionOfInterest or
    # yolo_ros yolo_msgs DetectionArray.
    detection_type: detection2d_array
    # QoS of the inputs: sensor_data (best effort, depth 5) or reliable (depth 1000, for
    # benches and replay).
    input_qos: sensor_data
    # Also publish yaw_correction_stamped (geometry_msgs/QuaternionStamped: the yaw as a
    # rotation about z of stamped_frame_id, REP-103, with the detection's capture
    # stamp).
    publish_stamped: true
    # Frame_id of yaw_correction_stamped: the frame whose z is up and whose x is the
    # direction the camera looks (levelled), so that a tf2 transform of the quaternion
    # gives the heading to turn to.
    stamped_frame_id: base_link
    # Where a camera-feature model's mounting pitch comes from: auto = the /tf_static
    # mount of CameraInfo's frame_id when published, else the model file's training
    # pitch (warned once); parameter = camera_pitch_deg; model = the model file's
    # training pitch.
    camera_mount: auto
    # Camera mounting down-tilt in degrees, positive = looking down, used with
    # camera_mount parameter.
    camera_pitch_deg: 0.0
    # Camera mounting roll about its optical axis in degrees (the Z-Y-X roll of its
    # x-forward frame on the body), used with camera_mount parameter.
    camera_roll_deg: 0.0
    # Camera mounting yaw on the body in degrees, CCW positive (the outputs stay
    # relative to the camera's heading; with an attitude source the tilt is levelled in
    # that frame), used with camera_mount parameter.
    camera_yaw_deg: 0.0
    # The camera's optical origin on the body, forward (metres, FLU), used with
    # camera_mount parameter: with attitude_source odom's height the bearing is then the
    # body origin's, as with the /tf_static mount's offset (all three 0: none).
    camera_offset_x_m: 0.0
    # The camera's optical origin on the body, left (metres, FLU), used with
    # camera_mount parameter: with attitude_source odom's height the bearing is then the
    # body origin's, as with the /tf_static mount's offset (all three 0: none).
    camera_offset_y_m: 0.0
    # The camera's optical origin on the body, up (metres, FLU), used with camera_mount
    # parameter: with attitude_source odom's height the bearing is then the body
    # origin's, as with the /tf_static mount's offset (all three 0: none).
    camera_offset_z_m: 0.0
    # The airframe's roll and pitch for camera-feature models: none (level), imu
    # (sensor_msgs/Imu orientation) or odom (nav_msgs/Odometry pose orientation, and its
    # position.z as the height above the floor: with the /tf_static mount's offset the
    # bearing is then the body origin's).
    attitude_source: none
    # Seconds: an attitude further than this from the detection's stamp is not used (the
    # frame is levelled with the mount pitch only, counted attitude_stale); a frame
    # newer than the newest orientation (within this) waits for the next one, at most
    # this long, to interpolate at its stamp.
    attitude_max_age: 0.1
    # Image width in px; 0 = from CameraInfo.
    image_width: 0
    # Image height in px; 0 = from CameraInfo.
    image_height: 0
    # Target class ids, comma-separated (a detector's class_id, yolo's class_name); ''
    # accepts any class. The default takes this package's 'ugv' and a COCO detector's
    # 'car' and 'truck'.
    target_class_id: ugv,car,truck
    # Minimum detection score.
    min_score: 0.0
    # Which detection is the target.
    selection: highest_score
    # Seconds without an accepted detection before the target counts as lost.
    target_timeout: 0.5
    # The clock of target_timeout: steady (a jump of the node's clock neither fakes nor
    # hides a loss) or node (the node's clock: with use_sim_time, a simulated or
    # replayed flight's losses in its own time).
    target_timeout_clock: steady
    # On target loss: silent (publish nothing) or zero (publish 0.0 once at the loss and
    # for each frame without a target while lost).
    lost_target_behavior: silent
    # Clamp |yaw| to this many degrees (model space); 0 disables.
    max_abs_yaw_deg: 90.0
    # Output smoothing.
    smoothing: none
    # EMA weight of the new value (smoothing=ema).
    ema_alpha: 0.5
    # Limit the output change rate (deg/s, detection stamps); 0 disables.
    max_yaw_rate_deg_s: 0.0
    # Units of yaw_correction.
    output_units: rad
    # Sign of yaw_correction: positive_left (REP-103, CCW) or positive_right (the model
    # space).
    output_sign: positive_left
    # Seconds: a detection stamp older than the newest one by more than this is a clock
    # jump of the source (accepted, filters restart); by less, an out-of-order frame
    # (dropped).
    clock_jump_threshold: 1.0
    # Seconds: drop detections whose stamp is older than this against the node clock
    # (use_sim_time applies); 0 disables.
    max_detection_age: 0.0
    # Publish the bearing predicted for the publish time (a tracker on the detections
    # and the gyro of imu/odom) instead of the one at capture; stamped outputs then
    # carry the publish time and yaw_correction_capture_stamp the capture stamp; also
    # publishes yaw_rate_command.
    prediction: false
    # Predict this many seconds beyond the publish time (the autopilot's own latency).
    prediction_lead_s: 0.0
    # Never extrapolate further than this many seconds past the capture stamp (counted).
    prediction_max_horizon_s: 0.3
    # Tracker: the target bearing's acceleration (deg/s^2, process noise).
    prediction_accel_deg_s2: 60.0
    # Tracker: the bearing's acceleration per squared bearing rate (deg/s^2 per deg/s x
    # rad/s; a target passing at constant velocity: 2 tan of its angle from the closest
    # approach), added to prediction_accel_deg_s2 in quadrature; 0 = a constant
    # acceleration.
    prediction_rate_accel: 3.0
    # Tracker: the published bearing of a frame with a box (published within 0.05 s of
    # its capture) comes from a constant-acceleration filter fed the same boxes, with
    # this white jerk (deg/s^3): it follows a fast turn the constant-velocity filter
    # lags; gating, coasts and the rate (the command's feed-forward) stay that filter's;
    # 0 = its bearing too.
    prediction_publish_jerk_deg_s3: 1500.0
    # Tracker: one frame's bearing error (deg, 1 sigma).
    prediction_meas_deg: 0.5
    # Tracker: the ceiling of the measurement error estimated from the innovations (deg,
    # 1 sigma; prediction_meas_deg is its floor; equal to it or below: no estimate,
    # prediction_meas_deg throughout).
    prediction_meas_max_deg: 3.0
    # Tracker: restart (the target choice's box, a frame beyond 6 sigmas restarts the
    # tracker) or gated (the box nearest the track within prediction_gate_sigma; a new
    # track needs prediction_confirm_frames frames; frames without a gated box coast on
    # the prediction); gated also works with prediction off (capture-time outputs, the
    # tracker choosing the box).
    prediction_association: restart
    # Gated: innovation sigmas a box may be off the track's prediction.
    prediction_gate_sigma: 4.0
    # Gated: consistent frames a new track needs before it is published.
    prediction_confirm_frames: 2
    # Gated, prediction: consistent frames a new track needs to replace one that is
    # still coasting (within prediction_coast_s of its last box; at least
    # prediction_confirm_frames): two false positives in a row during an occlusion do
    # not take over from the hidden target.
    prediction_replace_frames: 3
    # Gated: publish the prediction for at most this many seconds after the last gated
    # box (and never beyond target_timeout); 0 = no coasting.
    prediction_coast_s: 0.5
    # Yaw_rate_command: 1/s per radian of predicted bearing.
    yaw_rate_gain: 4.0
    # Yaw_rate_command: weight of the target's bearing rate (1 = follow it fully).
    yaw_rate_feedforward: 1.0
    # Yaw_rate_command clamp (deg/s).
    max_yaw_rate_command_deg_s: 90.0
    # Yaw_rate_command on target loss: zero (one 0 command: stop turning) or silent
    # (nothing: the autopilot holds the last).
    yaw_rate_lost_behavior: zero
    # Gated, prediction: a target whose last box touched the image edge has left the
    # image: clamp (coast, yaw_rate_command at max_yaw_rate_command_deg_s towards the
    # side it left: the last box's command's sign) or hold (nothing published: the
    # autopilot holds the last box's command).
    yaw_rate_exit_behavior: clamp
    # Yaw_rate_exit_behavior clamp: only when the last box's command was at least this
    # fast (deg/s); a slower one says nothing of the side the target left by (a UGV
    # passing under the UAV), and the exit coasts with the command law.
    yaw_rate_exit_min_deg_s: 10.0
    # How the node waits for its inputs: drain (one wait set, every ready message taken
    # per wake-up: the lighter one) or single (rclpy SingleThreadedExecutor).
    executor: drain
