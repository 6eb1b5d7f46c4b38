rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    fuzzy_yaw_ros.simulator: '{"arena_size": [12.0, 12.0], "attitude_jitter_deg":
      0.4, "camera_clock_offset_ms": 0.0, "camera_info_every": 1, "camera_offset_m":
      [0.08, 0.0, -0.04], "camera_pitch_deg": 25.0, "camera_yaw_offset_deg": 0.0,
      "clock_note": "detection and CameraInfo stamps = capture time on the VICON clock
      (no offset)", "detection_array": true, "distortion": [0.0, 0.0, 0.0, 0.0, 0.0],
      "distractors": true, "empty_frames": true, "false_positive_rate": 0.0, "focal_px":
      554.2562584220408, "hfov_deg": 59.99999999999999, "hover_jitter_mm": 4.0, "image_size":
      [640, 480], "label_hint": "relative labels: --camera-yaw-offset 0 (camera mounting
      yaw, CCW-positive)", "latency_ms": [25.0, 60.0], "min_visible_fraction": 0.4,
      "miss_rate": 0.03, "out_of_view_fraction": 0.1, "pixel_noise_px": 1.5, "pose_latency_ms":
      [1.5, 5.0], "pose_noise_deg": 0.05, "pose_noise_mm": 0.5, "pose_type": "pose",
      "range_m": [1.0, 6.0], "roi": false, "seconds": 230.0, "seed": 10, "start_epoch":
      1717243200.0, "topics": {"camera_info": "/camera/camera_info", "detections":
      "/detections", "roi": "/detections/roi", "uav_pose": "/vicon/uav/uav", "ugv_pose":
      "/vicon/ugv/ugv"}, "uav_heading_deg": 0.0, "uav_heading_drift_deg_s": 0.0, "uav_position":
      [0.0, 0.0, 1.35], "ugv_size": [0.45, 0.35, 0.25], "ugv_speed_m_s": [0.15, 0.9]}'
  duration:
    nanoseconds: 230003712885
  files:
  - duration:
      nanoseconds: 230003712885
    message_count: 59791
    path: sample_arena.mcap
    starting_time:
      nanoseconds_since_epoch: 1717243200000000000
  message_count: 59791
  relative_file_paths:
  - sample_arena.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1717243200000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 23001
    topic_metadata:
      name: /vicon/uav/uav
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 23001
    topic_metadata:
      name: /vicon/ugv/ugv
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 6894
    topic_metadata:
      name: /camera/camera_info
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/CameraInfo
      type_description_hash: 
        RIHS01_b3dfd68ff46c9d56c80fd3bd4ed22c7a4ddce8c8348f2f59c299e73118e7e275
  - message_count: 6894
    topic_metadata:
      name: /detections
      offered_qos_profiles: []
      serialization_format: cdr
      type: vision_msgs/msg/Detection2DArray
      type_description_hash: 
        RIHS01_214274120007f4a683866481336b70310268cfa107aebe9d594a6acf75bda968
  - message_count: 1
    topic_metadata:
      name: /tf_static
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 1
        durability: transient_local
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: tf2_msgs/msg/TFMessage
      type_description_hash: 
        RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087
  version: 9
