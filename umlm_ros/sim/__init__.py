"""MuJoCo simulation of the UMLM (mujoco and numpy only, no ROS).

- :mod:`umlm_ros.sim.mjcf`: :func:`~umlm_ros.sim.mjcf.build_spec` builds the model as a
  ``mujoco.MjSpec`` from the same parameters the model layer uses (``build_model`` compiles it,
  ``build_mjcf`` writes its MJCF text; the ``write_scene`` tool writes it to a file). Its
  parts: :mod:`~umlm_ros.sim.scene_options` (the simulator's settings and the
  names), :mod:`~umlm_ros.sim.placement` (where the object stands), :mod:`~umlm_ros.sim.robot`
  (vehicle, arm, gripper input, fingers), :mod:`~umlm_ros.sim.world` (the scene around it),
  :mod:`~umlm_ros.sim.spec_builder` (bodies placed by world points).
- :mod:`umlm_ros.sim.scene`: :class:`~umlm_ros.sim.scene.UMLMScene` loads it, steps it, drives
  the motor servo and reads joint states, the motor torque and the loop-closure errors by name.
- :mod:`umlm_ros.sim.assembly`: every joint position at the initial configuration.
- :mod:`umlm_ros.sim.objects`: the objects of Table 1.

Nothing is imported here: importing one module loads only what it needs (MuJoCo's GL backend is
chosen by :mod:`umlm_ros.sim.render` before mujoco is first imported).
"""
