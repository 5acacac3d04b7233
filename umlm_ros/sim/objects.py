"""The grasped objects of Table 1 and Sec. 6: shapes and masses from ``params.objects``.

Each object is one free body with one geom. The prism and the irregular object are meshes given
by their vertices only (from :mod:`umlm_ros.model.objects`, which the model's grasp depth uses
too); MuJoCo builds their convex hull, which is exactly the solid we mean (a regular pentagonal
prism is convex, and the irregular object is defined as a convex hull).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from umlm_ros.model import TestObjects
from umlm_ros.model.grasp import ConvexObject
from umlm_ros.model.objects import irregular_vertices, pentagonal_prism_vertices
from umlm_ros.model.planar import FloatArray

OBJECT_NAMES = ("sphere", "cylinder", "prism", "irregular")


@dataclass(frozen=True)
class ObjectShape:
    """One object's MJCF geometry, SI units, in the object's own frame.

    ``geom_type`` is a MuJoCo geom type; ``size`` its ``size`` attribute (m); ``vertices`` the
    mesh vertices (m, shape (n, 3)) for ``mesh`` objects; ``rest_height`` the height of the
    object frame above the ground when it rests in its default orientation (m). Every object's
    frame is at its centre (the sphere's and the cylinder's centre, the pentagon's centre at
    mid-length, the irregular body's bounding-box centre): the point a grasp aims at, and the
    position ``/umlm/sim/object_pose`` reports.
    """

    name: str
    geom_type: str
    mass: float
    size: tuple[float, ...] = ()
    vertices: FloatArray | None = None
    rest_height: float = 0.0
    description: str = ""


def _mesh_shape(name: str, mass: float, vertices: FloatArray, description: str) -> ObjectShape:
    """Return a convex mesh object resting on its lowest vertices (frame at its centre)."""
    return ObjectShape(name, "mesh", mass, vertices=vertices,
                       rest_height=float(-vertices[:, 2].min()), description=description)


def object_shape(
    name: str,
    objects: TestObjects,
    *,
    prism_length: float | None = None,
    irregular_size: float | None = None,
    irregular_seed: int = 0,
) -> ObjectShape:
    """Return the geometry of object ``name`` (one of :data:`OBJECT_NAMES`).

    Parameters
    ----------
    name : str
        ``sphere``, ``cylinder``, ``prism`` or ``irregular``.
    objects : TestObjects
        Diameters, lengths and masses (Table 1, Sec. 6).
    prism_length : float, m, optional
        Length of the pentagonal prism (the paper gives only the side, 64 mm); default
        ``objects.prism_length``.
    irregular_size : float, m, optional
        Overall size of the irregular object (the paper gives only its mass); default
        ``objects.irregular_size``.
    irregular_seed : int
        Seed of the irregular object's random vertices.

    Raises
    ------
    ValueError
        If ``name`` is not a known object.
    """
    prism_length = objects.prism_length if prism_length is None else prism_length
    irregular_size = objects.irregular_size if irregular_size is None else irregular_size
    if name == "sphere":
        radius = 0.5 * objects.sphere_diameter
        return ObjectShape(
            name, "sphere", objects.sphere_mass, (radius,), rest_height=radius,
            description="Table 1: sphere, diameter and mass",
        )
    if name == "cylinder":
        radius = 0.5 * objects.cylinder_diameter
        return ObjectShape(
            name, "cylinder", objects.cylinder_mass,
            (radius, 0.5 * objects.cylinder_length), rest_height=radius,
            description="Table 1 / Sec. 6: cylinder lying with its axis along the arm (x)",
        )
    if name == "prism":
        return _mesh_shape(
            name, objects.prism_mass,
            pentagonal_prism_vertices(objects.prism_side, prism_length),
            f"Table 1: regular pentagonal prism, side {objects.prism_side * 1e3:.0f} mm; "
            f"length {prism_length * 1e3:.0f} mm assumed; axis along x, a face down",
        )
    if name == "irregular":
        return _mesh_shape(
            name, objects.irregular_mass, irregular_vertices(irregular_seed, irregular_size),
            f"Table 1: irregular object (mass); convex hull of seeded random vertices, "
            f"seed {irregular_seed}, radii 0.3-0.5 x {irregular_size * 1e3:.0f} mm",
        )
    raise ValueError(f"object = {name!r} is not one of {', '.join(OBJECT_NAMES)}")


def rotation_from_quat_wxyz(quat_wxyz: ArrayLike) -> FloatArray:
    """Return the 3 x 3 rotation matrix of a quaternion in (w, x, y, z) order (normalised)."""
    w, x, y, z = np.asarray(quat_wxyz, dtype=float) / np.linalg.norm(quat_wxyz)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def convex_form(shape: ObjectShape, quat_wxyz: ArrayLike = (1.0, 0.0, 0.0, 0.0)) -> ConvexObject:
    """Return the model's convex form of an object shape, turned by ``quat_wxyz``.

    The one description of an object for the planner's grasp depth and the simulator's
    placement: the cylinder lies along its frame's x (as the simulator's geom does).
    """
    if shape.geom_type == "sphere":
        grasped = ConvexObject.sphere(2.0 * shape.size[0], shape.name)
    elif shape.geom_type == "cylinder":
        grasped = ConvexObject.cylinder(2.0 * shape.size[0], 2.0 * shape.size[1],
                                        (1.0, 0.0, 0.0), shape.name)
    else:
        grasped = ConvexObject.polytope(shape.vertices, shape.name)
    return grasped.rotated(rotation_from_quat_wxyz(quat_wxyz))
