"""Running a trained network: the step-by-step controller and the network acting in physics. No ROS."""
