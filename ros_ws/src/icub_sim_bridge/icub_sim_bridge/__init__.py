"""icub_sim_bridge: a simulated iCub (pybullet) seated at a table, and its ROS 2 bridge."""
