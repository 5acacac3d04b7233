"""Shapes of the objects (model layer): rotations, stable faces, the irregular body's centre."""

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from umlm_ros.model.objects import (
    irregular_vertices,
    most_stable_face,
    pentagonal_prism_vertices,
    rotation_onto,
    solid_centroid,
)

SEEDS = range(8)


def test_rotation_onto_turns_one_unit_vector_onto_another():
    rng = np.random.default_rng(1)
    for _ in range(20):
        source, target = (v / np.linalg.norm(v) for v in rng.normal(size=(2, 3)))
        rotation = rotation_onto(source, target)
        assert rotation @ source == pytest.approx(target, abs=1e-12)
        assert rotation @ rotation.T == pytest.approx(np.eye(3), abs=1e-12)
        assert np.linalg.det(rotation) == pytest.approx(1.0)
    z = np.array([0.0, 0.0, 1.0])
    assert rotation_onto(z, -z) @ z == pytest.approx(-z, abs=1e-12)
    assert rotation_onto(z, z) == pytest.approx(np.eye(3))


def test_a_box_rests_on_its_largest_face():
    box = np.array([[x, y, z] for x in (-0.05, 0.05) for y in (-0.03, 0.03)
                    for z in (-0.01, 0.01)])
    assert np.abs(most_stable_face(box)) == pytest.approx([0.0, 0.0, 1.0])


def test_the_prism_is_centred_with_a_face_down_and_sides_of_its_length():
    vertices = pentagonal_prism_vertices(0.064, 0.1)
    assert vertices.mean(axis=0) == pytest.approx(np.zeros(3), abs=1e-15)
    ring = vertices[:5, 1:]
    sides = np.linalg.norm(ring - np.roll(ring, 1, axis=0), axis=1)
    assert sides == pytest.approx(np.full(5, 0.064), rel=1e-12)
    assert np.sum(np.isclose(ring[:, 1], ring[:, 1].min())) == 2  # an edge, so a face, down


@pytest.mark.parametrize('seed', SEEDS)
def test_irregular_body_stands_on_a_face_that_carries_its_centre_of_mass(seed):
    points = irregular_vertices(seed, 0.09)
    assert 0.5 * (points.min(axis=0) + points.max(axis=0)) == pytest.approx(np.zeros(3),
                                                                            abs=1e-12)
    bottom = points[points[:, 2] < points[:, 2].min() + 1e-9]
    assert len(bottom) >= 3  # a face is down, not a vertex or an edge
    footprint = ConvexHull(bottom[:, :2])
    centre = solid_centroid(points)[:2]
    # Inside the footprint: every edge's outward normal has the centre behind it.
    assert np.all(footprint.equations[:, :2] @ centre + footprint.equations[:, 2] < 0.0)
