"""The objects of Table 1: frames at their centres, clear of the open fingers, plannable."""

import math

import mujoco
import numpy as np
import pytest

from umlm_ros.model import UMLMKinematics, load_parameters
from umlm_ros.model.grasp import phalanx_clearance
from umlm_ros.model.grasp_poses import GRASP_POSES, PAPER_PREGRASP
from umlm_ros.model.objects import irregular_vertices, solid_centroid
from umlm_ros.model.planner import VehicleArmPlanner
from umlm_ros.sim.assembly import assemble
from umlm_ros.sim.mjcf import build_model
from umlm_ros.sim.objects import OBJECT_NAMES, object_shape
from umlm_ros.sim.placement import default_grasp_depth, grasp_centre, grasp_pose, grasped_object
from umlm_ros.sim.readout import SceneReadout
from umlm_ros.sim.scene import UMLMScene
from umlm_ros.sim.scene_options import SceneOptions, scene_options

SEEDS = range(8)


@pytest.fixture(scope='module')
def params():
    return load_parameters()


@pytest.fixture(scope='module')
def kin(params):
    return UMLMKinematics(params)


def test_solid_centroid_is_mujocos_centre_of_mass():
    """MuJoCo computes a mesh's centre of mass from its volume: the same point."""
    points = irregular_vertices(3, 0.09)
    vertices = ' '.join(f'{v:.9g}' for v in points.ravel())
    model = mujoco.MjModel.from_xml_string(
        f'<mujoco><asset><mesh name="m" vertex="{vertices}"/></asset><worldbody>'
        '<body name="b"><freejoint/><geom type="mesh" mesh="m" density="1000"/></body>'
        '</worldbody></mujoco>'
    )
    assert model.body('b').ipos == pytest.approx(solid_centroid(points), abs=1e-9)


@pytest.mark.parametrize('seed', SEEDS)
def test_irregular_body_rests_on_its_post(seed):
    scene = UMLMScene.from_parameters(object_name='irregular', irregular_seed=seed)
    start = scene.data.body('object').xpos.copy()
    scene.step_for(1.0)
    assert np.linalg.norm(scene.data.body('object').xpos - start) < 1e-3


def test_grasp_poses_cover_every_object():
    assert set(GRASP_POSES) == set(OBJECT_NAMES)
    assert GRASP_POSES['sphere'] == PAPER_PREGRASP
    assert math.degrees(PAPER_PREGRASP.theta1_pregrasp) == pytest.approx(153.8)
    assert math.degrees(GRASP_POSES['cylinder'].theta1_pregrasp) == pytest.approx(110.0)
    for pose in GRASP_POSES.values():
        assert pose.theta1_lift < pose.theta1_pregrasp


@pytest.mark.parametrize('object_name', OBJECT_NAMES)
def test_each_object_starts_with_its_centre_at_the_grasp_centre_of_its_pose(params,
                                                                           object_name):
    options = scene_options(object_name=object_name)
    model = build_model(params, options)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    centre = grasp_centre(params, options)
    assert data.body('object').xpos == pytest.approx([centre[0], 0.0, centre[2]], abs=1e-9)
    assert grasp_pose(options) == GRASP_POSES[object_name]


def test_a_given_pregrasp_angle_moves_the_default_placement(params):
    paper = grasp_centre(params, scene_options(object_name='cylinder',
                                               theta1_pregrasp=math.radians(153.8)))
    own = grasp_centre(params, scene_options(object_name='cylinder'))
    assert np.linalg.norm(paper - own) > 0.05
    assert grasp_pose(scene_options(theta1_pregrasp=math.radians(140.0))).theta1_pregrasp == (
        pytest.approx(math.radians(140.0)))


def _mujoco_clearance(object_name, **options):
    """MuJoCo's smallest distance between the object and the open phalanges at the pre-grasp."""
    pose = GRASP_POSES[object_name]
    scene = UMLMScene.from_parameters(object_name=object_name,
                                      theta1_home=pose.theta1_pregrasp, **options)
    model, data = scene.model, scene.data
    target = model.geom('object_geom').id
    return min(
        mujoco.mj_geomDistance(model, data, target, model.geom(f'{side}_{part}_geom').id,
                               0.1, None)
        for side in ('left', 'right') for part in ('proximal', 'middle', 'distal')
    )


@pytest.mark.parametrize('object_name', OBJECT_NAMES)
def test_the_open_fingers_clear_each_object_at_its_pregrasp_pose(object_name):
    """The model's depth leaves finger_clearance (1 mm) by MuJoCo's mj_geomDistance."""
    assert _mujoco_clearance(object_name) == pytest.approx(SceneOptions().finger_clearance,
                                                           abs=2e-5)


@pytest.mark.parametrize(
    ('object_name', 'options'),
    [
        ('prism', {'object_quat_wxyz': (math.cos(0.3), 0.0, 0.0, math.sin(0.3))}),
        ('irregular', {'irregular_seed': 5, 'object_quat_wxyz': (0.8, 0.0, 0.6, 0.0)}),
        ('sphere', {'finger_clearance': 0.004}),
        # Small enough to clear the fingers by 6.3 mm at the shallowest depth searched (40 mm).
        ('irregular', {'irregular_seed': 3}),
    ],
)
def test_mujoco_measures_the_models_clearance_for_turned_objects_and_other_seeds(
    params, kin, object_name, options
):
    options = scene_options(object_name=object_name, **options)
    depth = default_grasp_depth(params, options)
    shape = object_shape(object_name, params.objects, prism_length=options.prism_length,
                         irregular_size=options.irregular_size,
                         irregular_seed=options.irregular_seed)
    theta0 = float(kin.arm.solve_lifting(GRASP_POSES[object_name].theta1_pregrasp).theta0)
    model = phalanx_clearance(kin, grasped_object(shape, options.object_quat_wxyz), theta0,
                              depth)
    assert model >= options.finger_clearance - 1e-12
    measured = _mujoco_clearance(object_name, **{
        name: getattr(options, name)
        for name in ('object_quat_wxyz', 'irregular_seed', 'finger_clearance')
    })
    assert measured == pytest.approx(model, abs=2e-5)


@pytest.mark.parametrize('object_name', OBJECT_NAMES)
def test_planning_from_the_default_placement_gives_back_the_grasp_pose(params, object_name):
    """The planner, from the placed object's centre alone, finds the object's grasp pose."""
    options = scene_options(object_name=object_name)
    model = build_model(params, options)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    centre = data.body('object').xpos.copy()
    shape = object_shape(object_name, params.objects, prism_length=options.prism_length,
                         irregular_size=options.irregular_size,
                         irregular_seed=options.irregular_seed)
    grasped = grasped_object(shape, options.object_quat_wxyz)
    plan = VehicleArmPlanner(params).plan(centre, grasped)
    pose = GRASP_POSES[object_name]
    assert math.degrees(plan.theta1_pregrasp - pose.theta1_pregrasp) == pytest.approx(
        0.0, abs=0.1)
    assert plan.vehicle_x == pytest.approx(options.vehicle_x, abs=1e-3)
    # The plan's pose puts the simulator's grasp centre on the object's centre.
    o3 = assemble(params, plan.theta1_pregrasp, plan.vehicle_x).o3
    assert o3.point([0.0, -plan.grasp_depth]) == pytest.approx(centre, abs=1e-9)


@pytest.mark.parametrize('object_name', OBJECT_NAMES)
def test_the_descent_does_not_press_the_fingers_onto_the_object(object_name):
    """Every phalanx is free of contact when the arm arrives at the pre-grasp pose."""
    scene = UMLMScene.from_parameters(object_name=object_name)
    pregrasp = scene.grasp_pose.theta1_pregrasp
    scene.command_motor(position=pregrasp, velocity=0.5)
    scene.step_for(abs(pregrasp - scene.joint_positions()['theta1']) / 0.5 + 0.5)
    wrenches = SceneReadout(scene).phalanx_wrenches()
    assert np.max(np.abs(wrenches.force)) == 0.0


def test_an_object_the_fingers_never_clear_is_refused(params):
    with pytest.raises(ValueError, match='do not clear the sphere by 200.0 mm'):
        default_grasp_depth(params, scene_options(finger_clearance=0.2))
