"""The paper's experiments as independent training jobs, their report and its figures. No ROS."""
