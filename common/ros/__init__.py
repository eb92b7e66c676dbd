"""ROS 2 interoperability without ROS installed: message types, CDR, image conversions (rosbags)."""
