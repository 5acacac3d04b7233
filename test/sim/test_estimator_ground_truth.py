"""The force estimator against the simulator's ground truth (no ROS).

A loading cycle with the sphere (group B) runs in MuJoCo; at every 10 ms sample the estimator
gets the joint states (as hardware_sim publishes them) and the object's pose, and its forces
are compared with MuJoCo's contact forces on each phalanx along the same inward normal. The
figures are quoted in docs/model.md ("Force estimator"), which this module keeps true.
"""

import math
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest

from umlm_ros.model import load_parameters
from umlm_ros.model.estimator import (
    JOINT_NAMES,
    PHALANX_FRAMES,
    RIGHT_STOP,
    TRAVELLING,
    EstimatorOptions,
    GripperForceEstimator,
    JointSample,
    ObjectGeometry,
)
from umlm_ros.model.gripper import link_direction_derivative
from umlm_ros.model.phases import Phase
from umlm_ros.sim.cycle import CycleCommands, run_loading_cycle
from umlm_ros.sim.objects import OBJECT_NAMES
from umlm_ros.sim.readout import PHALANX_BODIES, SceneReadout
from umlm_ros.sim.scene import JOINT_STATE_NAMES, UMLMScene
from umlm_ros.sim.scene_options import SceneOptions

DOCS = (Path(__file__).resolve().parents[2] / "docs" / "model.md").read_text()
TOUCHING = 1.0  # N: a simulated force above this is a contact worth a relative error
NO_CONTACT = 0.05  # N: below this the simulator has no contact

# What the estimator achieves (docs/model.md), with a margin: median relative error per
# phalanx (proximal, middle, distal), both fingers pooled.
TRAVELLING_LIMITS = (0.09, 0.12, 0.07)
HELD_LIMITS = (0.19, 0.09, 0.05)


@dataclass
class Run:
    """Samples of one cycle: phase, the estimator's input, its estimate, the simulated forces."""

    phases: list
    samples: list
    targets: list
    estimates: list
    simulated: np.ndarray  # (n, 6) pressing forces along each phalanx's inward normal, N
    world_normals: np.ndarray  # (n, 6, 3) each phalanx's inward normal from its MuJoCo frame
    estimator: GripperForceEstimator


def run_cycle(object_name, **options):
    params = load_parameters()
    scene = UMLMScene.from_parameters(params, object_name=object_name)
    readout = SceneReadout(scene)
    estimator = GripperForceEstimator(
        params, EstimatorOptions(object_name=object_name, **options))
    bodies = [scene.model.body(name).id for name in PHALANX_BODIES.values()]
    run = Run([], [], [], [], np.zeros((0, 6)), np.zeros((0, 6, 3)), estimator)
    simulated, normals = [], []

    def on_sample(scene, phase):
        joints = readout.joints()
        sample = JointSample.from_joints(dict(zip(readout.names, joints.position, strict=True)),
                                         dict(zip(readout.names, joints.effort, strict=True)))
        position, quat_wxyz = readout.body_pose(readout.object_body)
        target = (ObjectGeometry.from_pose(object_name, params.objects, position, quat_wxyz)
                  if object_name in ("sphere", "cylinder") else None)
        rotations = scene.data.xmat[bodies].reshape(-1, 3, 3)
        wrenches = readout.phalanx_wrenches()
        simulated.append(-np.einsum("ij,ij->i", wrenches.force, estimator.normals))
        normals.append(np.einsum("kij,kj->ki", rotations, estimator.normals))
        run.phases.append(phase)
        run.samples.append(sample)
        run.targets.append(target)
        run.estimates.append(estimator.estimate(sample, target))

    run_loading_cycle(scene, CycleCommands(sample_period=0.01), on_sample)
    run.simulated = np.array(simulated)
    run.world_normals = np.array(normals)
    return run


@pytest.fixture(scope="module")
def sphere():
    return run_cycle("sphere")


@pytest.fixture(scope="module")
def cylinder():
    """The cylinder at its own grasp pose, with the free-closing torque measured there."""
    return run_cycle("cylinder", free_closing_torque=-0.47)


def estimated_again(run, **options):
    """``run`` with its recorded samples estimated again by an estimator with ``options``."""
    estimator = GripperForceEstimator(
        load_parameters(), replace(run.estimator.options, **options))
    estimates = [estimator.estimate(sample, target)
                 for sample, target in zip(run.samples, run.targets, strict=True)]
    return replace(run, estimates=estimates, estimator=estimator)


def received(run, keep, **options):
    """``run`` as an estimator with ``options`` sees it when it receives only the samples
    ``keep`` (indices, in order): the others are lost, as by an overflowing queue."""
    keep = list(keep)
    estimator = GripperForceEstimator(
        load_parameters(), replace(run.estimator.options, **options))
    estimates = [estimator.estimate(run.samples[k], run.targets[k]) for k in keep]
    return replace(run, phases=[run.phases[k] for k in keep],
                   samples=[run.samples[k] for k in keep],
                   targets=[run.targets[k] for k in keep], estimates=estimates,
                   simulated=run.simulated[keep], world_normals=run.world_normals[keep],
                   estimator=estimator)


def lock_index(run):
    """The first sample with the slider on its right stop."""
    return next(k for k, estimate in enumerate(run.estimates)
                if estimate.slider_state == RIGHT_STOP)


def overflowed(run, missed_before_lock, stall_after_lock=29):
    """Indices a node with a keep-last queue of 10 receives when it stalls from
    ``missed_before_lock`` samples before the lock to ``stall_after_lock`` after it: what came
    before, then the newest 10 of the stall, then the rest."""
    lock = lock_index(run)
    resume = lock + stall_after_lock
    return [*range(lock - missed_before_lock), *range(resume - 9, len(run.samples))]


def median_errors(run, selected):
    """Median |estimate - simulated| / simulated per phalanx (both fingers pooled) over the
    samples ``selected`` picks, where the simulated phalanx presses by more than TOUCHING."""
    forces = np.array([estimate.forces for estimate in run.estimates])
    errors = []
    for part in range(3):
        rel = []
        for column in (part, part + 3):
            rows = [k for k in range(len(run.estimates))
                    if selected(k) and run.simulated[k, column] > TOUCHING]
            rel.extend(np.abs(forces[rows, column] - run.simulated[rows, column])
                       / run.simulated[rows, column])
        errors.append((float(np.median(rel)), len(rel)))
    return errors


def grasping_and_travelling(run):
    return lambda k: (run.phases[k] is Phase.GRASP
                      and run.estimates[k].slider_state == TRAVELLING)


def locked(run):
    return lambda k: (run.phases[k] is not Phase.DESCEND
                      and run.estimates[k].slider_state == RIGHT_STOP)


def quoted(label):
    """The three percentages of docs/model.md's row ``label`` of the estimator table."""
    row = DOCS.split(f"| {label} |", 1)[1].split("\n", 1)[0]
    return [float(value) for value in re.findall(r"([\d.]+) %", row)[:3]]


QUOTE_TOLERANCE = 0.1  # percentage points: one unit of the quoted figures' last digit


def assert_quoted(errors, label):
    """The medians (fractions) are docs/model.md's row ``label`` to its precision, 0.1 %.

    Within one unit of the last digit rather than equal once rounded: a median on a rounding
    edge (7.95 %) flips with an ulp of the model's numbers, which a refactoring of the scene
    builder or another CPU can bring; a real change of the estimator moves it further.
    """
    achieved = [100.0 * median for median, _ in errors]
    quoted_values = quoted(label)
    assert len(quoted_values) == len(achieved) == 3, (label, quoted_values)
    assert np.allclose(achieved, quoted_values, rtol=0.0, atol=QUOTE_TOLERANCE + 1e-9), (
        label, [round(value, 2) for value in achieved], quoted_values)


def test_the_contracts_agree_with_the_simulator():
    assert JOINT_NAMES == tuple(JOINT_STATE_NAMES)
    assert PHALANX_FRAMES == tuple(PHALANX_BODIES.values())
    assert set(OBJECT_NAMES) == {"sphere", "cylinder", "prism", "irregular"}
    defaults = EstimatorOptions()
    assert defaults.home_theta1 == SceneOptions.theta1_home
    assert defaults.phalanx_thickness is None  # the UMLM parameters finger.phalanx_*, which
    assert defaults.phalanx_width is None  # the simulator's phalanges have too


def test_phalanx_frames_are_the_simulators(sphere):
    """The normals the estimator publishes in, turned by MuJoCo's body rotations, are each
    phalanx's inward normal at every sample of the cycle (from the measured angles)."""
    for k in range(0, len(sphere.samples), 25):
        sample = sphere.samples[k]
        frames = sphere.estimator.finger_frames(sample.theta0, sample.vehicle_x)
        for side, alpha in enumerate((sample.left_alpha, sample.right_alpha)):
            _, x_axis, y_axis, _ = frames[side]
            for part, angle in enumerate(np.cumsum(alpha)):
                local = link_direction_derivative(angle)
                expected = local[0] * x_axis + local[1] * y_axis
                np.testing.assert_allclose(sphere.world_normals[k, 3 * side + part], expected,
                                           atol=2e-3)


def test_estimates_match_the_simulated_forces_while_the_slider_travels(sphere):
    errors = median_errors(sphere, grasping_and_travelling(sphere))
    assert_quoted(errors, "sphere, grasp, slider travelling")
    for (median, count), limit in zip(errors, TRAVELLING_LIMITS, strict=True):
        assert count >= 50
        assert median <= limit
        assert median <= 0.20  # the target


def test_after_the_lock_held_estimates_stay_close(sphere):
    errors = median_errors(sphere, locked(sphere))
    assert_quoted(errors, "sphere, locked (input torque held)")
    for (median, count), limit in zip(errors, HELD_LIMITS, strict=True):
        assert count >= 500
        assert median <= limit


@pytest.mark.parametrize(("label", "options", "when"), [
    ("sphere, midpoint contacts, slider travelling", {"contact_model": "midpoint"},
     grasping_and_travelling),
    ("sphere, no free-closing torque, slider travelling", {"free_closing_torque": 0.0},
     grasping_and_travelling),
    ("sphere, no free-closing torque, locked", {"free_closing_torque": 0.0}, locked),
])
def test_the_quoted_figures_of_the_other_estimators(sphere, label, options, when):
    """What midpoint contacts, or no free-closing torque, would give (docs/model.md)."""
    run = estimated_again(sphere, **options)
    assert_quoted(median_errors(run, when(run)), label)


def test_the_quoted_figures_of_the_cylinder(cylinder):
    for label, when in (("cylinder, grasp, slider travelling", grasping_and_travelling),
                        ("cylinder, locked (input torque held)", locked)):
        assert_quoted(median_errors(cylinder, when(cylinder)), label)


def test_no_contact_is_invented_and_no_force_is_negative(sphere):
    forces = np.array([estimate.forces for estimate in sphere.estimates])
    assert np.all(forces >= 0.0)
    invented = (forces > TOUCHING) & (sphere.simulated < NO_CONTACT)
    assert not invented.any(), np.argwhere(invented)[:5]
    missed = (forces < NO_CONTACT) & (sphere.simulated > 5.0)
    assert not missed.any(), np.argwhere(missed)[:5]


def test_the_input_torque_is_held_on_the_stop_and_said_so(sphere):
    sources = [(estimate.slider_state, estimate.left.input_torque_source)
               for estimate in sphere.estimates]
    on_stop = [source for state, source in sources if state == RIGHT_STOP]
    assert on_stop and set(on_stop) == {"held"}
    first = next(k for k, (state, _) in enumerate(sources) if state == RIGHT_STOP)
    held = sphere.estimates[first].left.input_torque
    assert held == pytest.approx(sphere.estimates[-1].left.input_torque, rel=1e-12)
    assert held == pytest.approx(sphere.estimates[first - 1].left.input_torque)


def test_the_free_closing_torque_is_the_simulators():
    """With no object (and fingers passing each other), the motor torque beyond the slider
    spring's is the six-bar's own: its median over the stroke is the default parameter."""
    params = load_parameters()
    scene = UMLMScene.from_parameters(params, object_pos=(2.0, 2.0, 0.05), support_height=0.0,
                                      fingers_collide=False)
    readout = SceneReadout(scene)
    options = EstimatorOptions(contact_model="midpoint", free_closing_torque=0.0)
    estimator = GripperForceEstimator(params, options)
    scene.command_motor(position=math.radians(153.8), velocity=0.5)
    scene.step_for(4.0)
    scene.command_motor(position=math.radians(96.0), velocity=0.3)
    residuals = []
    while scene.time < 5.3:
        scene.step(20)
        joints = readout.joints()
        sample = JointSample.from_joints(dict(zip(readout.names, joints.position, strict=True)),
                                         dict(zip(readout.names, joints.effort, strict=True)))
        estimate = estimator.estimate(sample)
        if estimate.motor_observable and 1e-3 < sample.slider_travel < 0.020:
            # tau1 = residual / (2 dtheta9/dtheta1): undo the division to get the torque.
            chain = estimator._chain.evaluate(sample, sample.slider_travel,
                                              (sample.left_alpha, sample.right_alpha))
            residuals.append(estimate.motor_input_torque * 2.0 * chain.dtheta9_dtheta1)
    assert len(residuals) > 30
    assert np.median(residuals) == pytest.approx(EstimatorOptions.free_closing_torque, abs=0.01)
    assert np.ptp(residuals) < 0.15  # nearly constant over the stroke


def test_the_motor_observes_the_input_while_an_object_holds_the_slider():
    """The prism stops the slider at about 13 mm, short of its stop: through the lift and
    the hold (theta0 up by 17 deg) the motor's tau1 is the simulator's generalised force of
    the contact wrenches on alpha1 (friction included): median 0.4 %, 95th percentile 1 %."""
    params = load_parameters()
    scene = UMLMScene.from_parameters(params, object_name="prism")
    readout = SceneReadout(scene)
    estimator = GripperForceEstimator(params, EstimatorOptions(contact_model="midpoint"))
    bodies = [scene.model.body(name).id for name in PHALANX_BODIES.values()]
    compared = []

    def on_sample(scene, phase):
        joints = readout.joints()
        sample = JointSample.from_joints(dict(zip(readout.names, joints.position, strict=True)),
                                         dict(zip(readout.names, joints.effort, strict=True)))
        estimate = estimator.estimate(sample)
        if phase not in (Phase.LIFT, Phase.HOLD) or not estimate.motor_observable:
            return
        axis = estimator.finger_frames(sample.theta0, sample.vehicle_x)[0][3]
        wrenches = readout.phalanx_wrenches()
        moment = 0.0
        for row in range(3):  # the left finger's phalanges, about its MCP joint
            rotation = scene.data.xmat[bodies[row]].reshape(3, 3)
            force, torque = rotation @ wrenches.force[row], rotation @ wrenches.torque[row]
            lever = scene.data.xpos[bodies[row]] - scene.data.xpos[bodies[0]]
            moment += float((torque + np.cross(lever, force)) @ axis)
        compared.append((estimate.motor_input_torque, -moment, phase))

    run_loading_cycle(scene, CycleCommands(sample_period=0.02), on_sample)
    assert {phase for _, _, phase in compared} == {Phase.LIFT, Phase.HOLD}
    motor, simulated, _ = (np.array(column) for column in zip(*compared, strict=True))
    assert len(motor) > 100 and np.all(simulated > 1.0)
    steady = np.abs(motor - simulated) / simulated
    assert np.median(steady) < 0.01
    assert np.percentile(steady, 95) < 0.02


# ---------------------------------------------------------------------- a missed lock
LOST_LOCK = 12  # samples into the stop lost (2.8 mm of travel): a stall like the loaded run's


@pytest.mark.parametrize(("label", "keep", "options"), [
    ("sphere, lock lost in a queue overflow, stale input held (before)",
     lambda run: overflowed(run, LOST_LOCK), {"lock_travel_tolerance": math.inf}),
    # Started on the stop: the estimator before began from tau1 = 0, as after an open sample.
    ("sphere, started on the stop, input from 0 (before)",
     lambda run: [0, *range(lock_index(run) + 5, len(run.samples))],
     {"lock_travel_tolerance": math.inf}),
    ("sphere, 3 samples into the stop lost (0.9 mm), held",
     lambda run: overflowed(run, 3), {}),
])
def test_the_quoted_figures_of_a_missed_lock(sphere, label, keep, options):
    """Holding what was observed last, wherever, is what a missed lock cost before
    (docs/model.md, "A missed lock"); a lock seen up to 1 mm short of the stop is held."""
    run = received(sphere, keep(sphere), **options)
    assert_quoted(median_errors(run, locked(run)), label)
    assert all(estimate.known for estimate in run.estimates)


def test_a_missed_lock_gives_no_estimate_instead_of_a_wrong_one(sphere):
    """The regression of the loaded run (HOLD 4.6 N estimated against 22.2 N simulated): the
    samples into the stop lost, or the estimator started on it, and three contacts on each
    finger. Before, the stale input was held and the HOLD forces were off by 40-118 %
    (test_the_quoted_figures_of_a_missed_lock); now every finger on the stop is unknown, with
    the interval of tau1 its springs allow, which holds the value observed at the lock."""
    held_at_lock = sphere.estimates[lock_index(sphere)].left.input_torque
    for keep in (overflowed(sphere, LOST_LOCK),
                 range(lock_index(sphere) + 5, len(sphere.samples))):
        run = received(sphere, keep)
        on_stop = [estimate for estimate in run.estimates
                   if estimate.slider_state == RIGHT_STOP]
        assert len(on_stop) > 400
        for estimate in on_stop:
            assert not estimate.known
            for finger in estimate.fingers:
                assert finger.input_torque_source == "unknown"
                assert np.isnan(finger.forces).all() and not finger.touching.any()
                low, high = finger.input_torque_bounds
                assert low < held_at_lock < high
        before = [estimate for estimate in run.estimates if estimate.slider_state != RIGHT_STOP]
        assert all(estimate.known for estimate in before)


def test_the_quoted_cost_of_holding_whatever_was_observed_last(sphere):
    """docs/model.md's errors of the estimator before (any last observation held) through lift
    and hold, by the samples into the stop lost in a stall."""
    quotes = re.findall(r"(\d) lost\s+([\d.]+)\s+/\s+([\d.]+)\s+/\s+([\d.]+) %", DOCS)
    assert [int(lost) for lost, *_ in quotes] == [1, 2, 3, 4, 6, 8]
    for lost, *figures in quotes:
        run = received(sphere, overflowed(sphere, int(lost)), lock_travel_tolerance=math.inf)
        achieved = [100.0 * median for median, _ in median_errors(run, locked(run))]
        assert np.allclose(achieved, [float(value) for value in figures], rtol=0.0,
                           atol=QUOTE_TOLERANCE + 1e-9), (lost, achieved, figures)
