"""ROS parameters of every node, declared from one schema.

Two kinds of parameter:

- A node's own (``object``, ``real_time_factor`` ...): a :class:`NodeParameter` each, with
  default, unit, range and whether it may change at run time.
- The UMLM's (``arm.l7``, ``gripper_groups.B.k1``, ``gripper_group`` ...): declared from the
  model's :class:`~umlm_ros.model.parameters.Spec` of each field
  (:func:`~umlm_ros.model.parameters.parameter_specs`), read-only, with the packaged
  ``config/umlm.yaml`` as defaults. So ``--ros-args --params-file my.yaml`` overrides them the
  ROS way (later files and ``-p`` win over earlier ones, node-specific entries over ``/**``),
  and ``ros2 param get /umlm/hardware_sim arm.l7`` answers.

rclpy checks every value against its descriptor's range (at start-up and at run time) before
a node sees it, and refuses NaN and infinity; :func:`declare` turns that refusal into a
:class:`~umlm_ros.nodes.errors.ConfigurationError` that names the parameter and the allowed
range, which the executables print as one line with exit code 2.

A params file shared by several nodes (``/**``) holds parameters some node does not declare.
That is normal in ROS and never fatal; :func:`report_unused_overrides` logs, once per process,
the overrides that no node of the process declared (most often a typing error).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterNotDeclaredException,
    ParameterUninitializedException,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from umlm_ros.model import ModelError, UMLMParameters, load_parameters
from umlm_ros.model.parameters import (
    GROUP_FIELDS,
    GROUPS_PREFIX,
    Spec,
    group_spec,
    parameter_specs,
    parameters_from_flat,
)
from umlm_ros.nodes.errors import ConfigurationError

GRIPPER_GROUP = "gripper_group"


@dataclass(frozen=True)
class NodeParameter:
    """One ROS parameter of a node: default, unit, range and whether it is read-only.

    ``default`` is a value, or a ``Parameter.Type`` for "declared without a value" (an
    optional parameter; :func:`declare` then returns None).
    """

    name: str
    default: object
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    read_only: bool = True
    constraints: str = ""
    integer: bool = False

    def range_text(self) -> str:
        """Return the allowed values as the docs and the error messages show them."""
        if self.low is None:
            return self.constraints
        if self.integer:
            return f"[{int(self.low)}, {int(self.high)}]"
        return f"[{self.low:g}, {self.high:g}] {self.unit}".rstrip()

    def descriptor(self) -> ParameterDescriptor:
        """Return the descriptor rclpy checks values against (``ros2 param describe`` shows it)."""
        descriptor = ParameterDescriptor(
            name=self.name,
            description=f"{self.description} ({self.unit})" if self.unit else self.description,
            read_only=self.read_only,
            additional_constraints=self.constraints,
        )
        if self.low is not None and self.integer:
            descriptor.integer_range = [
                IntegerRange(from_value=int(self.low), to_value=int(self.high), step=1)
            ]
        elif self.low is not None:
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=float(self.low), to_value=float(self.high),
                                   step=0.0)
            ]
        return descriptor

    def check(self, value: object) -> None:
        """Raise :class:`ConfigurationError` unless ``value`` is finite and in range."""
        if self.low is None:
            return
        if isinstance(value, bool) or not isinstance(value, int | float) or not (
            math.isfinite(value) and self.low <= value <= self.high
        ):
            raise ConfigurationError(
                f"parameter {self.name} = {value!r} is outside the allowed range "
                f"{self.range_text()} ({self.description})"
            )

    def refused(self, value: object, detail: str = "") -> ConfigurationError:
        """Return the error for a value of this parameter that is not allowed."""
        text = f"parameter {self.name} = {value!r} is refused: allowed {self.range_text()}"
        return ConfigurationError(text + (f" ({detail})" if detail else ""))


class RefusedChangesLogged:
    """Mixin for a :class:`~rclpy.node.Node`: a refused run-time parameter change is logged.

    rclpy checks a change (``ros2 param set``, the ``set_parameters`` services) against the
    descriptor and answers ``successful: false`` with a reason, but logs nothing, and for a
    value of the wrong type its reason does not name the parameter. With this mixin first in
    the bases, the node logs one warning naming the parameter, the value and the reason, and
    the answer's reason starts with the parameter and the value too. A parameter the node does
    not declare is answered the same way (rclpy raises ParameterNotDeclaredException, whose
    text its service sends as "undeclared parameter(s): []", naming nothing).
    """

    def set_parameters_atomically(self, parameter_list: list[Parameter]) -> SetParametersResult:
        """Set ``parameter_list`` as rclpy does; warn if it is refused (see the class)."""
        given = ", ".join(f"{item.name} = {item.value!r}" for item in parameter_list)
        try:
            result = super().set_parameters_atomically(parameter_list)
        except ParameterNotDeclaredException:
            undeclared = [item.name for item in parameter_list
                          if not self.has_parameter(item.name)]
            result = SetParametersResult(
                successful=False, reason=f"{', '.join(undeclared)} not declared by "
                f"{self.get_fully_qualified_name()}")
        if not result.successful:
            result.reason = f"{given}: {result.reason}"
            self.get_logger().warning(f"parameter change refused: {result.reason}")
        return result


def umlm_parameter(name: str, spec: Spec) -> NodeParameter:
    """Describe a read-only double parameter by the model's :class:`Spec`."""
    return NodeParameter(
        name, Parameter.Type.DOUBLE, f"{spec.description}; source: {spec.source}",
        unit=spec.unit, low=spec.low, high=spec.high,
    )


def settings_parameters(cls: type) -> list[NodeParameter]:
    """One read-only double :class:`NodeParameter` per field of a settings dataclass.

    Each field's metadata holds a :class:`Spec` (as in ``umlm_ros.model.phases.PhaseSettings``)
    and its default is the parameter's default.
    """
    out = []
    for item in fields(cls):
        spec: Spec = item.metadata["spec"]
        out.append(NodeParameter(item.name, float(item.default), spec.description,
                                 unit=spec.unit, low=spec.low, high=spec.high))
    return out


def overrides(node: Node) -> Mapping[str, Parameter]:
    """Return the values given to ``node`` from outside: params files, ``-p``, parameter_overrides.

    rclpy keeps them, before any declaration, in ``Node._parameter_overrides`` (no public
    accessor in Jazzy); this is the one place that reads it.
    """
    return getattr(node, "_parameter_overrides", {})


def _coerce_integer_override(node: Node, name: str) -> None:
    """Let ``l7: 0`` in a params file stand for 0.0 (rclpy would refuse an integer)."""
    given = overrides(node).get(name)
    if given is not None and given.type_ == Parameter.Type.INTEGER:
        overrides(node)[name] = Parameter(name, Parameter.Type.DOUBLE, float(given.value))


def declare(node: Node, spec: NodeParameter, default: object | None = None) -> object:
    """Declare one parameter and return its value (None if declared without a value).

    Raises
    ------
    ConfigurationError
        For a value of the wrong type or outside the range; the message names the parameter,
        the value given and what is allowed.
    """
    value = spec.default if default is None else default
    if spec.low is not None and not spec.integer:
        _coerce_integer_override(node, spec.name)
    try:
        node.declare_parameter(spec.name, value, spec.descriptor())
        return node.get_parameter(spec.name).value
    except ParameterUninitializedException:
        return None
    except InvalidParameterTypeException as error:
        kind = value if isinstance(value, Parameter.Type) else \
            Parameter.Type.from_parameter_value(value)
        given = overrides(node).get(spec.name)
        shown = f" = {given.value!r} ({given.type_.name})" if given is not None else ""
        raise ConfigurationError(
            f"parameter {spec.name}{shown} has the wrong type: expected {kind.name} "
            f"({spec.descriptor().description})"
        ) from error
    except InvalidParameterValueException as error:
        given = overrides(node).get(spec.name)
        shown = given.value if given is not None else value
        raise ConfigurationError(
            f"parameter {spec.name} = {shown!r} is outside the allowed range "
            f"{spec.range_text()} ({spec.description})"
        ) from error


def declare_all(node: Node, specs: Iterable[NodeParameter]) -> dict[str, object]:
    """Declare ``specs`` and return their values by name."""
    return {spec.name: declare(node, spec) for spec in specs}


def _override_groups(node: Node) -> set[str]:
    """Names of gripper groups that the overrides define (``gripper_groups.NAME.l16`` ...)."""
    found = set()
    for name in overrides(node):
        parts = name.split(".")
        if len(parts) == 3 and parts[0] == GROUPS_PREFIX and parts[2] in GROUP_FIELDS:
            found.add(parts[1])
    return found


def declare_umlm_parameters(node: Node) -> UMLMParameters:
    """Declare every UMLM parameter on ``node`` (read-only) and return them as the model's.

    Defaults come from the packaged ``config/umlm.yaml``; whatever the node was given
    (``--params-file``, ``-p``) overrides them parameter by parameter. Gripper groups found in
    the overrides (an ``optimize_gripper`` group file) are declared beside A and B; a group
    given only in part is refused naming the missing fields.

    Raises
    ------
    ConfigurationError
        For a value outside its range, of the wrong type, a relation between parameters that
        does not hold, or a ``gripper_group`` that names no group.
    """
    try:
        packaged = load_parameters()
    except ModelError as error:
        raise ConfigurationError(f"the packaged parameters cannot be read: {error}") from error
    values: dict[str, object] = {}
    for name, (spec, default) in parameter_specs(packaged).items():
        values[name] = declare(node, umlm_parameter(name, spec), default)
    for group in sorted(_override_groups(node) - set(packaged.gripper_groups)):
        missing = []
        for field_name in GROUP_FIELDS:
            name = f"{GROUPS_PREFIX}.{group}.{field_name}"
            values[name] = declare(node, umlm_parameter(name, group_spec(field_name)))
            if values[name] is None:
                missing.append(name)
        if missing:
            raise ConfigurationError(
                f"gripper group {group!r} is incomplete: missing parameter(s) "
                f"{', '.join(missing)}"
            )
    groups = sorted({name.split(".")[1] for name in values if name.startswith(GROUPS_PREFIX)})
    selected = declare(node, NodeParameter(
        GRIPPER_GROUP, packaged.gripper_group,
        "selected gripper design group: A, B or another group under gripper_groups",
        constraints=f"one of the groups under {GROUPS_PREFIX}: {', '.join(groups)}",
    ))
    if selected not in groups:
        raise ConfigurationError(
            f"parameter {GRIPPER_GROUP} = {selected!r} is refused: allowed one of "
            f"{', '.join(groups)} (the groups under {GROUPS_PREFIX})"
        )
    values[GRIPPER_GROUP] = selected
    try:
        return parameters_from_flat(values)
    except ModelError as error:
        raise ConfigurationError(f"the UMLM parameters are refused: {error}") from error


def unused_overrides(nodes: Iterable[Node]) -> list[str]:
    """Return the overrides given to any of ``nodes`` that none of them declares, sorted."""
    nodes = list(nodes)
    given = {name for node in nodes for name in overrides(node)}
    return sorted(name for name in given if not any(node.has_parameter(name) for node in nodes))


def report_unused_overrides(nodes: Iterable[Node], logger: object) -> list[str]:
    """Log one warning for the overrides no node of this process declares; return them."""
    unused = unused_overrides(nodes)
    if unused:
        logger.warning(
            f"{len(unused)} parameter override(s) are not used by any node of this process "
            f"(a typing error, or meant for another node): {', '.join(unused)}"
        )
    return unused
