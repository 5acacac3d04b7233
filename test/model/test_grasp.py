"""The grasp depth: the open phalanges, convex distances, where the fingers clear an object."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from umlm_ros.model import ModelError
from umlm_ros.model.grasp import (
    DEFAULT_FINGER_CLEARANCE,
    DEPTH_SEARCH,
    ConvexObject,
    _core_distance,
    grasp_depth,
    open_phalanx_boxes,
    phalanx_clearance,
)
from umlm_ros.model.objects import irregular_vertices, pentagonal_prism_vertices


def _box(low, high):
    return np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1])
                     for z in (low[2], high[2])], dtype=float)


def _point_box_distance(point, boxes):
    """Distance from ``point`` to each box, each given by its 8 corners, by projection."""
    out = []
    for corners in boxes:
        origin = corners[0]
        axes = corners[[4, 2, 1]] - origin  # the corners' x, y, z neighbours (see _box order)
        lengths = np.linalg.norm(axes, axis=1)
        local = (point - origin) @ (axes / lengths[:, None]).T
        nearest = np.clip(local, 0.0, lengths)
        out.append(np.linalg.norm(local - nearest))
    return np.array(out)


@pytest.fixture(scope='module')
def boxes(kin):
    return open_phalanx_boxes(kin)


@pytest.fixture(scope='module')
def objects(params):
    o = params.objects
    return {
        'sphere': ConvexObject.sphere(o.sphere_diameter),
        'cylinder': ConvexObject.cylinder(o.cylinder_diameter, o.cylinder_length),
        'prism': ConvexObject.polytope(pentagonal_prism_vertices(o.prism_side, 0.1), 'prism'),
        'irregular': ConvexObject.polytope(irregular_vertices(0, 0.09), 'irregular'),
    }


def test_the_open_phalanges_are_boxes_joint_to_joint_of_the_configured_size(params, kin,
                                                                            boxes):
    f = params.finger
    assert boxes.shape == (6, 8, 3)
    lengths = [f.l18, f.l19, f.l20] * 2
    for corners, length in zip(boxes, lengths, strict=True):
        edges = corners[[4, 2, 1]] - corners[0]  # along the phalanx, across it, along z3
        assert np.linalg.norm(edges, axis=1) == pytest.approx(
            [length, f.phalanx_thickness, f.phalanx_width], abs=1e-12)
        assert edges @ edges.T == pytest.approx(np.diag(np.sum(edges**2, axis=1)), abs=1e-15)
        assert corners[:, 2].min() == pytest.approx(-0.5 * f.phalanx_width)
    # The right finger is the left one's mirror image in x3 = 0.
    assert boxes[3:, :, 0].sum() == pytest.approx(-boxes[:3, :, 0].sum())
    # The proximal box starts at the left MCP joint (-l17 cos theta10, -l17 sin theta10) and
    # each box ends where the next begins.
    g = params.gripper_input
    mcp = np.array([-g.l17 * math.cos(g.theta10), -g.l17 * math.sin(g.theta10), 0.0])
    assert boxes[0][:4].mean(axis=0) == pytest.approx(mcp, abs=1e-12)
    for side in (0, 3):
        for first in range(side, side + 2):
            assert boxes[first][4:].mean(axis=0) == pytest.approx(
                boxes[first + 1][:4].mean(axis=0), abs=1e-12)


def test_core_distance_of_two_boxes_is_their_gap_and_minus_their_overlap():
    first = _box((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    apart = _box((1.5, 0.2, 0.3), (2.0, 0.8, 0.9))
    distance, nearest = _core_distance(first, apart)
    assert distance == pytest.approx(0.5, abs=1e-12)
    assert nearest[0] == pytest.approx(1.5)
    corner = _box((2.0, 3.0, 1.0), (3.0, 4.0, 2.0))  # nearest corner to corner
    assert _core_distance(first, corner)[0] == pytest.approx(math.sqrt(1 + 4), abs=1e-12)
    overlapping = _box((0.8, 0.2, 0.3), (2.0, 0.8, 0.9))
    distance, nearest = _core_distance(first, overlapping)
    assert distance == pytest.approx(-0.2, abs=1e-12)
    assert nearest is None


def test_sphere_clearance_is_the_point_box_distance_minus_the_radius(kin, boxes, objects):
    sphere = objects['sphere']
    for depth in (0.05, 0.08, 0.0958, 0.12, 0.2):
        centre = np.array([0.0, -depth, 0.0])
        expected = _point_box_distance(centre, boxes).min() - sphere.radius
        if expected > 0.0:
            assert phalanx_clearance(kin, sphere, 1.0, depth, boxes) == pytest.approx(
                expected, abs=1e-12)


@pytest.mark.parametrize('name', ['sphere', 'cylinder', 'prism', 'irregular'])
def test_grasp_depth_leaves_the_clearance_and_no_shallower_depth_does(kin, objects,
                                                                      pregrasp_theta0, name):
    grasped = objects[name]
    depth = grasp_depth(kin, grasped, pregrasp_theta0)
    assert phalanx_clearance(kin, grasped, pregrasp_theta0, depth) == pytest.approx(
        DEFAULT_FINGER_CLEARANCE, abs=1e-12)
    for shallower in np.arange(0.040, depth, 0.001):
        assert phalanx_clearance(kin, grasped, pregrasp_theta0, shallower) < (
            DEFAULT_FINGER_CLEARANCE)


@pytest.mark.parametrize('name', ['cylinder', 'prism', 'irregular'])
@pytest.mark.parametrize('offset', [-0.004, 0.0005, 0.003])
def test_a_warm_started_depth_search_finds_the_same_crossing(kin, objects, pregrasp_theta0,
                                                             name, offset):
    grasped = objects[name]
    cold = grasp_depth(kin, grasped, pregrasp_theta0 + 0.02)
    warm = grasp_depth(kin, grasped, pregrasp_theta0 + 0.02, near=cold + offset)
    assert warm == pytest.approx(cold, abs=1e-11)


def test_a_cylinder_across_the_finger_plane_needs_the_spheres_depth(kin, objects):
    """At theta0 = 90 deg the cylinder (along world x) runs along z3: its section is a circle."""
    sphere = grasp_depth(kin, objects['sphere'], 1.0)
    across = grasp_depth(kin, objects['cylinder'], 0.5 * math.pi)
    assert across == pytest.approx(sphere, abs=1e-12)
    # Tilted, the section is an ellipse taller than the circle: the cylinder sits deeper.
    assert grasp_depth(kin, objects['cylinder'], math.radians(71.6)) > sphere + 0.004


def test_the_spheres_depth_does_not_depend_on_the_arm_angle(kin, objects):
    depths = [grasp_depth(kin, objects['sphere'], math.radians(a)) for a in (40.0, 60.0, 85.0)]
    assert np.ptp(depths) < 1e-12


def test_a_cylinder_whose_end_is_nearest_is_refused(kin):
    short = ConvexObject.cylinder(0.05, 0.03, axis=(0.0, 1.0, 0.0), name='short cylinder')
    with pytest.raises(ModelError, match="nearest to the cylinder's end"):
        grasp_depth(kin, short, 1.0)


def test_an_object_the_fingers_never_clear_is_refused(kin, objects):
    with pytest.raises(ValueError, match='do not clear the sphere by 200.0 mm'):
        grasp_depth(kin, objects['sphere'], 1.0, clearance=0.2)
    with pytest.raises(ValueError, match='clearance = -0.001 m'):
        grasp_depth(kin, objects['sphere'], 1.0, clearance=-0.001)


def test_rotating_an_object_turns_its_core():
    prism = ConvexObject.polytope(pentagonal_prism_vertices(0.064, 0.1), 'prism')
    quarter = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    turned = prism.rotated(quarter)
    assert turned.core[:, 1] == pytest.approx(prism.core[:, 0])
    with pytest.raises(ValueError, match='radius'):
        ConvexObject('bad', np.zeros((1, 3)), radius=-1.0)


# ---------------------------------------------------------------------- properties
OBJECTS = st.one_of(
    st.builds(ConvexObject.sphere, st.floats(0.02, 0.16)),
    st.builds(ConvexObject.cylinder, st.floats(0.02, 0.14), st.floats(0.02, 0.8),
              st.tuples(*[st.floats(-1.0, 1.0)] * 3).filter(lambda v: np.linalg.norm(v) > 0.1)),
    st.builds(lambda side, length: ConvexObject.polytope(
        pentagonal_prism_vertices(side, length), 'prism'), st.floats(0.02, 0.08),
        st.floats(0.03, 0.2)),
)


@settings(max_examples=60)  # a scan of the depth range per example
@given(grasped=OBJECTS, theta0=st.floats(0.69, 1.5), clearance=st.floats(0.0, 0.02))
def test_property_grasp_depth_refuses_with_value_errors_only_and_clears_the_object(
        kin, boxes, grasped, theta0, clearance):
    """Objects of every kind and size over the pre-grasp range: a depth is finite, inside the
    search range, and clears the object by ``clearance``; the documented refusal (nothing in
    the range clears it) is a ValueError."""
    try:
        depth = grasp_depth(kin, grasped, theta0, clearance)
    except ValueError:
        return
    assert math.isfinite(depth) and DEPTH_SEARCH[0] <= depth <= DEPTH_SEARCH[1], depth
    assert phalanx_clearance(kin, grasped, theta0, depth, boxes) >= clearance - 1e-9
