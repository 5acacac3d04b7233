"""force_estimator in process: the topic contract, stamps, bad input, diagnostics, parameters."""

import math
from pathlib import Path

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from umlm_ros.model import UMLMKinematics, load_parameters
from umlm_ros.model.commands import MotorCommand
from umlm_ros.model.estimator import (
    JOINT_NAMES,
    PHALANX_FRAMES,
    EstimatorOptions,
    GripperForceEstimator,
    JointSample,
    ObjectGeometry,
)
from umlm_ros.model.gripper import link_direction, link_direction_derivative
from umlm_ros.model.kinetostatics import slider_start_torque
from umlm_ros.nodes import force_estimator
from umlm_ros.nodes.conversions import (
    joint_state_arrays,
    joint_state_message,
    motor_command_message,
    pose_stamped_message,
    stamp_ns_of,
    vector_of,
)
from umlm_ros.nodes.errors import ConfigurationError
from umlm_ros.nodes.force_estimator import PARAMETERS, WRENCH_NAMES, ForceEstimator
from umlm_ros.nodes.hardware_sim import HardwareSim

PARAMS = load_parameters()
KIN = UMLMKinematics(PARAMS)
THETA0 = float(KIN.arm.solve_lifting(math.radians(153.8)).theta0)
SLIDER_FORCE = 190.0
CONTRACT_TOPICS = {
    '/umlm/joint_states': 'sensor_msgs/msg/JointState',
    '/umlm/target_pose': 'geometry_msgs/msg/PoseStamped',
    '/umlm/grasp_uniformity': 'std_msgs/msg/Float64',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    **{f'/umlm/estimated_wrench/{name}': 'geometry_msgs/msg/WrenchStamped'
       for name in WRENCH_NAMES},
}


def sample_at(travel_fraction, alpha, tau1=0.0):
    """A consistent topology-2 JointSample with tau1 on each finger's input (the model)."""
    low, high = KIN.arm.grasping_interval(THETA0)
    theta1 = high + travel_fraction * (low - high)
    state = KIN.grasp(np.array([theta1]), THETA0)
    motor = (EstimatorOptions.free_closing_torque
             + slider_start_torque(KIN, state, SLIDER_FORCE).item()
             + 2.0 * tau1 * KIN.grasp_input_ratio(state).item())
    return JointSample(
        theta1=theta1, theta0=THETA0, theta2=state.arm.theta2.item(),
        theta4=state.arm.theta4.item(), slider_travel=state.slider_travel.item(),
        vehicle_x=0.0, motor_torque=motor, slider_force=SLIDER_FORCE,
        left_alpha=tuple(alpha), right_alpha=tuple(alpha))


def joint_state(sample, stamp_ns):
    """The joint_states message hardware_sim would publish for ``sample``."""
    position = {
        'theta1': sample.theta1, 'theta0': sample.theta0, 'theta2': sample.theta2,
        'theta4': sample.theta4, 'slider': sample.slider_travel, 'vehicle_x': sample.vehicle_x,
        **{f'left_alpha{i}': a for i, a in enumerate(sample.left_alpha, start=1)},
        **{f'right_alpha{i}': a for i, a in enumerate(sample.right_alpha, start=1)},
    }
    effort = dict.fromkeys(JOINT_NAMES, 0.0)
    effort['theta1'] = sample.motor_torque
    effort['slider'] = -sample.slider_force
    return joint_state_message(stamp_ns, JOINT_NAMES, [position[n] for n in JOINT_NAMES],
                               np.zeros(len(JOINT_NAMES)), [effort[n] for n in JOINT_NAMES])


THREE_CONTACTS = sample_at(0.6, (1.2, math.radians(35.0), math.radians(35.0)), tau1=1.6)


def wrench_topics(harness):
    return {name: harness.listen(WrenchStamped, f'/umlm/estimated_wrench/{name}')
            for name in WRENCH_NAMES}


def wait_for_all(harness, wrenches, stamp_ns):
    """Spin until every wrench topic has a message with ``stamp_ns``; return them by name."""
    def found():
        return all(any(stamp_ns_of(m.header.stamp) == stamp_ns for m in messages)
                   for messages in wrenches.values())

    assert harness.spin_until(found), {k: len(v) for k, v in wrenches.items()}
    return {name: next(m for m in messages if stamp_ns_of(m.header.stamp) == stamp_ns)
            for name, messages in wrenches.items()}


def graph(node):
    return dict(node.get_topic_names_and_types())


def test_every_topic_appears_with_the_contract_names_and_types(make_estimator):
    harness = make_estimator()
    assert harness.node.get_fully_qualified_name() == '/umlm/force_estimator'

    def visible():
        found = graph(harness.probe)
        return all(found.get(name) == [kind] for name, kind in CONTRACT_TOPICS.items())

    assert harness.spin_until(visible), graph(harness.probe)


def test_an_estimate_carries_its_joint_state_stamp_and_the_model_forces(make_estimator):
    harness = make_estimator(contact_model='midpoint')
    wrenches = wrench_topics(harness)
    uniformity = harness.listen(Float64, '/umlm/grasp_uniformity')
    diagnostics = harness.listen(DiagnosticArray, '/diagnostics')
    stamp = 12_345_678_901
    harness.publish(JointState, '/umlm/joint_states', joint_state(THREE_CONTACTS, stamp))
    received = wait_for_all(harness, wrenches, stamp)
    expected = GripperForceEstimator(PARAMS, EstimatorOptions(contact_model='midpoint'))
    estimate = expected.estimate(THREE_CONTACTS)
    force, torque = expected.wrenches(estimate)
    for row, name in enumerate(WRENCH_NAMES):
        msg = received[name]
        assert msg.header.frame_id == PHALANX_FRAMES[row]
        np.testing.assert_allclose(vector_of(msg.wrench.force), force[row], rtol=1e-9,
                                   atol=1e-12)
        np.testing.assert_allclose(vector_of(msg.wrench.torque), torque[row], rtol=1e-9,
                                   atol=1e-12)
    assert estimate.touching.all()  # a grasp where every phalanx presses
    assert harness.spin_until(lambda: uniformity and diagnostics)
    assert uniformity[-1].data == pytest.approx(estimate.uniformity)
    statuses = {status.name: status for status in diagnostics[-1].status}
    assert stamp_ns_of(diagnostics[-1].header.stamp) == stamp
    left = statuses['force_estimator: left finger']
    assert left.level == DiagnosticStatus.OK and 'motor' in left.message
    assert harness.node.estimates == 1


def test_object_contacts_follow_the_target_pose(make_estimator):
    """A sphere on the left proximal face: only left_1 presses; a target in another frame
    is dropped and the last good one stays."""
    harness = make_estimator()
    node = harness.node
    sample = sample_at(0.15, (1.05, 0.0, 0.0), tau1=0.1)
    origin, x_axis, y_axis, _ = node.estimator.finger_frames(sample.theta0, 0.0)[0]
    a1 = sample.left_alpha[0]
    point = (0.5 * PARAMS.finger.l18 * link_direction(a1)
             + (0.005 + 0.5 * PARAMS.objects.sphere_diameter) * link_direction_derivative(a1))
    centre = origin + point[0] * x_axis + point[1] * y_axis
    target = harness.publish(PoseStamped, '/umlm/target_pose',
                             pose_stamped_message(1, 'world', centre, [1.0, 0.0, 0.0, 0.0]))
    assert harness.spin_until(lambda: node.target is not None)
    np.testing.assert_allclose(node.target.centre, centre)
    wrenches = wrench_topics(harness)
    harness.publish(JointState, '/umlm/joint_states', joint_state(sample, 5))
    received = wait_for_all(harness, wrenches, 5)
    pressing = {name: -float(vector_of(msg.wrench.force) @ node.estimator.normals[row])
                for row, (name, msg) in enumerate(received.items())}
    assert pressing['left_1'] == pytest.approx(0.1 / (0.5 * PARAMS.finger.l18), rel=1e-6)
    assert all(value == 0.0 for name, value in pressing.items() if name != 'left_1')
    assert node.last_estimate.contact_model == 'object'
    target.publish(pose_stamped_message(2, 'map', centre + 0.5, [1.0, 0.0, 0.0, 0.0]))
    assert harness.spin_until(lambda: node.rejected['target_pose'] == 1)
    np.testing.assert_allclose(node.target.centre, centre)


def bad_joint_states():
    good = joint_state(THREE_CONTACTS, 7)

    def edited(**fields):
        msg = joint_state(THREE_CONTACTS, 7)
        for key, value in fields.items():
            setattr(msg, key, value)
        return msg

    position, effort, names = list(good.position), list(good.effort), list(good.name)
    return {
        'NaN position': edited(position=position[:7] + [math.nan] + position[8:]),
        'inf effort': edited(effort=[math.inf] + effort[1:]),
        'short position': edited(position=position[:-1]),
        'long effort': edited(effort=effort + [0.0]),
        'wrong velocity': edited(velocity=[0.0]),
        'unknown name': edited(name=names[:-1] + ['wrist']),
        'missing names': edited(name=names[:6], position=position[:6], velocity=[],
                                effort=effort[:6]),
        'repeated name': edited(name=names[:-1] + [names[0]]),
        'empty arrays': JointState(),
        'alpha beyond its range': edited(position=position[:7] + [2.0] + position[8:]),
        'slider beyond its stroke': edited(position=position[:4] + [0.1] + position[5:]),
    }


def bad_targets():
    nan = pose_stamped_message(1, 'world', [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0])
    nan.pose.position.y = math.nan
    zero = pose_stamped_message(1, 'world', [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0])
    zero.pose.orientation.w = 0.0
    return {
        'frame odom': pose_stamped_message(1, 'odom', [0.5, 0.0, 0.2], [1.0, 0.0, 0.0, 0.0]),
        'no frame': pose_stamped_message(1, '', [0.5, 0.0, 0.2], [1.0, 0.0, 0.0, 0.0]),
        'NaN position': nan,
        'zero quaternion': zero,
    }


def test_bad_input_is_dropped_and_the_node_keeps_publishing(make_estimator):
    harness = make_estimator(contact_model='midpoint')
    node = harness.node
    states = bad_joint_states()
    targets = bad_targets()
    state_publisher = harness.publish(JointState, '/umlm/joint_states', states.pop('NaN position'))
    target_publisher = harness.publish(PoseStamped, '/umlm/target_pose',
                                       targets.pop('frame odom'))
    assert harness.spin_until(lambda: node.rejected['joint_states'] == 1
                              and node.rejected['target_pose'] == 1)
    # One at a time: a burst beyond the subscription's depth (10) would lose the oldest.
    for publisher, topic, messages in ((state_publisher, 'joint_states', states),
                                       (target_publisher, 'target_pose', targets)):
        for name, msg in messages.items():
            before = node.rejected[topic]
            publisher.publish(msg)
            assert harness.spin_until(lambda t=topic, b=before: node.rejected[t] == b + 1), name
    assert node.estimates == 0 and node.target is None
    wrenches = wrench_topics(harness)
    state_publisher.publish(joint_state(THREE_CONTACTS, 99))
    wait_for_all(harness, wrenches, 99)
    assert node.estimates == 1


def test_bad_input_warnings_name_the_field_and_value(make_estimator):
    harness = make_estimator(contact_model='midpoint')
    warnings = []
    harness.node._warn = lambda kind, text: warnings.append(text)
    states = bad_joint_states()
    publisher = harness.publish(JointState, '/umlm/joint_states', states['NaN position'])
    publisher.publish(states['alpha beyond its range'])
    publisher.publish(states['unknown name'])
    assert harness.spin_until(lambda: len(warnings) == 3), warnings
    assert 'position of left_alpha2 = nan' in warnings[0]
    assert 'left_alpha2 = 2.0 rad' in warnings[1]
    assert "unknown joint(s) 'wrist'" in warnings[2]


def test_holding_is_diagnosed_once_the_slider_is_on_its_stop(make_estimator):
    harness = make_estimator(contact_model='midpoint')
    diagnostics = harness.listen(DiagnosticArray, '/diagnostics')
    alpha = (1.3, math.radians(35.0), math.radians(35.0))
    publisher = harness.publish(JointState, '/umlm/joint_states',
                                joint_state(sample_at(0.98, alpha, tau1=1.6), 10))
    assert harness.spin_until(lambda: diagnostics)
    locked = sample_at(1.0, alpha, tau1=1.6)
    publisher.publish(joint_state(locked, 20))

    def holding():
        if not diagnostics or stamp_ns_of(diagnostics[-1].header.stamp) != 20:
            return False
        return True

    assert harness.spin_until(holding)
    statuses = {status.name: status for status in diagnostics[-1].status}
    for side in ('left', 'right'):
        status = statuses[f'force_estimator: {side} finger']
        assert status.level == DiagnosticStatus.WARN
        assert status.message.startswith('holding: input torque held at 1.600 N*m')
        values = {item.key: item.value for item in status.values}
        assert values['input_torque_source'] == 'held'
    estimator_status = statuses['force_estimator: estimator']
    values = {item.key: item.value for item in estimator_status.values}
    assert values['slider_state'] == 'right_stop'
    assert values['motor_input_torque_Nm'] == 'not observable'
    # Unchanged statuses are not repeated within diagnostics_period (1 s of stamps).
    count = len(diagnostics)
    publisher.publish(joint_state(locked, 30))
    assert harness.spin_until(lambda: harness.node.estimates == 3)
    harness.spin_for(0.2)
    assert len(diagnostics) == count


def test_a_lock_not_observed_publishes_no_estimate_and_says_so(make_estimator):
    """Started with the slider on its stop (three contacts): the input torque is unknown, so
    no wrench and no uniformity is published for it (phase_manager sees the estimate absent)
    and both fingers WARN; once the slider travels again the estimates come back."""
    harness = make_estimator(contact_model='midpoint')
    node = harness.node
    wrenches = wrench_topics(harness)
    uniformity = harness.listen(Float64, '/umlm/grasp_uniformity')
    diagnostics = harness.listen(DiagnosticArray, '/diagnostics')
    alpha = (1.3, math.radians(35.0), math.radians(35.0))
    publisher = harness.publish(JointState, '/umlm/joint_states',
                                joint_state(sample_at(1.0, alpha, tau1=1.6), 20))
    assert harness.spin_until(lambda: node.withheld == 1)
    assert harness.spin_until(lambda: diagnostics)
    statuses = {status.name: status for status in diagnostics[-1].status}
    for side in ('left', 'right'):
        status = statuses[f'force_estimator: {side} finger']
        assert status.level == DiagnosticStatus.WARN
        assert status.message.startswith('input torque unknown: lock not observed')
        assert 'bound it to [' in status.message and 'no estimate published' in status.message
        values = {item.key: item.value for item in status.values}
        assert values['input_torque_source'] == 'unknown'
        assert values['input_torque_Nm'] == 'nan'
    values = {item.key: item.value
              for item in statuses['force_estimator: estimator'].values}
    assert values['estimates'] == '0' and values['estimates_withheld'] == '1'
    publisher.publish(joint_state(sample_at(0.6, alpha, tau1=1.6), 30))
    wait_for_all(harness, wrenches, 30)
    assert harness.spin_until(lambda: uniformity)
    assert all(stamp_ns_of(m.header.stamp) == 30 for messages in wrenches.values()
               for m in messages)
    assert len(uniformity) == 1 and node.estimates == 1 and node.withheld == 1


def test_object_contacts_without_a_target_are_midpoints_and_diagnosed(make_estimator):
    harness = make_estimator()
    diagnostics = harness.listen(DiagnosticArray, '/diagnostics')
    harness.publish(JointState, '/umlm/joint_states', joint_state(THREE_CONTACTS, 3))
    assert harness.spin_until(lambda: diagnostics)
    status = {s.name: s for s in diagnostics[-1].status}['force_estimator: estimator']
    assert status.level == DiagnosticStatus.WARN
    assert 'no target_pose received yet' in status.message


def test_namespace_remap_moves_every_topic_but_diagnostics(make_estimator):
    harness = make_estimator(cli_args=['--ros-args', '-r', '__ns:=/other'])
    assert harness.node.get_fully_qualified_name() == '/other/force_estimator'
    wanted = {name.replace('/umlm', '/other', 1): kind for name, kind in CONTRACT_TOPICS.items()}

    def visible():
        found = graph(harness.probe)
        return all(found.get(name) == [kind] for name, kind in wanted.items())

    assert harness.spin_until(visible)
    assert not any(name.startswith('/umlm/') for name in graph(harness.probe))


def test_use_sim_time_is_followed_not_redeclared(make_estimator):
    harness = make_estimator(use_sim_time=True, contact_model='midpoint')
    assert harness.node.get_parameter('use_sim_time').value is True
    wrenches = wrench_topics(harness)
    harness.publish(JointState, '/umlm/joint_states', joint_state(THREE_CONTACTS, 42))
    wait_for_all(harness, wrenches, 42)


@pytest.mark.parametrize(
    ('values', 'named', 'allowed'),
    [
        ({'contact_model': 'fingertips'}, 'contact_model', 'object, midpoint'),
        ({'contact_model': 3}, 'contact_model', 'STRING'),
        ({'object': 'cube'}, 'object', 'sphere, cylinder, prism, irregular'),
        ({'finger.phalanx_thickness': -0.01}, 'finger.phalanx_thickness', '[0.001, 0.05] m'),
        ({'contact_tolerance': math.nan}, 'contact_tolerance', '[0, 0.01] m'),
        ({'free_closing_torque': 20.0}, 'free_closing_torque', '[-10, 10] N*m'),
        ({'free_closing_torque': 'heavy'}, 'free_closing_torque', 'DOUBLE'),
        ({'diagnostics_period': 0.0}, 'diagnostics_period', '[0.01, 60] s'),
        ({'gripper_group': 'Z'}, 'gripper_group', 'A, B'),
        ({'arm.l7': 5.0}, 'arm.l7', '[0.01, 1] m'),
    ],
)
def test_a_bad_parameter_is_refused_with_its_name_and_allowed_values(
    ros_context, values, named, allowed
):
    overrides = [Parameter(name, value=value) for name, value in values.items()]
    with pytest.raises(ConfigurationError, match=f'parameter {named}') as raised:
        ForceEstimator(context=ros_context, parameter_overrides=overrides)
    assert allowed in str(raised.value)


def test_defaults_are_the_contract(ros_context):
    node = ForceEstimator(context=ros_context)
    try:
        assert node.get_fully_qualified_name() == '/umlm/force_estimator'
        expected = {'contact_model': 'object', 'object': 'sphere', 'gripper_group': 'B',
                    'free_closing_torque': -0.30, 'finger.phalanx_thickness': 0.010,
                    'finger.phalanx_width': 0.020, 'contact_tolerance': 1e-4,
                    'diagnostics_period': 1.0}
        for name, value in expected.items():
            assert node.get_parameter(name).value == value, name
        assert node.get_parameter('home_theta1').value == pytest.approx(math.radians(60.0))
        for name in list(PARAMETERS) + ['arm.l7', 'gripper_groups.B.k1']:
            assert node.describe_parameter(name).read_only, name
        assert '(N*m)' in node.describe_parameter('free_closing_torque').description
        assert node.options == EstimatorOptions()
    finally:
        node.destroy_node()


def test_a_shapeless_object_falls_back_to_midpoints(ros_context):
    node = ForceEstimator(context=ros_context,
                          parameter_overrides=[Parameter('object', value='prism')])
    try:
        assert not node.options.shaped
        assert node._read_target(pose_stamped_message(
            0, 'world', [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0])).shape == 'sphere'
    finally:
        node.destroy_node()


def test_docs_list_every_parameter_and_topic_of_the_node(documented_parameters):
    docs = (Path(__file__).resolve().parents[2] / 'docs' / 'interfaces.md').read_text()
    section = docs.split('### `force_estimator`', 1)[1].split('\n## ', 1)[0]
    assert documented_parameters('force_estimator') == set(PARAMETERS)
    names = [value for key, value in vars(force_estimator).items() if key.endswith('_TOPIC')]
    assert len(names) == 5
    for name in names:
        shown = name.replace('{name}', '{left,right}_{1,2,3}')
        assert f'| `{shown}` |' in section, name


def test_the_target_is_read_as_the_model_expects():
    msg = pose_stamped_message(0, 'world', [0.4, 0.1, 0.3], [math.sqrt(0.5), 0, 0,
                                                             math.sqrt(0.5)])
    geometry = ObjectGeometry.from_pose('cylinder', PARAMS.objects, [0.4, 0.1, 0.3],
                                        [math.sqrt(0.5), 0, 0, math.sqrt(0.5)])
    np.testing.assert_allclose(vector_of(msg.pose.position), geometry.centre)
    np.testing.assert_allclose(geometry.axis, [0.0, 1.0, 0.0], atol=1e-12)


def test_beside_hardware_sim_the_estimate_tracks_the_simulated_contact_wrench(
        ros_context, harness_type):
    """Both nodes on one executor, target_pose remapped to the simulator's object pose: during
    the sphere's grasp the estimated wrench on the left proximal phalanx follows
    sim/contact_wrench of the same stamp (the same quantity in the same frame)."""
    sim = HardwareSim(context=ros_context,
                      parameter_overrides=[Parameter('real_time_factor', value=0.0)])
    estimator = ForceEstimator(context=ros_context,
                               cli_args=['--ros-args', '-r', 'target_pose:=sim/object_pose'])
    probe = rclpy.create_node('probe', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        for node in (sim, estimator, probe):
            executor.add_node(node)
        harness = harness_type(ros_context, estimator, probe, executor)
        estimated = harness.listen(WrenchStamped, '/umlm/estimated_wrench/left_1')
        simulated = harness.listen(WrenchStamped, '/umlm/sim/contact_wrench/left_1')
        pregrasp = math.radians(153.8)
        commands = harness.publish(JointState, '/umlm/motor_command', motor_command_message(
            MotorCommand(position=pregrasp, velocity=0.5)))
        harness.wait_for_message(
            JointState, '/umlm/joint_states',
            lambda msg: abs(joint_state_arrays(msg)['theta1'][0] - pregrasp) < 0.01,
            timeout=30.0)
        assert estimator.target is not None
        commands.publish(motor_command_message(
            MotorCommand(position=math.radians(96.0), velocity=0.3)))

        def pressing(messages):
            normal = estimator.estimator.normals[0]
            return {stamp_ns_of(m.header.stamp): -float(vector_of(m.wrench.force) @ normal)
                    for m in messages}

        def compared():
            ours, theirs = pressing(estimated), pressing(simulated)
            return [(ours[stamp], theirs[stamp]) for stamp in set(ours) & set(theirs)
                    if theirs[stamp] > 10.0]

        assert harness.spin_until(lambda: len(compared()) >= 20, timeout=60.0)
        errors = [abs(ours - theirs) / theirs for ours, theirs in compared()]
        assert np.median(errors) < 0.2, np.median(errors)
        assert estimated[-1].header.frame_id == simulated[-1].header.frame_id
    finally:
        executor.shutdown()
        for node in (probe, estimator, sim):
            node.destroy_node()


def test_targets_waiting_in_the_queue_are_taken_before_the_joint_state(make_estimator):
    """Five targets and then a joint state, all waiting when the executor wakes: the estimate
    uses the newest target stamped before it (the fifth, on the face), not the first."""
    harness = make_estimator()
    node = harness.node
    sample = sample_at(0.15, (1.05, 0.0, 0.0), tau1=0.1)
    origin, x_axis, y_axis, _ = node.estimator.finger_frames(sample.theta0, 0.0)[0]
    a1 = sample.left_alpha[0]
    point = (0.5 * PARAMS.finger.l18 * link_direction(a1)
             + (0.005 + 0.5 * PARAMS.objects.sphere_diameter) * link_direction_derivative(a1))
    centre = origin + point[0] * x_axis + point[1] * y_axis
    wrenches = wrench_topics(harness)
    targets = harness.probe.create_publisher(PoseStamped, '/umlm/target_pose', 100)
    joints = harness.probe.create_publisher(JointState, '/umlm/joint_states', 10)
    assert harness.spin_until(lambda: targets.get_subscription_count() >= 1
                              and joints.get_subscription_count() >= 1)
    for stamp in range(1, 6):
        offset = 0.0 if stamp == 5 else 0.3
        targets.publish(pose_stamped_message(stamp, 'world', centre + offset,
                                             [1.0, 0.0, 0.0, 0.0]))
    joints.publish(joint_state(sample, 10))
    received = wait_for_all(harness, wrenches, 10)
    assert node.last_estimate.left.touching.tolist() == [True, False, False]
    assert -float(vector_of(received['left_1'].wrench.force) @ node.estimator.normals[0]) > 0
    assert node.stamped.late_targets == 0
