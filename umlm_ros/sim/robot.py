"""The UMLM robot in a ``mujoco.MjSpec``: vehicle, arm, gripper input, palm and fingers.

Everything that moves with the vehicle, its loop closures, its motor and vehicle drive, its
sensors and its home keyframe; the scene around it (ground, pedestal, object) is
:mod:`umlm_ros.sim.world`. Every length and angle comes from the assembly
(:func:`umlm_ros.sim.assembly.assemble`, the model layer's closed-form kinematics); the values
added here are the simulator's assumptions, fields of
:class:`~umlm_ros.sim.scene_options.SceneOptions`.

Modelling choices (also in the MJCF's header comment):

* Every body frame is parallel to the vehicle frame at the initial configuration, with its
  origin on its joint. Each joint's ``ref`` is its value at the initial configuration, so
  ``qpos`` reads the paper's angle directly (theta0, theta1, theta4, alpha1 ...), and
  ``mj_resetData`` starts with every loop closed.
* The arm is the real linkage: a spanning tree of hinges and slides, closed by ``connect``
  equalities between two sites that coincide at t = 0, with a tight ``solref`` (the loop error
  is measured by :meth:`umlm_ros.sim.scene.UMLMScene.loop_closure_errors`). Topology is not
  scripted: the slider sits between two joint-limit stops under its preloaded spring.
* Finger springs s1, s2 are joint stiffness with ``springref`` below the lower limit, so that
  at alpha = 0 they push against the stop with the preload tau_s (see :func:`spring_reference`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from umlm_ros.model.planar import FloatArray
from umlm_ros.sim.assembly import Frame
from umlm_ros.sim.scene_options import (
    ENVIRONMENT_BIT,
    HOME_KEYFRAME,
    MOTOR_ACTUATOR,
    MOTOR_TORQUE_SENSOR,
    PHALANX_BIT,
    PHALANX_NAMES,
    ROBOT_CLASS,
    VEHICLE_ACTUATOR,
)
from umlm_ros.sim.spec_builder import WORLD, SpecBuilder

LOOP_CLASS = "loop"
CHASSIS_HALF_SIZE = (0.3, 0.2, 0.05)
"""Half sizes of the vehicle's chassis box (x, y, z), m: a drawing, it collides with nothing."""
CHASSIS_CENTRE = (0.0, 0.0, 0.1)
"""Centre of the chassis box in the vehicle frame (origin on the ground), m."""
CHASSIS_TOP = CHASSIS_CENTRE[2] + CHASSIS_HALF_SIZE[2]
"""Height of the chassis' top, m: where the base columns under joints A and G stand."""


@dataclass
class RobotParts:
    """What the builder of the robot hands on: the loops to close, the chassis geom."""

    connects: list[tuple[str, str, str]] = field(default_factory=list)
    """(equality name, site 1, site 2) of every loop-closing connect."""
    chassis: mujoco.MjsGeom | None = None
    """The vehicle's chassis geom, whose mass makes up the system mass
    (:func:`set_chassis_mass`)."""


def spring_reference(stiffness: float, preload: float, rest: float = 0.0) -> float:
    """``springref`` that gives the spring force ``-preload`` at ``rest`` (qpos units).

    MuJoCo's passive spring force is ``-stiffness * (qpos - springref)``. A spring that pushes
    with ``preload`` towards smaller qpos at ``qpos = rest`` (against the lower stop) therefore
    has ``springref = rest - preload / stiffness``: it is "wound up" below the stop.
    """
    if not stiffness > 0.0:
        raise ValueError(f"stiffness = {stiffness!r} must be positive")
    return rest - preload / stiffness


def _solimp(current: FloatArray, dmin_dmax_width: tuple[float, float, float]) -> FloatArray:
    """MuJoCo's 5-value solimp with the first three replaced (midpoint and power kept)."""
    values = np.array(current, dtype=float)
    values[:3] = dmin_dmax_width
    return values


def _rgba(text: str) -> list[float]:
    return [float(value) for value in text.split()]


def add_defaults(builder: SpecBuilder, friction: float) -> None:
    """Add the robot's default class ``umlm`` and its classes (bars, phalanges, stops, sites).

    The robot's own defaults (no bar collides, joint damping, site group, loop solref) are in
    the class :data:`~umlm_ros.sim.scene_options.ROBOT_CLASS`, not in MuJoCo's root class
    ``main``, which stays the including scene's.
    """
    spec, options = builder.spec, builder.options
    root = spec.add_default(ROBOT_CLASS, spec.default)
    builder.note(
        "Linkage bars are visual and inertial only: contype = conaffinity = 0, so no bar "
        "collides with another bar, a phalanx or the object.",
    )
    root.geom.contype = 0
    root.geom.conaffinity = 0
    root.geom.group = 1
    root.joint.damping = [options.joint_damping, 0.0, 0.0]  # 4.x: polynomial
    root.site.group = 4
    timeconst = [options.timeconst, 1.0]
    solimp = options.constraint_solimp
    builder.note(
        f"Loop closures and hard stops: solref = ({options.timeconst:.15g} 1), 2 * timestep "
        "with critical damping, and solimp = "
        f"({' '.join(f'{v:.15g}' for v in solimp)}), nearly hard. With MuJoCo's defaults a "
        "four-bar opens by about 20 mm (../shared/notes/environment.md); "
        "test/sim/test_scene.py measures the loop error.",
    )
    root.equality.solref = timeconst
    root.equality.solimp = _solimp(root.equality.solimp, solimp)
    builder.note(
        "Phalanx contacts have condim 4: the sliding friction of Table 1 and MuJoCo's default "
        "torsional friction (0.005 m), so that a grasp resists turning about the line between "
        "its contacts. With condim 3 the irregular object turned 101 deg in the grasp as it was "
        "lifted, and fell (docs/simulation.md).",
    )
    capsule = mujoco.mjtGeom.mjGEOM_CAPSULE
    for name, radius, rgba in (("bar", 0.008, "0.55 0.57 0.6 1"),
                               ("gripper_bar", 0.004, "0.3 0.45 0.7 1"),
                               ("finger_bar", 0.002, "0.8 0.6 0.2 1")):
        bar = spec.add_default(name, root)
        bar.geom.type = capsule
        bar.geom.size = [radius, 0.0, 0.0]
        bar.geom.rgba = _rgba(rgba)
    phalanx = spec.add_default("phalanx", root)
    phalanx.geom.type = mujoco.mjtGeom.mjGEOM_BOX
    phalanx.geom.contype = PHALANX_BIT
    phalanx.geom.condim = 4
    phalanx.geom.conaffinity = PHALANX_BIT | ENVIRONMENT_BIT
    phalanx.geom.group = 2
    phalanx.geom.friction = [friction, 0.005, 0.0001]
    phalanx.geom.rgba = _rgba("0.85 0.35 0.25 1")
    loop = spec.add_default(LOOP_CLASS, root)
    loop.site.size = [0.003, loop.site.size[1], loop.site.size[2]]
    loop.site.rgba = _rgba("1 0 1 1")
    loop.site.group = 4
    stop = spec.add_default("stop", root)
    stop.joint.solref_limit = timeconst
    stop.joint.solimp_limit = _solimp(stop.joint.solimp_limit, solimp)
    finger_joint = spec.add_default("finger_joint", root)
    finger_joint.joint.damping = [options.finger_joint_damping, 0.0, 0.0]
    finger_joint.joint.armature = 1e-6
    finger_joint.joint.solref_limit = timeconst
    finger_joint.joint.solimp_limit = _solimp(finger_joint.joint.solimp_limit, solimp)


def add_vehicle(builder: SpecBuilder, parts: RobotParts) -> None:
    """Add the vehicle body on its slide with the base and the chassis geom."""
    a = builder.assembly
    options = builder.options
    params = a.params
    pts = a.points
    origin = np.array([options.vehicle_x, 0.0, 0.0])
    builder.note(
        "Vehicle: a slide along world x with a velocity actuator. It carries the base with "
        f"joint A (frame O1) at h_base = {params.vehicle.h_base:.6g} m and the arm pivot G "
        f"x_ofs = {params.vehicle.x_ofs:.6g} m behind the vehicle origin.",
    )
    builder.note(
        "vehicle_x_joint reads the vehicle origin's absolute world x (ref = the initial "
        "position) and stops at its travel, vehicle.travel_min and travel_max "
        f"([{params.vehicle.travel_min:.6g}, {params.vehicle.travel_max:.6g}] m), inside the "
        "ground plane.",
    )
    builder.body(WORLD, "vehicle", origin, ROBOT_CLASS)
    builder.joint("vehicle", "vehicle_x_joint", [1.0, 0.0, 0.0], options.vehicle_x,
                  kind="slide", cls="stop", damping=[0.0, 0.0, 0.0],
                  range=[params.vehicle.travel_min, params.vehicle.travel_max])
    parts.chassis = builder.geom(
        "vehicle", name="chassis", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(CHASSIS_HALF_SIZE),
        pos=list(CHASSIS_CENTRE), rgba=_rgba("0.25 0.25 0.3 1"),
    )
    builder.geom(
        "vehicle", "bar", name="base_column", size=[0.015, 0.0, 0.0], mass=0.0,
        fromto=np.concatenate([builder.local("vehicle", [pts["G"][0], 0, CHASSIS_TOP]),
                               builder.local("vehicle", pts["G"])]),
    )
    builder.geom(
        "vehicle", "bar", name="base_l0_l1", mass=0.0,
        fromto=np.concatenate([builder.local("vehicle", pts["A"]),
                               builder.local("vehicle", [pts["A"][0], 0, CHASSIS_TOP])]),
    )


def add_arm(builder: SpecBuilder, parts: RobotParts) -> None:
    """Add crank, coupler, arm rod, rocker, slider and slider coupler (Sec. 2.2)."""
    a = builder.assembly
    options = builder.options
    params = a.params
    arm, gi = params.arm, params.gripper_input
    kin = a.kinematics
    pts = a.points
    ccw = a.o1.z  # world -y: counter-clockwise in the (x, up) view
    bars = options.bar_linear_density

    builder.note("Motor crank l2 on joint A (theta1, counter-clockwise positive).")
    builder.body("vehicle", "crank", pts["A"])
    builder.joint("crank", "theta1_joint", ccw, a.angles["theta1"],
                  armature=options.motor_armature)
    builder.bar("crank", pts["A"], pts["B"], bars * arm.l2, name="l2")
    builder.body("crank", "coupler", pts["B"])
    builder.note("Coupler l3; theta2 is the exterior angle at B (docs/model.md).")
    builder.joint("coupler", "theta2_joint", ccw, a.angles["theta2"])
    builder.bar("coupler", pts["B"], pts["C"], bars * arm.l3, name="l3")
    builder.site("coupler", "l3_C", pts["C"])

    builder.note(
        "Arm rod l8 on the pivot G (theta0 from the downward vertical) with the slider rail "
        "and the palm; l7 turns about its end P (theta4, clockwise positive from the arm).",
    )
    builder.body("vehicle", "arm", pts["G"])
    if options.arm_pivot_friction > 0.0:
        builder.note("Dry friction at G: it holds theta0 while the slider travels "
                     "(calibrated, docs/simulation.md).")
    # solreffriction as stiff as the loops: MuJoCo's default lets a loaded dry-friction joint
    # creep, which would let the arm drift up or down during a grasp.
    pivot = builder.joint("arm", "theta0_joint", ccw, a.angles["theta0"],
                          frictionloss=options.arm_pivot_friction,
                          solref_friction=[options.timeconst, 1.0])
    pivot.solimp_friction = _solimp(pivot.solimp_friction, options.constraint_solimp)
    builder.bar("arm", pts["G"], pts["P"], bars * arm.l8, name="l8")
    u = a.arm_axis
    rail_end = pts["P"] + (kin.arm.slider_left + gi.l9_open) * u
    builder.bar("arm", pts["P"], rail_end,
                bars * float(np.linalg.norm(rail_end - pts["P"])), name="rail")
    builder.bar("arm", rail_end, pts["bell_crank_pivot"], bars * arm.l5,
                name="gripper_bracket")
    if options.arm_ballast_mass > 0.0:
        builder.geom(
            "arm", name="arm_ballast", type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[0.03, 0.0, 0.0], mass=options.arm_ballast_mass,
            rgba=_rgba("0.4 0.4 0.4 1"), pos=builder.local("arm", rail_end),
        )
    builder.body("arm", "rocker", pts["P"])
    toggle = kin.arm.slider_toggle_theta4
    backstop = 0.5 * (toggle + arm.theta4_right_stop)
    margin = float(kin.arm.slider_travel(toggle)) - kin.arm.slider_stroke
    builder.note(
        f"theta4 backstop at {math.degrees(backstop):.3f} deg, halfway between the slider's "
        f"right stop ({math.degrees(arm.theta4_right_stop):.3f} deg) and the slider-crank "
        f"toggle ({math.degrees(toggle):.3f} deg), {margin * 1e3:.3f} mm of slider travel "
        "beyond the right stop: an impact that pushed the soft slider stop that far would flip "
        "the slider crank onto its other branch.",
    )
    builder.joint("rocker", "theta4_joint", -ccw, a.angles["theta4"], cls="stop",
                  range=[backstop, 0.5 * math.pi])
    builder.bar("rocker", pts["P"], pts["C"], bars * arm.l7, name="l7")
    builder.site("rocker", "l7_C", pts["C"])

    builder.note(
        "Slider 7: slides along the arm; its travel (m) is 0 at the left stop and "
        f"{kin.arm.slider_stroke:.6g} m at the right stop (theta4 = "
        f"{math.degrees(arm.theta4_left_stop):.6g} -> {math.degrees(arm.theta4_right_stop):.6g} "
        "deg). The joint "
        "range is the pair of hard stops. Linear spring k = dynamics.slider_spring_stiffness "
        f"with a preload of {options.slider_preload:.6g} N towards the left stop: "
        "springref = -preload / k (SceneOptions.slider_preload).",
    )
    k_slider = params.dynamics.slider_spring_stiffness
    builder.body("arm", "slider", pts["slider"], "stop")
    builder.joint(
        "slider", "slider_joint", u, kind="slide", range=[0.0, kin.arm.slider_stroke],
        stiffness=[k_slider, 0.0, 0.0],
        springref=spring_reference(k_slider, options.slider_preload),
    )
    builder.geom(
        "slider", name="slider_block", type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.025, 0.012, 0.012], mass=options.slider_mass, rgba=_rgba("0.7 0.2 0.2 1"),
        pos=builder.local("slider", 0.5 * (pts["slider"] + pts["slider_pin_l11"])),
        xyaxes=np.concatenate([u, [0.0, 1.0, 0.0]]),
    )
    builder.body("slider", "slider_coupler", pts["slider"])
    builder.joint("slider_coupler", "slider_coupler_joint", ccw)
    builder.bar("slider_coupler", pts["slider"], pts["C"], bars * arm.l4, name="l4")
    builder.site("slider_coupler", "l4_C", pts["C"])

    parts.connects.extend([("l3_loop", "l3_C", "l7_C"), ("l4_loop", "l4_C", "l7_C")])


def add_gripper_input(builder: SpecBuilder, parts: RobotParts) -> None:
    """Add coupler l11, the bell crank, the pusher and its follower, couplers l15 (Sec. 2.3)."""
    a = builder.assembly
    options = builder.options
    pts = a.points
    ccw = a.o1.z  # world -y: counter-clockwise in the (x, up) view
    u = a.arm_axis
    gmass = options.gripper_link_mass
    builder.note(
        "Gripper coupler l11 from the slider pin (0, l10) of O2 to the bell crank (theta5).",
    )
    builder.body("slider", "gripper_coupler", pts["slider_pin_l11"])
    builder.joint("gripper_coupler", "theta5_joint", ccw, a.angles["theta5"])
    builder.bar("gripper_coupler", pts["slider_pin_l11"], pts["bell_crank_joint"], gmass,
                "gripper_bar", name="l11")
    builder.site("gripper_coupler", "l11_end", pts["bell_crank_joint"])
    builder.note(
        "Bell crank l12-l13 (angle alpha) on the arm at (l9, 0) of O2; theta6 is clockwise "
        "positive in O2 (Eq. 10 writes l12 along (-cos theta6, sin theta6)).",
    )
    builder.body("arm", "bell_crank", pts["bell_crank_pivot"])
    builder.joint("bell_crank", "theta6_joint", -ccw, a.angles["theta6"])
    builder.bar("bell_crank", pts["bell_crank_pivot"], pts["bell_crank_joint"], 0.5 * gmass,
                "gripper_bar", name="l12")
    builder.bar("bell_crank", pts["bell_crank_pivot"], pts["bell_crank_tip"], 0.5 * gmass,
                "gripper_bar", name="l13")
    builder.site("bell_crank", "l12_end", pts["bell_crank_joint"])
    builder.site("bell_crank", "l13_tip", pts["bell_crank_tip"])

    builder.note(
        "Pusher (the approximated prismatic pair, Eq. 13): a slide along y3 whose qpos is h. "
        "The pin in the slot is a follower sliding along the arm (the slot's direction) on "
        "the pusher, plus a connect from the follower to the bell-crank tip; the connect "
        "leaves the rotation free, so no hinge is needed. Only h reaches the pusher, as in "
        "the model (assumption A2).",
    )
    builder.body("arm", "pusher", pts["pusher_slot"])
    builder.joint("pusher", "pusher_joint", a.o3.y, a.angles["h"], kind="slide")
    builder.bar("pusher", pts["pusher_slot"], pts["drive_pin"], gmass, "gripper_bar",
                name="l14")
    builder.body("pusher", "pusher_follower", pts["bell_crank_tip"])
    builder.joint("pusher_follower", "pusher_slot_joint", u, kind="slide")
    builder.geom("pusher_follower", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.004, 0.0, 0.0],
                 mass=0.002, rgba=_rgba("0.3 0.45 0.7 1"))
    builder.site("pusher_follower", "slot_pin", pts["bell_crank_tip"])
    parts.connects.extend([
        ("l11_loop", "l11_end", "l12_end"),
        ("slot_loop", "slot_pin", "l13_tip"),
    ])
    for side in ("left", "right"):
        frame = a.fingers[side].frame
        builder.body("pusher", f"{side}_l15", pts["drive_pin"], "finger_joint")
        builder.note(f"Drive coupler l15 to the middle of the {side} input link l16 (theta8).")
        builder.joint(f"{side}_l15", f"{side}_theta8_joint", -frame.z, a.angles["theta8"])
        middle = a.fingers[side].points["input_middle"]
        builder.bar(f"{side}_l15", pts["drive_pin"], middle, options.finger_link_mass,
                    "finger_bar", name=f"{side}_l15_geom")
        builder.site(f"{side}_l15", f"{side}_l15_end", middle)
        parts.connects.append((f"{side}_l15_loop", f"{side}_l15_end", f"{side}_l16_middle"))


def add_palm(builder: SpecBuilder) -> None:
    """Add the palm plate in frame O3, rigid with the arm."""
    a = builder.assembly
    options = builder.options
    builder.note(
        "Palm (frame O3, rigid with the arm) carrying both fingers. The left finger is built "
        "in O3, the right one in O3 turned by pi about y3 (its mirror image in x3 = 0).",
    )
    builder.body("arm", "palm", a.points["bell_crank_pivot"])
    builder.geom(
        "palm", name="palm_plate", type=mujoco.mjtGeom.mjGEOM_BOX, mass=options.palm_mass,
        size=[0.035, 0.006, 0.02], rgba=_rgba("0.3 0.45 0.7 1"),
        xyaxes=np.concatenate([a.o3.x, a.o3.y]),
    )


def _phalanx_box(
    builder: SpecBuilder, body: str, start: FloatArray, end: FloatArray, normal: FloatArray,
    name: str,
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
    builder.geom(
        body, "phalanx", name=name, size=half, mass=mass,
        pos=builder.local(body, 0.5 * (start + end)),
        xyaxes=np.concatenate([x_axis, y_axis]),
    )


def add_finger(builder: SpecBuilder, side: str, parts: RobotParts) -> None:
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
    builder.note(f"{side} finger: input link l16 and loop-1 coupler l23 (Eq. 20)")
    builder.body("palm", f"{side}_input_link", p["mcp"], "finger_joint")
    builder.joint(f"{side}_input_link", f"{side}_theta9_joint", axis, a.angles["theta9"])
    builder.bar(f"{side}_input_link", p["mcp"], p["K"], link_mass, "finger_bar")
    builder.site(f"{side}_input_link", f"{side}_l16_middle", p["input_middle"])
    builder.body(f"{side}_input_link", f"{side}_l23", p["K"])
    builder.joint(f"{side}_l23", f"{side}_l23_joint", axis)
    builder.bar(f"{side}_l23", p["K"], p["N"], link_mass, "finger_bar")
    builder.site(f"{side}_l23", f"{side}_l23_N", p["N"])

    builder.note(f"{side} finger: phalanges l18, l19, l20 and links l21, l24, l22")
    builder.body("palm", f"{side}_proximal", p["mcp"], "finger_joint")
    builder.joint(f"{side}_proximal", f"{side}_alpha1_joint", axis, a.angles["alpha1"])
    _phalanx_box(builder, f"{side}_proximal", p["mcp"], p["pip"], axis,
                 f"{side}_proximal_geom")
    builder.body(f"{side}_proximal", f"{side}_l21", p["pip"])
    builder.joint(f"{side}_l21", f"{side}_psi2_joint", axis, a.angles["psi2"])
    builder.bar(f"{side}_l21", p["pip"], p["N"], link_mass, "finger_bar")
    builder.site(f"{side}_l21", f"{side}_l21_N", p["N"])
    builder.body(f"{side}_l21", f"{side}_l24", p["N"])
    builder.joint(f"{side}_l24", f"{side}_l24_joint", axis)
    builder.bar(f"{side}_l24", p["N"], p["S"], link_mass, "finger_bar")
    builder.site(f"{side}_l24", f"{side}_l24_S", p["S"])

    alpha_range = [0.0, fg.alpha_max]
    builder.body(f"{side}_proximal", f"{side}_middle", p["pip"])
    builder.note(
        f"{side} middle phalanx, spring s1: k1 = {group.k1:.6g} N*m/rad, preload tau_s1 = "
        f"{group.tau_s1:.6g} N*m against the stop alpha2 = 0: springref = -tau_s1 / k1.",
    )
    builder.joint(
        f"{side}_middle", f"{side}_alpha2_joint", axis, range=alpha_range,
        stiffness=[group.k1, 0.0, 0.0],
        springref=spring_reference(group.k1, group.tau_s1),
    )
    _phalanx_box(builder, f"{side}_middle", p["pip"], p["dip"], axis, f"{side}_middle_geom")
    builder.body(f"{side}_middle", f"{side}_distal", p["dip"])
    builder.note(
        f"{side} distal phalanx, spring s2: k2 = {group.k2:.6g} N*m/rad, preload tau_s2 = "
        f"{group.tau_s2:.6g} N*m; l22 (R to S) is rigid with the distal phalanx (Eq. 26).",
    )
    builder.joint(
        f"{side}_distal", f"{side}_alpha3_joint", axis, range=alpha_range,
        stiffness=[group.k2, 0.0, 0.0],
        springref=spring_reference(group.k2, group.tau_s2),
    )
    _phalanx_box(builder, f"{side}_distal", p["dip"], p["tip"], axis, f"{side}_distal_geom")
    builder.bar(f"{side}_distal", p["dip"], p["S"], link_mass, "finger_bar")
    builder.site(f"{side}_distal", f"{side}_l22_S", p["S"])
    parts.connects.extend([
        (f"{side}_l23_loop", f"{side}_l23_N", f"{side}_l21_N"),
        (f"{side}_l24_loop", f"{side}_l24_S", f"{side}_l22_S"),
    ])


def add_robot(builder: SpecBuilder) -> RobotParts:
    """Add the vehicle with the arm, the gripper input, the palm and both fingers.

    Returns the loops still to close (:func:`add_contacts_and_loops`) and the chassis geom.
    """
    parts = RobotParts()
    add_vehicle(builder, parts)
    add_arm(builder, parts)
    add_gripper_input(builder, parts)
    add_palm(builder)
    for side in ("left", "right"):
        add_finger(builder, side, parts)
    return parts


def add_contacts_and_loops(builder: SpecBuilder, parts: RobotParts) -> None:
    """Add the contact exclusions and the loop-closing connect equalities."""
    spec, options = builder.spec, builder.options
    builder.note(
        "Phalanges of one finger never touch each other: parent-child pairs are filtered by "
        "MuJoCo, proximal-distal here. Left and right phalanges do collide (the free finger "
        "would otherwise cross the other at the right stop, docs/model.md), unless "
        "fingers_collide is False.",
    )
    for side in ("left", "right"):
        spec.add_exclude(bodyname1=f"{side}_proximal", bodyname2=f"{side}_distal")
    if not options.fingers_collide:
        builder.note("fingers_collide = False: the fingers pass through each other.")
        for left in PHALANX_NAMES:
            for right in PHALANX_NAMES:
                spec.add_exclude(bodyname1=f"left_{left}", bodyname2=f"right_{right}")
    builder.note(
        "Loop closures: each connect joins two sites that coincide at the initial "
        "configuration (arm ABCG and the slider crank at C, l11 at the bell crank, the pin "
        "in the slot, and per finger l15 at l16's middle, l23 at N, l24 at S).",
    )
    robot_class = builder.default(ROBOT_CLASS, WORLD)
    for name, site1, site2 in parts.connects:
        spec.add_equality(default=robot_class, name=name, type=mujoco.mjtEq.mjEQ_CONNECT,
                          objtype=mujoco.mjtObj.mjOBJ_SITE, name1=site1, name2=site2)


def add_actuators_sensors_keyframe(builder: SpecBuilder) -> None:
    """Add the motor servo, the vehicle drive, the sensors and the home keyframe."""
    a = builder.assembly
    spec, options = builder.spec, builder.options
    ctrl_low, ctrl_high = a.kinematics.arm.servo_range()
    builder.note(
        f"Motor at joint A: position servo (kp {options.motor_kp:.6g} N*m/rad, kv "
        f"{options.motor_kv:.6g} N*m*s/rad) limited to +-{options.motor_torque_limit:.6g} N*m "
        "(a 120 W DC motor through a gearbox), built as MuJoCo's intvelocity actuator: its "
        "activation is the servo's set-point theta1 (rad), ctrl is the set-point's speed "
        f"(rad/s, ctrlrange +-{options.motor_speed_limit:.6g}, the speed limit) and actearly "
        "makes a step's force use the set-point at the step's end, so the set-point ramps "
        "towards a target inside MuJoCo and a block of steps is one mj_step call "
        "(umlm_ros.sim.scene lands it on the target exactly). actrange is the servo range "
        f"ArmKinematics.servo_range() ({math.degrees(ctrl_low):.3f} to "
        f"{math.degrees(ctrl_high):.3f} deg), inside topology 1's reach at both slider stops "
        "and short of the crank's dead point: a target at the dead point itself let the arm "
        "jam there, with more torque needed to lift it out than the motor has.",
    )
    joint = mujoco.mjtTrn.mjTRN_JOINT
    robot_class = builder.default(ROBOT_CLASS, WORLD)
    motor = spec.add_actuator(default=robot_class, name=MOTOR_ACTUATOR, trntype=joint,
                              target="theta1_joint",
                              ctrlrange=[-options.motor_speed_limit, options.motor_speed_limit],
                              forcerange=[-options.motor_torque_limit,
                                          options.motor_torque_limit])
    motor.set_to_intvelocity(kp=options.motor_kp, kv=options.motor_kv)
    motor.actlimited = mujoco.mjtLimited.mjLIMITED_TRUE
    motor.actrange = [ctrl_low, ctrl_high]
    motor.actearly = 1
    drive = spec.add_actuator(default=robot_class, name=VEHICLE_ACTUATOR, trntype=joint,
                              target="vehicle_x_joint", ctrlrange=[-options.vehicle_speed_limit,
                                         options.vehicle_speed_limit],
                              forcerange=[-options.vehicle_force_limit,
                                          options.vehicle_force_limit])
    drive.set_to_velocity(kv=options.vehicle_kv)
    spec.add_sensor(name=MOTOR_TORQUE_SENSOR, type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                    objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=MOTOR_ACTUATOR)
    spec.add_sensor(name="slider_stop_force", type=mujoco.mjtSensor.mjSENS_JOINTLIMITFRC,
                    objtype=mujoco.mjtObj.mjOBJ_JOINT, objname="slider_joint")
    builder.note(
        "Reset with the key 'home' (mj_resetDataKeyframe): its act holds the servo's "
        "set-point at the initial theta1 and its ctrl (both speeds) is 0; plain mj_resetData "
        "would set the set-point to 0 and swing the crank to theta1 = 0.",
    )
    spec.add_key(name=HOME_KEYFRAME, ctrl=[0.0, 0.0], act=[a.angles["theta1"]])



def moving_mass(model: mujoco.MjModel) -> float:
    """Mass that moves relative to the vehicle (arm, gripper, fingers), kg, from ``model``.

    The sum of the subtree masses of the vehicle body's children, as MuJoCo compiled them.
    """
    vehicle = model.body("vehicle").id
    children = [body for body in range(1, model.nbody)
                if body != vehicle and model.body_parentid[body] == vehicle]
    return float(sum(model.body_subtreemass[body] for body in children))


def set_chassis_mass(builder: SpecBuilder, parts: RobotParts, system_mass: float) -> float:
    """Give the chassis the rest of ``system_mass`` (kg) beyond the moving parts; return it.

    The moving mass is read from the compiled spec (:func:`moving_mass`), so that every geom's
    mass counts once, as MuJoCo counts it, and nothing is added up by hand.

    Raises
    ------
    ValueError
        If the moving parts weigh ``system_mass`` or more.
    """
    if parts.chassis is None:
        raise ValueError("the robot has no chassis geom yet (add_vehicle)")
    parts.chassis.mass = system_mass  # a placeholder: the vehicle body needs a mass to compile
    moving = moving_mass(builder.spec.compile())
    chassis_mass = system_mass - moving
    if chassis_mass <= 0.0:
        raise ValueError(
            f"the moving parts weigh {moving:.3f} kg, more than "
            f"dynamics.system_mass = {system_mass} kg"
        )
    parts.chassis.mass = chassis_mass
    builder.note(
        f"Chassis mass {chassis_mass:.4g} kg: dynamics.system_mass minus the "
        f"{moving:.4g} kg of the arm and gripper (the compiled subtree masses)."
    )
    return chassis_mass
