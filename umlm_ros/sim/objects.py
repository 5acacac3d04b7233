"""The grasped objects of Table 1 and Sec. 6: shapes and masses from ``params.objects``.

Each object is one free body with one geom. The prism and the irregular object are meshes given
by their vertices only (from :mod:`umlm_ros.model.objects`, which the model's grasp depth uses
too); MuJoCo builds their convex hull, which is exactly the solid we mean (a regular pentagonal
prism is convex, and the irregular object is defined as a convex hull).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from umlm_ros.model import TestObjects
from umlm_ros.model.objects import irregular_vertices, pentagonal_prism_vertices
from umlm_ros.model.planar import FloatArray

OBJECT_NAMES = ("sphere", "cylinder", "prism", "irregular")


@dataclass(frozen=True)
class GraspPose:
    """Motor angles of an object's loading cycle, rad.

    ``theta1_pregrasp`` is the top of the descent (topology 1, slider at its left stop); the
    default object position puts the object's centre at the grasp centre of that pose.
    ``theta1_lift`` is where the close-and-lift command goes (below the slider's lock).
    """

    theta1_pregrasp: float
    theta1_lift: float


PAPER_PREGRASP = GraspPose(math.radians(153.8), math.radians(96.0))
"""The pre-grasp pose of the errata (theta0 = 56.4 deg, the arm 34 deg below horizontal)."""

GRASP_POSES = {
    "sphere": PAPER_PREGRASP,
    "prism": PAPER_PREGRASP,
    "irregular": PAPER_PREGRASP,
    "cylinder": GraspPose(math.radians(110.0), math.radians(65.0)),
}
"""Each object's grasp pose. The cylinder (600 mm long, 4.94 kg, lying along x) is grasped
with the arm 18 deg below horizontal (theta0 = 71.6 deg): the fingers close in the plane
perpendicular to the arm, so at the paper's pose they meet its cross-section 34 deg obliquely
and slide along it as the arm lifts (docs/simulation.md)."""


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
    prism_length: float,
    irregular_size: float,
    irregular_seed: int,
) -> ObjectShape:
    """Return the geometry of object ``name`` (one of :data:`OBJECT_NAMES`).

    Parameters
    ----------
    name : str
        ``sphere``, ``cylinder``, ``prism`` or ``irregular``.
    objects : TestObjects
        Diameters, lengths and masses (Table 1, Sec. 6).
    prism_length : float, m
        Length of the pentagonal prism (the paper gives only the side, 64 mm).
    irregular_size : float, m
        Overall size of the irregular object (the paper gives only its mass).
    irregular_seed : int
        Seed of the irregular object's random vertices.

    Raises
    ------
    ValueError
        If ``name`` is not a known object.
    """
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
