"""The scene around the robot: solver options, the ground, the pedestal and the object.

The robot itself is :mod:`umlm_ros.sim.robot`; where the object stands is
:mod:`umlm_ros.sim.placement`.
"""

from __future__ import annotations

import mujoco
import numpy as np

from umlm_ros.model.planar import FloatArray
from umlm_ros.sim.objects import ObjectShape
from umlm_ros.sim.placement import support_top
from umlm_ros.sim.scene_options import ENVIRONMENT_BIT
from umlm_ros.sim.spec_builder import WORLD, SpecBuilder


def set_options(builder: SpecBuilder) -> None:
    """Set the compiler (radians, automatic limits) and the solver options."""
    spec, options = builder.spec, builder.options
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    builder.note(
        "implicitfast integrates the servo and joint damping implicitly; the elliptic "
        f"friction cone with impratio {options.impratio:g} keeps grasps from creeping.",
    )
    spec.option.timestep = options.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = options.impratio


def add_defaults(builder: SpecBuilder, friction: float) -> None:
    """Add the classes of the object and the environment (ground, pedestal)."""
    spec, options = builder.spec, builder.options
    for name, rgba, friction_sliding in (("object", [0.2, 0.7, 0.3, 1.0], friction),
                                         ("environment", None, options.ground_friction)):
        cls = spec.add_default(name, spec.default)
        cls.geom.contype = ENVIRONMENT_BIT
        cls.geom.conaffinity = ENVIRONMENT_BIT
        cls.geom.group = 2
        cls.geom.friction = [friction_sliding, 0.005, 0.0001]
        if rgba is not None:
            cls.geom.rgba = rgba


def add_assets_and_ground(
    builder: SpecBuilder, shape: ObjectShape, object_pos: FloatArray
) -> None:
    """Add the assets, the light, the ground and (if any) the pedestal under the object."""
    spec, options = builder.spec, builder.options
    spec.add_texture(
        name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
        rgb1=[0.3, 0.33, 0.36], rgb2=[0.4, 0.43, 0.46],
    )
    textures = [""] * mujoco.mjtTextureRole.mjNTEXROLE
    textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    spec.add_material(name="grid", textures=textures, texrepeat=[8.0, 8.0])
    if shape.vertices is not None:
        builder.note("Only vertices: MuJoCo uses their convex hull for collision and inertia.")
        spec.add_mesh(name=f"{shape.name}_mesh", uservert=shape.vertices.ravel())

    spec.worldbody.add_light(pos=[0.5, -1.5, 2.5], dir=[0.0, 0.5, -1.0])
    builder.note("The ground resists rolling (condim 6): an object let go rolls to rest "
                 "instead of on for ever; the pedestal does not (the grasp starts "
                 "there, as calibrated).")
    builder.geom(
        WORLD, "environment", name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[3.0, 3.0, 0.05], material="grid", condim=6,
        friction=[options.ground_friction, 0.005, options.ground_rolling_friction],
    )
    top = support_top(builder.assembly.params, options, shape)
    if top > 0.0:
        half = 0.5 * options.support_width
        builder.note(f"Pedestal under the object (the target vehicle of Eq. 27): a post "
                     f"{options.support_width * 1e3:g} mm square, narrower than the objects, "
                     "so that the fingers can close under them.")
        builder.geom(
            WORLD, "environment", name="pedestal", type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[half, half, 0.5 * top], pos=[object_pos[0], object_pos[1], 0.5 * top],
            rgba=[0.5, 0.4, 0.3, 1.0],
        )


GEOM_TYPES = {
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "mesh": mujoco.mjtGeom.mjGEOM_MESH,
}


def add_object(
    builder: SpecBuilder, shape: ObjectShape, object_pos: FloatArray, friction: float
) -> None:
    """Add the grasped object: a free body ``object`` with one geom ``object_geom``.

    The cylinder's axis is the object frame's x (``zaxis = (1, 0, 0)``).
    """
    options = builder.options
    builder.note(
        f"Object: {shape.description}; {shape.mass:.6g} kg. Phalanx-object friction "
        f"{friction:.6g} (Table 1's static value; MuJoCo has one coefficient per contact "
        "pair, so the dynamic 0.1 is not modelled).",
    )
    builder.body(WORLD, "object", object_pos, quat=list(options.object_quat_wxyz))
    builder.free_joint("object", "object_joint")
    geom: dict[str, object] = {"name": "object_geom", "type": GEOM_TYPES[shape.geom_type],
                               "mass": shape.mass}
    if shape.vertices is not None:
        geom["meshname"] = f"{shape.name}_mesh"
    else:
        size = np.zeros(3)
        size[:len(shape.size)] = shape.size
        geom["size"] = size
    if shape.name == "cylinder":
        geom["zaxis"] = [1.0, 0.0, 0.0]
    builder.geom("object", "object", **geom)
