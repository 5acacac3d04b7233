"""Generate the MuJoCo model (MJCF) of the UMLM on its vehicle from :class:`UMLMParameters`.

One source of truth: every length and angle comes from the parameters and the model layer's
closed-form kinematics (:mod:`umlm_ros.sim.assembly`); the values this module adds are the
simulator's own assumptions (masses, motor, contact and solver settings), all fields of
:class:`SceneOptions` with their reasons in the field docs.

Write the scene to a file that ``python -m mujoco.viewer --mjcf=...`` opens::

    python -m umlm_ros.sim.mjcf --output build/umlm_scene.xml [--object prism]

Modelling choices (repeated as comments in the XML):

* Every body frame is parallel to the vehicle frame at the initial configuration, with its
  origin on its joint, so local coordinates are vehicle-frame points minus the body origin.
  Each joint's ``ref`` is its value at the initial configuration, so ``qpos`` reads the
  paper's angle directly (theta0, theta1, theta4, alpha1 ...), and ``mj_resetData`` starts with
  every loop closed.
* The arm is the real linkage: a spanning tree of hinges and slides, closed by ``connect``
  equalities between two sites that coincide at t = 0, with a tight ``solref`` (the loop error
  is measured by :meth:`umlm_ros.sim.scene.UMLMScene.loop_closure_errors`). Topology is not
  scripted: the slider sits between two joint-limit stops under its preloaded spring.
* Finger springs s1, s2 are joint stiffness with ``springref`` below the lower limit, so that
  at alpha = 0 they push against the stop with the preload tau_s (see :func:`spring_reference`).
"""

from __future__ import annotations

import argparse
import math
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from umlm_ros.model import ModelError, UMLMKinematics, UMLMParameters, load_parameters
from umlm_ros.model.grasp import DEFAULT_FINGER_CLEARANCE, ConvexObject, grasp_depth
from umlm_ros.model.planar import FloatArray
from umlm_ros.sim.assembly import Assembly, Frame, assemble
from umlm_ros.sim.objects import (
    GRASP_POSES,
    OBJECT_NAMES,
    GraspPose,
    ObjectShape,
    convex_form,
    object_shape,
)

# Collision bits (contype / conaffinity). Two geoms collide if either's contype shares a bit
# with the other's conaffinity.
ENVIRONMENT_BIT = 1  # ground, pedestal and the object
PHALANX_BIT = 2  # the six phalanges

MOTOR_ACTUATOR = "theta1_motor"
VEHICLE_ACTUATOR = "vehicle_x_drive"
MOTOR_TORQUE_SENSOR = "theta1_torque"
HOME_KEYFRAME = "home"
CHASSIS_HALF_SIZE = (0.3, 0.2, 0.05)
"""Half sizes of the vehicle's chassis box (x, y, z), m: a drawing, it collides with nothing."""
CHASSIS_CENTRE = (0.0, 0.0, 0.1)
"""Centre of the chassis box in the vehicle frame (origin on the ground), m."""
CHASSIS_TOP = CHASSIS_CENTRE[2] + CHASSIS_HALF_SIZE[2]
"""Height of the chassis' top, m: where the base columns under joints A and G stand."""
PHALANX_NAMES = ("proximal", "middle", "distal")


@dataclass(frozen=True)
class SceneOptions:
    """The simulator's own settings; everything the parameters file does not hold.

    Lengths in m, angles in rad, masses in kg, forces in N, torques in N*m. Values marked
    *calibrate* are first guesses to be calibrated against Table 1's torques (issue 4).
    """

    object_name: str = "sphere"
    """Grasped object: ``sphere``, ``cylinder``, ``prism`` or ``irregular`` (Table 1)."""
    object_pos: tuple[float, float, float] | None = None
    """Position of the object's frame (its centre) in the world, m; None puts the centre at the
    grasp centre of the pre-grasp pose (``theta1_pregrasp``), on the support."""
    object_quat_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    """Object orientation, quaternion (w, x, y, z), MuJoCo order. The default lays the
    cylinder and the prism with their axes along world x, under the arm."""
    support_height: float | None = None
    """Height of a fixed pedestal under the object, m. None (default): the height that puts the
    default object's centre at the grasp centre of the pre-grasp pose (below), or no pedestal
    when ``object_pos`` is given; 0: no pedestal.
    With h_base = 0.3 m the open fingertips never come lower than about 0.12 m above the
    ground, so objects stand on a pedestal, as on the paper's target vehicle (y_veh, Eq. 27)."""
    grasp_depth: float | None = None
    """Depth of the grasp centre below the bell-crank pivot O3 along -y3, m: where the default
    object's centre sits at the pre-grasp pose. None: the shallowest depth at which the open
    phalanges clear the object by ``finger_clearance`` (:func:`default_grasp_depth`, the model's
    :func:`umlm_ros.model.grasp.grasp_depth`), so that the descent does not press the fingers
    onto the object (95.8 mm for the 100 mm sphere)."""
    finger_clearance: float = DEFAULT_FINGER_CLEARANCE
    """Gap between the open phalanges and the object at the pre-grasp pose, m, for the default
    ``grasp_depth``."""
    prism_length: float | None = None
    """Pentagonal prism length, m; None: the parameter ``objects.prism_length``."""
    irregular_size: float | None = None
    """Size of the irregular object, m; None: the parameter ``objects.irregular_size``."""
    irregular_seed: int = 0
    """Seed of the irregular object's random convex hull."""

    theta1_home: float = math.radians(60.0)
    """Motor angle of the initial configuration (topology 1, slider at its left stop)."""
    theta1_pregrasp: float | None = None
    """Pre-grasp motor angle, rad, for the default object position; None takes the object's
    grasp pose (``objects.GRASP_POSES``: 153.8 deg, the cylinder 110 deg)."""
    vehicle_x: float = 0.0
    """Initial vehicle position along world x, m (within vehicle.travel_min ... travel_max);
    ``vehicle_x_joint`` reads the absolute position."""

    slider_preload: float = 170.0
    """Slider spring force at the left stop, N (calibrated). 170 N is the force that
    12.6 N*m at joint A transmits to the slider at the pre-grasp pose by virtual work
    (|d travel / d theta1| = 74.3 mm/rad, Eqs. 4 and 7), gravity and friction ignored."""

    motor_torque_limit: float = 60.0
    """Peak torque at joint A, N*m: the 120 W DC motor (Table 1) through a gearbox of about
    150:1. Lifting the 4.94 kg cylinder needs up to 49 N*m (docs/simulation.md); the sphere's
    loaded lift needs 29 N*m (Table 1: 30.5 N*m)."""
    motor_speed_limit: float = 2.0
    """No-load speed at joint A, rad/s (2 rad/s * 60 N*m = 120 W): the scene helper moves
    the servo set-point at most this fast (MJCF has no velocity limit for a servo)."""
    motor_kp: float = 2000.0
    """Position-servo stiffness, N*m/rad: the peak 60 N*m at 30 mrad (1.7 deg) of error."""
    motor_kv: float = 60.0
    """Position-servo damping, N*m*s/rad (about critical with the arm's inertia)."""
    motor_armature: float = 0.1
    """Rotor inertia reflected through the gearbox, kg*m^2 (4.4e-6 kg*m^2 * 150^2)."""

    vehicle_kv: float = 2000.0
    """Vehicle velocity-servo gain, N/(m/s)."""
    vehicle_force_limit: float = 1000.0
    """Vehicle drive force limit, N."""
    vehicle_speed_limit: float = 1.0
    """Largest commanded vehicle speed, m/s (the actuator's ctrlrange)."""

    bar_linear_density: float = 1.5
    """Mass per length of the arm bars l2, l3, l4, l7, l8 and the rail, kg/m (*calibrate*;
    an aluminium tube about 30 x 15 mm with its joints)."""
    arm_ballast_mass: float = 4.0
    """A lumped mass on the arm at the end of the rail, above the palm, kg (calibrated with
    ``arm_pivot_friction`` and ``slider_preload``: docs/simulation.md, "Calibration")."""
    arm_pivot_friction: float = 55.0
    """Dry friction torque at the arm pivot G, N*m (``frictionloss`` of theta0_joint;
    calibrated). Without it no mass distribution gives the paper's order "slider first, lift
    after the lock": see docs/simulation.md, "Calibration"."""
    slider_mass: float = 0.30
    """Slider 7 with its carriage, kg (*calibrate*)."""
    gripper_link_mass: float = 0.05
    """Each of l11, the bell crank, the pusher, kg."""
    palm_mass: float = 0.30
    """Palm plate with the finger bearings, kg (rigid with the arm)."""
    phalanx_density: float = 2700.0
    """Phalanx density, kg/m^3 (aluminium)."""
    finger_link_mass: float = 0.004
    """Each finger coupler or link l15, l16, l21, l23, l24, kg."""

    finger_joint_damping: float = 0.002
    """Damping of every finger hinge, N*m*s/rad: the paper's "torsional spring-damping
    unit" (Sec. 2.1); it also keeps the light phalanges from ringing."""
    joint_damping: float = 0.01
    """Damping of the other hinges and slides, N*m*s/rad or N*s/m (bearing losses)."""
    friction: float | None = None
    """Phalanx-object friction; None takes ``dynamics.static_friction`` (0.2). MuJoCo has one
    coefficient per contact pair (no separate static and dynamic values)."""
    fingers_collide: bool = True
    """Whether left and right phalanges collide with each other. Without an object the free
    fingers meet at alpha1 of about 100 deg (14 mm of slider travel); False lets them pass
    through each other, to compare the free fingers with the model over the whole stroke."""
    ground_friction: float = 1.0
    """Friction of the ground and the pedestal against the object."""
    ground_rolling_friction: float = 0.002
    """Rolling friction of the ground (not the pedestal), m (MuJoCo's rolling coefficient: the
    resisting torque per newton of normal force; condim 6). 2 mm, a ball on a rough floor
    (rolling-resistance coefficient 0.04 for the 100 mm sphere). Without it a dropped sphere
    rolled on at 0.5 m/s; with it a sphere let go at 0.7 m/s stops within 0.5 m."""

    impratio: float = 200.0
    """MuJoCo's ratio of frictional to normal constraint impedance (elliptic cones; Menagerie's
    legged robots use 100). Soft friction lets a held object creep: over the 2 s hold the
    farthest point of the 4.94 kg cylinder moves 1.8 mm at 10, 0.54 mm at 100, 0.28 mm at 200
    and 0.20 mm at 300 (docs/simulation.md)."""

    timestep: float = 0.0005
    """Simulation time step, s."""
    constraint_timeconst: float | None = None
    """solref time constant of loops and joint limits, s; None gives 2 * timestep, the
    smallest MuJoCo accepts."""

    constraint_solimp: tuple[float, float, float] = (0.999, 0.9999, 0.0001)
    """solimp (dmin, dmax, width m) of loops and joint limits: the impedance grows from dmin
    to dmax as the violation grows to width."""

    def __post_init__(self) -> None:
        if self.object_name not in OBJECT_NAMES:
            raise ValueError(
                f"object_name = {self.object_name!r} is not one of {', '.join(OBJECT_NAMES)}"
            )
        for name in ("prism_length", "irregular_size"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} = {value!r} must be a finite number > 0")
        positive = (
            "motor_torque_limit", "motor_speed_limit",
            "motor_kp", "timestep", "bar_linear_density", "slider_mass", "gripper_link_mass",
            "palm_mass", "phalanx_density",
            "finger_link_mass", "vehicle_force_limit", "vehicle_speed_limit", "impratio",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} = {value!r} must be a finite positive number")
        non_negative = (
            "slider_preload", "motor_kv", "motor_armature", "vehicle_kv", "finger_clearance",
            "finger_joint_damping", "joint_damping", "ground_friction", "arm_ballast_mass",
            "ground_rolling_friction",
            "arm_pivot_friction",
        )
        for name in non_negative:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} = {value!r} must be a finite number >= 0")
        if self.grasp_depth is not None and not (
            isinstance(self.grasp_depth, int | float) and math.isfinite(self.grasp_depth)
            and self.grasp_depth >= 0.0
        ):
            raise ValueError(
                f"grasp_depth = {self.grasp_depth!r} must be None or a finite number >= 0"
            )
        if self.support_height is not None and not (
            math.isfinite(self.support_height) and self.support_height >= 0.0
        ):
            raise ValueError(
                f"support_height = {self.support_height!r} must be None or a finite number >= 0"
            )
        if self.constraint_timeconst is not None and not (
            self.constraint_timeconst >= 2.0 * self.timestep
        ):
            raise ValueError(
                f"constraint_timeconst = {self.constraint_timeconst!r} s must be at least "
                f"2 * timestep = {2.0 * self.timestep!r} s"
            )

    @property
    def timeconst(self) -> float:
        """The solref time constant actually used, s."""
        if self.constraint_timeconst is None:
            return 2.0 * self.timestep
        return self.constraint_timeconst


def spring_reference(stiffness: float, preload: float, rest: float = 0.0) -> float:
    """``springref`` that gives the spring force ``-preload`` at ``rest`` (qpos units).

    MuJoCo's passive spring force is ``-stiffness * (qpos - springref)``. A spring that pushes
    with ``preload`` towards smaller qpos at ``qpos = rest`` (against the lower stop) therefore
    has ``springref = rest - preload / stiffness``: it is "wound up" below the stop.
    """
    if not stiffness > 0.0:
        raise ValueError(f"stiffness = {stiffness!r} must be positive")
    return rest - preload / stiffness


def _fmt(values: float | Iterable[float]) -> str:
    if isinstance(values, int | float | np.floating):
        values = [float(values)]
    # 15 significant digits: exact to 1e-15 relative, and "0.697" rather than "0.6970000000000001";
    # "+ 0.0" turns -0.0 into 0.0.
    return " ".join(f"{float(v) + 0.0:.15g}" for v in values)


class _Builder:
    """Collects the XML tree; body origins are world points (every frame stays parallel)."""

    def __init__(self, assembly: Assembly, options: SceneOptions) -> None:
        self.assembly = assembly
        self.options = options
        self.origins: dict[str, FloatArray] = {}
        self.moving_mass = 0.0

    # ------------------------------------------------------------------ elements
    def body(
        self, parent: ET.Element, name: str, origin: FloatArray, parent_name: str | None,
        childclass: str | None = None,
    ) -> ET.Element:
        base = self.origins[parent_name] if parent_name else np.zeros(3)
        attrs = {"name": name, "pos": _fmt(origin - base)}
        if childclass:
            attrs["childclass"] = childclass
        self.origins[name] = np.asarray(origin, dtype=float)
        return ET.SubElement(parent, "body", attrs)

    def local(self, body: str, point: FloatArray) -> FloatArray:
        return np.asarray(point, dtype=float) - self.origins[body]

    def bar(
        self, element: ET.Element, body: str, start: FloatArray, end: FloatArray,
        mass: float, cls: str = "bar", name: str | None = None,
    ) -> ET.Element:
        attrs = {"class": cls, "fromto": _fmt(np.concatenate([self.local(body, start),
                                                              self.local(body, end)])),
                 "mass": _fmt(mass)}
        if name:
            attrs["name"] = name
        self.moving_mass += mass
        return ET.SubElement(element, "geom", attrs)

    def site(self, element: ET.Element, body: str, name: str, point: FloatArray) -> None:
        ET.SubElement(element, "site", {"name": name, "class": "loop",
                                        "pos": _fmt(self.local(body, point))})

    @staticmethod
    def joint(
        element: ET.Element, name: str, axis: FloatArray, ref: float = 0.0,
        kind: str = "hinge", **attrs: str,
    ) -> None:
        values = {"name": name, "type": kind, "axis": _fmt(axis)}
        if ref != 0.0:
            values["ref"] = _fmt(ref)
        values.update(attrs)
        ET.SubElement(element, "joint", values)

    @staticmethod
    def comment(element: ET.Element, text: str) -> None:
        element.append(ET.Comment(f" {text} "))


def _defaults(root: ET.Element, options: SceneOptions, friction: float) -> None:
    default = ET.SubElement(root, "default")
    _Builder.comment(
        default,
        "Linkage bars are visual and inertial only: contype = conaffinity = 0, so no bar "
        "collides with another bar, a phalanx or the object.",
    )
    ET.SubElement(default, "geom", {"contype": "0", "conaffinity": "0", "group": "1"})
    ET.SubElement(default, "joint", {"damping": _fmt(options.joint_damping)})
    ET.SubElement(default, "site", {"group": "4"})
    timeconst = _fmt([options.timeconst, 1.0])
    solimp = _fmt(options.constraint_solimp)
    _Builder.comment(
        default,
        f"Loop closures and hard stops: solref = ({timeconst}), 2 * timestep with critical "
        f"damping, and solimp = ({_fmt(options.constraint_solimp)}), nearly hard. With "
        "MuJoCo's defaults a four-bar opens by about 20 mm (../shared/notes/environment.md); "
        "test/sim/test_scene.py measures the loop error.",
    )
    ET.SubElement(default, "equality", {"solref": timeconst, "solimp": solimp})
    _Builder.comment(
        default,
        "Phalanx contacts have condim 4: the sliding friction of Table 1 and MuJoCo's default "
        "torsional friction (0.005 m), so that a grasp resists turning about the line between "
        "its contacts. With condim 3 the irregular object turned 101 deg in the grasp as it was "
        "lifted, and fell (docs/simulation.md).",
    )
    classes = {
        "bar": {"geom": {"type": "capsule", "size": "0.008", "rgba": "0.55 0.57 0.6 1"}},
        "gripper_bar": {"geom": {"type": "capsule", "size": "0.004", "rgba": "0.3 0.45 0.7 1"}},
        "finger_bar": {"geom": {"type": "capsule", "size": "0.002", "rgba": "0.8 0.6 0.2 1"}},
        "phalanx": {
            "geom": {
                "type": "box", "contype": str(PHALANX_BIT), "condim": "4",
                "conaffinity": str(PHALANX_BIT | ENVIRONMENT_BIT), "group": "2",
                "friction": _fmt([friction, 0.005, 0.0001]), "rgba": "0.85 0.35 0.25 1",
            }
        },
        "object": {
            "geom": {
                "contype": str(ENVIRONMENT_BIT), "conaffinity": str(ENVIRONMENT_BIT),
                "group": "2", "friction": _fmt([friction, 0.005, 0.0001]),
                "rgba": "0.2 0.7 0.3 1",
            }
        },
        "environment": {
            "geom": {
                "contype": str(ENVIRONMENT_BIT), "conaffinity": str(ENVIRONMENT_BIT),
                "group": "2", "friction": _fmt([options.ground_friction, 0.005, 0.0001]),
            }
        },
        "loop": {"site": {"size": "0.003", "rgba": "1 0 1 1", "group": "4"}},
        "stop": {"joint": {"solreflimit": timeconst, "solimplimit": solimp}},
        "finger_joint": {
            "joint": {
                "damping": _fmt(options.finger_joint_damping), "armature": "1e-6",
                "solreflimit": timeconst, "solimplimit": solimp,
            }
        },
    }
    for name, items in classes.items():
        element = ET.SubElement(default, "default", {"class": name})
        for tag, attrs in items.items():
            ET.SubElement(element, tag, attrs)


def _phalanx_box(
    builder: _Builder, element: ET.Element, body: str, start: FloatArray, end: FloatArray,
    normal: FloatArray, name: str,
) -> None:
    """Add a box phalanx from ``start`` to ``end``, its width along ``normal`` (the arm)."""
    options = builder.options
    along = end - start
    length = float(np.linalg.norm(along))
    x_axis = along / length
    y_axis = np.cross(normal, x_axis)
    finger = builder.assembly.params.finger  # one source with the model's grasp depth
    half = [0.5 * length, 0.5 * finger.phalanx_thickness, 0.5 * finger.phalanx_width]
    mass = options.phalanx_density * length * finger.phalanx_thickness * finger.phalanx_width
    builder.moving_mass += mass
    ET.SubElement(element, "geom", {
        "name": name, "class": "phalanx", "size": _fmt(half), "mass": _fmt(mass),
        "pos": _fmt(builder.local(body, 0.5 * (start + end))),
        "xyaxes": _fmt(np.concatenate([x_axis, y_axis])),
    })


def _finger(
    builder: _Builder, palm: ET.Element, side: str, connects: list[tuple[str, str, str]]
) -> None:
    """Both loops of one finger (Eqs. 20-26) on the palm; left and right differ by frame."""
    a = builder.assembly
    options = builder.options
    finger = a.fingers[side]
    frame: Frame = finger.frame
    p = finger.points
    axis = frame.z  # alphas, theta9, psi2 grow counter-clockwise about the finger frame's z
    group = a.params.group
    fg = a.params.finger
    link_mass = options.finger_link_mass
    builder.comment(palm, f"{side} finger: input link l16 and loop-1 coupler l23 (Eq. 20)")
    inp = builder.body(palm, f"{side}_input_link", p["mcp"], "palm", "finger_joint")
    builder.joint(inp, f"{side}_theta9_joint", axis, a.angles["theta9"])
    builder.bar(inp, f"{side}_input_link", p["mcp"], p["K"], link_mass, "finger_bar")
    builder.site(inp, f"{side}_input_link", f"{side}_l16_middle", p["input_middle"])
    l23 = builder.body(inp, f"{side}_l23", p["K"], f"{side}_input_link")
    builder.joint(l23, f"{side}_l23_joint", axis)
    builder.bar(l23, f"{side}_l23", p["K"], p["N"], link_mass, "finger_bar")
    builder.site(l23, f"{side}_l23", f"{side}_l23_N", p["N"])

    builder.comment(palm, f"{side} finger: phalanges l18, l19, l20 and links l21, l24, l22")
    proximal = builder.body(palm, f"{side}_proximal", p["mcp"], "palm", "finger_joint")
    builder.joint(proximal, f"{side}_alpha1_joint", axis, a.angles["alpha1"])
    _phalanx_box(builder, proximal, f"{side}_proximal", p["mcp"], p["pip"], axis,
                 f"{side}_proximal_geom")
    l21 = builder.body(proximal, f"{side}_l21", p["pip"], f"{side}_proximal")
    builder.joint(l21, f"{side}_psi2_joint", axis, a.angles["psi2"])
    builder.bar(l21, f"{side}_l21", p["pip"], p["N"], link_mass, "finger_bar")
    builder.site(l21, f"{side}_l21", f"{side}_l21_N", p["N"])
    l24 = builder.body(l21, f"{side}_l24", p["N"], f"{side}_l21")
    builder.joint(l24, f"{side}_l24_joint", axis)
    builder.bar(l24, f"{side}_l24", p["N"], p["S"], link_mass, "finger_bar")
    builder.site(l24, f"{side}_l24", f"{side}_l24_S", p["S"])

    alpha_range = _fmt([0.0, fg.alpha_max])
    middle = builder.body(proximal, f"{side}_middle", p["pip"], f"{side}_proximal")
    builder.comment(
        middle,
        f"Spring s1: k1 = {group.k1:.6g} N*m/rad, preload tau_s1 = {group.tau_s1:.6g} N*m "
        "against the stop alpha2 = 0: springref = -tau_s1 / k1.",
    )
    builder.joint(
        middle, f"{side}_alpha2_joint", axis, range=alpha_range, stiffness=_fmt(group.k1),
        springref=_fmt(spring_reference(group.k1, group.tau_s1)),
    )
    _phalanx_box(builder, middle, f"{side}_middle", p["pip"], p["dip"], axis,
                 f"{side}_middle_geom")
    distal = builder.body(middle, f"{side}_distal", p["dip"], f"{side}_middle")
    builder.comment(
        distal,
        f"Spring s2: k2 = {group.k2:.6g} N*m/rad, preload tau_s2 = {group.tau_s2:.6g} N*m; "
        "l22 (R to S) is rigid with the distal phalanx (Eq. 26).",
    )
    builder.joint(
        distal, f"{side}_alpha3_joint", axis, range=alpha_range, stiffness=_fmt(group.k2),
        springref=_fmt(spring_reference(group.k2, group.tau_s2)),
    )
    _phalanx_box(builder, distal, f"{side}_distal", p["dip"], p["tip"], axis,
                 f"{side}_distal_geom")
    builder.bar(distal, f"{side}_distal", p["dip"], p["S"], link_mass, "finger_bar")
    builder.site(distal, f"{side}_distal", f"{side}_l22_S", p["S"])
    connects.extend([
        (f"{side}_l23_loop", f"{side}_l23_N", f"{side}_l21_N"),
        (f"{side}_l24_loop", f"{side}_l24_S", f"{side}_l22_S"),
    ])


def grasp_pose(options: SceneOptions) -> GraspPose:
    """Return the grasp pose of the scene's object, with ``theta1_pregrasp`` if it is set."""
    pose = GRASP_POSES[options.object_name]
    if options.theta1_pregrasp is None:
        return pose
    return GraspPose(options.theta1_pregrasp, pose.theta1_lift)


def grasp_centre(params: UMLMParameters, options: SceneOptions) -> FloatArray:
    """World point ``grasp_depth`` below O3 along -y3 at the pre-grasp pose, m."""
    depth = options.grasp_depth
    if depth is None:
        depth = default_grasp_depth(params, options)
    pregrasp = assemble(params, grasp_pose(options).theta1_pregrasp, options.vehicle_x)
    return pregrasp.o3.point(np.array([0.0, -depth]))


def grasped_object(shape: ObjectShape, quat_wxyz: Sequence[float]) -> ConvexObject:
    """Return the model's convex form of the scene's object geom, turned by ``quat_wxyz``.

    The cylinder geom lies along the object frame's x (``zaxis="1 0 0"`` in :func:`_object`);
    :func:`umlm_ros.sim.objects.convex_form`.
    """
    return convex_form(shape, quat_wxyz)


def default_grasp_depth(params: UMLMParameters, options: SceneOptions) -> float:
    """Return the depth below O3 (m) at which the open fingers clear the scene's object.

    At the object's pre-grasp pose: the model's :func:`umlm_ros.model.grasp.grasp_depth`, with
    the object's geom as MuJoCo sees it and ``options.finger_clearance``. test/sim/
    test_objects.py checks with MuJoCo's ``mj_geomDistance`` that the open phalanges clear each
    object by that much.

    Raises
    ------
    ValueError
        If no depth in 40-250 mm clears the object.
    """
    kinematics = UMLMKinematics(params)
    theta0 = float(kinematics.arm.solve_lifting(grasp_pose(options).theta1_pregrasp).theta0)
    shape = scene_object_shape(params, options)
    grasped = grasped_object(shape, options.object_quat_wxyz)
    return grasp_depth(kinematics, grasped, theta0, options.finger_clearance)


def scene_object_shape(params: UMLMParameters, options: SceneOptions) -> ObjectShape:
    """Return the geometry of the scene's object (``options.object_name`` and its sizes)."""
    return object_shape(
        options.object_name, params.objects, prism_length=options.prism_length,
        irregular_size=options.irregular_size, irregular_seed=options.irregular_seed,
    )


def support_top(params: UMLMParameters, options: SceneOptions, shape: ObjectShape) -> float:
    """Height of the pedestal's top, m (see :attr:`SceneOptions.support_height`)."""
    if options.support_height is not None:
        return float(options.support_height)
    if options.object_pos is not None:
        return 0.0  # a placed object gets a pedestal only when support_height says so
    top = float(grasp_centre(params, options)[2]) - shape.rest_height
    if top < 0.0:
        raise ValueError(
            f"the {shape.name} cannot reach the grasp centre: it would need a pedestal "
            f"{-top * 1e3:.1f} mm below the ground (lower grasp_depth or theta1_pregrasp)"
        )
    return top


def _default_object_pos(
    params: UMLMParameters, options: SceneOptions, shape: ObjectShape
) -> FloatArray:
    centre = grasp_centre(params, options)
    return np.array([centre[0], 0.0, support_top(params, options, shape) + shape.rest_height])


def scene_options(options: SceneOptions | None = None, **overrides: object) -> SceneOptions:
    """Return ``options`` (default ``SceneOptions()``) with the named fields replaced.

    Raises
    ------
    ValueError
        If an override is not a field of :class:`SceneOptions`, or a value is bad.
    """
    options = options or SceneOptions()
    if not overrides:
        return options
    known = {item.name for item in fields(SceneOptions)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ValueError(f"unknown scene option(s): {', '.join(unknown)}")
    return replace(options, **overrides)  # type: ignore[arg-type]


def build_mjcf(
    params: UMLMParameters | None = None, options: SceneOptions | None = None,
    **overrides: object,
) -> str:
    """Return the MJCF (XML text) of the UMLM on its vehicle with one object.

    Parameters
    ----------
    params : UMLMParameters, optional
        Geometry, springs, masses of the objects; default :func:`load_parameters()`.
    options : SceneOptions, optional
        Simulator settings; default ``SceneOptions()``.
    **overrides
        Fields of :class:`SceneOptions` to replace, e.g. ``object_name="prism"``,
        ``slider_preload=150.0`` (N), ``motor_torque_limit=40.0`` (N*m).

    Raises
    ------
    ValueError
        For an unknown option or a bad value, or a ``theta1_home`` outside the servo range
        (:meth:`ArmKinematics.servo_range`); ``OutOfReachError`` if ``theta1_home`` is
        outside topology 1's reachable interval.
    """
    params = load_parameters() if params is None else params
    options = scene_options(options, **overrides)
    travel = (params.vehicle.travel_min, params.vehicle.travel_max)
    if not travel[0] <= options.vehicle_x <= travel[1]:
        raise ValueError(
            f"vehicle_x = {options.vehicle_x!r} m is outside the vehicle's travel "
            f"[{travel[0]:.6g}, {travel[1]:.6g}] m (vehicle.travel_min, vehicle.travel_max)"
        )
    if options.grasp_depth is None and options.object_pos is None:
        options = replace(options, grasp_depth=default_grasp_depth(params, options))
    assembly = assemble(params, options.theta1_home, options.vehicle_x)
    servo_low, servo_high = assembly.kinematics.arm.servo_range()
    if not servo_low <= options.theta1_home <= servo_high:
        raise ValueError(
            f"theta1_home = {math.degrees(options.theta1_home):.3f} deg is outside the servo "
            f"range [{math.degrees(servo_low):.3f}, {math.degrees(servo_high):.3f}] deg "
            "(ArmKinematics.servo_range): the servo could not hold the initial pose"
        )
    friction = params.dynamics.static_friction if options.friction is None else options.friction
    builder = _Builder(assembly, options)
    shape = scene_object_shape(params, options)
    object_pos = (
        np.asarray(options.object_pos, dtype=float) if options.object_pos is not None
        else _default_object_pos(params, options, shape)
    )
    root = _header(builder, friction)
    world = _assets_and_world(builder, root, shape, object_pos)
    vehicle, chassis = _vehicle(builder, world)
    arm_body, slider, connects = _arm(builder, vehicle)
    _gripper_input(builder, arm_body, slider, connects)
    palm = _palm(builder, arm_body)
    for side in ("left", "right"):
        _finger(builder, palm, side, connects)
    _object(builder, world, shape, object_pos, friction)
    # Chassis mass: the rest of the paper's 44.5 kg "UMLM system".
    chassis_mass = params.dynamics.system_mass - builder.moving_mass
    if chassis_mass <= 0.0:
        raise ValueError(
            f"the moving parts weigh {builder.moving_mass:.3f} kg, more than "
            f"dynamics.system_mass = {params.dynamics.system_mass} kg"
        )
    chassis.set("mass", _fmt(chassis_mass))
    vehicle.insert(1, ET.Comment(
        f" Chassis mass {chassis_mass:.4g} kg: dynamics.system_mass minus the "
        f"{builder.moving_mass:.4g} kg of the arm and gripper. "
    ))
    _contacts_and_loops(builder, root, connects)
    _actuators_sensors_keyframe(builder, root)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def _header(builder: _Builder, friction: float) -> ET.Element:
    """Return the root element with the compiler, option and default sections."""
    options = builder.options
    root = ET.Element("mujoco", {"model": "umlm"})
    builder.comment(
        root,
        "Generated by umlm_ros.sim.mjcf from the UMLM parameters (config/umlm.yaml); do not "
        "edit, regenerate. World: z up, x forward. The paper's arm frame O1 (x horizontal, "
        "y up) maps to world (x, z): the arm moves in the world x-z plane and its hinges turn "
        "about world y; an angle growing counter-clockwise in the (x, up) view turns about -y.",
    )
    builder.comment(
        root,
        "Every body frame is parallel to the world at the initial configuration (theta1 = "
        f"{math.degrees(options.theta1_home):.2f} deg, topology 1, slider at its left stop), "
        "with its origin on its joint; each joint's ref is its value there, so qpos reads the "
        "paper's angles (rad) and travels (m), and qpos0 closes every loop.",
    )
    ET.SubElement(root, "compiler", {"angle": "radian", "autolimits": "true"})
    builder.comment(
        root,
        "implicitfast integrates the servo and joint damping implicitly; the elliptic "
        f"friction cone with impratio {options.impratio:g} keeps grasps from creeping.",
    )
    ET.SubElement(root, "option", {
        "timestep": _fmt(options.timestep), "integrator": "implicitfast",
        "cone": "elliptic", "impratio": _fmt(options.impratio),
    })
    _defaults(root, options, friction)
    return root


def _assets_and_world(
    builder: _Builder, root: ET.Element, shape: ObjectShape, object_pos: FloatArray
) -> ET.Element:
    """Add the assets and the world body with the ground and the pedestal; return it."""
    options = builder.options
    asset = ET.SubElement(root, "asset")
    ET.SubElement(asset, "texture", {
        "name": "grid", "type": "2d", "builtin": "checker", "width": "256", "height": "256",
        "rgb1": "0.3 0.33 0.36", "rgb2": "0.4 0.43 0.46",
    })
    ET.SubElement(asset, "material", {"name": "grid", "texture": "grid", "texrepeat": "8 8"})
    if shape.vertices is not None:
        builder.comment(
            asset, "Only vertices: MuJoCo uses their convex hull for collision and inertia."
        )
        ET.SubElement(asset, "mesh", {"name": f"{shape.name}_mesh",
                                      "vertex": _fmt(shape.vertices.ravel())})

    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", {"pos": "0.5 -1.5 2.5", "dir": "0 0.5 -1"})
    builder.comment(world, "The ground resists rolling (condim 6): an object let go rolls to rest "
                           "instead of on for ever; the pedestal does not (the grasp starts "
                           "there, as calibrated).")
    ET.SubElement(world, "geom", {
        "name": "ground", "class": "environment", "type": "plane", "size": "3 3 0.05",
        "material": "grid", "condim": "6",
        "friction": _fmt([options.ground_friction, 0.005, options.ground_rolling_friction]),
    })
    top = support_top(builder.assembly.params, options, shape)
    if top > 0.0:
        builder.comment(world, "Pedestal under the object (the target vehicle of Eq. 27): a post "
                               "50 mm square, narrower than the objects, so that the fingers "
                               "can close under them.")
        ET.SubElement(world, "geom", {
            "name": "pedestal", "class": "environment", "type": "box",
            "size": _fmt([0.025, 0.025, 0.5 * top]),
            "pos": _fmt([object_pos[0], object_pos[1], 0.5 * top]), "rgba": "0.5 0.4 0.3 1",
        })
    return world


def _vehicle(builder: _Builder, world: ET.Element) -> tuple[ET.Element, ET.Element]:
    """Add the vehicle body on its slide with the base; return it and its chassis geom."""
    a = builder.assembly
    options = builder.options
    params = a.params
    pts = a.points
    origin = np.array([options.vehicle_x, 0.0, 0.0])
    builder.comment(
        world,
        "Vehicle: a slide along world x with a velocity actuator. It carries the base with "
        f"joint A (frame O1) at h_base = {params.vehicle.h_base:.6g} m and the arm pivot G "
        f"x_ofs = {params.vehicle.x_ofs:.6g} m behind the vehicle origin.",
    )
    builder.comment(
        world,
        "vehicle_x_joint reads the vehicle origin's absolute world x (ref = the initial "
        "position) and stops at its travel, vehicle.travel_min and travel_max "
        f"([{params.vehicle.travel_min:.6g}, {params.vehicle.travel_max:.6g}] m), inside the "
        "ground plane.",
    )
    vehicle = builder.body(world, "vehicle", origin, None)
    builder.joint(vehicle, "vehicle_x_joint", np.array([1.0, 0.0, 0.0]), options.vehicle_x,
                  kind="slide", damping="0",
                  range=_fmt([params.vehicle.travel_min, params.vehicle.travel_max]),
                  **{"class": "stop"})
    chassis = ET.SubElement(vehicle, "geom", {
        "name": "chassis", "type": "box", "size": _fmt(CHASSIS_HALF_SIZE),
        "pos": _fmt(CHASSIS_CENTRE),
        "rgba": "0.25 0.25 0.3 1",
    })
    ET.SubElement(vehicle, "geom", {
        "name": "base_column", "class": "bar", "size": "0.015", "mass": "0",
        "fromto": _fmt(np.concatenate([builder.local("vehicle", [pts["G"][0], 0, CHASSIS_TOP]),
                                       builder.local("vehicle", pts["G"])])),
    })
    ET.SubElement(vehicle, "geom", {
        "name": "base_l0_l1", "class": "bar", "mass": "0",
        "fromto": _fmt(np.concatenate([builder.local("vehicle", pts["A"]),
                                       builder.local("vehicle",
                                                     [pts["A"][0], 0, CHASSIS_TOP])])),
    })
    return vehicle, chassis


def _arm(
    builder: _Builder, vehicle: ET.Element
) -> tuple[ET.Element, ET.Element, list[tuple[str, str, str]]]:
    """Add crank, coupler, arm rod, rocker, slider and slider coupler (Sec. 2.2).

    Returns the arm body, the slider body and the loop-closing connects so far.
    """
    a = builder.assembly
    options = builder.options
    params = a.params
    arm, gi = params.arm, params.gripper_input
    kin = a.kinematics
    pts = a.points
    ccw = a.o1.z  # world -y: counter-clockwise in the (x, up) view
    bars = options.bar_linear_density

    builder.comment(vehicle, "Motor crank l2 on joint A (theta1, counter-clockwise positive).")
    crank = builder.body(vehicle, "crank", pts["A"], "vehicle")
    builder.joint(crank, "theta1_joint", ccw, a.angles["theta1"],
                  armature=_fmt(options.motor_armature))
    builder.bar(crank, "crank", pts["A"], pts["B"], bars * arm.l2, name="l2")
    coupler = builder.body(crank, "coupler", pts["B"], "crank")
    builder.comment(coupler, "Coupler l3; theta2 is the exterior angle at B (docs/model.md).")
    builder.joint(coupler, "theta2_joint", ccw, a.angles["theta2"])
    builder.bar(coupler, "coupler", pts["B"], pts["C"], bars * arm.l3, name="l3")
    builder.site(coupler, "coupler", "l3_C", pts["C"])

    builder.comment(
        vehicle,
        "Arm rod l8 on the pivot G (theta0 from the downward vertical) with the slider rail "
        "and the palm; l7 turns about its end P (theta4, clockwise positive from the arm).",
    )
    arm_body = builder.body(vehicle, "arm", pts["G"], "vehicle")
    if options.arm_pivot_friction > 0.0:
        builder.comment(arm_body, "Dry friction at G: it holds theta0 while the slider travels "
                                  "(calibrated, docs/simulation.md).")
    # solreffriction as stiff as the loops: MuJoCo's default lets a loaded dry-friction joint
    # creep, which would let the arm drift up or down during a grasp.
    builder.joint(arm_body, "theta0_joint", ccw, a.angles["theta0"],
                  frictionloss=_fmt(options.arm_pivot_friction),
                  solreffriction=_fmt([options.timeconst, 1.0]),
                  solimpfriction=_fmt(options.constraint_solimp))
    builder.bar(arm_body, "arm", pts["G"], pts["P"], bars * arm.l8, name="l8")
    u = a.arm_axis
    rail_end = pts["P"] + (kin.arm.slider_left + gi.l9_open) * u
    builder.bar(arm_body, "arm", pts["P"], rail_end, bars * float(np.linalg.norm(rail_end
                                                                                 - pts["P"])),
                name="rail")
    builder.bar(arm_body, "arm", rail_end, pts["bell_crank_pivot"], bars * arm.l5,
                name="gripper_bracket")
    if options.arm_ballast_mass > 0.0:
        ET.SubElement(arm_body, "geom", {
            "name": "arm_ballast", "type": "sphere", "size": "0.03",
            "mass": _fmt(options.arm_ballast_mass), "rgba": "0.4 0.4 0.4 1",
            "pos": _fmt(builder.local("arm", rail_end)),
        })
        builder.moving_mass += options.arm_ballast_mass
    rocker = builder.body(arm_body, "rocker", pts["P"], "arm")
    toggle = kin.arm.slider_toggle_theta4
    backstop = 0.5 * (toggle + arm.theta4_right_stop)
    margin = float(kin.arm.slider_travel(toggle)) - kin.arm.slider_stroke
    builder.comment(
        rocker,
        f"theta4 backstop at {math.degrees(backstop):.3f} deg, halfway between the slider's "
        f"right stop ({math.degrees(arm.theta4_right_stop):.3f} deg) and the slider-crank "
        f"toggle ({math.degrees(toggle):.3f} deg), {margin * 1e3:.3f} mm of slider travel "
        "beyond the right stop: an impact that pushed the soft slider stop that far would flip "
        "the slider crank onto its other branch.",
    )
    builder.joint(rocker, "theta4_joint", -ccw, a.angles["theta4"],
                  range=_fmt([backstop, 0.5 * math.pi]), **{"class": "stop"})
    builder.bar(rocker, "rocker", pts["P"], pts["C"], bars * arm.l7, name="l7")
    builder.site(rocker, "rocker", "l7_C", pts["C"])

    builder.comment(
        arm_body,
        "Slider 7: slides along the arm; its travel (m) is 0 at the left stop and "
        f"{kin.arm.slider_stroke:.6g} m at the right stop (theta4 = "
        f"{math.degrees(arm.theta4_left_stop):.6g} -> {math.degrees(arm.theta4_right_stop):.6g} "
        "deg). The joint "
        "range is the pair of hard stops. Linear spring k = dynamics.slider_spring_stiffness "
        f"with a preload of {options.slider_preload:.6g} N towards the left stop: "
        "springref = -preload / k (SceneOptions.slider_preload).",
    )
    k_slider = params.dynamics.slider_spring_stiffness
    slider = builder.body(arm_body, "slider", pts["slider"], "arm", "stop")
    builder.joint(
        slider, "slider_joint", u, kind="slide", range=_fmt([0.0, kin.arm.slider_stroke]),
        stiffness=_fmt(k_slider), springref=_fmt(spring_reference(k_slider,
                                                                   options.slider_preload)),
    )
    ET.SubElement(slider, "geom", {
        "name": "slider_block", "type": "box", "size": "0.025 0.012 0.012",
        "mass": _fmt(options.slider_mass), "rgba": "0.7 0.2 0.2 1",
        "pos": _fmt(builder.local("slider", 0.5 * (pts["slider"] + pts["slider_pin_l11"]))),
        "xyaxes": _fmt(np.concatenate([u, [0.0, 1.0, 0.0]])),
    })
    builder.moving_mass += options.slider_mass
    l4 = builder.body(slider, "slider_coupler", pts["slider"], "slider")
    builder.joint(l4, "slider_coupler_joint", ccw)
    builder.bar(l4, "slider_coupler", pts["slider"], pts["C"], bars * arm.l4, name="l4")
    builder.site(l4, "slider_coupler", "l4_C", pts["C"])

    connects = [("l3_loop", "l3_C", "l7_C"), ("l4_loop", "l4_C", "l7_C")]
    return arm_body, slider, connects


def _gripper_input(
    builder: _Builder, arm_body: ET.Element, slider: ET.Element,
    connects: list[tuple[str, str, str]],
) -> None:
    """Add coupler l11, the bell crank, the pusher and its follower, couplers l15 (Sec. 2.3)."""
    a = builder.assembly
    options = builder.options
    pts = a.points
    ccw = a.o1.z  # world -y: counter-clockwise in the (x, up) view
    u = a.arm_axis
    gmass = options.gripper_link_mass
    builder.comment(
        slider,
        "Gripper coupler l11 from the slider pin (0, l10) of O2 to the bell crank (theta5).",
    )
    l11 = builder.body(slider, "gripper_coupler", pts["slider_pin_l11"], "slider")
    builder.joint(l11, "theta5_joint", ccw, a.angles["theta5"])
    builder.bar(l11, "gripper_coupler", pts["slider_pin_l11"], pts["bell_crank_joint"], gmass,
                "gripper_bar", name="l11")
    builder.site(l11, "gripper_coupler", "l11_end", pts["bell_crank_joint"])
    builder.comment(
        arm_body,
        "Bell crank l12-l13 (angle alpha) on the arm at (l9, 0) of O2; theta6 is clockwise "
        "positive in O2 (Eq. 10 writes l12 along (-cos theta6, sin theta6)).",
    )
    bell = builder.body(arm_body, "bell_crank", pts["bell_crank_pivot"], "arm")
    builder.joint(bell, "theta6_joint", -ccw, a.angles["theta6"])
    builder.bar(bell, "bell_crank", pts["bell_crank_pivot"], pts["bell_crank_joint"],
                0.5 * gmass, "gripper_bar", name="l12")
    builder.bar(bell, "bell_crank", pts["bell_crank_pivot"], pts["bell_crank_tip"],
                0.5 * gmass, "gripper_bar", name="l13")
    builder.site(bell, "bell_crank", "l12_end", pts["bell_crank_joint"])
    builder.site(bell, "bell_crank", "l13_tip", pts["bell_crank_tip"])

    builder.comment(
        arm_body,
        "Pusher (the approximated prismatic pair, Eq. 13): a slide along y3 whose qpos is h. "
        "The pin in the slot is a follower sliding along the arm (the slot's direction) on "
        "the pusher, plus a connect from the follower to the bell-crank tip; the connect "
        "leaves the rotation free, so no hinge is needed. Only h reaches the pusher, as in "
        "the model (assumption A2).",
    )
    pusher = builder.body(arm_body, "pusher", pts["pusher_slot"], "arm")
    builder.joint(pusher, "pusher_joint", a.o3.y, a.angles["h"], kind="slide")
    builder.bar(pusher, "pusher", pts["pusher_slot"], pts["drive_pin"], gmass, "gripper_bar",
                name="l14")
    follower = builder.body(pusher, "pusher_follower", pts["bell_crank_tip"], "pusher")
    builder.joint(follower, "pusher_slot_joint", u, kind="slide")
    ET.SubElement(follower, "geom", {"type": "sphere", "size": "0.004", "mass": "0.002",
                                     "rgba": "0.3 0.45 0.7 1"})
    builder.moving_mass += 0.002
    builder.site(follower, "pusher_follower", "slot_pin", pts["bell_crank_tip"])
    connects.extend([
        ("l11_loop", "l11_end", "l12_end"),
        ("slot_loop", "slot_pin", "l13_tip"),
    ])
    for side in ("left", "right"):
        frame = a.fingers[side].frame
        drive = builder.body(pusher, f"{side}_l15", pts["drive_pin"], "pusher", "finger_joint")
        builder.comment(
            drive, f"Drive coupler l15 to the middle of the {side} input link l16 (theta8)."
        )
        builder.joint(drive, f"{side}_theta8_joint", -frame.z, a.angles["theta8"])
        middle = a.fingers[side].points["input_middle"]
        builder.bar(drive, f"{side}_l15", pts["drive_pin"], middle, options.finger_link_mass,
                    "finger_bar", name=f"{side}_l15_geom")
        builder.site(drive, f"{side}_l15", f"{side}_l15_end", middle)
        connects.append((f"{side}_l15_loop", f"{side}_l15_end", f"{side}_l16_middle"))


def _palm(builder: _Builder, arm_body: ET.Element) -> ET.Element:
    """Add the palm plate in frame O3, rigid with the arm; return the palm body."""
    a = builder.assembly
    options = builder.options
    builder.comment(
        arm_body,
        "Palm (frame O3, rigid with the arm) carrying both fingers. The left finger is built "
        "in O3, the right one in O3 turned by pi about y3 (its mirror image in x3 = 0).",
    )
    palm = builder.body(arm_body, "palm", a.points["bell_crank_pivot"], "arm")
    ET.SubElement(palm, "geom", {
        "name": "palm_plate", "type": "box", "mass": _fmt(options.palm_mass),
        "size": _fmt([0.035, 0.006, 0.02]), "rgba": "0.3 0.45 0.7 1",
        "xyaxes": _fmt(np.concatenate([a.o3.x, a.o3.y])),
    })
    builder.moving_mass += options.palm_mass
    return palm


def _object(
    builder: _Builder, world: ET.Element, shape: ObjectShape, object_pos: FloatArray,
    friction: float,
) -> None:
    """Add the grasped object: a free body with one geom."""
    options = builder.options
    builder.comment(
        world,
        f"Object: {shape.description}; {shape.mass:.6g} kg. Phalanx-object friction "
        f"{friction:.6g} (Table 1's static value; MuJoCo has one coefficient per contact "
        "pair, so the dynamic 0.1 is not modelled).",
    )
    obj = ET.SubElement(world, "body", {"name": "object", "pos": _fmt(object_pos),
                                        "quat": _fmt(options.object_quat_wxyz)})
    ET.SubElement(obj, "freejoint", {"name": "object_joint"})
    geom = {"name": "object_geom", "class": "object", "type": shape.geom_type,
            "mass": _fmt(shape.mass)}
    if shape.vertices is not None:
        geom["mesh"] = f"{shape.name}_mesh"
    else:
        geom["size"] = _fmt(shape.size)
    if shape.name == "cylinder":
        geom["zaxis"] = "1 0 0"
    ET.SubElement(obj, "geom", geom)


def _contacts_and_loops(
    builder: _Builder, root: ET.Element, connects: list[tuple[str, str, str]]
) -> None:
    """Add the contact exclusions and the loop-closing connect equalities."""
    options = builder.options
    contact = ET.SubElement(root, "contact")
    builder.comment(
        contact,
        "Phalanges of one finger never touch each other: parent-child pairs are filtered by "
        "MuJoCo, proximal-distal here. Left and right phalanges do collide (the free finger "
        "would otherwise cross the other at the right stop, docs/model.md), unless "
        "fingers_collide is False.",
    )
    for side in ("left", "right"):
        ET.SubElement(contact, "exclude", {"body1": f"{side}_proximal",
                                           "body2": f"{side}_distal"})
    if not options.fingers_collide:
        builder.comment(contact, "fingers_collide = False: the fingers pass through each other.")
        for left in PHALANX_NAMES:
            for right in PHALANX_NAMES:
                ET.SubElement(contact, "exclude", {"body1": f"left_{left}",
                                                   "body2": f"right_{right}"})
    equality = ET.SubElement(root, "equality")
    builder.comment(
        equality,
        "Loop closures: each connect joins two sites that coincide at the initial "
        "configuration (arm ABCG and the slider crank at C, l11 at the bell crank, the pin "
        "in the slot, and per finger l15 at l16's middle, l23 at N, l24 at S).",
    )
    for name, site1, site2 in connects:
        ET.SubElement(equality, "connect", {"name": name, "site1": site1, "site2": site2})


def _actuators_sensors_keyframe(builder: _Builder, root: ET.Element) -> None:
    """Add the motor servo, the vehicle drive, the sensors and the home keyframe."""
    a = builder.assembly
    options = builder.options
    ctrl_low, ctrl_high = a.kinematics.arm.servo_range()
    actuator = ET.SubElement(root, "actuator")
    builder.comment(
        actuator,
        f"Motor at joint A: position servo (kp {options.motor_kp:.6g} N*m/rad, kv "
        f"{options.motor_kv:.6g} N*m*s/rad) limited to +-{options.motor_torque_limit:.6g} N*m "
        "(a 120 W DC motor through a gearbox); the speed limit "
        f"({options.motor_speed_limit:.6g} rad/s) is applied to the set-point by "
        "umlm_ros.sim.scene. ctrl is the target theta1 in rad. ctrlrange is the servo range "
        f"ArmKinematics.servo_range() ({math.degrees(ctrl_low):.3f} to "
        f"{math.degrees(ctrl_high):.3f} deg), inside topology 1's reach at both slider stops "
        "and short of the crank's dead point: a target at the dead point itself let the arm "
        "jam there, with more torque needed to lift it out than the motor has.",
    )
    ET.SubElement(actuator, "position", {
        "name": MOTOR_ACTUATOR, "joint": "theta1_joint", "kp": _fmt(options.motor_kp),
        "kv": _fmt(options.motor_kv), "ctrlrange": _fmt([ctrl_low, ctrl_high]),
        "forcerange": _fmt([-options.motor_torque_limit, options.motor_torque_limit]),
    })
    ET.SubElement(actuator, "velocity", {
        "name": VEHICLE_ACTUATOR, "joint": "vehicle_x_joint", "kv": _fmt(options.vehicle_kv),
        "ctrlrange": _fmt([-options.vehicle_speed_limit, options.vehicle_speed_limit]),
        "forcerange": _fmt([-options.vehicle_force_limit, options.vehicle_force_limit]),
    })
    sensor = ET.SubElement(root, "sensor")
    ET.SubElement(sensor, "actuatorfrc", {"name": MOTOR_TORQUE_SENSOR,
                                          "actuator": MOTOR_ACTUATOR})
    ET.SubElement(sensor, "jointlimitfrc", {"name": "slider_stop_force",
                                            "joint": "slider_joint"})
    keyframe = ET.SubElement(root, "keyframe")
    builder.comment(
        keyframe,
        "Reset with this key (mj_resetDataKeyframe): it holds the servo at the initial "
        "theta1; plain mj_resetData would set ctrl = 0 and swing the crank to theta1 = 0.",
    )
    ET.SubElement(keyframe, "key", {"name": HOME_KEYFRAME,
                                    "ctrl": _fmt([a.angles["theta1"], 0.0])})


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="write_scene",
        description="Write the UMLM MuJoCo scene (MJCF) generated from the parameters.",
    )
    parser.add_argument("--output", type=Path, default=Path("build/umlm_scene.xml"),
                        help="MJCF file to write (default: build/umlm_scene.xml)")
    parser.add_argument("--params-file", type=Path, action="append", default=None,
                        help="ROS 2 params file(s), may be repeated "
                             "(default: the packaged config/umlm.yaml)")
    parser.add_argument("--gripper-group", default=None, help="gripper group (A, B, ...)")
    parser.add_argument("--object", default="sphere", choices=OBJECT_NAMES,
                        help="grasped object (default: sphere)")
    parser.add_argument("--object-pos", type=float, nargs=3, default=None,
                        metavar=("X", "Y", "Z"),
                        help="position of the object's centre in the world, m")
    parser.add_argument("--support-height", type=float, default=None,
                        help="pedestal height under the object, m (default: the height that "
                             "puts the object at the grasp centre; 0: none)")
    parser.add_argument("--slider-preload", type=float, default=SceneOptions.slider_preload,
                        help="slider spring preload at the left stop, N")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Write the scene; ``python -m umlm_ros.sim.mjcf --output X.xml``. Returns the exit code."""
    args = _parser().parse_args(argv)
    try:
        params = load_parameters(args.params_file, args.gripper_group)
        xml = build_mjcf(
            params,
            object_name=args.object,
            object_pos=None if args.object_pos is None else tuple(args.object_pos),
            support_height=args.support_height,
            slider_preload=args.slider_preload,
        )
    except (ModelError, ValueError) as error:
        print(f"umlm_ros.sim.mjcf: {error}", file=sys.stderr)
        return 2
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(xml, encoding="utf-8")
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
