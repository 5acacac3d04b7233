"""The grasped objects of Table 1 and Sec. 6: shapes and masses from ``params.objects``.

Each object is one free body with one geom. The prism and the irregular object are meshes given
by their vertices only; MuJoCo builds their convex hull, which is exactly the solid we mean (a
regular pentagonal prism is convex, and the irregular object is defined as a convex hull).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from umlm_ros.model import TestObjects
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


def pentagonal_prism_vertices(side: float, length: float) -> FloatArray:
    """Vertices (m) of a regular pentagonal prism with its axis along x, centred at the origin.

    The pentagon lies in the y-z plane with its centre on the x axis, one face down (at
    z = -inradius) and a vertex up (at z = circumradius); the prism runs from x = -length / 2
    to length / 2.
    """
    circumradius = side / (2.0 * math.sin(math.pi / 5.0))
    # Angles of the vertices about x, measured from +z: one vertex straight up.
    angles = np.pi / 2.0 + 2.0 * np.pi * np.arange(5) / 5.0
    y = circumradius * np.cos(angles)
    z = circumradius * np.sin(angles)
    ring = np.stack([y, z], axis=-1)
    return np.concatenate(
        [
            np.column_stack([np.full(5, -0.5 * length), ring]),
            np.column_stack([np.full(5, 0.5 * length), ring]),
        ]
    )


def irregular_vertices(seed: int, size: float, count: int = 24) -> FloatArray:
    """Vertices (m) of a seeded random convex body (radii 0.3-0.5 x ``size``) on a stable face.

    Directions are uniform on the sphere and radii uniform in [0.3, 0.5] * size, with a
    per-axis stretch in [0.8, 1.2]; one seed always gives the same body. The body is then
    turned so that it rests on its most stable face (:func:`most_stable_face`) with that face
    down (normal along -z), as it would come to rest on a table, and shifted so that the
    centre of its bounding box is at the origin.
    """
    rng = np.random.default_rng(seed)
    directions = rng.normal(size=(count, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    radii = rng.uniform(0.3, 0.5, size=(count, 1)) * size
    stretch = rng.uniform(0.8, 1.2, size=3)
    points = directions * radii * stretch
    normal = most_stable_face(points)
    points = points @ rotation_onto(normal, np.array([0.0, 0.0, -1.0])).T
    return points - 0.5 * (points.min(axis=0) + points.max(axis=0))


def solid_centroid(points: FloatArray) -> FloatArray:
    """Centre of mass (m) of the uniform solid convex hull of ``points``."""
    hull = ConvexHull(points)
    inner = points[hull.vertices].mean(axis=0)
    corners = points[hull.simplices]  # (faces, 3, 3)
    volumes = np.abs(np.einsum(
        "ij,ij->i", corners[:, 0] - inner,
        np.cross(corners[:, 1] - inner, corners[:, 2] - inner),
    )) / 6.0
    centroids = (corners.sum(axis=1) + inner) / 4.0
    return (volumes[:, None] * centroids).sum(axis=0) / volumes.sum()


def most_stable_face(points: FloatArray) -> FloatArray:
    """Outward unit normal of the hull face the body rests on most stably.

    A convex body rests on a face when its centre of mass projects into that face; of those,
    the face whose projected centre lies deepest inside (largest distance to the face's
    edges) tolerates the largest tilt before the body tips over.
    """
    hull = ConvexHull(points)
    centre = solid_centroid(points)
    best_margin, best_normal = -math.inf, None
    for simplex, equation in zip(hull.simplices, hull.equations, strict=True):
        normal = equation[:3]
        corners = points[simplex]
        foot = centre - (np.dot(normal, centre) + equation[3]) * normal
        margin = math.inf
        for i in range(3):
            a, b = corners[i], corners[(i + 1) % 3]
            inward = np.cross(normal, b - a)
            inward /= np.linalg.norm(inward)
            if np.dot(inward, corners[(i + 2) % 3] - a) < 0.0:
                inward = -inward
            margin = min(margin, float(np.dot(foot - a, inward)))
        if margin > best_margin:
            best_margin, best_normal = margin, normal
    assert best_normal is not None and best_margin > 0.0  # a convex body always has one
    return best_normal


def rotation_onto(source: FloatArray, target: FloatArray) -> FloatArray:
    """Rotation matrix that turns unit vector ``source`` onto unit vector ``target``."""
    axis = np.cross(source, target)
    sine, cosine = float(np.linalg.norm(axis)), float(np.dot(source, target))
    if sine < 1e-12:
        if cosine > 0.0:
            return np.eye(3)
        # Opposite: half a turn about any axis perpendicular to source.
        other = np.array([1.0, 0.0, 0.0]) if abs(source[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        axis = np.cross(source, other)
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    axis /= sine
    skew = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + sine * skew + (1.0 - cosine) * skew @ skew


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
