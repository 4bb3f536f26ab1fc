"""Demonstrations: bags (rosbag2, MCAP), recording by the teacher, the dataset and the held-out sets. No ROS."""
