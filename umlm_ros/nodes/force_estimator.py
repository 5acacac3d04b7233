"""The gripper force estimator: ``ros2 run umlm_ros force_estimator``.

Each phalanx's contact force, estimated from the joint states alone (the motor torque, the
slider spring, the finger springs' deflections) and, for ``object`` contacts, the target's
pose: the maths is :class:`~umlm_ros.model.estimator.GripperForceEstimator`
(docs/model.md, "Force estimator"); this node only reads the messages, calls it and publishes.
Default namespace ``/umlm``; every name is relative except ``/diagnostics``, so
``--ros-args -r __ns:=/other`` moves the whole interface (docs/interfaces.md, section
``force_estimator``).

One estimate per ``joint_states`` message, published at once with that message's stamp, made
with the newest ``target_pose`` stamped before it (none for a joint state on the slider's right
stop when the node did not see the slider reach it: the input torque is unknown then, and
diagnostics say "input torque unknown: lock not observed"): the work on each message is
:class:`~umlm_ros.nodes.estimation.StampedEstimator`'s, which ``replay_estimator`` runs over a
recorded bag, so a replay of the same ``joint_states`` and ``target_pose`` gives the same
estimates bit for bit. A joint state wakes the node; the targets waiting then are taken and
kept first (:class:`~umlm_ros.nodes.wakeups.SubscriptionBatch`), so a target alone is read at
the next joint state. The phase (``phase``) is not read: what the motor observes is decided
from the measured slider travel.

Parameters: the node's own (:data:`PARAMETERS`) and every UMLM parameter of the packaged
``config/umlm.yaml``, declared read-only from the model's schema
(:func:`~umlm_ros.nodes.parameters.declare_umlm_parameters`), so ``--params-file`` works. The
node follows ``use_sim_time`` as every node does (rclpy declares it); it needs no clock of its
own: estimates and diagnostics carry the stamp of the joint state they describe.
"""

from __future__ import annotations

import collections
import math
import sys
from collections.abc import Callable, Mapping

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from umlm_ros.model import ModelError
from umlm_ros.model.estimator import (
    CONTACT_MODELS,
    FROM_MOTOR,
    FROM_SPRINGS,
    HELD,
    KNOWN_OBJECTS,
    OPEN,
    SHAPED_OBJECTS,
    SIDES,
    UNKNOWN,
    EstimatorOptions,
    ForceEstimate,
    ObjectGeometry,
)
from umlm_ros.nodes.conversions import time_message
from umlm_ros.nodes.errors import CommandError, ConfigurationError, MeasurementError
from umlm_ros.nodes.estimation import StampedEstimate, StampedEstimator
from umlm_ros.nodes.health import InputHealth
from umlm_ros.nodes.launching import run_nodes
from umlm_ros.nodes.parameters import (
    NodeParameter,
    RefusedChangesLogged,
    declare,
    declare_umlm_parameters,
)
from umlm_ros.nodes.throttle import WarningThrottle
from umlm_ros.nodes.wakeups import SubscriptionBatch, Taken, create_quiet_publisher, dispatch

NODE_NAME = "force_estimator"
DEFAULT_NAMESPACE = "/umlm"

# Topic names (relative except /diagnostics), docs/interfaces.md.
JOINT_STATES_TOPIC = "joint_states"
TARGET_POSE_TOPIC = "target_pose"
ESTIMATED_WRENCH_TOPIC = "estimated_wrench/{name}"  # name: left_1 ... right_3
GRASP_UNIFORMITY_TOPIC = "grasp_uniformity"
DIAGNOSTICS_TOPIC = "/diagnostics"

WRENCH_NAMES = tuple(f"{side}_{index}" for side in SIDES for index in (1, 2, 3))
"""Topic suffixes, in :data:`~umlm_ros.model.estimator.PHALANX_FRAMES` order."""
QOS_DEPTH = 10
"""Keep-last depth of the published topics."""
JOINT_STATES_QOS_DEPTH = 100
"""Keep-last depth of ``joint_states`` (1 s of hardware_sim's 100 Hz): the estimator must see
the samples that bring the slider onto its right stop, or it has no input torque to hold there
(docs/model.md, "A missed lock"); at depth 10 a stall of the executor longer than 0.1 s lost
them."""
TARGET_QOS_DEPTH = 200
"""Keep-last depth of ``target_pose`` (2 s of hardware_sim's poses): deeper than
``joint_states``' queue, so that after a stall of the executor the target stamped before the
oldest joint state still waiting is still there to take (:meth:`ForceEstimator._on_inputs`). The
targets do not wake the node: they are taken with the next joint state."""

PARAMETERS: dict[str, NodeParameter] = {
    item.name: item
    for item in (
        NodeParameter(
            "contact_model", "object",
            "where the phalanges touch: object (the object's shape at target_pose) or "
            "midpoint (each phalanx's middle)",
            constraints=f"one of {', '.join(CONTACT_MODELS)}",
        ),
        NodeParameter(
            "object", "sphere",
            "grasped object, as hardware_sim's; object contacts know the sphere and the "
            "cylinder, the others get midpoint contacts",
            constraints=f"one of {', '.join(KNOWN_OBJECTS)}",
        ),
        NodeParameter(
            "contact_tolerance", EstimatorOptions.contact_tolerance,
            "largest gap between a phalanx face and the object at which it may touch",
            unit="m", low=0.0, high=0.01,
        ),
        NodeParameter(
            "free_closing_torque", EstimatorOptions.free_closing_torque,
            "motor torque beyond the slider spring's that closes the free fingers (gravity "
            "of the six-bar, bearing losses), counter-clockwise positive; hardware_sim's is "
            "-0.30 N*m at the paper's pre-grasp pose, -0.47 N*m at the cylinder's",
            unit="N*m", low=-10.0, high=10.0,
        ),
        NodeParameter(
            "slider_stop_margin", EstimatorOptions.slider_stop_margin,
            "slider travel within which the slider counts as on a stop", unit="m",
            low=0.0, high=0.005,
        ),
        NodeParameter(
            "joint_stop_tolerance", EstimatorOptions.joint_stop_tolerance,
            "alpha2 or alpha3 at or below which the joint rests on its stop", unit="rad",
            low=0.0, high=0.1,
        ),
        NodeParameter(
            "home_theta1", EstimatorOptions.home_theta1,
            "motor angle at which every phalanx frame is parallel to the world "
            "(hardware_sim's initial configuration, 60 deg)", unit="rad",
            low=0.0, high=2.0 * math.pi,
        ),
        NodeParameter(
            "diagnostics_period", 1.0,
            "longest time between two /diagnostics messages, in joint-state stamp time (a "
            "change of a status is published at once)", unit="s", low=0.01, high=60.0,
        ),
    )
}


def estimator_options(values: Mapping[str, object]) -> EstimatorOptions:
    """Return the estimator's settings from the node's parameter values by name.

    The node calls it with its declared values and ``replay_estimator`` with those of a params
    file, so both build the estimator alike. Ranges are the caller's to check (rclpy checks the
    node's against each :data:`PARAMETERS` descriptor).

    Raises
    ------
    ConfigurationError
        For a ``contact_model`` or ``object`` that is not one of the allowed names.
    """
    if values["contact_model"] not in CONTACT_MODELS:
        raise PARAMETERS["contact_model"].refused(values["contact_model"])
    if values["object"] not in KNOWN_OBJECTS:
        raise PARAMETERS["object"].refused(values["object"])
    return EstimatorOptions(
        contact_model=values["contact_model"],
        object_name=values["object"],
        contact_tolerance=values["contact_tolerance"],
        free_closing_torque=values["free_closing_torque"],
        slider_stop_margin=values["slider_stop_margin"],
        joint_stop_tolerance=values["joint_stop_tolerance"],
        home_theta1=values["home_theta1"],
    )


_SOURCE_TEXT = {
    FROM_SPRINGS: "input torque from the spring deflections",
    FROM_MOTOR: "input torque from the motor (slider travelling)",
    OPEN: "gripper open (slider on its left stop): input torque taken as 0",
}
LOCK_NOT_OBSERVED = "input torque unknown: lock not observed"


class ForceEstimator(RefusedChangesLogged, Node):
    """Contact forces of both fingers from ``joint_states`` (and ``target_pose``).

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``cli_args``,
        ``parameter_overrides``, ...). ``namespace`` defaults to ``/umlm``.

    Raises
    ------
    ConfigurationError
        If a parameter is refused; the message names it and gives the allowed values.
    """

    def __init__(self, **kwargs: object) -> None:
        kwargs.setdefault("namespace", DEFAULT_NAMESPACE)
        super().__init__(NODE_NAME, **kwargs)
        self.rejected: collections.Counter[str] = collections.Counter()
        self.health = InputHealth((JOINT_STATES_TOPIC, TARGET_POSE_TOPIC))
        self.estimates = 0
        self._warn = WarningThrottle(self.get_logger())
        try:
            self.params = declare_umlm_parameters(self)
            self.options, self.diagnostics_period = self._read_parameters()
            self.stamped = StampedEstimator(self.params, self.options)
        except ConfigurationError:
            self.destroy_node()
            raise
        except ModelError as error:
            self.destroy_node()
            raise ConfigurationError(f"the UMLM parameters are refused: {error}") from error
        self.estimator = self.stamped.estimator
        self.last_estimate: ForceEstimate | None = None
        self.withheld = 0  # estimates not published: an input torque unknown
        self._held_since: list[int | None] = [None, None]
        self._last_diagnostics: tuple[int, tuple] | None = None

        qos = QoSProfile(depth=QOS_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        self._wrench_pubs = [
            create_quiet_publisher(self, WrenchStamped, ESTIMATED_WRENCH_TOPIC.format(name=name),
                                   qos)
            for name in WRENCH_NAMES
        ]
        self._wrench_msgs = [WrenchStamped() for _ in WRENCH_NAMES]
        self._uniformity_pub = create_quiet_publisher(self, Float64, GRASP_UNIFORMITY_TOPIC, qos)
        self._diagnostics_pub = create_quiet_publisher(self, DiagnosticArray, DIAGNOSTICS_TOPIC,
                                                       qos)
        target_qos = QoSProfile(depth=TARGET_QOS_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.VOLATILE)
        # A joint state wakes the node; the targets that wait are taken with it and kept
        # first (umlm_ros.nodes.wakeups), so a target stamped before a joint state is there
        # even if it arrived behind it.
        self._inputs = SubscriptionBatch(self, on_batch=self._on_inputs)
        self._inputs.subscribe(PoseStamped, TARGET_POSE_TOPIC, self._on_target_pose,
                               target_qos, key=TARGET_POSE_TOPIC)
        joint_qos = QoSProfile(depth=JOINT_STATES_QOS_DEPTH,
                               reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.VOLATILE)
        self._inputs.subscribe(JointState, JOINT_STATES_TOPIC, self._on_joint_states,
                               joint_qos)
        self.get_logger().info(
            f"estimating with {self._contact_text()}, gripper group "
            f"{self.params.gripper_group!r}, free-closing torque "
            f"{self.options.free_closing_torque:g} N*m")

    def on_exit(self) -> None:
        """Log the estimates made, the messages dropped, the late targets, the withheld ones."""
        rclpy.logging.get_logger(NODE_NAME).info(
            f"{self.estimates} estimates; dropped {dict(self.rejected) or 'none'}; "
            f"{self.stamped.late_targets} late {TARGET_POSE_TOPIC}; {self.withheld} withheld "
            "(input torque unknown)")

    @property
    def target(self) -> ObjectGeometry | None:
        """The target received last (None before the first)."""
        return self.stamped.target

    # ------------------------------------------------------------------ start-up
    def _read_parameters(self) -> tuple[EstimatorOptions, float]:
        values = {name: declare(self, spec) for name, spec in PARAMETERS.items()}
        options = estimator_options(values)
        if options.contact_model == "object" and not options.shaped:
            self.get_logger().warning(
                f"object {options.object_name!r} has no contact shape (object contacts know "
                f"{', '.join(SHAPED_OBJECTS)}): using midpoint contacts")
        return options, float(values["diagnostics_period"])

    def _contact_text(self) -> str:
        if self.options.shaped:
            return f"object contacts ({self.options.object_name} at {TARGET_POSE_TOPIC})"
        return "midpoint contacts"

    # ------------------------------------------------------------------ bad input

    def _parse_or_drop(self, topic: str, parse: Callable, msg: object) -> object:
        """Return ``parse(msg)``, or None after a throttled warning if the message is bad.

        Nothing escapes an executor callback: an unexpected error drops the message too.
        """
        try:
            return parse(msg)
        except (MeasurementError, CommandError) as error:
            reason = str(error)
        except Exception as error:  # noqa: BLE001 - nothing escapes an executor callback
            reason = f"unreadable ({error!r})"
        self.rejected[topic] += 1
        self.health.dropped(topic, reason)
        self._warn(topic, f"{topic} dropped: {reason}")
        return None

    # ------------------------------------------------------------------ callbacks
    def _read_target(self, msg: PoseStamped) -> ObjectGeometry:
        return self.stamped.read_target(msg)

    def _on_target_pose(self, msg: PoseStamped) -> None:
        self.health.received(TARGET_POSE_TOPIC)
        self._parse_or_drop(TARGET_POSE_TOPIC, self.stamped.add_target, msg)

    def _on_inputs(self, batch: list[Taken]) -> None:
        """Keep every target of a take, then estimate its joint states, each in arrival order.

        A target stamped before a joint state may arrive behind it (another publisher, or the
        simulator's own order within a period): kept first, it is there for that estimate.
        """
        dispatch(sorted(batch, key=lambda item: item.topic.key != TARGET_POSE_TOPIC))

    def _on_joint_states(self, msg: JointState) -> None:
        self.health.received(JOINT_STATES_TOPIC)
        result = self._parse_or_drop(JOINT_STATES_TOPIC, self.stamped.estimate, msg)
        if result is None:
            return
        known = result.estimate.known
        try:
            if known:  # else no estimate: no number rather than a wrong one
                self._publish(result)
            self._diagnose(result.estimate, result.stamp_ns)
        except Exception as error:  # noqa: BLE001 - nothing escapes an executor callback
            self.health.error(f"publishing the estimate failed: {error!r}")
            self.get_logger().error(f"publishing the estimate failed: {error!r}")
            return
        if known:
            self.estimates += 1
        else:
            self.withheld += 1
        self.last_estimate = result.estimate

    # ------------------------------------------------------------------ output
    def _publish(self, result: StampedEstimate) -> None:
        for publisher, msg in zip(self._wrench_pubs, self.stamped.wrench_messages(
                result, self._wrench_msgs), strict=True):
            publisher.publish(msg)
        self._uniformity_pub.publish(Float64(data=float(result.estimate.uniformity)))

    def _finger_status(self, side: int, estimate: ForceEstimate, stamp: int) -> DiagnosticStatus:
        finger = estimate.fingers[side]
        source = finger.input_torque_source
        if source == HELD:
            if self._held_since[side] is None:
                self._held_since[side] = stamp
            level = DiagnosticStatus.WARN
            message = (
                f"holding: input torque held at {finger.input_torque:.3f} N*m since "
                f"{self._held_since[side] / 1e9:.3f} s (slider on its right stop: the motor "
                "no longer observes it); forces follow the spring deflections")
        elif source == UNKNOWN:
            self._held_since[side] = None
            level = DiagnosticStatus.WARN
            bounds = finger.input_torque_bounds
            message = (
                f"{LOCK_NOT_OBSERVED} (slider on its right stop, not seen reaching it; the "
                "springs " + ("allow no input torque" if bounds is None else
                              f"bound it to [{bounds[0]:.3f}, {bounds[1]:.3f}] N*m")
                + "): no estimate published")
        else:
            self._held_since[side] = None
            level = DiagnosticStatus.OK
            message = _SOURCE_TEXT[source]
        if finger.known and not finger.balanced:
            level = DiagnosticStatus.WARN
            message += ("; the balance does not close (balance_residual_Nm): wrong contacts? "
                        f"check {TARGET_POSE_TOPIC}")
        values = {
            "input_torque_Nm": f"{finger.input_torque:.4f}",
            "input_torque_source": source,
            "touching": " ".join("1" if t else "0" for t in finger.touching),
            **{f"force_{part}_N": f"{force:.3f}" for part, force in zip(
                ("proximal", "middle", "distal"), finger.forces, strict=True)},
            "balance_residual_Nm": f"{finger.residual:.4f}",
        }
        return _status(level, f"{NODE_NAME}: {SIDES[side]} finger", message, values)

    def _estimator_status(self, estimate: ForceEstimate, advance: bool) -> DiagnosticStatus:
        level, message = DiagnosticStatus.OK, self._contact_text()
        if self.options.contact_model == "object" and estimate.contact_model == "midpoint":
            level = DiagnosticStatus.WARN
            if not self.options.shaped:
                message = f"midpoint contacts: {self.options.object_name} has no contact shape"
            elif self.target is None:
                message = f"midpoint contacts: no {TARGET_POSE_TOPIC} received yet"
            else:
                message = (f"midpoint contacts: no {TARGET_POSE_TOPIC} stamped before the "
                           "joint state (its stamp must be on the joint states' clock)")
        motor = estimate.motor_input_torque
        values = {
            "contact_model": estimate.contact_model,
            "slider_state": estimate.slider_state,
            "motor_input_torque_Nm": "not observable" if motor is None else f"{motor:.4f}",
            "grasp_uniformity": f"{estimate.uniformity:.4f}",
            "estimates": str(self.estimates + int(estimate.known)),
            "estimates_withheld": str(self.withheld + int(not estimate.known)),
            f"late_{TARGET_POSE_TOPIC}": str(self.stamped.late_targets),
            **self.health.values(advance=advance),
        }
        return _status(level, f"{NODE_NAME}: estimator", message, values)

    def _diagnose(self, estimate: ForceEstimate, stamp: int) -> None:
        """Publish /diagnostics when a status changes, else every ``diagnostics_period``."""
        last = self._last_diagnostics
        period_ns = round(self.diagnostics_period * 1e9)
        periodic = last is None or not 0 <= stamp - last[0] < period_ns
        statuses = [self._estimator_status(estimate, advance=periodic)] + [
            self._finger_status(side, estimate, stamp) for side in (0, 1)]
        key = tuple((status.level, status.message) for status in statuses)
        if not periodic and key == last[1]:
            return
        array = DiagnosticArray()
        time_message(max(stamp, 0), array.header.stamp)
        array.status = statuses
        self._diagnostics_pub.publish(array)
        self._last_diagnostics = (stamp, key)


def _status(level: bytes, name: str, message: str, values: dict[str, str]) -> DiagnosticStatus:
    return DiagnosticStatus(level=level, name=name, message=message, hardware_id="umlm",
                            values=[KeyValue(key=k, value=v) for k, v in values.items()])


def main(args: list[str] | None = None) -> int:
    """Run the node until SIGINT or SIGTERM; 0 then, 2 for a refused parameter or command line.

    :func:`umlm_ros.nodes.launching.run_nodes`; on the way out the node logs how many estimates
    it made and what it dropped.
    """
    return run_nodes(args, [ForceEstimator], NODE_NAME)


if __name__ == "__main__":
    sys.exit(main())
