"""The vehicle-arm planner (Sec. 3): poses that put the grasp point on the target, Eqs. 27-29."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from umlm_ros.model import ModelError
from umlm_ros.model.arm import arm_direction
from umlm_ros.model.errors import PlanningError, UnreachableTargetError
from umlm_ros.model.grasp import ConvexObject, grasp_depth
from umlm_ros.model.planner import (
    DEFAULT_LIFT_HEIGHT,
    Plan,
    VehicleArmPlanner,
    paper_end_effector,
    paper_theta0,
    paper_vehicle_distance,
)

SPHERE_DEPTH = 0.0958  # m, about the sphere's clearance depth; any depth works here
# theta0 where every check passes with the configured geometry (docs/model.md, "Planner"):
# below about 41.7 deg topology 2 cannot be assembled, above about 73.5 deg the 80 mm lift
# leaves topology 1's range at the right stop.
THETA0_GRID = np.radians(np.linspace(43.0, 72.0, 9))
X_GRID = (-1.5, 0.0, 0.4, 2.0)


@pytest.fixture(scope='module')
def planner(params, kin):
    return VehicleArmPlanner(params, kinematics=kin)


@pytest.fixture(scope='module')
def paper(params, kin):
    return VehicleArmPlanner(params, 'paper', kinematics=kin)


def grasp_point_of_the_linkage(params, kin, theta1, vehicle_x, depth):
    """World grasp point of the pose theta1 (topology 1, left stop), from the arm's joints.

    Independent of the planner: the slider pin S from ArmKinematics.points, O3 at l9 along
    the arm from it (O2 is at S), then depth along -y3.
    """
    pose = kin.arm.solve_lifting(theta1)
    theta0 = float(pose.theta0)
    slider = kin.arm.points(pose)['slider']
    o3 = slider + params.gripper_input.l9_open * arm_direction(theta0)
    y3 = np.array([math.cos(theta0), math.sin(theta0)])
    point = o3 - depth * y3  # in O1 (x forward, y up), origin at joint A
    a_x = vehicle_x + params.arm.l1 - params.vehicle.x_ofs
    return np.array([a_x + point[0], 0.0, params.vehicle.h_base + point[1]])


def target_at(planner, theta0, x, depth):
    """A target the mechanism's grasp point reaches at theta0 with the vehicle at 0."""
    point = planner.grasp_point(theta0, 0.0, depth)
    return np.array([point[0] + x, 0.0, point[2]])


@pytest.mark.parametrize('x', X_GRID)
def test_planned_pose_puts_the_grasp_point_on_the_target(params, kin, planner, x):
    for theta0 in THETA0_GRID:
        target = target_at(planner, theta0, x, SPHERE_DEPTH)
        plan = planner.plan(target, SPHERE_DEPTH)
        reached = grasp_point_of_the_linkage(params, kin, plan.theta1_pregrasp,
                                             plan.vehicle_x, SPHERE_DEPTH)
        assert np.abs(reached - target).max() < 1e-9
        assert plan.theta0 == pytest.approx(theta0, abs=1e-12)
        assert plan.vehicle_x == pytest.approx(x, abs=1e-12)


@pytest.mark.parametrize('theta0', THETA0_GRID)
def test_the_motor_angles_give_the_loading_cycle(params, kin, planner, theta0):
    g = params.arm
    plan = planner.plan(target_at(planner, theta0, 0.3, SPHERE_DEPTH), SPHERE_DEPTH)
    arm = kin.arm
    assert float(arm.solve_lifting(plan.theta1_pregrasp).theta0) == pytest.approx(
        plan.theta0, abs=1e-12)
    # Topology 2 starts at the pre-grasp pose with the slider at its left stop and locks at the
    # right stop.
    start = arm.solve_grasping(plan.theta1_pregrasp, plan.theta0)
    lock = arm.solve_grasping(plan.theta1_lock, plan.theta0)
    assert float(start.theta4) == pytest.approx(g.theta4_left_stop, abs=1e-12)
    assert float(lock.theta4) == pytest.approx(g.theta4_right_stop, abs=1e-12)
    # The lift continues from the lock in topology 1 at the right stop.
    locked = arm.solve_lifting(plan.theta1_lock, g.theta4_right_stop)
    lifted = arm.solve_lifting(plan.theta1_lift, g.theta4_right_stop)
    assert float(locked.theta0) == pytest.approx(plan.theta0, abs=1e-12)
    assert float(lifted.theta0) == pytest.approx(plan.theta0_lift, abs=1e-12)
    assert plan.theta1_lift < plan.theta1_lock < plan.theta1_pregrasp
    low, high = planner.servo_range
    for theta1 in (plan.theta1_pregrasp, plan.theta1_lock, plan.theta1_lift):
        assert low <= theta1 <= high


@pytest.mark.parametrize('lift_height', [0.0, 0.02, DEFAULT_LIFT_HEIGHT])
def test_delta_h_is_the_rise_of_the_grasp_point_from_lock_to_lift(planner, lift_height):
    plan = planner.plan(target_at(planner, math.radians(55.0), 0.0, SPHERE_DEPTH),
                        SPHERE_DEPTH, lift_height=lift_height)
    locked = planner.grasp_point(plan.theta0, plan.vehicle_x, SPHERE_DEPTH)
    lifted = planner.grasp_point(plan.theta0_lift, plan.vehicle_x, SPHERE_DEPTH)
    assert lifted[2] - locked[2] == pytest.approx(lift_height, abs=1e-12)
    assert plan.lift_height == lift_height


def test_the_default_lift_is_80_mm(planner):
    plan = planner.plan(target_at(planner, 1.0, 0.0, SPHERE_DEPTH), SPHERE_DEPTH)
    assert plan.lift_height == DEFAULT_LIFT_HEIGHT == pytest.approx(0.08)


def test_a_plan_is_a_frozen_record_in_si_units(planner):
    plan = planner.plan([0.5, 0.0, 0.25], SPHERE_DEPTH)
    assert isinstance(plan, Plan)
    assert plan.mode == 'mechanism' and plan.grasp_depth == SPHERE_DEPTH
    assert plan.target == (0.5, 0.0, 0.25)
    with pytest.raises(AttributeError):
        plan.vehicle_x = 0.0


# ------------------------------------------------------------------ the paper's equations
def test_eqs_27_to_29_round_trip_exactly(params, paper):
    v, g = params.vehicle, params.arm
    rng = np.random.default_rng(7)
    symbols = dict(reach=paper.reach, l0=g.l0, h_base=v.h_base)
    for _ in range(50):
        ee_x, ee_y = rng.uniform(-0.5, 0.5, size=2)
        y_veh = rng.uniform(0.0, 0.6)
        try:
            theta0 = paper_theta0(ee_y, y_veh, **symbols)
        except UnreachableTargetError:
            continue
        x_veh = paper_vehicle_distance(ee_x, theta0, reach=paper.reach, x_ofs=v.x_ofs)
        back = paper_end_effector(theta0, x_veh, y_veh, x_ofs=v.x_ofs, **symbols)
        assert back == pytest.approx((ee_x, ee_y), abs=1e-15)


def test_the_paper_mode_puts_eq_27s_end_effector_on_the_target(params, paper):
    v, g = params.vehicle, params.arm
    assert paper.reach == pytest.approx(
        g.l8 + paper.kinematics.arm.slider_left + params.gripper_input.l9_open + v.l_ofs)
    for z in np.linspace(0.25, 0.5, 6):
        target = (0.7, 0.0, float(z))
        plan = paper.plan(target)
        x_veh = target[0] - plan.vehicle_x  # the paper's x_veh: vehicle to object
        ee = paper_end_effector(plan.theta0, x_veh, target[2], reach=paper.reach, l0=g.l0,
                                h_base=v.h_base, x_ofs=v.x_ofs)
        assert ee == pytest.approx((0.0, 0.0), abs=1e-15)
        # Eq. 27's end effector is on the arm line, at L from the pivot G.
        pivot = np.array([plan.vehicle_x - v.x_ofs, v.h_base + g.l0])
        end = pivot + paper.reach * arm_direction(plan.theta0)
        assert end == pytest.approx([target[0], target[2]], abs=1e-15)
        assert plan.grasp_depth is None and plan.mode == 'paper'


def test_eq_28s_second_root_points_the_arm_backwards_and_is_never_taken(params, paper):
    g, v = params.arm, params.vehicle
    y_veh = 0.35
    theta0 = paper_theta0(0.0, y_veh, reach=paper.reach, l0=g.l0, h_base=v.h_base)
    q = (y_veh - v.h_base - g.l0) / paper.reach
    other = 1.5 * math.pi - math.asin(q)
    for root in (theta0, other):  # both satisfy EE_y = 0 of Eq. 27
        _, ee_y = paper_end_effector(root, 0.0, y_veh, reach=paper.reach, l0=g.l0,
                                     h_base=v.h_base, x_ofs=v.x_ofs)
        assert ee_y == pytest.approx(0.0, abs=1e-15)
    low, high = paper.theta0_range()
    assert low <= theta0 <= high
    assert not low <= other <= high
    assert paper.plan([0.5, 0.0, y_veh]).theta0 == pytest.approx(theta0, abs=1e-15)


def test_eq_28_beyond_its_reach_is_refused(params, paper):
    with pytest.raises(UnreachableTargetError, match=r'q of Eq\. 28 = -1\.13.*domain of asin'):
        paper.plan([0.5, 0.0, 0.0])


def test_the_paper_and_the_mechanism_differ_by_the_offset_of_the_grasp_point(params, planner,
                                                                             paper):
    """The paper's plan misses the target by l5 + depth, across the arm (Eq. 27's omission)."""
    target = (0.2, 0.0, 0.3)
    ours, theirs = planner.plan(target, SPHERE_DEPTH), paper.plan(target)
    reached = planner.grasp_point(theirs.theta0, theirs.vehicle_x, SPHERE_DEPTH)
    miss = reached - np.array(target)
    assert np.linalg.norm(miss) == pytest.approx(params.arm.l5 + SPHERE_DEPTH, abs=1e-12)
    assert miss[2] < 0.0  # the grasp point hangs below the arm line
    assert abs(ours.theta0 - theirs.theta0) > math.radians(5.0)


# ------------------------------------------------------------------ objects
def test_planning_for_a_sphere_uses_its_clearance_depth(kin, params, planner):
    sphere = ConvexObject.sphere(params.objects.sphere_diameter)
    plan = planner.plan([0.3, 0.0, 0.25], sphere)
    assert plan.grasp_depth == pytest.approx(grasp_depth(kin, sphere, 1.0), abs=1e-12)
    same = planner.plan([0.3, 0.0, 0.25], plan.grasp_depth)
    assert same.theta1_pregrasp == pytest.approx(plan.theta1_pregrasp, abs=1e-12)


def test_planning_for_a_cylinder_settles_its_depth_with_theta0(kin, params, planner):
    cylinder = ConvexObject.cylinder(params.objects.cylinder_diameter,
                                     params.objects.cylinder_length)
    plan = planner.plan([0.3, 0.0, 0.3], cylinder)
    assert plan.grasp_depth == pytest.approx(grasp_depth(kin, cylinder, plan.theta0),
                                             abs=1e-10)
    reached = planner.grasp_point(plan.theta0, plan.vehicle_x, plan.grasp_depth)
    assert reached == pytest.approx([0.3, 0.0, 0.3], abs=1e-12)


# ------------------------------------------------------------------ refusals
@pytest.mark.parametrize(
    ('target', 'message'),
    [
        ((0.5, 0.0, 0.6), r'theta0 = .* above the arm\'s pre-grasp range = 1\.49959 rad '
                          r'\(85\.920 deg\) for the target height z = 0\.6 m'),
        ((0.5, 0.0, 0.1), r'theta0 = .* below the arm\'s pre-grasp range = 0\.694984 rad '
                          r'\(39\.820 deg\)'),
        ((0.5, 0.0, 0.0), r'target z = 0 m, below the grasp point\'s reach = 0\.06'),
        ((0.5, 0.0, 1.5), r'target z = 1\.5 m, above the grasp point\'s reach = 1\.3'),
        ((3.0, 0.0, 0.25), r'vehicle_x = 2\.55389 m, above vehicle\.travel_max = 2\.5 m for '
                           r'the target x = 3 m'),
        ((-2.5, 0.0, 0.25), r'vehicle_x = -2\.94611 m, below vehicle\.travel_min = -2\.5 m'),
        ((0.5, 0.01, 0.25), r'target \|y\| = 0\.01 m, above the finger clearance = 0\.001 m'),
    ],
)
def test_unreachable_targets_are_refused_naming_the_limit_and_value(planner, target, message):
    with pytest.raises(UnreachableTargetError, match=message):
        planner.plan(target, SPHERE_DEPTH)


def test_a_lift_beyond_topology_1s_range_is_refused(planner):
    target = target_at(planner, math.radians(72.0), 0.0, SPHERE_DEPTH)
    planner.plan(target, SPHERE_DEPTH)
    with pytest.raises(UnreachableTargetError,
                       match=r"theta0_lift = .* above the lift's range = 1\.42484 rad "
                             r"\(81\.637 deg\) for lift_height = 0\.15 m") as caught:
        planner.plan(target, SPHERE_DEPTH, lift_height=0.15)
    assert caught.value.limit == "the lift's range"
    assert caught.value.unit == 'rad' and caught.value.value > caught.value.bound


def test_a_pose_where_the_slider_cannot_reach_its_right_stop_is_refused(planner):
    """Above theta0 = 81.67 deg crank and coupler align before the slider's right stop."""
    target = target_at(planner, math.radians(85.0), 0.0, SPHERE_DEPTH)
    with pytest.raises(UnreachableTargetError,
                       match=r"theta0 = .* \(85\.000 deg\), beyond the grasping topology's "
                             r"assembly .*\[41\.636, 81\.668\] deg"):
        planner.plan(target, SPHERE_DEPTH)


def test_a_pose_where_topology_2_cannot_lock_the_slider_is_refused(planner):
    """Below theta0 = 40.2 deg the rocker cannot reach the right stop (docs/model.md).

    40 deg is inside the servo's range (which ends at theta0 = 39.82 deg).
    """
    target = target_at(planner, math.radians(40.0), 0.0, SPHERE_DEPTH)
    with pytest.raises(UnreachableTargetError,
                       match=r"theta0 = .* \(40\.000 deg\), beyond the grasping topology's "
                             r"assembly|theta4 = .* above the slider's right stop"):
        planner.plan(target, SPHERE_DEPTH)


def test_an_unreachable_target_is_a_planning_error_and_a_value_error(planner):
    with pytest.raises(PlanningError):
        planner.plan([0.5, 0.0, 0.6], SPHERE_DEPTH)
    assert issubclass(UnreachableTargetError, ModelError)
    assert issubclass(UnreachableTargetError, ValueError)


@pytest.mark.parametrize(
    ('kwargs', 'message'),
    [
        ({'target': (0.5, 0.25), 'grasp': SPHERE_DEPTH}, r'target = .* three finite numbers'),
        ({'target': (0.5, 0.0, math.nan), 'grasp': SPHERE_DEPTH}, 'three finite numbers'),
        ({'target': (0.5, 0.0, 0.25)}, 'mechanism mode needs the grasp depth'),
        ({'target': (0.5, 0.0, 0.25), 'grasp': -0.01}, r'grasp depth = -0\.01 m'),
        ({'target': (0.5, 0.0, 0.25), 'grasp': SPHERE_DEPTH, 'lift_height': -0.1},
         r'lift_height = -0\.1 m'),
    ],
)
def test_bad_arguments_are_refused(planner, kwargs, message):
    with pytest.raises(ValueError, match=message):
        planner.plan(**kwargs)


def test_an_unknown_mode_is_refused(params):
    with pytest.raises(ValueError, match=r"mode = 'adams' is not one of paper, mechanism"):
        VehicleArmPlanner(params, 'adams')


def test_the_planner_uses_the_servo_range_of_the_arm(params, kin):
    """The same range as the simulator's servo actrange (ArmKinematics.servo_range)."""
    planner = VehicleArmPlanner(params, kinematics=kin)
    assert planner.servo_range == kin.arm.servo_range()
    low, high = planner.theta0_range()
    theta0_at = [float(kin.arm.solve_lifting(end).theta0) for end in planner.servo_range]
    assert min(theta0_at) <= low and high <= max(theta0_at)


@pytest.mark.parametrize('mode', ['mechanism', 'paper'])
def test_a_lift_beyond_the_arms_reach_is_refused_in_metres(params, kin, mode):
    planner = VehicleArmPlanner(params, mode, kinematics=kin)
    with pytest.raises(UnreachableTargetError,
                       match=r"lifted z = 1\.5 m, above the planned point's reach = "
                             r"1\.3[0-9]* m") as caught:
        planner.plan([0.2, 0.0, 0.3], SPHERE_DEPTH, lift_height=1.2)
    along, across = planner._offsets(SPHERE_DEPTH)
    assert caught.value.bound == pytest.approx(planner.pivot_height + math.hypot(along, across))


# ---------------------------------------------------------------------- properties
GRASPS = st.one_of(st.floats(0.03, 0.2), st.sampled_from(['sphere', 'cylinder']))


def _grasp_of(params, grasp):
    if grasp == 'sphere':
        return ConvexObject.sphere(params.objects.sphere_diameter)
    if grasp == 'cylinder':
        return ConvexObject.cylinder(params.objects.cylinder_diameter,
                                     params.objects.cylinder_length)
    return grasp


@settings(max_examples=25)  # an object's depth costs a search per fixed-point step
@given(x=st.floats(-3.0, 3.0), off_plane=st.floats(-1.2, 1.2), z=st.floats(0.1, 0.7),
       grasp=GRASPS, lift_height=st.floats(0.0, 0.15), clearance=st.floats(0.0, 0.03))
def test_property_plan_refuses_only_with_planning_errors_and_gives_finite_plans(
        planner, params, x, off_plane, z, grasp, lift_height, clearance):
    """Targets all over and beyond the reach: a refusal is a ModelError (UnreachableTarget...),
    never another exception; a plan is finite and puts the grasp point on the target. The
    target's y is drawn as a fraction of the clearance (beyond 1: off the arm's plane)."""
    y = off_plane * clearance
    try:
        plan = planner.plan([x, y, z], _grasp_of(params, grasp), lift_height=lift_height,
                            clearance=clearance)
    except ModelError:
        return
    numbers = [*plan.target, plan.theta0, plan.vehicle_x, plan.theta1_pregrasp,
               plan.theta1_lock, plan.theta1_lift, plan.theta0_lift, plan.lift_height,
               plan.grasp_depth]
    assert all(math.isfinite(value) for value in numbers), plan
    point = planner.grasp_point(plan.theta0, plan.vehicle_x, plan.grasp_depth)
    assert np.allclose(point[[0, 2]], [x, z], atol=1e-6), (point, plan)


@given(x=st.floats(-4.0, 4.0), z=st.floats(-0.3, 0.9))
def test_property_paper_plan_refuses_only_with_planning_errors(paper, x, z):
    try:
        plan = paper.plan([x, 0.0, z])
    except ModelError:
        return
    assert all(math.isfinite(value) for value in (plan.theta0, plan.vehicle_x,
                                                 plan.theta1_pregrasp, plan.theta1_lift))
