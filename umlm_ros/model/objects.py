"""Shapes of the grasped objects of Table 1 that the model and the simulator share.

Vertex sets only (m, in a frame at the object's centre whose axes are the world's when the object
lies in its default orientation); the simulator (:mod:`umlm_ros.sim.objects`) turns them into
MuJoCo geoms, the model (:mod:`umlm_ros.model.grasp`) into the convex sets the open fingers must
clear. The convex hull is the solid meant in both: a regular pentagonal prism is convex, and the
irregular object is defined as a convex hull.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import ConvexHull

from umlm_ros.model.planar import FloatArray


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
