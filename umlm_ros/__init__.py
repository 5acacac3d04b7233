"""UMLM mechanism: model, simulation and ROS 2 nodes."""
