"""The objects of Table 1: frames at their centres, the irregular body on a stable face."""

import math

import mujoco
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from umlm_ros.model import load_parameters
from umlm_ros.sim.mjcf import (
    SceneOptions,
    build_mjcf,
    clear_grasp_depth,
    grasp_centre,
    grasp_pose,
    scene_options,
)
from umlm_ros.sim.objects import (
    GRASP_POSES,
    OBJECT_NAMES,
    PAPER_PREGRASP,
    irregular_vertices,
    most_stable_face,
    rotation_onto,
    solid_centroid,
)
from umlm_ros.sim.readout import SceneReadout
from umlm_ros.sim.scene import UMLMScene

SEEDS = range(8)


@pytest.fixture(scope='module')
def params():
    return load_parameters()


def test_rotation_onto_turns_one_unit_vector_onto_another():
    rng = np.random.default_rng(1)
    for _ in range(20):
        source, target = (v / np.linalg.norm(v) for v in rng.normal(size=(2, 3)))
        rotation = rotation_onto(source, target)
        assert rotation @ source == pytest.approx(target, abs=1e-12)
        assert rotation @ rotation.T == pytest.approx(np.eye(3), abs=1e-12)
        assert np.linalg.det(rotation) == pytest.approx(1.0)
    z = np.array([0.0, 0.0, 1.0])
    assert rotation_onto(z, -z) @ z == pytest.approx(-z, abs=1e-12)
    assert rotation_onto(z, z) == pytest.approx(np.eye(3))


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


def test_a_box_rests_on_its_largest_face():
    box = np.array([[x, y, z] for x in (-0.05, 0.05) for y in (-0.03, 0.03)
                    for z in (-0.01, 0.01)])
    assert np.abs(most_stable_face(box)) == pytest.approx([0.0, 0.0, 1.0])


@pytest.mark.parametrize('seed', SEEDS)
def test_irregular_body_stands_on_a_face_that_carries_its_centre_of_mass(seed):
    points = irregular_vertices(seed, 0.09)
    assert 0.5 * (points.min(axis=0) + points.max(axis=0)) == pytest.approx(np.zeros(3),
                                                                            abs=1e-12)
    bottom = points[points[:, 2] < points[:, 2].min() + 1e-9]
    assert len(bottom) >= 3  # a face is down, not a vertex or an edge
    footprint = ConvexHull(bottom[:, :2])
    centre = solid_centroid(points)[:2]
    # Inside the footprint: every edge's outward normal has the centre behind it.
    assert np.all(footprint.equations[:, :2] @ centre + footprint.equations[:, 2] < 0.0)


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
    model = mujoco.MjModel.from_xml_string(build_mjcf(params, options))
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


@pytest.mark.parametrize('object_name', OBJECT_NAMES)
def test_the_open_fingers_clear_each_object_at_its_pregrasp_pose(object_name):
    """The default depth leaves finger_clearance (1 mm) between open phalanges and object."""
    pose = GRASP_POSES[object_name]
    scene = UMLMScene.from_parameters(object_name=object_name,
                                      theta1_home=pose.theta1_pregrasp)
    model, data = scene.model, scene.data
    target = model.geom('object_geom').id
    gaps = [mujoco.mj_geomDistance(model, data, target, model.geom(f'{side}_{part}_geom').id,
                                   0.1, None)
            for side in ('left', 'right') for part in ('proximal', 'middle', 'distal')]
    assert min(gaps) == pytest.approx(SceneOptions().finger_clearance, abs=2e-5)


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
        clear_grasp_depth(params, scene_options(finger_clearance=0.2))
