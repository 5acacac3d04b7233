"""Small vectorised planar-geometry helpers shared by the linkage solvers.

Points are numpy arrays whose last axis has length 2 (x, y) in metres; every function
broadcasts over the leading axes so that one call solves a whole grid of configurations.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

TANGENCY_TOLERANCE = 1e-10
"""Relative tolerance on the squared half chord below which two circles count as touching."""


def rotate90(vector: FloatArray) -> FloatArray:
    """Rotate planar vectors by +90 deg (counter-clockwise)."""
    return np.stack([-vector[..., 1], vector[..., 0]], axis=-1)


def cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Scalar (z) component of the planar cross product ``a x b``."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def dot(a: FloatArray, b: FloatArray) -> FloatArray:
    """Dot product over the last axis."""
    return np.sum(a * b, axis=-1)


def polar(angle: ArrayLike, length: ArrayLike = 1.0) -> FloatArray:
    """Vector ``length * (cos angle, sin angle)``."""
    angle = np.asarray(angle, dtype=float)
    length = np.asarray(length, dtype=float)
    return np.stack([length * np.cos(angle), length * np.sin(angle)], axis=-1)


def circle_intersection_discriminant(
    center1: FloatArray, radius1: float, center2: FloatArray, radius2: float
) -> FloatArray:
    """Return ``h**2 / r1**2`` of the circle intersection; negative where none exists.

    ``h`` is the half chord of the two circles' intersection; the value is 0 at tangency
    (a dead point of the linkage) and negative where the circles do not meet.
    """
    separation = np.linalg.norm(center2 - center1, axis=-1)
    along = (radius1**2 - radius2**2 + separation**2) / (2.0 * separation)
    return 1.0 - (along / radius1) ** 2


def circle_intersection(
    center1: FloatArray,
    radius1: float,
    center2: FloatArray,
    radius2: float,
    branch: int,
) -> tuple[FloatArray, FloatArray]:
    """Intersect circle (center1, radius1) with circle (center2, radius2) in closed form.

    Parameters
    ----------
    center1, center2 : array (..., 2), m
        Circle centres.
    radius1, radius2 : float, m
        Circle radii.
    branch : {+1, -1}
        Assembly mode: +1 takes the intersection to the left of the directed line
        centre1 -> centre2, -1 the one to the right. A linkage keeps its branch between
        dead points, so one sign per loop gives a continuous solution.

    Returns
    -------
    point : array (..., 2), m
        The intersection point (NaN where the circles do not meet).
    valid : bool array (...)
        Where an intersection exists.
    """
    offset = center2 - center1
    separation = np.linalg.norm(offset, axis=-1)
    along = (radius1**2 - radius2**2 + separation**2) / (2.0 * separation)
    half_chord_sq = radius1**2 - along**2
    # At a dead point the circles touch and rounding can push h^2 a hair below zero:
    # treat |h^2| below TANGENCY_TOLERANCE * r1^2 as tangency, not as "no solution".
    valid = half_chord_sq >= -TANGENCY_TOLERANCE * radius1**2
    half_chord = np.sqrt(np.where(valid, np.maximum(half_chord_sq, 0.0), np.nan))
    unit = offset / separation[..., None]
    point = center1 + along[..., None] * unit + branch * half_chord[..., None] * rotate90(unit)
    return point, valid
