"""UMLM parameters: frozen dataclasses in SI units, loaded from a ROS 2 params file.

Every field carries a :class:`Spec` (unit, allowed range, source) in its dataclass metadata.
The same specs validate the values here and give the ROS nodes their parameter descriptors,
so a range is written once. Values the paper gives (Table 1, Sec. 5) are converted to SI once,
by hand, in ``config/umlm.yaml`` and checked against the paper's numbers in
``test/model/test_parameters.py``; values the paper leaves open are marked ``assumption`` and
their choice is explained in ``docs/model.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import Any

import yaml

from umlm_ros.model.errors import ParameterError

DEFAULT_CONFIG = "umlm.yaml"


@dataclass(frozen=True)
class Spec:
    """Unit, allowed closed range and source of one parameter."""

    unit: str
    low: float
    high: float
    source: str
    description: str


def _param(unit: str, low: float, high: float, source: str, description: str) -> Any:
    return field(metadata={"spec": Spec(unit, low, high, source, description)})


def spec_of(cls: type, name: str) -> Spec:
    """Return the :class:`Spec` of field ``name`` of parameter dataclass ``cls``."""
    for item in fields(cls):
        if item.name == name:
            return item.metadata["spec"]
    raise KeyError(f"{cls.__name__} has no parameter {name!r}")


def _deg(value: float) -> float:
    return math.radians(value)


@dataclass(frozen=True)
class ArmGeometry:
    """Arm linkage of Fig. 3a (Sec. 2.2); lengths in m, angles in rad.

    Loop (Eq. 1): l2 + l3 + l7 = l1 + l0 + l8, with joint A (motor) at the origin of
    O1, the arm pivot G at (-l1, l0), rod l8 from G at theta0 from the downward vertical,
    link l7 from the end of l8 at theta4 from the arm, slider-crank l7-l4 with offset l5
    driving the slider along the arm (Eq. 6).
    """

    l0: float = _param("m", 0.05, 2.0, "Table 1: 397 mm", "vertical base rod l0 (O1 to G)")
    l1: float = _param("m", 0.01, 2.0, "Table 1: 181 mm", "horizontal base rod l1")
    l2: float = _param("m", 0.01, 1.0, "Table 1: 130 mm", "motor crank l2 (A to B)")
    l3: float = _param("m", 0.01, 1.0, "Table 1: 180 mm", "coupler l3 (B to C)")
    l4: float = _param("m", 0.01, 1.0, "Table 1: 160 mm", "slider coupler l4")
    l5: float = _param("m", 0.0, 0.5, "Table 1: 58 mm", "slider offset l5 from the arm line")
    l7: float = _param("m", 0.01, 1.0, "assumption (errata note)", "rocker l7 (C to arm)")
    l8: float = _param("m", 0.01, 1.0, "assumption (errata note)", "arm rod l8 (G to rocker)")
    theta4_left_stop: float = _param(
        "rad", _deg(1.0), _deg(89.0), "assumption", "theta4 with the slider at its left stop"
    )
    theta4_right_stop: float = _param(
        "rad", _deg(1.0), _deg(89.0), "assumption", "theta4 with the slider at its right stop"
    )


@dataclass(frozen=True)
class GripperInput:
    """Slider-to-gripper input mechanism (Eqs. 9-19); lengths in m, angles in rad.

    The slider carries pin (0, l10) of frame O2; the bell crank l12-l13 (angle alpha between
    them) pivots on the arm at (l9, 0), with l9 = l9_open - slider_travel; coupler l11 joins
    them (Eqs. 9-10). The bell-crank tip drives the pusher through a pin in a slot (the paper's
    "approximated prismatic pair"), so the pusher rises by h (Eq. 13) and its drive pin sits at
    (0, h - l14) in frame O3. Coupler l15 joins that pin to the middle of each finger's input
    link l16, whose pivot (the MCP joint) is at (-/+ l17 cos theta10, -l17 sin theta10).
    """

    l9_open: float = _param(
        "m", 0.01, 0.5, "assumption", "bell-crank pivot ahead of the slider pin, slider at left"
    )
    l10: float = _param("m", 0.001, 0.3, "assumption", "slider pin height l10 in O2")
    l11: float = _param("m", 0.005, 0.3, "assumption", "coupler l11, slider to bell crank")
    l12: float = _param("m", 0.005, 0.3, "assumption", "bell-crank arm l12")
    alpha: float = _param(
        "rad", -math.pi, math.pi, "assumption", "bell-crank angle alpha between l12 and l13"
    )
    l13: float = _param("m", 0.005, 0.3, "assumption", "bell-crank arm l13 (drives the pusher)")
    l14: float = _param("m", 0.0, 0.3, "assumption", "pusher stem l14, slot to drive pin")
    l15: float = _param("m", 0.005, 0.3, "assumption", "finger drive coupler l15")
    l17: float = _param("m", 0.005, 0.3, "assumption", "palm vector l17, O3 to a finger's MCP")
    theta10: float = _param(
        "rad", -math.pi, math.pi, "assumption", "angle theta10 of l17 below the x3 axis"
    )


@dataclass(frozen=True)
class FingerGeometry:
    """Finger linkage of Fig. 2b / Sec. 2.5 except the PSO design variables; m, rad.

    Loop 1 (Eq. 20): input link l16 at the MCP joint, coupler l23, link l21 at the PIP joint,
    proximal phalanx l18. Loop 2 (Eq. 23): l21, coupler l24, link l22 rigid with the distal
    phalanx, middle phalanx l19. The distal phalanx l20 and l22 form the rigid triangle of
    Eq. 26 with the angle ``distal_link_angle`` between them.

    Each phalanx is a box joint to joint (no end caps), ``phalanx_thickness`` across its line in
    the finger plane and ``phalanx_width`` along the arm, centred on the finger plane: the
    simulator's collision geoms and the model's grasp depth (:mod:`umlm_ros.model.grasp`).
    """

    l18: float = _param("m", 0.005, 0.2, "Sec. 5: 38.3 mm", "proximal phalanx l18")
    l19: float = _param("m", 0.005, 0.2, "Sec. 5: 30 mm", "middle phalanx l19")
    l20: float = _param("m", 0.005, 0.2, "assumption", "distal phalanx l20")
    l23: float = _param("m", 0.005, 0.2, "assumption", "loop-1 coupler l23")
    l24: float = _param("m", 0.005, 0.2, "Sec. 5: 20.5 mm", "loop-2 coupler l24")
    distal_link_angle: float = _param(
        "rad", -math.pi, math.pi, "assumption", "angle from the distal phalanx l20 to link l22"
    )
    alpha_max: float = _param(
        "rad", _deg(5.0), _deg(120.0), "assumption", "largest relative angle alpha2, alpha3"
    )
    phalanx_width: float = _param(
        "m", 0.002, 0.1, "assumption", "width of a phalanx along the arm (normal to its plane)"
    )
    phalanx_thickness: float = _param(
        "m", 0.001, 0.05, "assumption", "thickness of a phalanx in the finger plane"
    )


@dataclass(frozen=True)
class GripperGroup:
    """One set of the paper's PSO design variables x (Sec. 5, Table 2) in SI units."""

    l16: float = _param("m", 0.020, 0.030, "Sec. 5 bounds: 20-30 mm", "finger input link l16")
    l21: float = _param("m", 0.010, 0.015, "Sec. 5 bounds: 10-15 mm", "PIP link l21")
    l22: float = _param("m", 0.010, 0.015, "Sec. 5 bounds: 10-15 mm", "DIP link l22")
    k1: float = _param("N*m/rad", 0.010, 1.0, "Sec. 5 bounds: 10-1000 N mm/rad", "spring s1")
    k2: float = _param("N*m/rad", 0.010, 1.0, "Sec. 5 bounds: 10-1000 N mm/rad", "spring s2")
    tau_s1: float = _param("N*m", 0.0, 0.2, "Sec. 5 bounds: 0-200 N mm", "preload of s1")
    tau_s2: float = _param("N*m", 0.0, 0.2, "Sec. 5 bounds: 0-200 N mm", "preload of s2")


@dataclass(frozen=True)
class Dynamics:
    """Masses, springs, friction and measured torques of Table 1 and Sec. 6, SI units."""

    slider_spring_stiffness: float = _param(
        "N/m", 1.0, 1.0e6, "Table 1: 4.2 N/mm", "slider spring stiffness k"
    )
    motor_power: float = _param("W", 1.0, 1.0e4, "Table 1: 120 W", "DC motor rated power")
    system_mass: float = _param("kg", 0.1, 1.0e3, "Table 1: 44.5 kg", "mass of the UMLM system")
    static_friction: float = _param("1", 0.0, 2.0, "Table 1: 0.2", "static friction mu_s")
    dynamic_friction: float = _param("1", 0.0, 2.0, "Table 1: 0.1", "dynamic friction mu_d")
    contact_force_exponent: float = _param(
        "1", 1.0, 3.0, "Table 1: 1.50", "Adams contact force exponent"
    )
    slider_compression_torque: float = _param(
        "N*m", 0.0, 1.0e3, "Table 1: 12.6 N m", "motor torque at which the slider starts"
    )
    lift_torque: float = _param(
        "N*m", 0.0, 1.0e3, "Table 1: 30.5 N m", "motor torque that lifts the loaded arm"
    )


@dataclass(frozen=True)
class TestObjects:
    """The grasped objects of Table 1 and Sec. 6, SI units."""

    sphere_diameter: float = _param("m", 0.01, 1.0, "Table 1: 100 mm", "sphere diameter")
    sphere_mass: float = _param("kg", 0.01, 50.0, "Table 1: 0.52 kg", "sphere mass")
    cylinder_diameter: float = _param("m", 0.01, 1.0, "Table 1: 100 mm", "cylinder diameter")
    cylinder_length: float = _param("m", 0.01, 2.0, "Sec. 6: 600 mm", "cylinder length")
    cylinder_mass: float = _param("kg", 0.01, 50.0, "Table 1: 4.94 kg", "cylinder mass")
    prism_side: float = _param("m", 0.01, 1.0, "Table 1: 64 mm", "pentagonal prism side")
    prism_mass: float = _param("kg", 0.01, 50.0, "Table 1: 0.95 kg", "pentagonal prism mass")
    irregular_mass: float = _param("kg", 0.01, 50.0, "Table 1: 0.65 kg", "irregular object mass")
    prism_length: float = _param(
        "m", 0.01, 1.0, "assumption: the paper gives only the 64 mm side", "prism length")
    irregular_size: float = _param(
        "m", 0.01, 1.0, "assumption: the paper gives only 0.65 kg", "irregular object size")


@dataclass(frozen=True)
class VehicleMounting:
    """Offsets of the arm on its vehicle in the planner's Eqs. 27-29, and the vehicle's travel, m.

    Eq. 27 places the end effector at distance l8 + l6 + l9 + l_ofs from the arm pivot G,
    along the arm, with G at height h_base + l0 and at -x_veh - x_ofs horizontally in the
    object's frame O4. The vehicle origin moves along world x between ``travel_min`` and
    ``travel_max`` (absolute positions in odom/world, the simulator's slide-joint range).
    """

    h_base: float = _param(
        "m", 0.0, 3.0, "assumption", "height h_base of joint A (frame O1) above the ground"
    )
    x_ofs: float = _param(
        "m", -2.0, 2.0, "assumption", "x_ofs: horizontal offset of G behind the vehicle origin"
    )
    l_ofs: float = _param(
        "m", -0.5, 0.5, "assumption", "l_ofs: grasp centre beyond the bell-crank pivot"
    )
    travel_min: float = _param(
        "m", -100.0, 100.0, "assumption", "lowest vehicle position along world x"
    )
    travel_max: float = _param(
        "m", -100.0, 100.0, "assumption", "highest vehicle position along world x"
    )


@dataclass(frozen=True)
class UMLMParameters:
    """All parameters of one UMLM: arm, gripper input, fingers, the selected gripper group."""

    arm: ArmGeometry
    gripper_input: GripperInput
    finger: FingerGeometry
    gripper_groups: Mapping[str, GripperGroup]
    gripper_group: str
    dynamics: Dynamics
    objects: TestObjects
    vehicle: VehicleMounting

    @property
    def group(self) -> GripperGroup:
        """The selected gripper design group."""
        return self.gripper_groups[self.gripper_group]

    def with_group(self, name: str) -> UMLMParameters:
        """Return a copy with another gripper group selected."""
        if name not in self.gripper_groups:
            raise ParameterError(
                f"gripper_group = {name!r} is not one of {sorted(self.gripper_groups)}"
            )
        return replace(self, gripper_group=name)


_SECTIONS: dict[str, type] = {
    "arm": ArmGeometry,
    "gripper_input": GripperInput,
    "finger": FingerGeometry,
    "dynamics": Dynamics,
    "objects": TestObjects,
    "vehicle": VehicleMounting,
}


def _build(cls: type, values: Mapping[str, Any], prefix: str) -> Any:
    """Build dataclass ``cls`` from a mapping, checking names, types and ranges."""
    if not isinstance(values, Mapping):
        raise ParameterError(f"{prefix} must be a mapping of parameters, got {values!r}")
    names = {item.name for item in fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        names_text = ", ".join(f"{prefix}.{name}" for name in unknown)
        raise ParameterError(f"unknown parameter(s) {names_text}")
    missing = sorted(names - set(values))
    if missing:
        names_text = ", ".join(f"{prefix}.{name}" for name in missing)
        raise ParameterError(f"missing parameter(s) {names_text}")
    kwargs = {}
    for item in fields(cls):
        kwargs[item.name] = check_value(f"{prefix}.{item.name}", values[item.name], item.metadata)
    return cls(**kwargs)


def check_value(name: str, value: Any, metadata: Mapping[str, Any]) -> float:
    """Return ``value`` as float if it is a finite number inside its spec's range."""
    spec: Spec = metadata["spec"]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(f"{name} must be a number in {spec.unit}, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or not spec.low <= value <= spec.high:
        raise ParameterError(
            f"{name} = {value!r} {spec.unit} is outside the allowed range "
            f"[{spec.low:.6g}, {spec.high:.6g}] {spec.unit} ({spec.description})"
        )
    return value


def validate(params: UMLMParameters) -> UMLMParameters:
    """Check relations between parameters that single ranges cannot express.

    Loop closure over the working ranges is checked by the kinematics classes, which know the
    assembly branches; this function checks the simple inequalities and names the parameters.
    """
    arm = params.arm
    if not arm.theta4_right_stop < arm.theta4_left_stop:
        raise ParameterError(
            f"arm.theta4_right_stop = {arm.theta4_right_stop:.6g} rad must be smaller than "
            f"arm.theta4_left_stop = {arm.theta4_left_stop:.6g} rad (the slider moves right "
            "as theta4 decreases)"
        )
    vehicle = params.vehicle
    if not vehicle.travel_min < vehicle.travel_max:
        raise ParameterError(
            f"vehicle.travel_min = {vehicle.travel_min:.6g} m must be smaller than "
            f"vehicle.travel_max = {vehicle.travel_max:.6g} m"
        )
    if params.gripper_group not in params.gripper_groups:
        raise ParameterError(
            f"gripper_group = {params.gripper_group!r} is not one of "
            f"{sorted(params.gripper_groups)}"
        )
    return params


def parameters_from_dict(values: Mapping[str, Any]) -> UMLMParameters:
    """Build and validate :class:`UMLMParameters` from the ``ros__parameters`` mapping."""
    if not isinstance(values, Mapping):
        raise ParameterError(f"parameters must be a mapping, got {type(values).__name__}")
    known = set(_SECTIONS) | {"gripper_groups", "gripper_group"}
    sections = {k: v for k, v in values.items() if k in known}
    missing = sorted(known - set(sections))
    if missing:
        raise ParameterError(f"missing parameter section(s): {', '.join(missing)}")
    built = {name: _build(cls, sections[name], name) for name, cls in _SECTIONS.items()}
    groups_raw = sections["gripper_groups"]
    if not isinstance(groups_raw, Mapping) or not groups_raw:
        raise ParameterError("gripper_groups must map group names to gripper parameters")
    groups = {
        str(name): _build(GripperGroup, group, f"gripper_groups.{name}")
        for name, group in groups_raw.items()
    }
    return validate(
        UMLMParameters(
            gripper_groups=groups,
            gripper_group=str(sections["gripper_group"]),
            **built,
        )
    )


def _deep_merge(base: dict[str, Any], update: Mapping[str, Any]) -> dict[str, Any]:
    """Merge ``update`` into ``base`` parameter by parameter (ROS dotted-name semantics)."""
    for key, value in update.items():
        if isinstance(value, Mapping) and isinstance(base.get(key), dict):
            _deep_merge(base[key], value)
        elif isinstance(value, Mapping):
            base[key] = _deep_merge({}, value)
        else:
            base[key] = value
    return base


def _ros_parameters(document: Any, path: Path, merged: dict[str, Any]) -> dict[str, Any]:
    """Merge the ``ros__parameters`` of a ROS 2 params file (``/**`` and node entries)."""
    if not isinstance(document, Mapping):
        raise ParameterError(f"{path}: not a ROS 2 parameters file (top level is not a mapping)")
    for node_name, node_values in document.items():
        if not isinstance(node_values, Mapping) or "ros__parameters" not in node_values:
            raise ParameterError(f"{path}: entry {node_name!r} has no 'ros__parameters'")
        _deep_merge(merged, node_values["ros__parameters"])
    return merged


def default_config_path() -> Path:
    """Path of the packaged ``config/umlm.yaml`` (source tree or installed share dir)."""
    here = Path(__file__).resolve()
    candidates = [here.parents[2] / "config" / DEFAULT_CONFIG]
    # Installed with colcon: <prefix>/lib/pythonX.Y/site-packages/umlm_ros/model/parameters.py
    # and the config in <prefix>/share/umlm_ros/config/.
    for parent in here.parents:
        candidates.append(parent / "share" / "umlm_ros" / "config" / DEFAULT_CONFIG)
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise ParameterError(f"cannot find {DEFAULT_CONFIG}; looked in {[str(c) for c in candidates]}")


def load_parameters(
    path: str | Path | Sequence[str | Path] | None = None, gripper_group: str | None = None
) -> UMLMParameters:
    """Load UMLM parameters from ROS 2 params files (default: the packaged umlm.yaml).

    Parameters
    ----------
    path : str, Path or sequence of them, optional
        ``--params-file`` style YAML (``/**: ros__parameters: ...``). With several files, a
        later one overrides an earlier one parameter by parameter, as repeated
        ``--params-file`` arguments do in ROS 2: e.g. ``[default_config_path(),
        "pso_robust.yaml"]`` adds an optimiser's gripper group to the defaults.
    gripper_group : str, optional
        Override the files' ``gripper_group`` (``A``, ``B`` or an optimiser group name).
    """
    if path is None:
        paths = [default_config_path()]
    elif isinstance(path, str | Path):
        paths = [Path(path)]
    else:
        paths = [Path(item) for item in path]
    merged: dict[str, Any] = {}
    for item in paths:
        try:
            document = yaml.safe_load(item.read_text())
        except (OSError, yaml.YAMLError) as error:
            raise ParameterError(f"cannot read parameters from {item}: {error}") from error
        _ros_parameters(document, item, merged)
    params = parameters_from_dict(merged)
    return params.with_group(gripper_group) if gripper_group is not None else params


GROUPS_PREFIX = "gripper_groups"
GROUP_FIELDS: tuple[str, ...] = tuple(item.name for item in fields(GripperGroup))


def parameter_specs(params: UMLMParameters) -> dict[str, tuple[Spec, float]]:
    """Every numeric parameter by its dotted ROS name, with its :class:`Spec` and value.

    The names are those of the params file (``arm.l7``, ``gripper_groups.B.k1``); the one
    string parameter, ``gripper_group``, is not included. This is the schema the ROS nodes
    declare their read-only parameters from, so a range is written once.
    """
    out: dict[str, tuple[Spec, float]] = {}
    for section, cls in _SECTIONS.items():
        values = getattr(params, section)
        for item in fields(cls):
            out[f"{section}.{item.name}"] = (item.metadata["spec"], getattr(values, item.name))
    for group_name, group in params.gripper_groups.items():
        for item in fields(GripperGroup):
            out[f"{GROUPS_PREFIX}.{group_name}.{item.name}"] = (
                item.metadata["spec"], getattr(group, item.name))
    return out


def group_spec(field_name: str) -> Spec:
    """Return the :class:`Spec` of a gripper group's field ``field_name`` (``l16``, ``k1`` ...)."""
    return spec_of(GripperGroup, field_name)


def parameters_from_flat(values: Mapping[str, Any]) -> UMLMParameters:
    """Build and validate :class:`UMLMParameters` from dotted names (``arm.l7``: 0.2, ...).

    The inverse of :func:`flatten`; names are nested at their dots as a params file nests them.
    """
    nested: dict[str, Any] = {}
    for name, value in values.items():
        *path, leaf = name.split(".")
        target = nested
        for key in path:
            target = target.setdefault(key, {})
            if not isinstance(target, dict):
                raise ParameterError(f"parameter {name!r} nests below a value")
        target[leaf] = value
    return parameters_from_dict(nested)


def flatten(params: Any, prefix: str = "") -> dict[str, float | str]:
    """Flatten parameter dataclasses to ROS-style dotted names (``arm.l0``)."""
    out: dict[str, float | str] = {}
    if is_dataclass(params):
        for item in fields(params):
            out.update(flatten(getattr(params, item.name), f"{prefix}{item.name}."))
    elif isinstance(params, Mapping):
        for key, value in params.items():
            out.update(flatten(value, f"{prefix}{key}."))
    else:
        out[prefix[:-1]] = params
    return out
