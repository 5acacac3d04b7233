"""ROS 2 nodes (rclpy adapters over the model and simulation layers).

- :mod:`umlm_ros.nodes.hardware_sim`: the MuJoCo simulator behind the hardware's topics
  (``ros2 run umlm_ros hardware_sim``).
- :mod:`umlm_ros.nodes.conversions`: the one place that turns numpy into messages and back.

The node reads the scene through :mod:`umlm_ros.sim.readout` (joint states, body poses and
per-phalanx contact wrenches as numpy arrays), which belongs to the ROS-free simulation layer.

Nothing is imported here, so that ``python -m umlm_ros.nodes.hardware_sim`` runs the module
only once.
"""
