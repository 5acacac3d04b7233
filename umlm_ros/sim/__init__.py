"""MuJoCo simulation of the UMLM (mujoco and numpy only, no ROS).

- :mod:`umlm_ros.sim.mjcf`: :func:`~umlm_ros.sim.mjcf.build_mjcf` generates the MJCF from the
  same parameters the model layer uses; ``python -m umlm_ros.sim.mjcf --output X.xml`` writes
  it to a file.
- :mod:`umlm_ros.sim.scene`: :class:`~umlm_ros.sim.scene.UMLMScene` loads it, steps it, drives
  the motor servo and reads joint states, the motor torque and the loop-closure errors by name.
- :mod:`umlm_ros.sim.assembly`: every joint position at the initial configuration.
- :mod:`umlm_ros.sim.objects`: the objects of Table 1.

Nothing is imported here, so that ``python -m umlm_ros.sim.mjcf`` runs the module only once.
"""
