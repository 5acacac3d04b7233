"""A live and recorded 3-D view of the UMLM for RViz and Foxglove: ``ros2 run umlm_ros markers``.

Publishes ``markers`` (``visualization_msgs/MarkerArray``, every marker in frame ``world``):
the linkage as line strips from the measured joint states (arm, slider, bell crank, pusher,
each finger's phalanges and four-bar links), the vehicle, the object from ``sim/object_pose``
and one arrow per phalanx for the estimated contact force (``estimated_wrench/*``) and one for
the simulator's (``sim/contact_wrench/*``), in two colours. The geometry is the model's
(:class:`~umlm_ros.model.world_geometry.WorldGeometry`: forward kinematics from the same
parameters the simulator is built from); this node only reads the messages, calls it and
fills the markers. Default namespace ``/umlm``; every name is relative, so
``--ros-args -r __ns:=/other`` moves the whole interface (docs/interfaces.md, ``markers``).

One array per ``joint_states`` message, at most ``marker_rate`` per second of the messages'
stamps, stamped with that joint state's stamp: a replayed bag (``ros2 bag play``, Foxglove)
gives the same arrays. The inputs are taken in one go every ``1/marker_rate`` s of steady time
(0.1 s at most; :class:`~umlm_ros.nodes.wakeups.SubscriptionBatch`) and handled in the order
they arrived, so an array may appear up to that long after its joint state, with the same
content; with ``marker_rate`` 0 each message wakes the node and takes what waits. There is
no ``/tf`` (``tf2_msgs`` is not in the PyPI wheels): every marker is in ``world``.

Parameters: the node's own (:data:`PARAMETERS`) and every UMLM parameter of the packaged
``config/umlm.yaml``, declared read-only from the model's schema, so ``--params-file`` works.
"""

from __future__ import annotations

import collections
import math
import sys
from collections.abc import Callable

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from umlm_ros.model import ModelError, UMLMKinematics
from umlm_ros.model.world_geometry import (
    JOINT_NAMES,
    PHALANX_FRAMES,
    POLYLINES,
    JointPositions,
    WorldGeometry,
    convex_hull_triangles,
    quat_multiply_wxyz,
)
from umlm_ros.nodes.conversions import (
    hide_marker,
    joint_state_by_name,
    marker_message,
    pose_from_message,
    stamp_ns_of,
    update_marker,
    vector_of,
)
from umlm_ros.nodes.errors import CommandError, ConfigurationError, MeasurementError
from umlm_ros.nodes.force_estimator import PARAMETERS as ESTIMATOR_PARAMETERS
from umlm_ros.nodes.force_estimator import WRENCH_NAMES
from umlm_ros.nodes.health import (
    DIAGNOSTICS_PERIOD_S,
    DIAGNOSTICS_TOPIC,
    InputHealth,
    publish_statuses,
    status,
)
from umlm_ros.nodes.launching import run_nodes
from umlm_ros.nodes.parameters import (
    NodeParameter,
    RefusedChangesLogged,
    declare,
    declare_umlm_parameters,
)
from umlm_ros.nodes.throttle import WarningThrottle
from umlm_ros.nodes.wakeups import SubscriptionBatch
from umlm_ros.sim.objects import OBJECT_NAMES, object_shape
from umlm_ros.sim.robot import CHASSIS_CENTRE, CHASSIS_HALF_SIZE, CHASSIS_TOP

NODE_NAME = "markers"
DEFAULT_NAMESPACE = "/umlm"

# Topic names (relative), docs/interfaces.md.
JOINT_STATES_TOPIC = "joint_states"
OBJECT_POSE_TOPIC = "sim/object_pose"
ESTIMATED_WRENCH_TOPIC = "estimated_wrench/{name}"  # name: left_1 ... right_3
CONTACT_WRENCH_TOPIC = "sim/contact_wrench/{name}"
MARKERS_TOPIC = "markers"

WORLD_FRAME = "world"
QOS_DEPTH = 10
# The inputs are taken every MAX_TAKE_PERIOD_S at most (umlm_ros.nodes.wakeups); their
# queues hold 1 s at the simulator's 100 Hz.
MAX_TAKE_PERIOD_S = 0.1
INPUT_QOS_DEPTH = 100
SEED_MAX = 2**31 - 1

# Marker namespaces (``ns``); ids are stable: a polyline's index in POLYLINES, a phalanx's in
# PHALANX_FRAMES, 0 for the chassis and the object.
LINKAGE_NS = "linkage"
VEHICLE_NS = "vehicle"
OBJECT_NS = "object"
ESTIMATED_NS = "estimated_force"
TRUE_NS = "true_force"
WRENCH_SOURCES = (ESTIMATED_NS, TRUE_NS)

# Drawing choices: the simulator's colours (umlm_ros.sim.mjcf's geom classes), rgba.
GROUP_COLOURS = {
    "vehicle": (0.25, 0.25, 0.3, 1.0),
    "arm": (0.55, 0.57, 0.6, 1.0),
    "gripper_input": (0.3, 0.45, 0.7, 1.0),
    "finger_link": (0.8, 0.6, 0.2, 1.0),
    "phalanx": (0.85, 0.35, 0.25, 1.0),
}
OBJECT_COLOUR = (0.2, 0.7, 0.3, 0.5)  # half transparent: the arrows inside stay visible
FORCE_COLOURS = {ESTIMATED_NS: (1.0, 0.1, 0.6, 1.0), TRUE_NS: (0.1, 0.8, 1.0, 1.0)}
# Line widths, m: about the simulator's bar diameters; the phalanges are as thick as theirs.
GROUP_WIDTHS = {"vehicle": 0.03, "arm": 0.016, "gripper_input": 0.008, "finger_link": 0.004}
ARROW_SHAFT, ARROW_HEAD = 0.005, 0.012  # m: diameters (head length: the viewer's default)
# The cylinder lies along its frame's x (as the simulator's geom); a CYLINDER marker along z.
Z_TO_X_WXYZ = (math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0)  # +90 deg about y

PARAMETERS: dict[str, NodeParameter] = {
    item.name: item
    for item in (
        NodeParameter(
            "object", "sphere", "the object hardware_sim simulates, drawn at sim/object_pose",
            constraints=f"one of {', '.join(OBJECT_NAMES)}",
        ),
        NodeParameter(
            "seed", 0, "seed of the irregular object's shape, as hardware_sim's",
            low=0, high=SEED_MAX, integer=True,
        ),
        NodeParameter(
            "marker_rate", 10.0,
            "largest number of marker arrays per second of joint-state stamp time; 0: one "
            "per joint_states message", unit="Hz", low=0.0, high=1000.0,
        ),
        NodeParameter(
            "force_scale", 0.005, "length of a force arrow per newton", unit="m/N",
            low=0.0, high=1.0,
        ),
        NodeParameter(
            "min_force", 0.1, "a wrench with a smaller force gets no arrow", unit="N",
            low=0.0, high=1000.0,
        ),
        NodeParameter(
            "wrench_timeout", 0.5,
            "a wrench whose stamp is this much older than the joint state's gets no arrow",
            unit="s", low=0.001, high=60.0,
        ),
        ESTIMATOR_PARAMETERS["home_theta1"],
    )
}


class Markers(RefusedChangesLogged, Node):
    """The UMLM as a ``MarkerArray`` in ``world`` from ``joint_states`` and the wrenches.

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
        self.published = 0
        self.joint_states = 0  # accepted joint_states messages (drawn or skipped by the rate)
        self._dropped_reported = 0  # drops counted at the last diagnostics
        self.health = InputHealth((JOINT_STATES_TOPIC, OBJECT_POSE_TOPIC,
                                   ESTIMATED_WRENCH_TOPIC.format(name="*"),
                                   CONTACT_WRENCH_TOPIC.format(name="*")))
        self._warn = WarningThrottle(self.get_logger())
        try:
            self.params = declare_umlm_parameters(self)
            values = {name: declare(self, spec) for name, spec in PARAMETERS.items()}
            if values["object"] not in OBJECT_NAMES:
                raise PARAMETERS["object"].refused(values["object"])
            self.geometry = WorldGeometry(UMLMKinematics(self.params), values["home_theta1"],
                                          base_height=CHASSIS_TOP)
            self._object = self._object_marker(values["object"], int(values["seed"]))
        except ConfigurationError:
            self.destroy_node()
            raise
        except (ModelError, ValueError) as error:
            self.destroy_node()
            raise ConfigurationError(f"the UMLM parameters are refused: {error}") from error
        self.object_name = values["object"]
        rate = float(values["marker_rate"])
        self.period_ns = round(1e9 / rate) if rate > 0.0 else 0
        self.force_scale = float(values["force_scale"])
        self.min_force = float(values["min_force"])
        self.wrench_timeout_ns = round(float(values["wrench_timeout"]) * 1e9)
        self.object_pose: tuple[np.ndarray, np.ndarray] | None = None
        # Latest wrench per source and phalanx: (stamp ns, force N, torque N*m), phalanx frame.
        self.wrenches: dict[str, list[tuple[int, np.ndarray, np.ndarray] | None]] = {
            source: [None] * len(PHALANX_FRAMES) for source in WRENCH_SOURCES}
        self._last_stamp: int | None = None
        self._build_markers()

        qos = QoSProfile(depth=QOS_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        self._publisher = self.create_publisher(MarkerArray, MARKERS_TOPIC, qos)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        self.create_timer(DIAGNOSTICS_PERIOD_S, self.publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        # 14 topics at the simulator's rate, for an array at most marker_rate times a second:
        # taken that often (with marker_rate 0, each arrival wakes the node and takes them).
        self._inputs = SubscriptionBatch(
            self, period=min(MAX_TAKE_PERIOD_S, 1.0 / rate) if rate > 0.0 else None)
        inputs_qos = QoSProfile(depth=INPUT_QOS_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.VOLATILE)
        self._inputs.subscribe(JointState, JOINT_STATES_TOPIC, self._on_joint_states,
                               inputs_qos)
        self._inputs.subscribe(PoseStamped, OBJECT_POSE_TOPIC, self._on_object_pose,
                               inputs_qos)
        for source, template in ((ESTIMATED_NS, ESTIMATED_WRENCH_TOPIC),
                                 (TRUE_NS, CONTACT_WRENCH_TOPIC)):
            for index, name in enumerate(WRENCH_NAMES):
                self._inputs.subscribe(
                    WrenchStamped, template.format(name=name),
                    self._wrench_callback(source, index, template.format(name=name)),
                    inputs_qos)
        every = "every joint state" if not self.period_ns else f"at most {rate:g} Hz"
        self.get_logger().info(
            f"drawing the UMLM (gripper group {self.params.gripper_group!r}) and the "
            f"{self.object_name} in {WORLD_FRAME!r} on {MARKERS_TOPIC}, {every}; forces at "
            f"{self.force_scale:g} m/N")

    def on_exit(self) -> None:
        """Log how many arrays the node published and what it dropped (on the way out)."""
        rclpy.logging.get_logger(NODE_NAME).info(
            f"{self.published} marker arrays from {self.joint_states} joint states; dropped "
            f"{dict(self.rejected) or 'none'}")

    def diagnostics_status(self) -> DiagnosticStatus:
        """Return the node's health: inputs received and dropped, arrays published.

        OK while joint states are drawn; WARN before the first, and for a period in which a
        message was dropped.
        """
        values = {**self.health.values(advance=True), "published": str(self.published)}
        dropped = sum(self.rejected.values())
        fresh_drops, self._dropped_reported = dropped > self._dropped_reported, dropped
        if not self.published:
            level, message = DiagnosticStatus.WARN, f"no {JOINT_STATES_TOPIC} drawn yet"
        elif fresh_drops:
            level, message = DiagnosticStatus.WARN, f"dropped: {self.health.last_error}"
        else:
            level, message = DiagnosticStatus.OK, f"drawing on {MARKERS_TOPIC}"
        return status(level, f"{NODE_NAME}: markers", message, values)

    def publish_diagnostics(self) -> None:
        """Publish :meth:`diagnostics_status` (every second, steady clock)."""
        publish_statuses(self, self._diagnostics_pub, [self.diagnostics_status()])

    # ------------------------------------------------------------------ start-up
    def _object_marker(self, name: str, seed: int) -> Marker:
        """Return the object's marker in its own frame (the simulator's shape of ``name``)."""
        shape = object_shape(name, self.params.objects, irregular_seed=seed)
        if shape.geom_type == "sphere":
            diameter = 2.0 * shape.size[0]
            return marker_message(OBJECT_NS, 0, Marker.SPHERE, OBJECT_COLOUR,
                                  (diameter, diameter, diameter), WORLD_FRAME)
        if shape.geom_type == "cylinder":
            diameter, length = 2.0 * shape.size[0], 2.0 * shape.size[1]
            return marker_message(OBJECT_NS, 0, Marker.CYLINDER, OBJECT_COLOUR,
                                  (diameter, diameter, length), WORLD_FRAME)
        marker = marker_message(OBJECT_NS, 0, Marker.TRIANGLE_LIST, OBJECT_COLOUR,
                                (1.0, 1.0, 1.0), WORLD_FRAME)
        update_marker(marker, 0, points=convex_hull_triangles(shape.vertices))
        return marker

    def _build_markers(self) -> None:
        """Build the array's markers once; each message updates them in place."""
        thickness = self.params.finger.phalanx_thickness
        self._lines = [
            marker_message(LINKAGE_NS, index, Marker.LINE_STRIP, GROUP_COLOURS[line.group],
                           (GROUP_WIDTHS.get(line.group, thickness), 0.0, 0.0), WORLD_FRAME)
            for index, line in enumerate(POLYLINES)]
        self._chassis = marker_message(VEHICLE_NS, 0, Marker.CUBE, GROUP_COLOURS["vehicle"],
                                       [2.0 * half for half in CHASSIS_HALF_SIZE], WORLD_FRAME)
        self._arrows = {
            source: [marker_message(source, index, Marker.ARROW, FORCE_COLOURS[source],
                                    (ARROW_SHAFT, ARROW_HEAD, 0.0), WORLD_FRAME)
                     for index in range(len(PHALANX_FRAMES))]
            for source in WRENCH_SOURCES}
        self._array = MarkerArray()
        self._array.markers = [*self._lines, self._chassis, self._object,
                               *self._arrows[ESTIMATED_NS], *self._arrows[TRUE_NS]]

    # ------------------------------------------------------------------ bad input
    def _parse_or_drop(self, topic: str, key: str, parse: Callable, msg: object) -> object:
        """Return ``parse(msg)``, or None after a throttled warning if the message is bad.

        Nothing escapes an executor callback: an unexpected error drops the message too.
        """
        try:
            return parse(msg)
        except (MeasurementError, CommandError) as error:
            reason = str(error)
        except Exception as error:  # noqa: BLE001 - nothing escapes an executor callback
            reason = f"unreadable ({error!r})"
        self.rejected[key] += 1
        self.health.dropped(key, reason)
        self._warn(key, f"{topic} dropped: {reason}")
        return None

    # ------------------------------------------------------------------ callbacks
    def _on_object_pose(self, msg: PoseStamped) -> None:
        self.health.received(OBJECT_POSE_TOPIC)
        pose = self._parse_or_drop(OBJECT_POSE_TOPIC, OBJECT_POSE_TOPIC,
                                   lambda m: pose_from_message(m, WORLD_FRAME), msg)
        if pose is not None:
            self.object_pose = pose

    def _wrench_callback(self, source: str, index: int, topic: str) -> Callable:
        frame = PHALANX_FRAMES[index]
        key = ESTIMATED_WRENCH_TOPIC if source == ESTIMATED_NS else CONTACT_WRENCH_TOPIC

        def read(msg: WrenchStamped) -> tuple[int, np.ndarray, np.ndarray]:
            if msg.header.frame_id != frame:
                raise MeasurementError(f"header.frame_id = {msg.header.frame_id!r}: expected "
                                       f"{frame!r}")
            force, torque = vector_of(msg.wrench.force), vector_of(msg.wrench.torque)
            for name, values in (("wrench.force", force), ("wrench.torque", torque)):
                if not np.all(np.isfinite(values)):
                    raise MeasurementError(f"{name} = {values.tolist()} is not finite")
            return stamp_ns_of(msg.header.stamp), force, torque

        def on_wrench(msg: WrenchStamped) -> None:
            self.health.received(key.format(name="*"))
            wrench = self._parse_or_drop(topic, key.format(name="*"), read, msg)
            if wrench is not None:
                self.wrenches[source][index] = wrench

        return on_wrench

    def _read_joints(self, msg: JointState) -> JointPositions:
        fields = joint_state_by_name(msg, JOINT_NAMES, fields=("position",))
        return JointPositions.from_mapping(fields["position"])

    def _due(self, stamp: int) -> bool:
        """Whether a joint state of this stamp gets an array (``marker_rate``)."""
        last = self._last_stamp
        return not self.period_ns or last is None or not 0 <= stamp - last < self.period_ns

    def _on_joint_states(self, msg: JointState) -> None:
        self.health.received(JOINT_STATES_TOPIC)
        joints = self._parse_or_drop(JOINT_STATES_TOPIC, JOINT_STATES_TOPIC,
                                     self._read_joints, msg)
        if joints is None:
            return
        self.joint_states += 1
        stamp = stamp_ns_of(msg.header.stamp)
        if not self._due(stamp):
            return
        points = self._parse_or_drop(JOINT_STATES_TOPIC, JOINT_STATES_TOPIC,
                                     self.geometry.points, joints)
        if points is None:
            return
        try:
            self._publisher.publish(self._fill(stamp, joints, points))
        except Exception as error:  # noqa: BLE001 - nothing escapes an executor callback
            self.health.error(f"publishing the markers failed: {error!r}")
            self.get_logger().error(f"publishing the markers failed: {error!r}")
            return
        self._last_stamp = stamp
        self.published += 1

    # ------------------------------------------------------------------ output
    def _fill(self, stamp: int, joints: JointPositions,
              points: dict[str, np.ndarray]) -> MarkerArray:
        """Update every marker for one joint state; return the array."""
        lines = self.geometry.polylines(joints, points)
        for marker, line in zip(self._lines, POLYLINES, strict=True):
            update_marker(marker, stamp, points=lines[line.name])
        update_marker(self._chassis, stamp,
                      position=self.geometry.vehicle_origin(joints) + np.asarray(CHASSIS_CENTRE))
        if self.object_pose is None:
            hide_marker(self._object, stamp)
        else:
            position, quat_wxyz = self.object_pose
            if self._object.type == Marker.CYLINDER:
                quat_wxyz = quat_multiply_wxyz(quat_wxyz, Z_TO_X_WXYZ)
            update_marker(self._object, stamp, position=position, quat_wxyz=quat_wxyz)
        poses = None  # the phalanx frames, computed once a wrench needs them
        for source in WRENCH_SOURCES:
            for index, marker in enumerate(self._arrows[source]):
                arrow = None
                wrench = self.wrenches[source][index]
                if wrench is not None and abs(stamp - wrench[0]) <= self.wrench_timeout_ns \
                        and float(np.linalg.norm(wrench[1])) >= max(self.min_force, 1e-12):
                    poses = poses or self.geometry.phalanx_poses(joints, points)
                    arrow = poses.force_arrow(index, wrench[1], wrench[2], self.force_scale)
                if arrow is None:
                    hide_marker(marker, stamp)
                else:
                    update_marker(marker, stamp, points=np.array(arrow))
        return self._array


def main(args: list[str] | None = None) -> int:
    """Run the node until SIGINT or SIGTERM; 0 then, 2 for a refused parameter or command line.

    :func:`umlm_ros.nodes.launching.run_nodes`; on the way out the node logs how many arrays
    it published and what it dropped.
    """
    return run_nodes(args, [Markers], NODE_NAME)


if __name__ == "__main__":
    sys.exit(main())
