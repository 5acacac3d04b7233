"""The simulator's own settings (:class:`SceneOptions`) and the names other modules look up.

Everything the parameters file does not hold: masses, motor, contact and solver settings, and
where the object stands; each field says why it has its value. The names (actuators, sensor,
keyframe, phalanges, collision bits) are the contract between the scene builder
(:mod:`umlm_ros.sim.mjcf`) and its readers (:mod:`umlm_ros.sim.scene`,
:mod:`umlm_ros.sim.readout`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from umlm_ros.model.grasp import DEFAULT_FINGER_CLEARANCE
from umlm_ros.sim.objects import OBJECT_NAMES

# Collision bits (contype / conaffinity). Two geoms collide if either's contype shares a bit
# with the other's conaffinity.
ENVIRONMENT_BIT = 1  # ground, pedestal and the object
PHALANX_BIT = 2  # the six phalanges

MOTOR_ACTUATOR = "theta1_motor"
VEHICLE_ACTUATOR = "vehicle_x_drive"
MOTOR_TORQUE_SENSOR = "theta1_torque"
HOME_KEYFRAME = "home"
ROBOT_CLASS = "umlm"
"""Default class of the robot: every robot default hangs below it, and the vehicle body (the
robot's root) has it as its childclass, so that a scene that includes the robot keeps its own
root defaults (MuJoCo Menagerie's pattern)."""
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
    support_width: float = 0.050
    """Side of the pedestal's square section, m: narrower than the Table 1 objects (100 mm
    across, the prism 64 mm), so that the fingers close under them. Under a smaller object
    the middle phalanges strike it (docs/simulation.md, "The grasp envelope")."""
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
    grasp pose (``umlm_ros.model.grasp_poses.GRASP_POSES``: 153.8 deg, the cylinder 110 deg)."""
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
            "palm_mass", "phalanx_density", "support_width",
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
