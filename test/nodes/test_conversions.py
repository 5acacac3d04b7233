"""numpy <-> messages: quaternion order, stamps, joint states and the command readers."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from hypothesis import given
from hypothesis import strategies as st
from sensor_msgs.msg import JointState

from umlm_ros.nodes.conversions import (
    PLAN_NAMES,
    MotorCommand,
    clock_message,
    joint_state_arrays,
    joint_state_by_name,
    joint_state_message,
    motor_command_from_joint_state,
    motor_command_message,
    odometry_message,
    plan_message,
    plan_values,
    pose_from_message,
    pose_stamped_message,
    quat_wxyz_of,
    quat_wxyz_to_xyzw,
    quat_xyzw_to_wxyz,
    stamp_ns_of,
    time_message,
    vector_of,
    vehicle_speed_from_twist,
    wrench_stamped_message,
)
from umlm_ros.nodes.errors import CommandError, MeasurementError


def test_quaternion_order_is_reordered_at_the_boundary():
    # A quarter turn about z: MuJoCo (w, x, y, z) = (c, 0, 0, s), ROS (x, y, z, w) = (0, 0, s, c).
    c = s = math.sqrt(0.5)
    assert np.allclose(quat_wxyz_to_xyzw([c, 0.0, 0.0, s]), [0.0, 0.0, s, c])
    assert np.allclose(quat_xyzw_to_wxyz([0.0, 0.0, s, c]), [c, 0.0, 0.0, s])
    msg = pose_stamped_message(5, 'world', [1.0, 2.0, 3.0], [c, 0.0, 0.0, s])
    o = msg.pose.orientation
    assert (o.x, o.y, o.z, o.w) == pytest.approx((0.0, 0.0, s, c))
    assert np.allclose(quat_wxyz_of(o), [c, 0.0, 0.0, s])
    assert np.allclose(vector_of(msg.pose.position), [1.0, 2.0, 3.0])
    assert msg.header.frame_id == 'world'


@given(st.integers(min_value=0, max_value=10**15))
def test_stamps_round_trip_in_integer_nanoseconds(stamp_ns):
    msg = time_message(stamp_ns)
    assert 0 <= msg.nanosec < 1_000_000_000
    assert stamp_ns_of(msg) == stamp_ns
    assert stamp_ns_of(clock_message(stamp_ns).clock) == stamp_ns


def test_joint_state_round_trips_and_reuses_the_message():
    names = ['theta1', 'slider']
    msg = joint_state_message(7, names, np.array([1.0, 0.01]), [0.5, 0.0], [3.0, -170.0])
    assert joint_state_arrays(msg) == {'theta1': (1.0, 0.5, 3.0), 'slider': (0.01, 0.0, -170.0)}
    again = joint_state_message(8, names, [2.0, 0.02], [0.0, 0.0], [0.0, 0.0], out=msg)
    assert again is msg and joint_state_arrays(msg)['theta1'][0] == 2.0
    with pytest.raises(ValueError, match='position has 1 values, expected 2'):
        joint_state_message(9, names, [1.0], [0.0, 0.0], [0.0, 0.0])


def test_odometry_and_wrench_carry_frames_and_vectors():
    odom = odometry_message(1, 'odom', 'base_link', [1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0],
                            [0.3, 0.0, 0.0], [0.0, 0.0, 0.1])
    assert (odom.header.frame_id, odom.child_frame_id) == ('odom', 'base_link')
    assert odom.pose.pose.orientation.w == 1.0
    assert odom.twist.twist.linear.x == 0.3 and odom.twist.twist.angular.z == 0.1
    wrench = wrench_stamped_message(1, 'left_distal', np.array([1.0, -2.0, 3.0]), [0.0, 0.0, 0.5])
    assert wrench.header.frame_id == 'left_distal'
    assert np.allclose(vector_of(wrench.wrench.force), [1.0, -2.0, 3.0])


def test_motor_command_reads_fields_and_keeps_missing_ones_as_none():
    command = motor_command_from_joint_state(
        motor_command_message(MotorCommand(position=2.0, effort=10.0)))
    assert command == MotorCommand(position=2.0, velocity=None, effort=10.0)
    assert motor_command_from_joint_state(JointState(name=['theta1'])).empty


@pytest.mark.parametrize(
    ('fields', 'match'),
    [
        ({'name': ['theta0'], 'position': [1.0]}, 'expected exactly'),
        ({'name': [], 'position': [1.0]}, 'expected exactly'),
        ({'name': ['theta1', 'theta1'], 'position': [1.0, 1.0]}, 'expected exactly'),
        ({'position': [1.0, 2.0]}, 'position has 2 values'),
        ({'velocity': [math.nan]}, 'velocity = nan is not finite'),
        ({'effort': [-math.inf]}, 'effort = -inf is not finite'),
    ],
)
def test_motor_command_refuses_wrong_names_lengths_and_non_finite_values(fields, match):
    msg = JointState(name=fields.pop('name', ['theta1']))
    for key, value in fields.items():
        setattr(msg, key, value)
    with pytest.raises(CommandError, match=match):
        motor_command_from_joint_state(msg)


def test_twist_gives_linear_x_and_names_and_values_what_the_vehicle_ignores():
    msg = Twist()
    msg.linear.x, msg.angular.z = 0.4, 0.2
    assert vehicle_speed_from_twist(msg) == (0.4, ('angular.z = 0.2',))
    msg.linear.x = math.inf
    with pytest.raises(CommandError, match='linear.x = inf'):
        vehicle_speed_from_twist(msg)


def test_joint_state_by_name_reads_the_fields_asked_for():
    msg = joint_state_message(1, ['slider', 'theta1'], [0.01, 2.0], [0.0, 0.3], [-170.0, -12.0])
    fields = joint_state_by_name(msg, ['theta1', 'slider'])
    assert fields == {'position': {'slider': 0.01, 'theta1': 2.0},
                      'effort': {'slider': -170.0, 'theta1': -12.0}}
    msg.velocity = []  # a field not asked for may be empty
    assert joint_state_by_name(msg, ['theta1', 'slider'])['position']['theta1'] == 2.0


@pytest.mark.parametrize(('edit', 'match'), [
    ({'name': []}, 'name is empty'),
    ({'name': ['slider', 'wrist']}, "unknown joint\\(s\\) 'wrist'"),
    ({'name': ['slider', 'slider']}, "repeats 'slider'"),
    ({'position': [0.01]}, 'position has 1 values for 2 names'),
    ({'effort': [0.0, 0.0, 0.0]}, 'effort has 3 values for 2 names'),
    ({'velocity': [0.0]}, 'velocity has 1 values for 2 names'),
    ({'position': [0.01, math.nan]}, 'position of theta1 = nan'),
    ({'effort': [-math.inf, 0.0]}, 'effort of slider = -inf'),
])
def test_joint_state_by_name_refuses_a_bad_message_naming_the_field(edit, match):
    msg = joint_state_message(1, ['slider', 'theta1'], [0.01, 2.0], [0.0, 0.3], [-170.0, -12.0])
    for key, value in edit.items():
        setattr(msg, key, value)
    with pytest.raises(MeasurementError, match=match):
        joint_state_by_name(msg, ['theta1', 'slider'])


def test_joint_state_by_name_names_the_missing_joints():
    msg = joint_state_message(1, ['theta1'], [2.0], [0.0], [-12.0])
    with pytest.raises(MeasurementError, match="lacks 'slider'"):
        joint_state_by_name(msg, ['theta1', 'slider'])


def test_pose_from_message_checks_frame_and_values():
    c = s = math.sqrt(0.5)
    msg = pose_stamped_message(3, 'world', [1.0, 2.0, 3.0], [c, 0.0, 0.0, s])
    position, quat_wxyz = pose_from_message(msg, 'world')
    assert np.allclose(position, [1.0, 2.0, 3.0]) and np.allclose(quat_wxyz, [c, 0, 0, s])
    with pytest.raises(MeasurementError, match="frame_id = 'map': expected 'world'"):
        pose_from_message(pose_stamped_message(3, 'map', [0, 0, 0], [1, 0, 0, 0]), 'world')
    msg.pose.orientation.z = math.nan
    with pytest.raises(MeasurementError, match='orientation .* is not finite'):
        pose_from_message(msg, 'world')
    zero = pose_stamped_message(3, 'world', [0, 0, 0], [1, 0, 0, 0])
    zero.pose.orientation.w = 0.0
    with pytest.raises(MeasurementError, match='zero length'):
        pose_from_message(zero, 'world')


# ---------------------------------------------------------------------- round trips (properties)
FINITE = st.floats(allow_nan=False, allow_infinity=False, width=64)
STAMPS = st.integers(min_value=0, max_value=10**15)
JOINT_NAMES = st.lists(st.text(min_size=1, max_size=12), min_size=0, max_size=16, unique=True)


@given(STAMPS, JOINT_NAMES.flatmap(lambda names: st.tuples(
    st.just(names), *[st.lists(FINITE, min_size=len(names), max_size=len(names))] * 3)))
def test_property_joint_state_round_trips_exactly(stamp_ns, fields):
    names, position, velocity, effort = fields
    msg = joint_state_message(stamp_ns, names, np.array(position), velocity, effort)
    assert stamp_ns_of(msg.header.stamp) == stamp_ns
    assert joint_state_arrays(msg) == {
        name: (p, v, e) for name, p, v, e in zip(names, position, velocity, effort,
                                                 strict=True)}


@given(STAMPS, st.lists(FINITE, min_size=3, max_size=3),
       st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(
           lambda q: np.linalg.norm(q) > 1e-6))
def test_property_pose_stamped_round_trips_position_and_quaternion_order(stamp_ns, position,
                                                                          quat_wxyz):
    msg = pose_stamped_message(stamp_ns, 'world', np.array(position), np.array(quat_wxyz))
    back_position, back_quat = pose_from_message(msg, 'world')
    assert stamp_ns_of(msg.header.stamp) == stamp_ns
    assert back_position.tolist() == position
    assert back_quat.tolist() == quat_wxyz  # (w, x, y, z) in, (w, x, y, z) out


@given(STAMPS, st.lists(FINITE, min_size=3, max_size=3), st.lists(FINITE, min_size=3,
                                                                  max_size=3))
def test_property_wrench_stamped_round_trips(stamp_ns, force, torque):
    msg = wrench_stamped_message(stamp_ns, 'left_1', np.array(force), torque)
    assert stamp_ns_of(msg.header.stamp) == stamp_ns
    assert msg.header.frame_id == 'left_1'
    assert vector_of(msg.wrench.force).tolist() == force
    assert vector_of(msg.wrench.torque).tolist() == torque


@given(STAMPS, st.lists(FINITE, min_size=len(PLAN_NAMES), max_size=len(PLAN_NAMES)))
def test_property_plan_round_trips(stamp_ns, values):
    msg = plan_message(stamp_ns, values)
    assert stamp_ns_of(msg.header.stamp) == stamp_ns
    assert plan_values(msg) == dict(zip(PLAN_NAMES, values, strict=True))
