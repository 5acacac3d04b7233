"""Scene read-out: contact-frame conventions of mj_contactForce, joint arrays, phalanx wrenches."""

import math

import mujoco
import numpy as np
import pytest

from umlm_ros.sim.readout import (
    PHALANX_BODIES,
    SceneReadout,
    body_contact_wrenches,
)
from umlm_ros.sim.scene import JOINT_STATE_NAMES, UMLMScene

G = 9.81
BLOCKS = """
<mujoco>
  <option gravity="0 0 -9.81" timestep="0.001"/>
  <worldbody>
    <geom name="ground" type="plane" size="2 2 0.1"/>
    <body name="bottom" pos="0 0 0.05" quat="{quat}">
      <freejoint/>
      <geom type="box" size="0.05 0.05 0.05" mass="2" pos="{offset}"/>
    </body>
    <body name="top" pos="{top_x} 0 0.151">
      <freejoint/>
      <geom type="box" size="0.03 0.03 0.03" mass="0.5"/>
    </body>
  </worldbody>
</mujoco>
"""


def settled(quat='1 0 0 0', offset='0 0 0', top_x=0.0):
    model = mujoco.MjModel.from_xml_string(BLOCKS.format(quat=quat, offset=offset, top_x=top_x))
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=1500)
    return model, data


def bodies(model, *names):
    return np.array([model.body(name).id for name in names])


def world(data, body_id, vector):
    return data.xmat[body_id].reshape(3, 3) @ vector


def test_a_resting_block_feels_its_weight_upwards_and_the_block_above_downwards():
    model, data = settled()
    ids = bodies(model, 'bottom', 'top')
    wrenches = body_contact_wrenches(model, data, ids)
    bottom = world(data, ids[0], wrenches.force[0])
    top = world(data, ids[1], wrenches.force[1])
    # Top: the bottom block carries it. Bottom: the ground pushes up (2.5 kg), the top down.
    assert top == pytest.approx([0.0, 0.0, 0.5 * G], abs=1e-3)
    assert bottom == pytest.approx([0.0, 0.0, 2.0 * G], abs=1e-3)
    assert wrenches.contacts[0] >= 5 and wrenches.contacts[1] >= 1


def test_the_force_is_expressed_in_the_body_frame():
    # The bottom block turned by 90 deg about world x: its z axis points along world -y.
    c = s = math.sqrt(0.5)
    model, data = settled(quat=f'{c} {s} 0 0')
    wrenches = body_contact_wrenches(model, data, bodies(model, 'bottom'))
    # World up (0, 0, 1) is (0, 1, 0) in the turned frame.
    assert wrenches.force[0] == pytest.approx([0.0, 2.0 * G, 0.0], abs=1e-3)


def test_the_torque_is_about_the_body_origin():
    # The box sits 0.1 m ahead of its body's origin: the ground's push, 2.5 kg * g up at
    # x = +0.1 m, turns the origin by r x F = (0.1, 0, .) x (0, 0, F) = (0, -0.1 F, 0).
    model, data = settled(offset='0.1 0 0', top_x=0.1)
    ids = bodies(model, 'bottom')
    wrenches = body_contact_wrenches(model, data, ids)
    torque = world(data, ids[0], wrenches.torque[0])
    assert torque[1] == pytest.approx(-0.1 * 2.0 * G, rel=0.02)
    assert abs(torque[0]) < 1e-2


@pytest.fixture(scope='module')
def scene():
    return UMLMScene.from_parameters()


def test_joint_arrays_follow_the_published_names(scene):
    readout = SceneReadout(scene)
    joints = readout.joints()
    assert readout.names == tuple(JOINT_STATE_NAMES)
    by_name = dict(zip(readout.names, joints.position, strict=True))
    assert by_name == pytest.approx(scene.joint_positions())
    effort = dict(zip(readout.names, joints.effort, strict=True))
    assert effort['theta1'] == scene.motor_torque()
    # The slider spring pushes the slider to its left stop with its preload.
    assert effort['slider'] < -100.0
    assert effort['theta0'] == 0.0 and effort['left_alpha1'] == 0.0


def test_phalanx_wrenches_are_zero_without_contact(scene):
    wrenches = SceneReadout(scene).phalanx_wrenches()
    assert list(PHALANX_BODIES) == [f'{s}_{i}' for s in ('left', 'right') for i in (1, 2, 3)]
    assert not wrenches.force.any() and not wrenches.torque.any()
    assert not wrenches.contacts.any()


def test_an_object_pressed_on_the_fingers_pushes_them_away_and_feels_the_opposite():
    scene = UMLMScene.from_parameters()
    model, data = scene.model, scene.data
    readout = SceneReadout(scene)
    # Teleport the object 2 mm into the left distal phalanx, moving into the finger.
    geom = model.geom('left_distal_geom')
    thickness_axis = data.geom_xmat[geom.id].reshape(3, 3)[:, 1]
    radius = float(model.geom('object_geom').size[0])
    centre = data.geom_xpos[geom.id] + (radius + geom.size[1] - 0.002) * thickness_axis
    joint = model.joint('object_joint')
    data.qpos[joint.qposadr[0]:joint.qposadr[0] + 3] = centre
    data.qvel[joint.dofadr[0]:joint.dofadr[0] + 3] = -0.3 * thickness_axis
    mujoco.mj_forward(model, data)

    wrenches = readout.phalanx_wrenches()
    phalanx_ids = bodies(model, *PHALANX_BODIES.values())
    on_phalanges = np.array([world(data, b, f) for b, f in zip(phalanx_ids, wrenches.force,
                                                               strict=True)])
    magnitudes = np.linalg.norm(on_phalanges, axis=1)
    assert magnitudes.max() > 0.5  # N
    assert np.all(wrenches.contacts[magnitudes > 0.0] >= 1)
    for row in np.flatnonzero(magnitudes > 0.05):
        # Away from the object: along the line from the object's centre to the phalanx.
        away = data.geom_xpos[model.geom(f'{list(PHALANX_BODIES.values())[row]}_geom').id] - centre
        assert on_phalanges[row] @ away > 0.0, list(PHALANX_BODIES)[row]
    # Newton's third law: the object (clear of the ground) feels minus the sum.
    on_object = body_contact_wrenches(model, data, bodies(model, 'object'))
    assert world(data, readout.object_body, on_object.force[0]) == pytest.approx(
        -on_phalanges.sum(axis=0), abs=1e-6)
