"""ROS 2 nodes (rclpy adapters over the model and simulation layers).

- :mod:`umlm_ros.nodes.hardware_sim`: the MuJoCo simulator behind the hardware's topics
  (``ros2 run umlm_ros hardware_sim``).
- :mod:`umlm_ros.nodes.force_estimator`: each phalanx's contact force from the joint states
  (``ros2 run umlm_ros force_estimator``; the maths is :mod:`umlm_ros.model.estimator`).
- :mod:`umlm_ros.nodes.conversions`: the one place that turns numpy into messages and back.

hardware_sim reads the scene through :mod:`umlm_ros.sim.readout` (joint states, body poses and
per-phalanx contact wrenches as numpy arrays), which belongs to the ROS-free simulation layer.

Nothing is imported here, so that ``python -m umlm_ros.nodes.hardware_sim`` (or
``force_estimator``) runs the module only once.
"""
