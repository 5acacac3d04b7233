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
