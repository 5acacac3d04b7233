"""The generated MJCF: compiles for every object, closes every loop, carries the parameters.

Menagerie-style model test: compile, step 1 s under deterministic control noise, no MuJoCo
warnings, no NaN, loop closure under a stated bound.
"""

import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from umlm_ros.model import load_parameters
from umlm_ros.model.kinematics import UMLMKinematics
from umlm_ros.model.objects import pentagonal_prism_vertices
from umlm_ros.sim.mjcf import build_mjcf, build_model, build_spec
from umlm_ros.sim.objects import OBJECT_NAMES
from umlm_ros.sim.robot import spring_reference
from umlm_ros.sim.scene import JOINT_STATE_NAMES, UMLMScene
from umlm_ros.sim.scene_options import SceneOptions

NOISE_LOOP_BOUND = 0.5e-3  # m, over 1 s of motor noise about the home pose


@pytest.fixture(scope='module')
def params():
    return load_parameters()


@pytest.fixture(scope='module')
def scene():
    return UMLMScene.from_parameters()


def passive_force(model, data, joint, qpos):
    data.qpos[model.joint(joint).qposadr[0]] = qpos
    mujoco.mj_forward(model, data)
    return float(data.qfrc_spring[model.joint(joint).dofadr[0]])


@pytest.mark.parametrize('object_name', OBJECT_NAMES)
def test_scene_steps_one_second_under_motor_noise_without_warnings(object_name):
    scene = UMLMScene.from_parameters(object_name=object_name)
    rng = np.random.default_rng(42)
    home = scene.motor_target
    worst = 0.0
    for _ in range(round(1.0 / scene.timestep / 10)):
        scene.command_motor(position=home + 0.02 * rng.standard_normal(),
                            velocity=scene.peak_speed)
        scene.command_vehicle(0.05 * rng.standard_normal())
        scene.step(10)
        worst = max(worst, scene.loop_closure_errors().max)
    assert scene.time == pytest.approx(1.0)
    assert all(count == 0 for count in scene.warnings().values()), scene.warnings()
    assert np.all(np.isfinite(scene.data.qpos)) and np.all(np.isfinite(scene.data.qacc))
    assert worst <= NOISE_LOOP_BOUND, f'loop closure error {worst * 1e3:.4f} mm'
    # The object rests where it was put (it does not fall through or jump).
    assert abs(float(scene.data.body('object').cvel[5])) < 0.05


def test_every_loop_is_closed_at_the_initial_configuration(scene):
    scene.reset()
    errors = scene.loop_closure_errors()
    assert len(errors.names) == 10
    assert errors.max < 1e-9, dict(zip(errors.names, errors.distances, strict=True))


def test_joints_read_the_paper_angles_at_reset(scene, params):
    kin = UMLMKinematics(params)
    scene.reset()
    q = scene.joint_positions()
    pose = kin.arm.solve_lifting(math.radians(60.0))
    assert q['theta1'] == pytest.approx(math.radians(60.0), abs=1e-12)
    assert q['theta0'] == pytest.approx(float(pose.theta0), abs=1e-12)
    assert q['theta2'] == pytest.approx(float(pose.theta2), abs=1e-12)
    assert q['theta4'] == pytest.approx(params.arm.theta4_left_stop, abs=1e-12)
    assert q['slider'] == 0.0
    state = kin.gripper_input.solve(0.0)
    alpha1 = float(kin.finger.free_alpha1(state.theta9))
    for side in ('left', 'right'):
        assert q[f'{side}_alpha1'] == pytest.approx(alpha1, abs=1e-12)
        assert q[f'{side}_alpha2'] == 0.0 and q[f'{side}_alpha3'] == 0.0
    assert scene.joint_position('pusher_joint') == pytest.approx(float(state.h), abs=1e-12)


def test_every_published_joint_exists_and_follows_the_naming_convention(scene):
    model = scene.model
    for name, joint in JOINT_STATE_NAMES.items():
        assert joint == f'{name}_joint'
        model.joint(joint)  # raises KeyError if missing
    for index in range(model.njnt):
        name = model.joint(index).name
        assert name.endswith('_joint'), name


def test_angles_are_radians_and_the_arm_turns_about_world_y(scene):
    spec = build_spec()
    assert not spec.compiler.degree and spec.compiler.autolimits
    assert ET.fromstring(build_mjcf()).find('compiler').get('angle') == 'radian'
    model = scene.model
    # Counter-clockwise in the (x, up) view is a rotation about world -y.
    for joint in ('theta1_joint', 'theta0_joint', 'theta2_joint'):
        assert model.joint(joint).axis == pytest.approx([0.0, -1.0, 0.0])
    assert model.joint('theta4_joint').axis == pytest.approx([0.0, 1.0, 0.0])


def test_slider_has_hard_stops_at_the_stroke_and_a_preloaded_spring(params):
    kin = UMLMKinematics(params)
    scene = UMLMScene.from_parameters(params, slider_preload=123.0)
    model, data = scene.model, mujoco.MjData(scene.model)
    joint = model.joint('slider_joint')
    assert joint.range == pytest.approx([0.0, kin.arm.slider_stroke])
    assert model.jnt_limited[joint.id]
    assert joint.stiffness == pytest.approx(params.dynamics.slider_spring_stiffness)
    assert passive_force(model, data, 'slider_joint', 0.0) == pytest.approx(-123.0)
    stroke = kin.arm.slider_stroke
    assert passive_force(model, data, 'slider_joint', stroke) == pytest.approx(
        -123.0 - params.dynamics.slider_spring_stiffness * stroke)


def test_vehicle_reads_its_absolute_position_and_stops_at_its_travel(params):
    scene = UMLMScene.from_parameters(params, vehicle_x=0.4)
    model = scene.model
    joint = model.joint('vehicle_x_joint')
    assert model.jnt_limited[joint.id]
    assert joint.range == pytest.approx([params.vehicle.travel_min, params.vehicle.travel_max])
    assert scene.joint_positions()['vehicle_x'] == pytest.approx(0.4)
    assert scene.data.body('vehicle').xpos[0] == pytest.approx(0.4)
    with pytest.raises(ValueError, match=r'vehicle_x = 2\.6 m is outside the vehicle\'s travel'):
        build_spec(params, vehicle_x=2.6)


@pytest.mark.parametrize('group', ['A', 'B'])
def test_finger_springs_hold_their_preload_against_the_stops(group):
    params = load_parameters(gripper_group=group)
    g = params.group
    scene = UMLMScene.from_parameters(params)
    model, data = scene.model, mujoco.MjData(scene.model)
    for side in ('left', 'right'):
        for joint, k, preload in ((f'{side}_alpha2_joint', g.k1, g.tau_s1),
                                  (f'{side}_alpha3_joint', g.k2, g.tau_s2)):
            assert model.joint(joint).range == pytest.approx([0.0, params.finger.alpha_max])
            assert model.joint(joint).stiffness == pytest.approx(k)
            assert passive_force(model, data, joint, 0.0) == pytest.approx(-preload)
            assert passive_force(model, data, joint, 0.5) == pytest.approx(-preload - 0.5 * k)


def test_spring_reference_gives_the_preload():
    assert spring_reference(2.0, 0.5) == pytest.approx(-0.25)
    assert -2.0 * (0.0 - spring_reference(2.0, 0.5)) == pytest.approx(-0.5)
    with pytest.raises(ValueError, match='stiffness'):
        spring_reference(0.0, 1.0)


def test_motor_is_a_torque_limited_servo_whose_torque_is_readable(scene):
    model = scene.model
    actuator = model.actuator('theta1_motor')
    peak = SceneOptions().motor_torque_limit
    assert peak == scene.peak_torque == 60.0
    assert actuator.forcerange == pytest.approx([-peak, peak])
    assert model.jnt_dofadr[actuator.trnid[0]] == model.joint('theta1_joint').dofadr[0]
    scene.reset()
    scene.command_motor(position=scene.motor_target + 0.5)  # far: saturates
    scene.step(20)
    assert scene.motor_torque() == pytest.approx(float(scene.data.actuator_force[actuator.id]))
    assert abs(scene.motor_torque()) <= peak + 1e-9
    scene.command_motor(effort=5.0)
    scene.step(5)
    assert abs(scene.motor_torque()) == pytest.approx(5.0)
    scene.command_motor(effort=1e3)  # clamped to the peak
    assert model.actuator_forcerange[actuator.id] == pytest.approx([-peak, peak])
    with pytest.raises(ValueError, match='position'):
        scene.command_motor(position=float('nan'))
    scene.reset()


def test_total_mass_is_the_system_mass_plus_the_object(params):
    for name, mass in (('sphere', params.objects.sphere_mass),
                       ('cylinder', params.objects.cylinder_mass)):
        model = build_model(params, object_name=name)
        assert float(model.body('object').mass[0]) == pytest.approx(mass)
        assert float(np.sum(model.body_mass)) == pytest.approx(
            params.dynamics.system_mass + mass)


def test_objects_have_table_1_sizes(params):
    o = params.objects
    vertices = pentagonal_prism_vertices(o.prism_side, o.prism_length)
    # Centred on the pentagon's centre: one face down at the inradius, a vertex up.
    inradius = o.prism_side / (2.0 * math.tan(math.pi / 5.0))
    circumradius = o.prism_side / (2.0 * math.sin(math.pi / 5.0))
    assert np.sum(np.isclose(vertices[:, 2], -inradius)) == 4
    assert vertices[:, 2].max() == pytest.approx(circumradius)
    # One end's five vertices, in order around the pentagon, are 64 mm apart.
    end = vertices[vertices[:, 0] < 0.0]
    hull = end[:, 1:] - end[:, 1:].mean(axis=0)
    order = np.argsort(np.arctan2(hull[:, 1], hull[:, 0]))
    ring = hull[order]
    edges = np.linalg.norm(ring - np.roll(ring, 1, axis=0), axis=1)
    assert edges == pytest.approx(np.full(5, o.prism_side))
    prism = build_model(params, object_name='prism')
    assert float(prism.body('object').mass[0]) == pytest.approx(o.prism_mass)
    cylinder = build_model(params, object_name='cylinder')
    assert cylinder.geom('object_geom').size[:2] == pytest.approx(
        [0.5 * o.cylinder_diameter, 0.5 * o.cylinder_length])
    sphere = build_model(params, object_name='sphere')
    assert sphere.geom('object_geom').size[0] == pytest.approx(0.5 * o.sphere_diameter)


def test_irregular_object_is_seeded(params):
    same = [build_mjcf(params, object_name='irregular', irregular_seed=3) for _ in range(2)]
    other = build_mjcf(params, object_name='irregular', irregular_seed=4)
    assert same[0] == same[1]
    assert same[0] != other


def test_only_phalanges_and_the_environment_collide(scene):
    model = scene.model

    def collide(a, b):
        ga, gb = model.geom(a), model.geom(b)
        return bool((ga.contype & gb.conaffinity) or (gb.contype & ga.conaffinity))

    assert collide('left_proximal_geom', 'object_geom')
    assert collide('right_distal_geom', 'object_geom')
    assert collide('left_distal_geom', 'right_distal_geom')
    assert collide('object_geom', 'ground')
    assert not collide('l2', 'l3')
    assert not collide('l8', 'object_geom')
    assert not collide('left_l15_geom', 'left_proximal_geom')
    friction = load_parameters().dynamics.static_friction
    assert model.geom('object_geom').friction[0] == pytest.approx(friction)
    assert model.geom('left_middle_geom').friction[0] == pytest.approx(friction)


def test_builder_rejects_bad_options():
    with pytest.raises(ValueError, match='object_name'):
        build_spec(object_name='banana')
    with pytest.raises(ValueError, match='unknown scene option'):
        build_spec(slider_spring=3.0)
    with pytest.raises(ValueError, match='motor_torque_limit'):
        SceneOptions(motor_torque_limit=-1.0)
    with pytest.raises(ValueError, match='constraint_timeconst'):
        SceneOptions(timestep=0.001, constraint_timeconst=0.001)


def test_xml_explains_its_modelling_choices():
    text = build_mjcf()
    for phrase in ('springref = -tau_s1 / k1', 'one coefficient per contact', 'connect',
                   'pin in the slot', 'about -y', 'preload'):
        assert phrase in text, phrase


def test_mjcf_text_compiles_to_the_model_within_the_writers_six_digits():
    """build_mjcf is MjSpec.to_xml (6 significant digits): for the viewer, not for simulation."""
    exact = build_model()
    written = mujoco.MjModel.from_xml_string(build_mjcf())
    for kind, count in (('body', exact.nbody), ('joint', exact.njnt), ('geom', exact.ngeom),
                        ('site', exact.nsite), ('equality', exact.neq)):
        assert [getattr(exact, kind)(i).name for i in range(count)] == [
            getattr(written, kind)(i).name for i in range(count)]
    for array in ('body_pos', 'body_mass', 'jnt_range', 'qpos0', 'geom_size', 'site_pos'):
        assert getattr(written, array) == pytest.approx(getattr(exact, array), rel=1e-5,
                                                        abs=1e-6), array


def test_an_including_scene_keeps_its_own_root_defaults(tmp_path):
    """The robot's defaults are in class 'umlm', not in the root class an includer shares.

    With them in the root class, the included file overrode the host's: the host's hinge got
    the robot's 0.01 N*m*s/rad and its geom stopped colliding (contype 0).
    """
    (tmp_path / 'umlm.xml').write_text(build_mjcf())
    (tmp_path / 'host.xml').write_text(
        '<mujoco><default><joint damping="5"/><geom contype="1"/></default><worldbody>'
        '<body name="door" pos="5 0 1"><joint name="door_hinge" axis="0 0 1"/>'
        '<geom name="door_panel" type="box" size="0.5 0.02 1"/></body></worldbody>'
        '<include file="umlm.xml"/></mujoco>')
    model = mujoco.MjModel.from_xml_path(str(tmp_path / 'host.xml'))
    assert model.joint('door_hinge').damping[0] == 5.0
    assert model.geom('door_panel').contype == 1
    options = SceneOptions()
    assert model.joint('theta1_joint').damping[0] == pytest.approx(options.joint_damping)
    assert model.joint('left_alpha2_joint').damping[0] == pytest.approx(
        options.finger_joint_damping)
    assert model.geom('l2').contype == 0


def test_the_robot_attaches_to_another_spec_once_its_keyframe_is_removed():
    """docs/simulation.md's recipe for MjSpec.attach.

    MuJoCo checks the attached spec's keyframe against the host's actuators before it adds the
    robot's (google-deepmind/mujoco#2102: keyframes on attach are an open question), so the
    spec with its 'home' key does not attach; without it the robot attaches, and a host that
    takes the robot's solver options and its home act (the servo's set-point) holds the home pose.
    """
    host = mujoco.MjSpec.from_string(
        '<mujoco><worldbody><body name="door" pos="5 0 1"><joint name="door_hinge"/>'
        '<geom type="box" size="0.5 0.02 1"/></body></worldbody>'
        '<actuator><motor name="door_motor" joint="door_hinge"/></actuator></mujoco>')
    bare = mujoco.MjSpec()
    with pytest.raises(ValueError, match="Keyframe home has invalid act size"):
        bare.attach(build_spec(), prefix='umlm_', frame=bare.worldbody.add_frame())
    robot = build_spec()
    home = robot.key('home')
    home_ctrl, home_act = np.array(home.ctrl), np.array(home.act)
    robot.delete(home)
    for name in ('timestep', 'impratio', 'integrator', 'cone'):
        setattr(host.option, name, getattr(robot.option, name))
    host.attach(robot, prefix='umlm_', frame=host.worldbody.add_frame())
    model = host.compile()
    data = mujoco.MjData(model)
    assert [model.actuator(i).name for i in range(model.nu)] == [
        'door_motor', 'umlm_theta1_motor', 'umlm_vehicle_x_drive']
    data.ctrl[1:] = home_ctrl
    data.act[:] = home_act  # the door's motor has no activation: the servo's is the only one
    mujoco.mj_forward(model, data)
    theta1 = float(data.joint('umlm_theta1_joint').qpos[0])
    assert theta1 == pytest.approx(SceneOptions().theta1_home, abs=1e-9)
    for _ in range(round(1.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    assert float(data.joint('umlm_theta1_joint').qpos[0]) == pytest.approx(theta1, abs=0.005)
