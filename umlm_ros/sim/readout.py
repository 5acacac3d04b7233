"""Read a :class:`~umlm_ros.sim.scene.UMLMScene` into numpy arrays for the ROS messages.

mujoco and numpy only (no rclpy): this belongs with the simulator's contact extraction and can
move to ``umlm_ros/sim/scene.py`` unchanged. It sits here because the node needs arrays in the
message order, read fast (one fancy index instead of a dict per joint), which
:class:`~umlm_ros.sim.scene.UMLMScene` does not offer yet.

Contact wrenches use MuJoCo's own :func:`mujoco.mj_contactForce`. Its result is in the contact
frame, whose rows (``contact.frame``) are the normal, pointing from geom1 to geom2, and two
tangents; it is the force geom1 exerts on geom2 (positive normal force pushes geom2 away from
geom1). So the force on geom2 in the world is ``frame.T @ f[:3]`` and the force on geom1 its
negative; ``test/nodes/test_scene_readout.py`` checks this against an object's weight.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from umlm_ros.sim.scene import JOINT_STATE_NAMES, UMLMScene
from umlm_ros.sim.scene_options import PHALANX_NAMES, VEHICLE_ACTUATOR

# Published wrench names -> phalanx bodies: left_1 is the left proximal phalanx, and so on.
PHALANX_BODIES: dict[str, str] = {
    f"{side}_{index}": f"{side}_{part}"
    for side in ("left", "right")
    for index, part in enumerate(PHALANX_NAMES, start=1)
}
VEHICLE_BODY = "vehicle"
OBJECT_BODY = "object"


@dataclass(frozen=True)
class JointArrays:
    """Joint states in :data:`JOINT_STATE_NAMES` order; rad, m, rad/s, m/s, N*m, N."""

    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


@dataclass(frozen=True)
class PhalanxWrenches:
    """Summed contact wrench on each of some bodies (the phalanges), in each body's frame.

    ``force`` (N) and ``torque`` (N*m, about the body origin: a phalanx's joint) have shape
    (n, 3), rows in :data:`PHALANX_BODIES` order for the phalanges; ``contacts`` counts the
    contacts on each body.
    """

    force: np.ndarray
    torque: np.ndarray
    contacts: np.ndarray


class SceneReadout:
    """Index arrays into one scene's ``MjData``, built once.

    Parameters
    ----------
    scene : UMLMScene
        The scene to read; its model must not be recompiled afterwards.

    Notes
    -----
    Efforts: ``theta1`` is the applied motor torque (sensor ``theta1_torque``), ``vehicle_x``
    the vehicle drive force, a joint with a spring (``slider``, ``*_alpha2``, ``*_alpha3``)
    the spring's force or torque on it (``qfrc_spring``), every other joint 0.
    """

    names: tuple[str, ...] = tuple(JOINT_STATE_NAMES)
    wrench_names: tuple[str, ...] = tuple(PHALANX_BODIES)

    def __init__(self, scene: UMLMScene) -> None:
        model = scene.model
        self.scene = scene
        joints = [model.joint(JOINT_STATE_NAMES[name]) for name in self.names]
        self._qpos = np.array([int(j.qposadr[0]) for j in joints])
        self._dof = np.array([int(j.dofadr[0]) for j in joints])
        springs = [i for i, j in enumerate(joints) if float(model.jnt_stiffness[j.id]) > 0.0]
        self._spring_rows = np.array(springs, dtype=int)
        self._theta1_row = self.names.index("theta1")
        self._vehicle_row = self.names.index("vehicle_x")
        self._vehicle_actuator = model.actuator(VEHICLE_ACTUATOR).id
        self.vehicle_body = model.body(VEHICLE_BODY).id
        self.object_body = model.body(OBJECT_BODY).id
        self._phalanx_ids = np.array([model.body(b).id for b in PHALANX_BODIES.values()])
        # Row of each body in the wrench arrays, -1 for a body that is no phalanx.
        self._row_of_body = np.full(model.nbody, -1, dtype=int)
        self._row_of_body[self._phalanx_ids] = np.arange(len(self._phalanx_ids))
        self._velocity6 = np.zeros(6)

    def joints(self) -> JointArrays:
        """Positions, velocities and efforts of :attr:`names` (copies)."""
        data = self.scene.data
        effort = np.zeros(len(self.names))
        effort[self._spring_rows] = data.qfrc_spring[self._dof[self._spring_rows]]
        effort[self._theta1_row] = self.scene.motor_torque()
        effort[self._vehicle_row] = data.actuator_force[self._vehicle_actuator]
        return JointArrays(data.qpos[self._qpos].copy(), data.qvel[self._dof].copy(), effort)

    def body_pose(self, body_id: int) -> tuple[np.ndarray, np.ndarray]:
        """World position (m) and orientation ``quat_wxyz`` (MuJoCo order) of a body (copies)."""
        data = self.scene.data
        return data.xpos[body_id].copy(), data.xquat[body_id].copy()

    def body_velocity_local(self, body_id: int) -> tuple[np.ndarray, np.ndarray]:
        """Linear (m/s) and angular (rad/s) velocity of a body's origin, in the body's frame."""
        mujoco.mj_objectVelocity(self.scene.model, self.scene.data, mujoco.mjtObj.mjOBJ_BODY,
                                 body_id, self._velocity6, 1)
        return self._velocity6[3:].copy(), self._velocity6[:3].copy()

    def phalanx_wrenches(self) -> PhalanxWrenches:
        """Sum the contact wrenches on each phalanx, in the phalanx's body frame.

        Every contact counts, whatever the other side is: the object, the pedestal, the other
        finger.
        """
        return body_contact_wrenches(self.scene.model, self.scene.data, self._phalanx_ids,
                                     self._row_of_body)


def body_contact_wrenches(
    model: mujoco.MjModel, data: mujoco.MjData, body_ids: np.ndarray,
    row_of_body: np.ndarray | None = None,
) -> PhalanxWrenches:
    """Sum the contact wrenches on each of ``body_ids``, each in its own body frame.

    Parameters
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        After a step (or ``mj_forward``): contacts and ``efc_force`` are current.
    body_ids : array of int
        The bodies, one row each in the result.
    row_of_body : array of int, optional
        ``row_of_body[body] = row`` for the listed bodies and -1 for every other body;
        computed from ``body_ids`` when not given (pass it to save the work).

    Returns
    -------
    PhalanxWrenches
        Force (N) and torque about each body's origin (N*m) in that body's frame.
    """
    body_ids = np.asarray(body_ids, dtype=int)
    count = len(body_ids)
    if row_of_body is None:
        row_of_body = np.full(model.nbody, -1, dtype=int)
        row_of_body[body_ids] = np.arange(count)
    ncon = data.ncon
    rows = row_of_body[model.geom_bodyid[data.contact.geom[:ncon]]]  # (ncon, 2)
    touching = np.flatnonzero(np.any(rows >= 0, axis=1))
    if touching.size == 0:
        zeros = np.zeros((count, 3))
        return PhalanxWrenches(zeros, zeros.copy(), np.zeros(count, dtype=int))
    # Field arrays of the whole contact list: indexing data.contact[i] builds a Python
    # object per contact, about ten times slower than these views.
    contact = data.contact
    frames = contact.frame[touching].reshape(-1, 3, 3)  # rows: normal (geom1 -> geom2), tangents
    local = np.empty((touching.size, 6))
    force6 = np.empty(6)
    for k, index in enumerate(touching):
        mujoco.mj_contactForce(model, data, int(index), force6)
        local[k] = force6
    # Force and torque on geom2 in the world; geom1 gets the opposite.
    on_geom2_force = np.einsum("kji,kj->ki", frames, local[:, :3])
    on_geom2_torque = np.einsum("kji,kj->ki", frames, local[:, 3:])
    # One entry per (contact, side) that touches a listed body.
    which, side = np.nonzero(rows[touching] >= 0)
    target = rows[touching][which, side]
    sign = np.where(side == 1, 1.0, -1.0)[:, None]
    force = sign * on_geom2_force[which]
    arm = contact.pos[touching][which] - data.xpos[body_ids[target]]
    torque = _cross(arm, force) + sign * on_geom2_torque[which]
    force_world = np.zeros((count, 3))
    torque_world = np.zeros((count, 3))
    np.add.at(force_world, target, force)
    np.add.at(torque_world, target, torque)
    contacts = np.bincount(target, minlength=count)
    # Body frame: xmat is body -> world, so world -> body is its transpose.
    rotations = data.xmat[body_ids].reshape(count, 3, 3)
    force_body = np.einsum("kji,kj->ki", rotations, force_world)
    torque_body = np.einsum("kji,kj->ki", rotations, torque_world)
    return PhalanxWrenches(force_body, torque_body, contacts)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (np.cross costs ten times more for small n)."""
    return np.column_stack((
        a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
        a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
        a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
    ))


def _geom_end(model: mujoco.MjModel, data: mujoco.MjData, name: str, sign: float) -> np.ndarray:
    """Return the start (``sign`` -1) or end (+1) of a bar or phalanx geom in the world, m.

    A phalanx box lies along its x axis from start to end (``xyaxes`` in the MJCF). A capsule
    built from ``fromto`` has its z axis from the end to the start, as MuJoCo compiles it.
    """
    geom = model.geom(name).id
    axes = data.geom_xmat[geom].reshape(3, 3)
    if int(model.geom_type[geom]) == int(mujoco.mjtGeom.mjGEOM_BOX):
        return data.geom_xpos[geom] + sign * model.geom_size[geom][0] * axes[:, 0]
    return data.geom_xpos[geom] - sign * model.geom_size[geom][1] * axes[:, 2]


def linkage_points(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, list[np.ndarray]]:
    """Return where the simulator has the joints :mod:`umlm_ros.model.world_geometry` names.

    For each name, every body origin, site and geom end of the scene that sits on that joint
    (a joint shared by several bodies, or closed by a ``connect``, has several; they differ by
    the loop-closure error). Read from ``data`` as it is: after ``mj_step`` the positions are
    those of the step's start, so call ``mujoco.mj_kinematics`` first for the current ``qpos``.
    The ground truth of the markers' geometry (test/sim/test_world_geometry_ground_truth.py).
    """

    def body(name: str) -> np.ndarray:
        return data.xpos[model.body(name).id].copy()

    def site(name: str) -> np.ndarray:
        return data.site_xpos[model.site(name).id].copy()

    def end(name: str, sign: float) -> np.ndarray:
        return _geom_end(model, data, name, sign)

    points = {
        "A": [body("crank"), end("l2", -1.0)],
        "B": [body("coupler"), end("l2", 1.0), end("l3", -1.0)],
        "C": [site("l7_C"), site("l3_C"), site("l4_C")],
        "G": [body("arm"), end("l8", -1.0)],
        "P": [body("rocker"), end("l8", 1.0), end("rail", -1.0)],
        "rail_end": [end("rail", 1.0), end("gripper_bracket", -1.0)],
        "slider": [body("slider"), body("slider_coupler")],
        "slider_pin_l11": [body("gripper_coupler")],
        "bell_crank_pivot": [body("bell_crank"), body("palm"), end("gripper_bracket", 1.0)],
        "bell_crank_joint": [site("l11_end"), site("l12_end")],
        "bell_crank_tip": [site("l13_tip"), site("slot_pin")],
        "pusher_slot": [body("pusher")],
        "drive_pin": [body("left_l15"), body("right_l15")],
    }
    for side in ("left", "right"):
        points.update({
            f"{side}_mcp": [body(f"{side}_proximal"), body(f"{side}_input_link"),
                            end(f"{side}_proximal_geom", -1.0)],
            f"{side}_pip": [body(f"{side}_middle"), body(f"{side}_l21"),
                            end(f"{side}_proximal_geom", 1.0), end(f"{side}_middle_geom", -1.0)],
            f"{side}_dip": [body(f"{side}_distal"), end(f"{side}_middle_geom", 1.0),
                            end(f"{side}_distal_geom", -1.0)],
            f"{side}_tip": [end(f"{side}_distal_geom", 1.0)],
            f"{side}_K": [body(f"{side}_l23")],
            f"{side}_N": [site(f"{side}_l21_N"), site(f"{side}_l23_N"), body(f"{side}_l24")],
            f"{side}_S": [site(f"{side}_l22_S"), site(f"{side}_l24_S")],
            f"{side}_input_middle": [site(f"{side}_l16_middle"), site(f"{side}_l15_end")],
        })
    return points
