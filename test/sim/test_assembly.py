"""The assembled initial configuration: every link has its length, the planes are right."""

import math

import numpy as np
import pytest

from umlm_ros.model import load_parameters
from umlm_ros.model.grasp import gripper_rotation
from umlm_ros.sim.assembly import assemble


@pytest.fixture(scope='module')
def params():
    return load_parameters()


@pytest.fixture(scope='module')
def assembly(params):
    return assemble(params, math.radians(60.0), vehicle_x=0.25)


def distance(a, b):
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)))


def test_arm_links_have_their_lengths(params, assembly):
    arm, gi = params.arm, params.gripper_input
    p = assembly.points
    pairs = [('A', 'B', arm.l2), ('B', 'C', arm.l3), ('G', 'P', arm.l8), ('P', 'C', arm.l7),
             ('slider', 'C', arm.l4), ('slider_pin_l11', 'bell_crank_joint', gi.l11),
             ('bell_crank_pivot', 'bell_crank_joint', gi.l12),
             ('bell_crank_pivot', 'bell_crank_tip', gi.l13),
             ('pusher_slot', 'drive_pin', gi.l14)]
    for first, second, length in pairs:
        assert distance(p[first], p[second]) == pytest.approx(length, abs=1e-12), (first, second)


def test_arm_moves_in_the_world_x_z_plane_with_a_at_h_base(params, assembly):
    for name, point in assembly.points.items():
        assert point[1] == pytest.approx(0.0, abs=1e-12), name
    assert assembly.points['A'] == pytest.approx([0.25 + params.arm.l1, 0.0,
                                                  params.vehicle.h_base])
    assert assembly.points['G'][2] == pytest.approx(params.vehicle.h_base + params.arm.l0)


def test_bell_crank_tip_height_is_eq_13_h(params, assembly):
    tip = assembly.points['bell_crank_tip'] - assembly.o3.origin
    assert float(tip @ assembly.o3.y) == pytest.approx(assembly.angles['h'], abs=1e-12)
    # The pusher's slot point is on the slot line through the tip (along the arm).
    slot = assembly.points['pusher_slot'] - assembly.points['bell_crank_tip']
    assert float(slot @ assembly.o3.y) == pytest.approx(0.0, abs=1e-12)


def test_bell_crank_angle_between_its_arms_is_alpha(params, assembly):
    p = assembly.points
    l12 = p['bell_crank_joint'] - p['bell_crank_pivot']
    l13 = p['bell_crank_tip'] - p['bell_crank_pivot']
    cosine = float(l12 @ l13) / (np.linalg.norm(l12) * np.linalg.norm(l13))
    assert math.acos(cosine) == pytest.approx(abs(params.gripper_input.alpha), abs=1e-9)


@pytest.mark.parametrize('side', ['left', 'right'])
def test_finger_links_have_their_lengths(params, assembly, side):
    f, g, gi = params.finger, params.group, params.gripper_input
    p = assembly.fingers[side].points
    pairs = [('mcp', 'pip', f.l18), ('pip', 'dip', f.l19), ('dip', 'tip', f.l20),
             ('mcp', 'K', g.l16), ('K', 'N', f.l23), ('pip', 'N', g.l21), ('N', 'S', f.l24),
             ('dip', 'S', g.l22), ('mcp', 'input_middle', 0.5 * g.l16)]
    for first, second, length in pairs:
        assert distance(p[first], p[second]) == pytest.approx(length, abs=1e-12), (first, second)
    assert distance(assembly.points['drive_pin'], p['input_middle']) == pytest.approx(gi.l15)


@pytest.mark.parametrize('side', ['left', 'right'])
def test_fingers_lie_in_the_cross_section_perpendicular_to_the_arm(assembly, side):
    for name, point in assembly.fingers[side].points.items():
        offset = point - assembly.o3.origin
        assert float(offset @ assembly.arm_axis) == pytest.approx(0.0, abs=1e-12), name


def test_right_finger_is_the_left_one_mirrored_across_the_arm_plane(assembly):
    left, right = assembly.fingers['left'].points, assembly.fingers['right'].points
    for name in left:
        assert right[name] == pytest.approx(left[name] * np.array([1.0, -1.0, 1.0]),
                                            abs=1e-12), name
    # The left finger is on the robot's left (world +y), both hang below the palm.
    assert left['mcp'][1] > 0.0
    assert left['tip'][2] < left['mcp'][2]


def test_frames_are_right_handed_and_o3_x_points_to_the_right_finger(assembly):
    for frame in (assembly.o1, assembly.o2, assembly.o3):
        matrix = np.column_stack([frame.x, frame.y, frame.z])
        assert np.linalg.det(matrix) == pytest.approx(1.0)
        assert matrix.T @ matrix == pytest.approx(np.eye(3))
    right_mcp = assembly.fingers['right'].points['mcp'] - assembly.o3.origin
    assert float(right_mcp @ assembly.o3.x) > 0.0


def test_the_models_gripper_rotation_is_o3_of_the_assembly(params):
    theta1 = math.radians(153.8)
    a = assemble(params, theta1)
    rotation = gripper_rotation(a.angles['theta0'])
    assert rotation == pytest.approx(np.stack([a.o3.x, a.o3.y, a.o3.z]), abs=1e-12)
