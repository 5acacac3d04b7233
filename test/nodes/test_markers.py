"""markers in process: the linkage on the simulator's bodies, force arrows, bad input, rate."""

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool
from visualization_msgs.msg import Marker, MarkerArray

from umlm_ros.model import UMLMKinematics, load_parameters
from umlm_ros.model.commands import MotorCommand
from umlm_ros.model.world_geometry import (
    JOINT_NAMES,
    PHALANX_FRAMES,
    POLYLINES,
    JointPositions,
    WorldGeometry,
)
from umlm_ros.nodes import markers
from umlm_ros.nodes.conversions import (
    joint_state_arrays,
    joint_state_message,
    motor_command_message,
    pose_stamped_message,
    stamp_ns_of,
    vector_of,
    wrench_stamped_message,
)
from umlm_ros.nodes.errors import ConfigurationError
from umlm_ros.nodes.markers import (
    ESTIMATED_NS,
    FORCE_COLOURS,
    LINKAGE_NS,
    OBJECT_NS,
    PARAMETERS,
    TRUE_NS,
    VEHICLE_NS,
    WRENCH_NAMES,
    Markers,
)
from umlm_ros.sim.readout import PHALANX_BODIES, linkage_points
from umlm_ros.sim.robot import CHASSIS_CENTRE

TOLERANCE = 1e-3  # m: the bound on a marker point's distance from the simulator's body
PARAMS = load_parameters()
KIN = UMLMKinematics(PARAMS)
GEOMETRY = WorldGeometry(KIN, math.radians(60.0))
THETA0 = float(KIN.arm.solve_lifting(math.radians(153.8)).theta0)


def consistent_joints(fraction=0.5, alpha=(1.2, 0.3, 0.4)):
    """Joint positions the model closes: topology 2 at the paper's pre-grasp theta0."""
    low, high = KIN.arm.grasping_interval(THETA0)
    state = KIN.grasp(high + fraction * (low - high), THETA0)
    return JointPositions(float(state.arm.theta1), THETA0, float(state.arm.theta2),
                          float(state.arm.theta4), float(state.slider_travel), 0.0,
                          alpha, alpha)


def joint_state(joints, stamp_ns):
    """The joint_states message hardware_sim would publish for ``joints`` (no efforts)."""
    position = {
        'theta1': joints.theta1, 'theta0': joints.theta0, 'theta2': joints.theta2,
        'theta4': joints.theta4, 'slider': joints.slider_travel, 'vehicle_x': joints.vehicle_x,
        **{f'left_alpha{i}': a for i, a in enumerate(joints.left_alpha, start=1)},
        **{f'right_alpha{i}': a for i, a in enumerate(joints.right_alpha, start=1)},
    }
    zeros = np.zeros(len(JOINT_NAMES))
    return joint_state_message(stamp_ns, JOINT_NAMES, [position[n] for n in JOINT_NAMES],
                               zeros, zeros)


def by_key(array):
    return {(m.ns, m.id): m for m in array.markers}


def points_of(marker):
    return np.array([[p.x, p.y, p.z] for p in marker.points])


def current(scene):
    """A copy of the scene's data with the kinematics of its current qpos."""
    data = mujoco.MjData(scene.model)
    data.qpos[:] = scene.data.qpos
    mujoco.mj_kinematics(scene.model, data)
    return data


# ---------------------------------------------------------------------- against the simulator
def worst_marker_distance(array, scene):
    """Largest distance (m) of a marker point from the simulator's points on its joint, and
    the chassis' from its geom; with the name of the worst point."""
    data = current(scene)
    truth = linkage_points(scene.model, data)
    keyed = by_key(array)
    worst, where, checked = 0.0, None, 0
    for index, line in enumerate(POLYLINES):
        marker = keyed[(LINKAGE_NS, index)]
        assert marker.type == Marker.LINE_STRIP and marker.action == Marker.ADD
        assert marker.header.frame_id == 'world'
        for name, point in zip(line.points, points_of(marker), strict=True):
            for reference in truth.get(name, ()):
                gap = float(np.linalg.norm(point - reference))
                checked += 1
                if gap > worst:
                    worst, where = gap, name
    chassis = keyed[(VEHICLE_NS, 0)]
    gap = float(np.linalg.norm(vector_of(chassis.pose.position)
                               - data.geom_xpos[scene.model.geom('chassis').id]))
    if gap > worst:
        worst, where = gap, 'chassis'
    assert checked > 80
    return worst, where


def paused_markers(harness, arrays, pause=True):
    """Pause the simulator, wait for the markers of its last joint state; return them."""
    sim = harness.node
    response = harness.call(SetBool, '/umlm/sim/pause', SetBool.Request(data=pause))
    assert response.success, response.message
    last = sim.sim_time_ns()
    assert harness.spin_until(
        lambda: any(stamp_ns_of(a.markers[0].header.stamp) == last for a in arrays)), last
    harness.spin_for(0.2)
    return next(a for a in arrays if stamp_ns_of(a.markers[0].header.stamp) == last)


def resume(harness):
    response = harness.call(SetBool, '/umlm/sim/pause', SetBool.Request(data=False))
    assert response.success, response.message


def test_the_markers_lie_on_the_simulators_bodies_through_a_grasp(make_sim):
    """hardware_sim and markers on one executor. At five poses (home, pre-grasp, closing,
    locked, lifting) the simulator is paused and every point of the array drawn from its last
    joint state is held against the bodies, sites and geom ends on that joint; the object
    marker sits at the object, the true-force arrows follow sim/contact_wrench."""
    harness = make_sim(real_time_factor=0.0)
    node = Markers(context=harness.context,
                   parameter_overrides=[Parameter('marker_rate', value=0.0)])
    harness.executor.add_node(node)
    try:
        arrays = harness.listen(MarkerArray, '/umlm/markers')
        object_poses = harness.listen(PoseStamped, '/umlm/sim/object_pose')
        contact_wrenches = [harness.listen(WrenchStamped, f'/umlm/sim/contact_wrench/{name}')
                            for name in WRENCH_NAMES]
        scene = harness.node.runner.scene
        results = {}
        results['home'] = worst_marker_distance(paused_markers(harness, arrays), scene)
        resume(harness)
        pregrasp = math.radians(153.8)
        commands = harness.publish(JointState, '/umlm/motor_command', motor_command_message(
            MotorCommand(position=pregrasp, velocity=0.5)))
        harness.wait_for_message(
            JointState, '/umlm/joint_states',
            lambda msg: abs(joint_state_arrays(msg)['theta1'][0] - pregrasp) < 0.01,
            timeout=60.0)
        results['pregrasp'] = worst_marker_distance(paused_markers(harness, arrays), scene)
        resume(harness)
        commands.publish(motor_command_message(
            MotorCommand(position=math.radians(96.0), velocity=0.3)))
        for label, travel in (('closing', 0.008), ('locked', 0.021)):
            harness.wait_for_message(
                JointState, '/umlm/joint_states',
                lambda msg, t=travel: joint_state_arrays(msg)['slider'][0] > t, timeout=60.0)
            array = paused_markers(harness, arrays)
            results[label] = worst_marker_distance(array, scene)
            resume(harness)
        harness.wait_for_message(
            JointState, '/umlm/joint_states',
            lambda msg: joint_state_arrays(msg)['theta1'][0] < math.radians(110.0),
            timeout=60.0)
        array = paused_markers(harness, arrays)
        results['lifting'] = worst_marker_distance(array, scene)
        for label, (worst, where) in results.items():
            assert worst < TOLERANCE, (label, worst, where)
        # The object where the simulator has it; true forces where it touches, no estimate.
        data = current(scene)
        truth = linkage_points(scene.model, data)
        keyed = by_key(array)
        sphere = keyed[(OBJECT_NS, 0)]
        assert sphere.type == Marker.SPHERE and sphere.action == Marker.ADD
        assert sphere.scale.x == pytest.approx(PARAMS.objects.sphere_diameter)
        # The newest object pose the node had when the joint state came (the pose of the same
        # stamp may come just after it): one of the last published, within a period's motion.
        drawn_at = vector_of(sphere.pose.position)
        assert any(np.array_equal(drawn_at, vector_of(msg.pose.position))
                   for msg in object_poses[-3:])
        # The simulator, flat out, is paused a few periods after that joint state: the object
        # is where the scene has it now, give or take its motion since the oldest of those poses
        # (a CI run: 1.7 mm while lifting).
        now = data.xpos[scene.model.body('object').id]
        motion = np.linalg.norm(vector_of(object_poses[-3].pose.position) - now)
        assert np.linalg.norm(drawn_at - now) < TOLERANCE + motion
        assert all(keyed[(ESTIMATED_NS, i)].action == Marker.DELETE for i in range(6))
        drawn = 0
        for index, body in enumerate(PHALANX_BODIES.values()):
            arrow = keyed[(TRUE_NS, index)]
            # The newest sim/contact_wrench the node had: that of the joint state's stamp, or
            # one a few periods before it (under load in a full run the arrow was 2e-5 m and
            # 4e-5 m off the last two, a wrench one period older still).
            last = [vector_of(msg.wrench.force) for msg in contact_wrenches[index][-5:]]
            if max(np.linalg.norm(force) for force in last) < node.min_force:
                assert arrow.action == Marker.DELETE
                continue
            drawn += 1
            tail, head = points_of(arrow)
            rotation = data.xmat[scene.model.body(body).id].reshape(3, 3)
            gaps = [np.linalg.norm(head - tail - node.force_scale * rotation @ force)
                    for force in last]
            assert min(gaps) < 1e-9, gaps
            # The tail is in the phalanx: within half its thickness of its axis segment.
            side, part = body.split('_')
            start, end = (('mcp', 'pip'), ('pip', 'dip'), ('dip', 'tip'))[index % 3]
            a, b = truth[f'{side}_{start}'][0], truth[f'{side}_{end}'][0]
            t = float(np.clip((tail - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0))
            off_axis = float(np.linalg.norm(tail - (a + t * (b - a))))
            assert off_axis < 0.5 * PARAMS.finger.phalanx_thickness, (body, off_axis)
        assert drawn >= 2
    finally:
        harness.executor.remove_node(node)
        node.destroy_node()


# ---------------------------------------------------------------------- arrows
def test_arrows_follow_the_estimated_and_true_wrenches(make_markers):
    harness = make_markers(marker_rate=0.0, force_scale=0.01, min_force=0.5)
    node = harness.node
    arrays = harness.listen(MarkerArray, '/umlm/markers')
    joints = consistent_joints()
    poses = GEOMETRY.phalanx_poses(joints)
    wrench_in = {
        (ESTIMATED_NS, 0): ([0.0, -12.0, 0.0], [0.0, 0.0, -0.25]),
        (TRUE_NS, 0): ([1.0, -10.0, 0.5], [0.01, 0.02, -0.2]),
        (TRUE_NS, 4): ([0.0, 8.0, 0.0], [0.0, 0.0, 0.1]),
        (ESTIMATED_NS, 5): ([0.0, 0.2, 0.0], [0.0, 0.0, 0.0]),  # below min_force
    }
    publishers = {}
    for (source, index), (force, torque) in wrench_in.items():
        topic = (f'/umlm/estimated_wrench/{WRENCH_NAMES[index]}' if source == ESTIMATED_NS
                 else f'/umlm/sim/contact_wrench/{WRENCH_NAMES[index]}')
        publishers[(source, index)] = harness.publish(WrenchStamped, topic, wrench_stamped_message(
            1_000_000_000, PHALANX_FRAMES[index], force, torque))
    assert harness.spin_until(lambda: all(
        node.wrenches[source][index] is not None for source, index in wrench_in))
    states = harness.publish(JointState, '/umlm/joint_states', joint_state(joints, 1_010_000_000))
    assert harness.spin_until(lambda: arrays)
    keyed = by_key(arrays[-1])
    for source in (ESTIMATED_NS, TRUE_NS):
        for index in range(6):
            arrow = keyed[(source, index)]
            assert arrow.type == Marker.ARROW
            color = (arrow.color.r, arrow.color.g, arrow.color.b, arrow.color.a)
            assert color == pytest.approx(FORCE_COLOURS[source])
            given = wrench_in.get((source, index))
            if given is None or np.linalg.norm(given[0]) < 0.5:
                assert arrow.action == Marker.DELETE, (source, index)
                continue
            assert arrow.action == Marker.ADD
            tail, head = points_of(arrow)
            expected = poses.force_arrow(index, *given, 0.01)
            np.testing.assert_allclose(tail, expected[0], atol=1e-12)
            np.testing.assert_allclose(head, expected[1], atol=1e-12)
            assert np.linalg.norm(head - tail) == pytest.approx(0.01 * np.linalg.norm(given[0]))
    assert FORCE_COLOURS[ESTIMATED_NS] != FORCE_COLOURS[TRUE_NS]
    # The estimate acts at its contact point: 0.25 / 12 m along the left proximal phalanx.
    tail, _ = points_of(keyed[(ESTIMATED_NS, 0)])
    start = GEOMETRY.points(joints)['left_mcp']
    assert np.linalg.norm(tail - start) == pytest.approx(0.25 / 12.0)
    # A wrench older than wrench_timeout (0.5 s) is no longer drawn.
    states.publish(joint_state(joints, 1_600_000_000))
    assert harness.spin_until(lambda: len(arrays) >= 2)
    keyed = by_key(arrays[-1])
    assert all(keyed[(source, index)].action == Marker.DELETE
               for source in (ESTIMATED_NS, TRUE_NS) for index in range(6))


# ---------------------------------------------------------------------- bad input
def bad_joint_states():
    good = joint_state(consistent_joints(), 5)

    def edited(**fields):
        msg = joint_state(consistent_joints(), 5)
        for name, value in fields.items():
            setattr(msg, name, value)
        return msg

    nan = list(good.position)
    nan[JOINT_NAMES.index('left_alpha2')] = math.nan
    far = list(good.position)
    far[JOINT_NAMES.index('slider')] = 0.5
    return {
        'NaN position': edited(position=nan),
        'unknown name': edited(name=[*JOINT_NAMES[:-1], 'wrist']),
        'missing name': edited(name=list(JOINT_NAMES[:-1]), position=list(good.position)[:-1],
                               velocity=[], effort=[]),
        'slider beyond reach': edited(position=far),
    }


def test_bad_input_is_dropped_with_a_warning_and_the_node_keeps_publishing(make_markers):
    harness = make_markers(marker_rate=0.0)
    node = harness.node
    warnings = []
    node._warn = lambda kind, text: warnings.append(text)
    arrays = harness.listen(MarkerArray, '/umlm/markers')
    states = bad_joint_states()
    publisher = harness.publish(JointState, '/umlm/joint_states', states.pop('NaN position'))
    assert harness.spin_until(lambda: node.rejected['joint_states'] == 1)
    for name, msg in states.items():
        before = node.rejected['joint_states']
        publisher.publish(msg)
        assert harness.spin_until(lambda b=before: node.rejected['joint_states'] == b + 1), name
    nan_pose = pose_stamped_message(1, 'world', [0.4, 0.0, 0.2], [1.0, 0.0, 0.0, 0.0])
    nan_pose.pose.position.z = math.nan
    poses = harness.publish(PoseStamped, '/umlm/sim/object_pose', nan_pose)
    poses.publish(pose_stamped_message(1, 'odom', [0.4, 0.0, 0.2], [1.0, 0.0, 0.0, 0.0]))
    wrench = harness.publish(WrenchStamped, '/umlm/estimated_wrench/left_2',
                             wrench_stamped_message(1, 'left_proximal', [1, 0, 0], [0, 0, 0]))
    wrench.publish(wrench_stamped_message(1, 'left_middle', [math.nan, 0, 0], [0, 0, 0]))
    assert harness.spin_until(lambda: node.rejected['sim/object_pose'] == 2
                              and node.rejected['estimated_wrench/*'] == 2)
    assert arrays == [] and node.published == 0 and node.object_pose is None
    assert node.wrenches[ESTIMATED_NS][1] is None
    assert 'position of left_alpha2 = nan' in warnings[0]
    assert "unknown joint(s) 'wrist'" in warnings[1]
    assert "lacks 'right_alpha3'" in warnings[2]
    assert 'slider = 0.5 m' in warnings[3]
    for expected in ("sim/object_pose dropped: pose.position = [0.4, 0.0, nan]",
                     "sim/object_pose dropped: header.frame_id = 'odom': expected 'world'",
                     "estimated_wrench/left_2 dropped: header.frame_id = 'left_proximal': "
                     "expected 'left_middle'",
                     "estimated_wrench/left_2 dropped: wrench.force = [nan, 0.0, 0.0]"):
        assert any(expected in text for text in warnings[4:]), (expected, warnings)
    # Still alive: the next good message gets its array.
    publisher.publish(joint_state(consistent_joints(), 77))
    assert harness.spin_until(lambda: arrays)
    assert stamp_ns_of(arrays[-1].markers[0].header.stamp) == 77 and node.published == 1
    # The node's health counts it all, and says the period had drops.
    health = node.diagnostics_status()
    values = {kv.key: kv.value for kv in health.values}
    assert health.name == 'markers: markers' and health.level == DiagnosticStatus.WARN
    assert values['dropped_joint_states'] == str(len(states) + 1)
    assert values['received_joint_states'] == str(len(states) + 2)
    assert values['dropped_sim/object_pose'] == '2' and values['dropped_estimated_wrench/*'] == '2'
    assert values['published'] == '1' and 'wrench.force = [nan' in values['last_error']
    assert node.diagnostics_status().level == DiagnosticStatus.OK  # a period without drops


def test_marker_rate_limits_the_arrays_by_stamp(make_markers):
    harness = make_markers(marker_rate=20.0)
    arrays = harness.listen(MarkerArray, '/umlm/markers')
    joints = consistent_joints()
    publisher = harness.publish(JointState, '/umlm/joint_states', joint_state(joints, 0))
    assert harness.spin_until(lambda: len(arrays) == 1)
    for step in range(1, 21):  # 100 Hz for 0.2 s, one at a time (the queue is 10 deep)
        count = harness.node.joint_states
        publisher.publish(joint_state(joints, step * 10_000_000))
        assert harness.spin_until(lambda c=count: harness.node.joint_states > c)
    assert harness.spin_until(lambda: len(arrays) == harness.node.published == 5)
    stamps = [stamp_ns_of(a.markers[0].header.stamp) for a in arrays]
    assert stamps == [0, 50_000_000, 100_000_000, 150_000_000, 200_000_000]


# ---------------------------------------------------------------------- the object
@pytest.mark.parametrize('object_name', ['sphere', 'cylinder', 'prism', 'irregular'])
def test_the_object_is_drawn_in_its_shape_at_its_pose(make_markers, object_name):
    harness = make_markers(marker_rate=0.0, object=object_name)
    arrays = harness.listen(MarkerArray, '/umlm/markers')
    publisher = harness.publish(JointState, '/umlm/joint_states',
                                joint_state(consistent_joints(), 1))
    assert harness.spin_until(lambda: arrays)
    assert by_key(arrays[-1])[(OBJECT_NS, 0)].action == Marker.DELETE  # no pose yet
    turn = [math.cos(0.3), 0.0, 0.0, math.sin(0.3)]  # 0.6 rad about z (w, x, y, z)
    harness.publish(PoseStamped, '/umlm/sim/object_pose',
                    pose_stamped_message(1, 'world', [0.4, 0.05, 0.2], turn))
    assert harness.spin_until(lambda: harness.node.object_pose is not None)
    publisher.publish(joint_state(consistent_joints(), 2))
    assert harness.spin_until(lambda: len(arrays) >= 2)
    marker = by_key(arrays[-1])[(OBJECT_NS, 0)]
    assert marker.action == Marker.ADD
    np.testing.assert_allclose(vector_of(marker.pose.position), [0.4, 0.05, 0.2])
    objects = PARAMS.objects
    q = marker.pose.orientation
    w, x, y, z = q.w, q.x, q.y, q.z
    marker_z = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
    if object_name == 'sphere':
        assert marker.type == Marker.SPHERE
        assert marker.scale.x == marker.scale.z == pytest.approx(objects.sphere_diameter)
    elif object_name == 'cylinder':
        assert marker.type == Marker.CYLINDER
        assert (marker.scale.x, marker.scale.z) == pytest.approx(
            (objects.cylinder_diameter, objects.cylinder_length))
        # The marker's axis (z) is the object frame's x, turned by 0.6 rad about world z.
        np.testing.assert_allclose(marker_z, [math.cos(0.6), math.sin(0.6), 0.0], atol=1e-12)
    else:
        assert marker.type == Marker.TRIANGLE_LIST
        assert len(marker.points) % 3 == 0 and len(marker.points) >= 3 * 16
        np.testing.assert_allclose([q.x, q.y, q.z, q.w], [0.0, 0.0, math.sin(0.3),
                                                          math.cos(0.3)], atol=1e-12)


# ---------------------------------------------------------------------- contract
def test_every_topic_appears_with_the_contract_names_and_types(make_markers):
    harness = make_markers()
    node = harness.node
    assert node.get_fully_qualified_name() == '/umlm/markers'
    expected = {
        '/umlm/markers': 'visualization_msgs/msg/MarkerArray',
        '/umlm/joint_states': 'sensor_msgs/msg/JointState',
        '/umlm/sim/object_pose': 'geometry_msgs/msg/PoseStamped',
        **{f'/umlm/estimated_wrench/{name}': 'geometry_msgs/msg/WrenchStamped'
           for name in WRENCH_NAMES},
        **{f'/umlm/sim/contact_wrench/{name}': 'geometry_msgs/msg/WrenchStamped'
           for name in WRENCH_NAMES},
    }

    def visible():
        graph = dict(node.get_topic_names_and_types())
        return all(expected[name] in graph.get(name, []) for name in expected)

    assert harness.spin_until(visible)


def test_defaults_are_the_contract(ros_context):
    node = Markers(context=ros_context)
    try:
        expected = {'object': 'sphere', 'seed': 0, 'marker_rate': 10.0, 'force_scale': 0.005,
                    'min_force': 0.1, 'wrench_timeout': 0.5, 'gripper_group': 'B'}
        for name, value in expected.items():
            assert node.get_parameter(name).value == value, name
        assert node.get_parameter('home_theta1').value == pytest.approx(math.radians(60.0))
        for name in list(PARAMETERS) + ['arm.l7', 'vehicle.x_ofs']:
            assert node.describe_parameter(name).read_only, name
        assert '(m/N)' in node.describe_parameter('force_scale').description
        assert node.geometry.base_height == pytest.approx(CHASSIS_CENTRE[2] + 0.05)
    finally:
        node.destroy_node()


@pytest.mark.parametrize('values, named', [
    ({'object': 'box'}, 'object'),
    ({'force_scale': -1.0}, 'force_scale'),
    ({'marker_rate': 5000.0}, 'marker_rate'),
])
def test_a_bad_parameter_is_refused_with_its_name(ros_context, values, named):
    overrides = [Parameter(name, value=value) for name, value in values.items()]
    with pytest.raises(ConfigurationError, match=f'parameter {named}'):
        Markers(context=ros_context, parameter_overrides=overrides)


def test_docs_list_every_parameter_and_topic_of_the_node(documented_parameters):
    docs = (Path(__file__).resolve().parents[2] / 'docs' / 'interfaces.md').read_text()
    section = docs.split('### `markers`', 1)[1].split('\n### ', 1)[0]
    assert documented_parameters('markers') == set(PARAMETERS)
    # The array as the docs describe it: its markers and the linkage's ids.
    node_markers = len(POLYLINES) + 2 + 2 * len(PHALANX_FRAMES)
    assert f'| {node_markers} markers, all in frame `world`' in section
    assert f'`linkage` ids 0–{len(POLYLINES) - 1}, one `LINE_STRIP`' in section
    names = [value for key, value in vars(markers).items() if key.endswith('_TOPIC')]
    assert len(names) == 6
    for name in names:
        shown = name.replace('{name}', '{left,right}_{1,2,3}')
        assert f'| `{shown}` |' in section, name
