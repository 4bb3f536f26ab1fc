"""The ROS 2 side: the graph's nodes (parser, recorder, controller, speech), the launcher and a graph client.

These modules, the CLI and the bench's graph figures are the only ones that import rclpy.
"""
