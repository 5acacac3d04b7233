"""vehicle_arm_planner in process: plans from targets, refusals with reasons, bad input."""

import math

import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.parameter import Parameter

from umlm_ros.model.grasp_poses import GRASP_POSES
from umlm_ros.model.phases import CYCLE
from umlm_ros.nodes.conversions import PLAN_NAMES, plan_values
from umlm_ros.nodes.errors import ConfigurationError
from umlm_ros.nodes.vehicle_arm_planner import VehicleArmPlannerNode


def parameters(**values):
    return [Parameter(name, value=value) for name, value in values.items()]


def target(x, z, frame='world'):
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.z = float(x), float(z)
    msg.pose.orientation.w = 1.0
    return msg


def test_a_target_gives_a_plan_whose_grasp_point_is_on_it(planner_harness):
    h = planner_harness
    point = h.node.planner.grasp_point(math.radians(60.0), 0.25, 0.0958406259659)
    h.publish(PoseStamped, '/umlm/target_pose', target(point[0], point[2]))
    assert h.spin_until(lambda: h.plans, timeout=10.0), h.status
    values = plan_values(h.plans[-1])
    assert tuple(h.plans[-1].name) == PLAN_NAMES
    assert values['theta0'] == pytest.approx(math.radians(60.0), abs=1e-6)
    assert values['vehicle_x'] == pytest.approx(0.25, abs=1e-6)
    assert h.spin_until(lambda: h.status and h.status[-1].startswith(
        'planned: vehicle_x 0.2500 m, theta0 60.00 deg')), h.status


@pytest.mark.parametrize(('x', 'z', 'reason'), [
    (0.5, 0.6, "refused: unreachable target: theta0 = .* above the arm's pre-grasp range"),
    (3.5, 0.3, 'refused: unreachable target: vehicle_x = .* above vehicle.travel_max = 2.5 m'),
])
def test_an_unreachable_target_is_refused_with_the_reason_and_no_plan(planner_harness, x, z,
                                                                      reason):
    import re

    h = planner_harness
    h.publish(PoseStamped, '/umlm/target_pose', target(x, z))
    assert h.spin_until(lambda: any(re.match(reason, line) for line in h.status)), h.status
    assert h.plans == [] and h.node.refused == 1


@pytest.mark.parametrize(('msg', 'reason'), [
    (target(0.3, 0.25, frame='odom'), "dropped: frame_id 'odom': expected 'world'"),
    (target(math.nan, 0.25), 'dropped: position .* is not finite'),
    (target(0.3, math.inf), 'dropped: position .* is not finite'),
])
def test_bad_targets_are_dropped_and_the_node_keeps_planning(planner_harness, msg, reason):
    import re

    h = planner_harness
    h.publish(PoseStamped, '/umlm/target_pose', msg)
    assert h.spin_until(lambda: any(re.match(reason, line) for line in h.status)), h.status
    point = h.node.planner.grasp_point(math.radians(60.0), 0.0, 0.0958406259659)
    h.publish(PoseStamped, '/umlm/target_pose', target(point[0], point[2]))
    assert h.spin_until(lambda: h.plans, timeout=10.0)
    assert h.node.rejected == 1


def test_the_suite_loads_the_object_from_its_simulated_pose(suite):
    """hardware_sim, phase_manager and the planner: sim/object_pose as the target."""
    s = suite()
    planner = VehicleArmPlannerNode(context=s.context)
    s.executor.add_node(planner)
    try:
        pose = s.wait_for_message(PoseStamped, '/umlm/sim/object_pose')
        s.publish(PoseStamped, '/umlm/target_pose', pose)
        assert s.spin_until(lambda: 'HOLD' in s.phases, timeout=40.0), s.phases
        assert s.phases == ['IDLE', *[phase.value for phase in CYCLE]]
        # The sphere has settled on its pedestal by the time its pose is read (soft contact:
        # under a millimetre), so the plan is near, not at, the pose it was placed for.
        plan = planner.last_plan
        assert plan.theta1_pregrasp == pytest.approx(GRASP_POSES['sphere'].theta1_pregrasp,
                                                     abs=math.radians(0.5))
        assert abs(plan.vehicle_x) < 1e-3
    finally:
        s.executor.remove_node(planner)
        planner.destroy_node()


@pytest.mark.parametrize(('values', 'named'), [
    ({'object': 'cube'}, 'object'),
    ({'model': 'exact'}, 'model'),
    ({'lift_height': -0.1}, 'lift_height'),
])
def test_a_bad_parameter_is_refused_by_name(ros_context, values, named):
    with pytest.raises(ConfigurationError, match=f'parameter {named}'):
        VehicleArmPlannerNode(context=ros_context, parameter_overrides=parameters(**values))


def test_docs_list_every_parameter_and_topic_of_the_node(documented_parameters):
    from pathlib import Path

    from umlm_ros.nodes import vehicle_arm_planner

    docs = (Path(__file__).resolve().parents[2] / 'docs' / 'interfaces.md').read_text()
    section = docs.split('### `vehicle_arm_planner`', 1)[1].split('\n### ', 1)[0]
    assert documented_parameters('vehicle_arm_planner') == set(vehicle_arm_planner.PARAMETERS)
    for key, value in vars(vehicle_arm_planner).items():
        if key.endswith('_TOPIC'):
            assert f'| `{value}` |' in section, value


def test_diagnostics_count_targets_drops_refusals_and_plans(planner_harness):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    h = planner_harness
    statuses = []
    h.probe.create_subscription(DiagnosticArray, '/diagnostics', lambda array: statuses.extend(
        s for s in array.status if s.name == 'vehicle_arm_planner: planner'), 10)

    def values(status):
        return {item.key: item.value for item in status.values}

    h.publish(PoseStamped, '/umlm/target_pose', target(math.nan, 0.25))
    assert h.spin_until(lambda: statuses and values(statuses[-1])['dropped_target_pose'] == '1')
    assert statuses[-1].level == DiagnosticStatus.WARN
    assert statuses[-1].message.startswith('dropped: position [nan, 0.0, 0.25]')
    assert values(statuses[-1])['last_error'].startswith('target_pose: position [nan')
    h.publish(PoseStamped, '/umlm/target_pose', target(3.5, 0.3))
    assert h.spin_until(lambda: values(statuses[-1])['refused'] == '1')
    assert 'vehicle_x' in values(statuses[-1])['last_error']
    point = h.node.planner.grasp_point(math.radians(60.0), 0.0, 0.0958406259659)
    h.publish(PoseStamped, '/umlm/target_pose', target(point[0], point[2]))
    assert h.spin_until(lambda: values(statuses[-1])['plans'] == '1', timeout=10.0)
    last = values(statuses[-1])
    assert statuses[-1].level == DiagnosticStatus.OK and statuses[-1].message.startswith(
        'planned: ')
    assert last['received_target_pose'] == '3' and float(last['planning_time_s']) > 0.0
    # Every second (steady clock) without a target too, with the rate over that second.
    count = len(statuses)
    assert h.spin_until(lambda: len(statuses) > count, timeout=3.0)
    assert 'rate_target_pose_Hz' in values(statuses[-1])
