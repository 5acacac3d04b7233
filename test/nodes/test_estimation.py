"""StampedEstimator, the force estimator's work on each message (no ROS graph): which target a
joint state is paired with, late targets, the wrench messages, bad input."""

import itertools
import math

import numpy as np
import pytest
from test_force_estimator import PARAMS, THREE_CONTACTS, joint_state, sample_at

from umlm_ros.model.errors import MeasurementError
from umlm_ros.model.estimator import PHALANX_FRAMES, EstimatorOptions
from umlm_ros.model.gripper import link_direction, link_direction_derivative
from umlm_ros.nodes.conversions import pose_stamped_message, stamp_ns_of, vector_of
from umlm_ros.nodes.estimation import TARGET_HISTORY, StampedEstimator

IDENTITY = [1.0, 0.0, 0.0, 0.0]
SAMPLE = sample_at(0.15, (1.05, 0.0, 0.0), tau1=0.1)


def make():
    return StampedEstimator(PARAMS, EstimatorOptions())


def touching_centre(stamped):
    """A sphere centre on the left proximal face of SAMPLE (only left_1 can touch)."""
    origin, x_axis, y_axis, _ = stamped.estimator.finger_frames(SAMPLE.theta0, 0.0)[0]
    a1 = SAMPLE.left_alpha[0]
    point = (0.5 * PARAMS.finger.l18 * link_direction(a1)
             + (0.005 + 0.5 * PARAMS.objects.sphere_diameter) * link_direction_derivative(a1))
    return origin + point[0] * x_axis + point[1] * y_axis


def targets(stamped):
    """Targets stamped 10, 20, 30 ns: only the one at 20 touches."""
    centre = touching_centre(stamped)
    return {stamp: pose_stamped_message(stamp, 'world', centre + (0.0 if stamp == 20 else 0.3),
                                        IDENTITY)
            for stamp in (10, 20, 30)}


def wrench_bytes(stamped, result):
    return [(m.header.frame_id, stamp_ns_of(m.header.stamp),
             np.array([*vector_of(m.wrench.force), *vector_of(m.wrench.torque)]).tobytes())
            for m in stamped.wrench_messages(result)]


@pytest.mark.parametrize('order', list(itertools.permutations((10, 20, 30))))
def test_a_joint_state_is_paired_with_the_newest_target_stamped_before_it(order):
    """Whatever order the targets arrive in: at 25 the one of 20 (it touches), at 20 the one
    of 10 (its own stamp's is not used), at 10 none; the estimates are bit-identical."""
    stamped = make()
    messages = targets(stamped)
    for stamp in order:
        stamped.add_target(messages[stamp])
    results = {stamp: stamped.estimate(joint_state(SAMPLE, stamp)) for stamp in (10, 20, 25)}
    assert {stamp: r.target_stamp_ns for stamp, r in results.items()} == {
        10: None, 20: 10, 25: 20}
    assert results[10].estimate.contact_model == 'midpoint'
    assert results[25].estimate.left.touching.tolist() == [True, False, False]
    assert not results[20].estimate.touching.any()
    reference = make()
    for stamp in (10, 20, 30):
        reference.add_target(messages[stamp])
    again = {stamp: reference.estimate(joint_state(SAMPLE, stamp)) for stamp in (10, 20, 25)}
    for stamp in results:
        assert wrench_bytes(stamped, results[stamp]) == wrench_bytes(reference, again[stamp])


def test_an_unstamped_target_counts_as_before_and_the_newest_arrival_is_the_target():
    stamped = make()
    stamped.add_target(pose_stamped_message(0, 'world', [0.5, 0.0, 0.2], IDENTITY))
    assert stamped.estimate(joint_state(SAMPLE, 1)).target_stamp_ns == 0
    stamped.add_target(pose_stamped_message(0, 'world', [0.6, 0.0, 0.2], IDENTITY))
    np.testing.assert_allclose(stamped.target.centre, [0.6, 0.0, 0.2])
    # Two of the same stamp: the one received last.
    result = stamped.estimate(joint_state(SAMPLE, 2))
    assert result.target_stamp_ns == 0


def test_a_target_that_comes_after_an_estimate_that_needed_it_is_counted_late():
    stamped = make()
    messages = targets(stamped)
    stamped.add_target(messages[10])
    assert stamped.estimate(joint_state(SAMPLE, 25)).target_stamp_ns == 10
    stamped.add_target(messages[30])  # after 25: not needed by it
    assert stamped.late_targets == 0
    stamped.add_target(messages[20])  # 10 < 20 < 25: the estimate at 25 would have used it
    assert stamped.late_targets == 1
    assert stamped.estimate(joint_state(SAMPLE, 26)).target_stamp_ns == 20


def test_the_history_holds_the_last_targets_received():
    stamped = make()
    for stamp in range(1, TARGET_HISTORY + 2):
        stamped.add_target(pose_stamped_message(stamp, 'world', [0.5, 0.0, 0.2], IDENTITY))
    assert stamped.target_for(2) is None  # stamp 1 was the first received: forgotten
    assert stamped.target_for(3).stamp_ns == 2
    assert stamped.target_for(10**12).stamp_ns == TARGET_HISTORY + 1


def test_the_wrench_messages_are_the_models_wrenches_with_the_joint_state_stamp():
    stamped = make()
    result = stamped.estimate(joint_state(THREE_CONTACTS, 12_345_678_901))
    force, torque = stamped.estimator.wrenches(result.estimate)
    messages = stamped.wrench_messages(result)
    assert [m.header.frame_id for m in messages] == list(PHALANX_FRAMES)
    assert {stamp_ns_of(m.header.stamp) for m in messages} == {12_345_678_901}
    for row, msg in enumerate(messages):
        assert vector_of(msg.wrench.force).tobytes() == force[row].tobytes()
        assert vector_of(msg.wrench.torque).tobytes() == torque[row].tobytes()
    assert result.estimate.touching.all()
    reused = stamped.wrench_messages(result, messages)
    assert all(a is b for a, b in zip(reused, messages, strict=True))


def test_bad_messages_raise_and_change_nothing():
    stamped = make()
    with pytest.raises(MeasurementError, match='frame_id'):
        stamped.add_target(pose_stamped_message(1, 'map', [0.5, 0.0, 0.2], IDENTITY))
    assert stamped.target is None
    bad = joint_state(THREE_CONTACTS, 5)
    bad.position = [math.nan] + list(bad.position[1:])
    with pytest.raises(MeasurementError, match='not finite'):
        stamped.estimate(bad)
    stamped.add_target(pose_stamped_message(1, 'world', [0.5, 0.0, 0.2], IDENTITY))
    stamped.add_target(pose_stamped_message(3, 'world', [0.5, 0.0, 0.2], IDENTITY))
    assert stamped.late_targets == 0  # the refused joint state made no estimate
