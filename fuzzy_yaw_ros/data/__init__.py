"""Data layer: CSV samples, rosbag2/MCAP recordings, motion-capture sync and
labels, and the arena simulator. Needs no ROS install (rosbags is pure Python)."""
