"""How the metamorphosis depends on the three constants the paper does not name.

The simulator gets the paper's order (the slider travels first, the arm lifts only after the
slider locks) from three tuned values: 55 N*m of dry friction at the arm pivot G
(``SceneOptions.arm_pivot_friction``), the 4 kg ballast on the arm
(``SceneOptions.arm_ballast_mass``) and the slider's right stop at theta4 = 27 deg
(``arm.theta4_right_stop`` in config/umlm.yaml). This script varies each alone around its
value, the others at their defaults, and runs the calibration experiment of issue 4 for each:
the sphere of Table 1 with gripper group B, descend to the pre-grasp pose, then ramp the
motor's torque limit at 1 N*m/s (:func:`umlm_ros.sim.calibration.run_torque_ramp`). It
reports the torque at which the slider starts, at which it locks (reaches its right stop, or
comes to rest short of it), at which the loaded arm lifts (theta0 up 1 deg), theta0's drift
before the lock, and whether the paper's order holds (start, lock, lift, with theta0 held
within 0.1 deg until the lock).

``--mechanisms`` also puts a part at G in place of the friction: a one-way clutch that lets the
arm rise but not fall, and a latch released by the slider at its right stop (with 0 and 4 kg).

Run ``python design/metamorphosis_sensitivity.py`` (about 35 s, 45 s with ``--mechanisms``:
one ramp per row, one after another); ``--markdown`` prints the tables of docs/simulation.md
("The three tuned constants: sensitivity and what to buy"); ``--constant`` runs one
constant's rows only.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

from umlm_ros.model import UMLMParameters, load_parameters
from umlm_ros.model.errors import KinematicsError
from umlm_ros.model.parameters import validate
from umlm_ros.sim.calibration import (
    HOLD_TOLERANCE,
    LIFT_ANGLE,
    SLIDER_MOVED,
    RampThresholds,
    TorqueRamp,
    ramp_thresholds,
    run_torque_ramp,
)
from umlm_ros.sim.scene import UMLMScene
from umlm_ros.sim.scene_options import SceneOptions

OBJECT_NAME = "sphere"
GRIPPER_GROUP = "B"
MAX_TORQUE = SceneOptions().motor_torque_limit
"""The ramp ends at the motor's peak torque, N*m (60 N*m), if the arm has not lifted by then."""


@dataclass(frozen=True)
class Constant:
    """One tuned constant: how it is named, its unit in the table and the values tried.

    ``values`` are in the table's unit (N*m, kg, deg); ``default`` is the simulator's.
    """

    name: str
    label: str
    unit: str
    default: float
    values: tuple[float, ...]


def _default_right_stop_deg() -> float:
    return math.degrees(load_parameters().arm.theta4_right_stop)


CONSTANTS = {
    "friction": Constant(
        "friction", "friction at G (`arm_pivot_friction`)", "N·m",
        SceneOptions().arm_pivot_friction, (35.0, 45.0, 47.0, 48.0, 50.0, 55.0, 60.0, 70.0),
    ),
    "ballast": Constant(
        "ballast", "ballast (`arm_ballast_mass`)", "kg",
        SceneOptions().arm_ballast_mass, (0.0, 2.0, 3.0, 4.0, 5.0, 6.0),
    ),
    "stop": Constant(
        "stop", "right stop (`arm.theta4_right_stop`)", "°",
        round(_default_right_stop_deg(), 6), (20.0, 23.0, 25.0, 26.6, 27.0, 28.0, 30.0, 32.0),
    ),
}
"""The three constants and the values tried. Right stops below 26.6 deg do not assemble with
the gripper input of config/umlm.yaml (its pusher passes its dead point at 1.04 x the 27 deg
stroke: docs/simulation.md, "Holding heavy objects"); they are tried all the same, and the
table says so."""


@dataclass(frozen=True)
class Case:
    """One row: a constant at one value (table unit), the ramp's thresholds and the stroke.

    ``thresholds`` is None when the mechanism does not assemble (``error`` says why);
    ``stroke`` is the slider's travel between its stops (m), ``slider_at_lift`` its travel
    when the arm lifted (m, None if it did not); ``wrap`` the smaller of the two fingers'
    alpha2 and of their alpha3 at the lock (rad, None without a lock): how far the fingers
    had closed round the sphere; ``max_torque`` where the ramp was to end (N*m).
    """

    constant: Constant
    value: float
    thresholds: RampThresholds | None
    stroke: float | None
    slider_at_lift: float | None
    wrap: tuple[float, float] | None = None
    max_torque: float = MAX_TORQUE
    error: str | None = None

    @property
    def order_holds(self) -> bool:
        """Whether the paper's order holds (:attr:`RampThresholds.order_holds`)."""
        return self.thresholds is not None and self.thresholds.order_holds


def case_settings(constant: Constant, value: float) -> tuple[UMLMParameters, dict[str, float]]:
    """Return the parameters and scene options of one row (the others at their defaults).

    Raises
    ------
    ValueError
        If ``value`` is not finite.
    """
    if not math.isfinite(value):
        raise ValueError(f"value = {value!r} of {constant.name} is not finite")
    params = load_parameters(gripper_group=GRIPPER_GROUP)
    options: dict[str, float] = {}
    if constant.name == "friction":
        options["arm_pivot_friction"] = value
    elif constant.name == "ballast":
        options["arm_ballast_mass"] = value
    elif constant.name == "stop":
        arm = replace(params.arm, theta4_right_stop=math.radians(value))
        params = validate(replace(params, arm=arm))
    else:
        raise ValueError(f"constant = {constant.name!r} is not one of {', '.join(CONSTANTS)}")
    return params, options


def run_case(constant: Constant, value: float, max_torque: float = MAX_TORQUE) -> Case:
    """Run the torque ramp of one row (:func:`run_torque_ramp`, the sphere, group B)."""
    params, options = case_settings(constant, value)
    try:
        ramp = run_torque_ramp(max_torque, OBJECT_NAME, params, **options)
    except KinematicsError as error:
        return Case(constant, value, None, None, None, max_torque=max_torque, error=str(error))
    return _case(constant, value, ramp, max_torque)


def _case(constant: Constant, value: float, ramp: TorqueRamp, max_torque: float) -> Case:
    found = ramp_thresholds(ramp)
    at_lift = None if found.lift_index is None else ramp.states[found.lift_index]["slider"]
    wrap = None
    if found.lock_index is not None:
        q = ramp.states[found.lock_index]
        wrap = tuple(min(q[f"{side}_{joint}"] for side in ("left", "right"))
                     for joint in ("alpha2", "alpha3"))
    return Case(constant, value, found, ramp.stroke, at_lift, wrap, max_torque)


def sensitivity(
    names: Sequence[str] = tuple(CONSTANTS), max_torque: float = MAX_TORQUE,
    progress: bool = False,
) -> list[Case]:
    """Every row of the named constants, in order; the default settings run once."""
    cases: list[Case] = []
    default: Case | None = None
    for name in names:
        constant = CONSTANTS[name]
        for value in constant.values:
            if math.isclose(value, constant.default) and default is not None:
                cases.append(replace(default, constant=constant, value=value))
                continue
            case = run_case(constant, value, max_torque)
            if math.isclose(value, constant.default):
                default = case
            cases.append(case)
            if progress:
                print(f"  {describe(case)}", file=sys.stderr)
    return cases


LATCH_TORQUE = 500.0
"""Holding torque of the modelled latch at G, N*m: far above any load on it (about 50 N*m)."""


def _latch() -> Callable[[UMLMScene], None]:
    """Return a latch at G: theta0 held from the pre-grasp pose until the lock, then free.

    Modelled as dry friction of ``LATCH_TORQUE`` at G (``dof_frictionloss``, changed at run
    time) that drops to zero once the slider is within ``SLIDER_MOVED`` of its right stop, as a
    pawl or a brake tripped by the slider carriage at its stop would.
    """
    released = False

    def hook(scene: UMLMScene) -> None:
        nonlocal released
        model = scene.model
        dof = int(model.joint("theta0_joint").dofadr[0])
        stroke = float(model.jnt_range[model.joint("slider_joint").id][1])
        if not released and scene.joint_position("slider") > stroke - SLIDER_MOVED:
            released = True
        model.dof_frictionloss[dof] = 0.0 if released else LATCH_TORQUE

    return hook


def _one_way_clutch() -> Callable[[UMLMScene], None]:
    """Return a one-way clutch (ratchet) at G that lets the arm rise but not fall.

    Modelled as a lower joint limit on theta0 that follows the arm up from the pre-grasp pose.
    """
    low = math.inf

    def hook(scene: UMLMScene) -> None:
        nonlocal low
        model = scene.model
        joint = model.joint("theta0_joint").id
        theta0 = scene.joint_position("theta0")
        low = theta0 if not math.isfinite(low) else max(low, theta0)
        model.jnt_limited[joint] = 1
        model.jnt_range[joint] = (low - 1e-4, math.pi)

    return hook


@dataclass(frozen=True)
class Mechanism:
    """A part at G that might replace the tuned friction: a label and its model (a hook)."""

    name: str
    label: str
    hook: Callable[[], Callable[[UMLMScene], None]]


MECHANISMS = {
    "one-way": Mechanism(
        "one-way", "one-way clutch: holds θ0 against descent only, no friction",
        _one_way_clutch,
    ),
    "latch": Mechanism(
        "latch", "latch released by the slider at its right stop, no friction", _latch,
    ),
}
MECHANISM_BALLASTS = (0.0, 4.0)
"""Ballasts tried with each mechanism, kg."""


def run_mechanism(mechanism: Mechanism, ballast: float, max_torque: float = MAX_TORQUE) -> Case:
    """Run the torque ramp with ``mechanism`` at G instead of the friction (the sphere, B)."""
    constant = Constant(mechanism.name, mechanism.label, "kg ballast",
                        SceneOptions().arm_ballast_mass, MECHANISM_BALLASTS)
    ramp = run_torque_ramp(
        max_torque, OBJECT_NAME, load_parameters(gripper_group=GRIPPER_GROUP),
        ramp_hook=mechanism.hook(), arm_pivot_friction=0.0, arm_ballast_mass=ballast,
    )
    return _case(constant, ballast, ramp, max_torque)


def mechanisms(max_torque: float = MAX_TORQUE, progress: bool = False) -> list[Case]:
    """Every mechanism with every ballast of ``MECHANISM_BALLASTS``."""
    cases = []
    for mechanism in MECHANISMS.values():
        for ballast in MECHANISM_BALLASTS:
            cases.append(run_mechanism(mechanism, ballast, max_torque))
            if progress:
                print(f"  {describe(cases[-1])}", file=sys.stderr)
    return cases


def _torque(value: float | None) -> str:
    return "—" if value is None else f"{value:.1f}"


def verdict(case: Case) -> str:
    """Whether the paper's order holds and, if not, why (one line)."""
    found = case.thresholds
    if found is None:
        if case.error is not None and "dead point" in case.error:
            return "does not assemble: the gripper input passes its dead point"
        return f"does not assemble: {case.error}"
    if found.start_index is None:
        if found.lift_index is not None:
            return "no: the arm lifted before the slider moved"
        return "no: the slider never moved"
    if found.start_index == 0:
        return "no: the slider slipped in the descent"
    if found.lift_index is None:
        return f"no: the arm did not lift by {case.max_torque:g} N·m"
    if found.lock_index is None or found.lift_index <= found.lock_index:
        travel = case.slider_at_lift * 1e3 if case.slider_at_lift is not None else math.nan
        return (f"no: the arm lifted first, the slider at {travel:.1f} of "
                f"{case.stroke * 1e3:.1f} mm")
    if found.theta0_drift > HOLD_TOLERANCE:
        return f"no: θ0 drifted {math.degrees(found.theta0_drift):.3f}° before the lock"
    where = "at the stop" if found.lock_at_stop else "short of the stop"
    return f"yes (locks {where})"


def _wrap(case: Case) -> str:
    if case.wrap is None:
        return "—"
    return "/".join(f"{math.degrees(angle):.0f}" for angle in case.wrap)


def _value(case: Case) -> str:
    text = f"{case.value:g} {case.constant.unit}".replace(" °", "°")
    return f"**{text}**" if math.isclose(case.value, case.constant.default) else text


def table_row(case: Case) -> str:
    """One markdown row: constant, value, stroke, start, lock, wrap, lift, drift, order."""
    found = case.thresholds
    stroke = "—" if case.stroke is None else f"{case.stroke * 1e3:.1f}"
    if found is None:
        cells = [case.constant.label, _value(case), stroke, *["—"] * 5, verdict(case)]
    else:
        drift = "—" if found.theta0_drift is None else f"{math.degrees(found.theta0_drift):.3f}"
        cells = [case.constant.label, _value(case), stroke, _torque(found.start_torque),
                 _torque(found.lock_torque), _wrap(case), _torque(found.lift_torque), drift,
                 verdict(case)]
    return "| " + " | ".join(cells) + " |"


TABLE_HEADER = (
    "| {first} | value | stroke (mm) | slider starts (N·m) | slider locks (N·m) "
    "| α2/α3 at the lock (°) | arm lifts, θ0 up 1° (N·m) | θ0 drift before the lock (°) "
    "| paper's order |\n"
    "|---|---|---|---|---|---|---|---|---|"
)


def markdown_table(cases: Sequence[Case], first: str = "constant") -> str:
    """Return a table of docs/simulation.md (bold: the simulator's default value).

    ``first`` heads the first column: ``constant`` for the sensitivity table, ``at G`` for the
    mechanisms'.
    """
    header = TABLE_HEADER.format(first=first)
    return "\n".join([header, *(table_row(case) for case in cases)])


def describe(case: Case) -> str:
    """One line of plain text for a row."""
    found = case.thresholds
    head = f"{case.constant.name} = {case.value:g} {case.constant.unit}:"
    if found is None:
        return f"{head} {verdict(case)}"
    drift = "—" if found.theta0_drift is None else f"{math.degrees(found.theta0_drift):.3f} deg"
    return (f"{head} start {_torque(found.start_torque)}, lock {_torque(found.lock_torque)}, "
            f"lift {_torque(found.lift_torque)} N·m; drift {drift}; {verdict(case)}")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--markdown", action="store_true",
                        help="print the markdown table of docs/simulation.md")
    parser.add_argument("--constant", choices=tuple(CONSTANTS), action="append",
                        help="run this constant's rows only (repeatable; default: all three)")
    parser.add_argument("--mechanisms", action="store_true",
                        help="also run a one-way clutch and a latch at G in place of the "
                             "friction (a second table)")
    parser.add_argument("--max-torque", type=float, default=MAX_TORQUE,
                        help=f"end of the ramp, N*m (default {MAX_TORQUE:g}, the motor's peak)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the rows and print them (plain lines, or the markdown table)."""
    args = _parser().parse_args(argv)
    names = args.constant or list(CONSTANTS)
    tables = [sensitivity(names, args.max_torque, progress=args.markdown)]
    if args.mechanisms:
        tables.append(mechanisms(args.max_torque, progress=args.markdown))
    if args.markdown:
        heads = ("constant", "at G")[:len(tables)]
        print("\n\n".join(markdown_table(cases, head)
                           for cases, head in zip(tables, heads, strict=True)))
    else:
        for case in (case for cases in tables for case in cases):
            print(describe(case))
    print(f"(the sphere, group {GRIPPER_GROUP}; lift = θ0 up {math.degrees(LIFT_ANGLE):g}°, "
          f"order = θ0 within {math.degrees(HOLD_TOLERANCE):g}° until the lock)",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
