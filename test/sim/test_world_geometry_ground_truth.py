"""The model's world geometry against the simulator's bodies, through grasps (no ROS).

``umlm_ros.model.world_geometry`` draws the UMLM from the measured joint positions alone (what
``joint_states`` carries); the markers node draws exactly that. Here every named point is held
against the MuJoCo bodies, sites and geom ends on the same joint
(:func:`umlm_ros.sim.readout.linkage_points`), at the home pose, the pre-grasp pose, through
the closing, with the slider locked and lifting; and the phalanx frames against the bodies'
orientations, and the contact wrench's line of action against the contact points.
"""

import math

import mujoco
import numpy as np
import pytest

from umlm_ros.model import UMLMKinematics, load_parameters
from umlm_ros.model.world_geometry import (
    PHALANX_FRAMES,
    JointPositions,
    WorldGeometry,
    line_of_action_point,
)
from umlm_ros.sim.readout import PHALANX_BODIES, SceneReadout, linkage_points
from umlm_ros.sim.scene import UMLMScene

TOLERANCE = 1e-3  # m: the bound on a marker point's distance from its body
PARAMS = load_parameters()


def current(scene):
    """A copy of the scene's data with the kinematics of its current qpos."""
    data = mujoco.MjData(scene.model)
    data.qpos[:] = scene.data.qpos
    mujoco.mj_kinematics(scene.model, data)
    return data


def worst_distance(geometry, scene):
    """Largest distance (m) of a model point from the simulator's points on its joint."""
    joints = JointPositions.from_mapping(scene.joint_positions())
    ours = geometry.points(joints)
    truth = linkage_points(scene.model, current(scene))
    worst, where = 0.0, None
    for name, references in truth.items():
        for reference in references:
            gap = float(np.linalg.norm(ours[name] - reference))
            if gap > worst:
                worst, where = gap, name
    return worst, where, joints


def cycle_distances(scene, pregrasp_deg, lift_deg, geometry):
    """Worst distances at home, pre-grasp and every 0.25 s of a close-and-lift."""
    out = [(0.0,) + worst_distance(geometry, scene)[:2]]
    scene.command_motor(position=math.radians(pregrasp_deg), velocity=0.5)
    scene.step_for(abs(math.radians(pregrasp_deg - 60.0)) / 0.5 + 1.0)
    out.append((1.0,) + worst_distance(geometry, scene)[:2])
    scene.command_motor(position=math.radians(lift_deg), velocity=0.3)
    travels = []
    for step in range(24):
        scene.step_for(0.25)
        worst, where, joints = worst_distance(geometry, scene)
        out.append((2.0 + step, worst, where))
        travels.append(joints.slider_travel)
    return out, travels


@pytest.fixture(scope="module")
def geometry():
    return WorldGeometry(UMLMKinematics(PARAMS), math.radians(60.0))


@pytest.mark.slow
@pytest.mark.parametrize("object_name, pregrasp_deg, lift_deg",
                         [("sphere", 153.8, 96.0), ("cylinder", 110.0, 65.0)])
def test_every_point_lies_on_its_body_through_a_grasp(geometry, object_name, pregrasp_deg,
                                                      lift_deg):
    scene = UMLMScene.from_parameters(PARAMS, object_name=object_name)
    distances, travels = cycle_distances(scene, pregrasp_deg, lift_deg, geometry)
    assert max(travels) > 0.02  # the fingers closed on the object
    worst = max(distances, key=lambda item: item[1])
    assert worst[1] < TOLERANCE, worst


@pytest.mark.slow
def test_every_point_lies_on_its_body_with_the_fingers_closed_on_nothing(geometry):
    """No object under the gripper: the slider runs to its right stop, the fingers close
    until they meet each other."""
    scene = UMLMScene.from_parameters(PARAMS, object_name="sphere",
                                      object_pos=(1.5, 1.5, 0.05), support_height=0.0)
    distances, travels = cycle_distances(scene, 153.8, 96.0, geometry)
    stroke = UMLMKinematics(PARAMS).arm.slider_stroke
    assert max(travels) == pytest.approx(stroke, abs=5e-4)
    joints = JointPositions.from_mapping(scene.joint_positions())
    assert joints.left_alpha[0] > math.radians(90.0)  # closed far past the open 55 deg
    worst = max(distances, key=lambda item: item[1])
    assert worst[1] < TOLERANCE, worst


@pytest.mark.slow
def test_phalanx_frames_and_wrench_lines_match_the_simulator(geometry):
    scene = UMLMScene.from_parameters(PARAMS, object_name="sphere")
    readout = SceneReadout(scene)
    scene.command_motor(position=math.radians(153.8), velocity=0.5)
    scene.step_for(4.0)
    scene.command_motor(position=math.radians(96.0), velocity=0.3)
    checked = 0
    for _ in range(12):
        scene.step_for(0.25)
        joints = JointPositions.from_mapping(scene.joint_positions())
        poses = geometry.phalanx_poses(joints)
        data = current(scene)
        for index, body in enumerate(PHALANX_FRAMES):
            body_id = scene.model.body(body).id
            np.testing.assert_allclose(poses.rotations[index],
                                       data.xmat[body_id].reshape(3, 3), atol=1e-9)
            np.testing.assert_allclose(poses.origins[index], data.xpos[body_id], atol=1e-9)
        # The contact wrench (after the step, with its contacts): the line of action through
        # the phalanx's single contact point. Not exactly: the torsional friction's moment
        # about the contact normal, which leans off the force by the friction angle, shifts
        # the line (0.3 mm was seen).
        wrenches = readout.phalanx_wrenches()
        model, raw = scene.model, scene.data
        rows = list(PHALANX_BODIES.values())
        for index, body in enumerate(rows):
            if wrenches.contacts[index] != 1:
                continue
            body_id = model.body(body).id
            contact = next(c for c in raw.contact[:raw.ncon]
                           if body_id in model.geom_bodyid[[c.geom1, c.geom2]])
            rotation = raw.xmat[body_id].reshape(3, 3)
            force = rotation @ wrenches.force[index]
            point = raw.xpos[body_id] + rotation @ line_of_action_point(
                wrenches.force[index], wrenches.torque[index])
            offset = contact.pos - point
            off_line = offset - (offset @ force) / (force @ force) * force
            assert np.linalg.norm(off_line) < TOLERANCE, (body, np.linalg.norm(off_line))
            checked += 1
    assert checked >= 6
