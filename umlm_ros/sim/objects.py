"""The grasped objects of Table 1 and Sec. 6: shapes and masses from ``params.objects``.

Each object is one free body with one geom. The prism and the irregular object are meshes given
by their vertices only; MuJoCo builds their convex hull, which is exactly the solid we mean (a
regular pentagonal prism is convex, and the irregular object is defined as a convex hull).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from umlm_ros.model import TestObjects
from umlm_ros.model.planar import FloatArray

OBJECT_NAMES = ("sphere", "cylinder", "prism", "irregular")


@dataclass(frozen=True)
class ObjectShape:
    """One object's MJCF geometry, SI units, in the object's own frame.

    ``geom_type`` is a MuJoCo geom type; ``size`` its ``size`` attribute (m); ``vertices`` the
    mesh vertices (m, shape (n, 3)) for ``mesh`` objects; ``rest_height`` the height of the
    object frame above the ground when it rests in its default orientation (m).
    """

    name: str
    geom_type: str
    mass: float
    size: tuple[float, ...] = ()
    vertices: FloatArray | None = None
    rest_height: float = 0.0
    description: str = ""


def pentagonal_prism_vertices(side: float, length: float) -> FloatArray:
    """Vertices (m) of a regular pentagonal prism with its axis along x.

    The pentagon lies in the y-z plane with one face down (z = 0 at the bottom face) and a
    vertex up; the prism runs from x = -length / 2 to length / 2.
    """
    circumradius = side / (2.0 * math.sin(math.pi / 5.0))
    # Angles of the vertices about x, measured from +z: one vertex straight up.
    angles = np.pi / 2.0 + 2.0 * np.pi * np.arange(5) / 5.0
    y = circumradius * np.cos(angles)
    z = circumradius * np.sin(angles)
    z = z - z.min()
    ring = np.stack([y, z], axis=-1)
    return np.concatenate(
        [
            np.column_stack([np.full(5, -0.5 * length), ring]),
            np.column_stack([np.full(5, 0.5 * length), ring]),
        ]
    )


def irregular_vertices(seed: int, size: float, count: int = 24) -> FloatArray:
    """Vertices (m) of a seeded random convex body about ``size`` across, bottom at z = 0.

    Directions are uniform on the sphere and radii uniform in [0.3, 0.5] * size, with a
    per-axis stretch in [0.8, 1.2]; one seed always gives the same body.
    """
    rng = np.random.default_rng(seed)
    directions = rng.normal(size=(count, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    radii = rng.uniform(0.3, 0.5, size=(count, 1)) * size
    stretch = rng.uniform(0.8, 1.2, size=3)
    points = directions * radii * stretch
    points[:, 2] -= points[:, 2].min()
    return points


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
        vertices = pentagonal_prism_vertices(objects.prism_side, prism_length)
        return ObjectShape(
            name, "mesh", objects.prism_mass, vertices=vertices,
            description=(
                f"Table 1: regular pentagonal prism, side {objects.prism_side * 1e3:.0f} mm; "
                f"length {prism_length * 1e3:.0f} mm assumed; axis along x, a face down"
            ),
        )
    if name == "irregular":
        vertices = irregular_vertices(irregular_seed, irregular_size)
        return ObjectShape(
            name, "mesh", objects.irregular_mass, vertices=vertices,
            description=(
                f"Table 1: irregular object (mass); convex hull of seeded random vertices, "
                f"seed {irregular_seed}, about {irregular_size * 1e3:.0f} mm across"
            ),
        )
    raise ValueError(f"object = {name!r} is not one of {', '.join(OBJECT_NAMES)}")
