"""The grasp point: how deep below the palm an object sits when the open fingers clear it.

The grasp point of a pre-grasp pose is the point ``grasp_depth`` below O3 along -y3 (docs/model.md,
"Planner"). It is rigid with the arm: O3 is the bell-crank pivot, fixed on the arm, so the grasp
point does not move while the slider travels (l6 + l9 is constant). :func:`grasp_depth` gives the
shallowest depth at which the open phalanges clear an object by a clearance (1 mm by default), so
that a descent onto the object does not press the fingers onto it.

Geometry (all in O3: x3 across the arm towards the right finger, y3 away from the fingers, z3
back along the arm):

* **Phalanges.** Each is a box from joint to joint, ``finger.phalanx_thickness`` across its line
  in the finger plane and ``finger.phalanx_width`` along z3, centred on the plane z3 = 0: the
  simulator's collision geoms (:mod:`umlm_ros.sim.mjcf` builds them from the same parameters).
  The open pose is the chain at the slider's left stop with alpha2 = alpha3 = 0
  (:class:`~umlm_ros.model.kinematics.UMLMKinematics`); the right finger is the mirror image of
  the left one in x3 = 0.
* **Objects** (:class:`ConvexObject`): a convex core (vertices) grown by a radius, given in a
  frame at the object's centre whose axes are the world's. A sphere is a point grown by its
  radius; a cylinder is its axis segment grown by its radius (a capsule: the two differ only
  within a radius of the flat ends, and :func:`phalanx_clearance` checks that no phalanx is
  closest there); the prism and the irregular object are the convex hulls of their vertices.
  The world axes turn into O3 with theta0 (:func:`gripper_rotation`): x3 = -y, y3 = (cos
  theta0, 0, sin theta0), z3 = (-sin theta0, 0, cos theta0).
* **Distance.** Two convex sets are apart by the distance of the origin from their Minkowski
  difference, the convex hull of the vertex differences: the nearest hull triangle outside,
  minus the penetration depth (the nearest facet plane) inside. It is exact for polytopes; the
  radius is then subtracted. The depth search scans 1 mm steps and refines the crossing with
  scipy's ``brentq``, as the simulator's MuJoCo check did (``mj_geomDistance``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq
from scipy.spatial import ConvexHull

from umlm_ros.model.errors import ModelError
from umlm_ros.model.gripper import left_mcp_position
from umlm_ros.model.kinematics import UMLMKinematics
from umlm_ros.model.planar import FloatArray

DEFAULT_FINGER_CLEARANCE = 0.001
"""Gap between the open phalanges and the object at the pre-grasp pose, m."""

DEPTH_SEARCH = (0.040, 0.250, 0.001)
"""Depths below O3 (first, last, step; m) that :func:`grasp_depth` scans for the crossing."""


@dataclass(frozen=True)
class ConvexObject:
    """A convex object as the fingers meet it: the hull of ``core`` grown by ``radius``.

    ``core`` holds vertices (m, shape (n, 3)) in a frame at the object's centre (the point a grasp
    aims at) whose axes are the world's. ``flat_ends`` marks a cylinder, whose core is its axis
    segment: the grown segment is a capsule, which is the cylinder wherever the nearest core
    point lies strictly inside the segment.
    """

    name: str
    core: FloatArray
    radius: float = 0.0
    flat_ends: bool = False

    def __post_init__(self) -> None:
        core = np.array(self.core, dtype=float).reshape(-1, 3)
        if core.size == 0 or not np.all(np.isfinite(core)):
            raise ValueError(f"{self.name}: core must hold finite (n, 3) vertices, got {core!r}")
        if not (math.isfinite(self.radius) and self.radius >= 0.0):
            raise ValueError(f"{self.name}: radius = {self.radius!r} must be finite and >= 0")
        if self.flat_ends and core.shape[0] != 2:
            raise ValueError(f"{self.name}: a cylinder's core is its axis segment (2 vertices)")
        core.setflags(write=False)
        object.__setattr__(self, "core", core)

    @classmethod
    def sphere(cls, diameter: float, name: str = "sphere") -> ConvexObject:
        """Return a sphere of ``diameter`` (m) about its centre."""
        return cls(name, np.zeros((1, 3)), 0.5 * float(diameter))

    @classmethod
    def cylinder(
        cls, diameter: float, length: float, axis: ArrayLike = (1.0, 0.0, 0.0),
        name: str = "cylinder",
    ) -> ConvexObject:
        """Return a cylinder (m) about its centre, its axis along the world direction ``axis``."""
        direction = np.asarray(axis, dtype=float)
        direction = direction / np.linalg.norm(direction)
        half = 0.5 * float(length) * direction
        return cls(name, np.stack([-half, half]), 0.5 * float(diameter), flat_ends=True)

    @classmethod
    def polytope(cls, vertices: ArrayLike, name: str) -> ConvexObject:
        """Return the convex hull of ``vertices`` (m, (n, 3), about the object's centre)."""
        return cls(name, np.asarray(vertices, dtype=float))

    def rotated(self, rotation: ArrayLike) -> ConvexObject:
        """Return the object turned about its centre by the rotation matrix ``rotation``."""
        matrix = np.asarray(rotation, dtype=float)
        return ConvexObject(self.name, self.core @ matrix.T, self.radius, self.flat_ends)


def gripper_rotation(theta0: float) -> FloatArray:
    """Rows x3, y3, z3 of O3 in world coordinates at arm angle theta0 (rad).

    ``gripper_rotation(theta0) @ v`` gives a world vector ``v`` in O3 (sim/assembly.py builds the
    same frame: x3 = -world y, y3 perpendicular to the arm towards the arm rod).
    """
    s, c = math.sin(theta0), math.cos(theta0)
    return np.array([[0.0, -1.0, 0.0], [c, 0.0, s], [-s, 0.0, c]])


def open_phalanx_boxes(kinematics: UMLMKinematics) -> FloatArray:
    """Corners of the six phalanx boxes of the open gripper in O3, m, shape (6, 8, 3).

    Order: left proximal, middle, distal, then right proximal, middle, distal. The pose is the
    slider's left stop with the springs holding alpha2 = alpha3 = 0.
    """
    finger = kinematics.params.finger
    state = kinematics.gripper_input.solve(0.0)
    alpha1 = float(kinematics.finger.free_alpha1(state.theta9))
    joints = kinematics.finger.phalanx_points(alpha1, 0.0, 0.0)
    mcp = left_mcp_position(kinematics.params.gripper_input)
    chain = [mcp + joints[name] for name in ("mcp", "pip", "dip", "tip")]
    half_thickness = 0.5 * finger.phalanx_thickness
    half_width = 0.5 * finger.phalanx_width
    boxes = []
    for mirror in (1.0, -1.0):
        for start, end in zip(chain[:-1], chain[1:], strict=True):
            start, end = start * [mirror, 1.0], end * [mirror, 1.0]
            along = (end - start) / np.linalg.norm(end - start)
            across = half_thickness * np.array([-along[1], along[0]])
            corners = [
                np.append(point + sign * across, z)
                for point in (start, end) for sign in (1.0, -1.0)
                for z in (-half_width, half_width)
            ]
            boxes.append(corners)
    return np.asarray(boxes)


def _closest_on_triangles(triangles: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Distance of the origin from each triangle and the barycentric weights of the nearest point.

    ``triangles`` has shape (m, 3, 3) (corners a, b, c). The nearest point is the projection on
    the plane where it falls inside the triangle, else the nearest point of an edge.
    """
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    ab, ac = b - a, c - a
    d00 = np.einsum("ij,ij->i", ab, ab)
    d01 = np.einsum("ij,ij->i", ab, ac)
    d11 = np.einsum("ij,ij->i", ac, ac)
    d20 = -np.einsum("ij,ij->i", a, ab)
    d21 = -np.einsum("ij,ij->i", a, ac)
    denominator = d00 * d11 - d01**2
    with np.errstate(divide="ignore", invalid="ignore"):
        v = (d11 * d20 - d01 * d21) / denominator
        w = (d00 * d21 - d01 * d20) / denominator
    u = 1.0 - v - w
    inside = (u >= 0.0) & (v >= 0.0) & (w >= 0.0) & (denominator > 0.0)
    weights = [np.where(inside[:, None], np.stack([u, v, w], axis=-1), np.nan)]
    for first, second in ((0, 1), (1, 2), (2, 0)):
        p, q = triangles[:, first], triangles[:, second]
        edge = q - p
        t = np.clip(-np.einsum("ij,ij->i", p, edge) / np.einsum("ij,ij->i", edge, edge), 0.0, 1.0)
        edge_weights = np.zeros((len(triangles), 3))
        edge_weights[:, first] = 1.0 - t
        edge_weights[:, second] = t
        weights.append(edge_weights)
    candidates = np.stack(weights)  # (4, m, 3)
    points = np.einsum("kmi,mij->kmj", np.nan_to_num(candidates), triangles)
    distances = np.where(np.isnan(candidates[..., 0]), np.inf, np.linalg.norm(points, axis=-1))
    best = np.argmin(distances, axis=0)
    rows = np.arange(len(triangles))
    return distances[best, rows], candidates[best, rows]


def _core_distance(box: FloatArray, core: FloatArray) -> tuple[float, FloatArray | None]:
    """Signed distance (m) between conv(box) and conv(core), and the nearest core point.

    Negative is the penetration depth; the core point is then None.
    """
    differences = (box[:, None, :] - core[None, :, :]).reshape(-1, 3)
    core_index = np.tile(np.arange(len(core)), len(box))
    hull = ConvexHull(differences)
    offsets = hull.equations[:, 3]
    if np.all(offsets <= 0.0):
        return float(offsets.max()), None  # the origin is inside: minus the penetration depth
    distances, weights = _closest_on_triangles(differences[hull.simplices])
    nearest = int(np.argmin(distances))
    corners = core[core_index[hull.simplices[nearest]]]
    return float(distances[nearest]), weights[nearest] @ corners


def phalanx_clearance(
    kinematics: UMLMKinematics,
    grasped: ConvexObject,
    theta0: float,
    depth: float,
    boxes: FloatArray | None = None,
) -> float:
    """Smallest signed distance (m) between the object and the six open phalanges.

    Parameters
    ----------
    kinematics : UMLMKinematics
        The chain (finger geometry and the open pose).
    grasped : ConvexObject
        The object, in its world orientation.
    theta0 : float, rad
        The arm angle, which turns the object's world axes into O3.
    depth : float, m
        The object's centre at (0, -depth, 0) in O3.
    boxes : array (6, 8, 3), optional
        :func:`open_phalanx_boxes`, to save recomputing them.

    Raises
    ------
    ModelError
        If a cylinder's nearest point is at one of its ends, where the capsule model would not
        be the cylinder.
    """
    boxes = open_phalanx_boxes(kinematics) if boxes is None else boxes
    rotation = gripper_rotation(theta0)
    centre = np.array([0.0, -float(depth), 0.0])
    core = grasped.core @ rotation.T + centre
    best, nearest = math.inf, None
    for box in boxes:
        distance, point = _core_distance(box, core)
        if distance < best:
            best, nearest = distance, point
    if grasped.flat_ends and nearest is not None:
        axis = core[1] - core[0]
        along = float(np.dot(nearest - core[0], axis) / np.dot(axis, axis))
        if not 0.0 < along < 1.0:
            raise ModelError(
                f"{grasped.name}: a phalanx is nearest to the cylinder's end at depth "
                f"{depth * 1e3:.3f} mm; the capsule model of the cylinder does not hold there"
            )
    return best - grasped.radius


def grasp_depth(
    kinematics: UMLMKinematics,
    grasped: ConvexObject,
    theta0: float,
    clearance: float = DEFAULT_FINGER_CLEARANCE,
    near: float | None = None,
) -> float:
    """Shallowest depth below O3 (m) at which the open phalanges clear the object by ``clearance``.

    The object's centre moves along -y3 from ``DEPTH_SEARCH[0]`` in steps of ``DEPTH_SEARCH[2]``
    until :func:`phalanx_clearance` reaches ``clearance``; scipy's ``brentq`` then refines the
    crossing to 1e-12 m. With ``near`` (a depth found for a nearby theta0, as the planner's
    fixed-point iteration has), the search starts there instead: it steps from ``near`` towards
    the crossing and follows the same crossing, in a few evaluations instead of a scan.

    Parameters
    ----------
    kinematics : UMLMKinematics
        The chain.
    grasped : ConvexObject
        The object, in its world orientation.
    theta0 : float, rad
        The pre-grasp arm angle (it turns every object but a sphere relative to the fingers).
    clearance : float, m
        Gap to leave between the open phalanges and the object.

    Raises
    ------
    ValueError
        If ``clearance`` is negative, or no depth in the search range clears the object.
    """
    if not (math.isfinite(clearance) and clearance >= 0.0):
        raise ValueError(f"clearance = {clearance!r} m must be a finite number >= 0")
    boxes = open_phalanx_boxes(kinematics)

    def gap(depth: float) -> float:
        return phalanx_clearance(kinematics, grasped, theta0, depth, boxes) - clearance

    first, last, step = DEPTH_SEARCH
    if near is not None and first < near < last:
        fine = 0.1 * step
        low, high = near, near
        while gap(low) >= 0.0 and low - fine > first:
            low -= fine
        while gap(high) < 0.0 and high + fine < last:
            high += fine
        low = max(low, high - fine)
        if gap(low) < 0.0 <= gap(high):
            return float(brentq(gap, low, high, xtol=1e-12, rtol=1e-15))
    depths = np.arange(first, last + 0.5 * step, step)
    for index, depth in enumerate(depths.tolist()):
        if gap(depth) >= 0.0:
            if index == 0:
                return depth
            # The previous depth, one step shallower, did not clear: the crossing lies between.
            return float(brentq(gap, depth - step, depth, xtol=1e-12, rtol=1e-15))
    raise ValueError(
        f"the open fingers do not clear the {grasped.name} by {clearance * 1e3:.1f} mm at any "
        f"depth from {first * 1e3:.0f} to {last * 1e3:.0f} mm below O3"
    )
