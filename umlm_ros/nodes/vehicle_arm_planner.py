"""The coordinated vehicle-arm planner as a ROS node: ``ros2 run umlm_ros vehicle_arm_planner``.

A thin adapter around :class:`~umlm_ros.model.planner.VehicleArmPlanner` (paper Sec. 3, Eqs.
27-29; docs/model.md "Planner"): a ``target_pose`` (the object's centre and orientation in
``world``) in, a ``plan`` (the vehicle position and the cycle's motor angles) and a
``planner/status`` line out. In the ``mechanism`` mode the grasp point is the depth below the
palm at which the open fingers clear the object (``object`` and ``seed``, the same parameters
as ``hardware_sim``'s, so one ``-p object:=...`` reaches both), turned by the target's
orientation.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from umlm_ros.model import ModelError, UMLMKinematics
from umlm_ros.model.errors import PlanningError
from umlm_ros.model.planner import DEFAULT_LIFT_HEIGHT, MODES, Plan, VehicleArmPlanner
from umlm_ros.nodes.conversions import (
    PLAN_NAMES,
    plan_message,
    quat_wxyz_of,
    stamp_ns_of,
    vector_of,
)
from umlm_ros.nodes.errors import ConfigurationError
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
from umlm_ros.sim.objects import OBJECT_NAMES, convex_form, object_shape

NODE_NAME = "vehicle_arm_planner"
DEFAULT_NAMESPACE = "/umlm"
TARGET_TOPIC = "target_pose"
PLAN_TOPIC = "plan"
STATUS_TOPIC = "planner/status"
WORLD_FRAME = "world"
SEED_MAX = 2**31 - 1

TARGET_QOS = QoSProfile(depth=10)
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

PARAMETERS: dict[str, NodeParameter] = {
    item.name: item
    for item in (
        NodeParameter("object", "sphere", "the object to grasp (Table 1): its shape gives the "
                      "grasp depth", constraints=f"one of {', '.join(OBJECT_NAMES)}"),
        NodeParameter("seed", 0, "seed of the irregular object's shape (as hardware_sim's)",
                      low=0, high=SEED_MAX, integer=True),
        NodeParameter("model", "mechanism",
                      "mechanism: the grasp point of our linkage, solved exactly; paper: "
                      "Eqs. 27-29 as printed", constraints=f"one of {', '.join(MODES)}"),
        NodeParameter("lift_height", DEFAULT_LIFT_HEIGHT,
                      "Delta h: the rise of the grasp point from the locked pose to the end "
                      "of the lift", unit="m", low=0.0, high=0.5),
        NodeParameter("finger_clearance", 0.001,
                      "gap between the open fingers and the object at the pre-grasp pose, and "
                      "the largest distance of the target from the arm's plane y = 0",
                      unit="m", low=0.0, high=0.05),
    )
}


class VehicleArmPlannerNode(RefusedChangesLogged, Node):
    """The planner behind ``target_pose``, ``plan`` and ``planner/status``.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node`; ``namespace`` defaults to ``/umlm``.

    Raises
    ------
    ConfigurationError
        If a parameter is refused; the message names it and gives the allowed values.
    """

    def __init__(self, **kwargs: object) -> None:
        kwargs.setdefault("namespace", DEFAULT_NAMESPACE)
        super().__init__(NODE_NAME, **kwargs)
        self._warn = WarningThrottle(self.get_logger())
        try:
            self.params = declare_umlm_parameters(self)
            values = {name: declare(self, spec) for name, spec in PARAMETERS.items()}
            if values["object"] not in OBJECT_NAMES:
                raise PARAMETERS["object"].refused(values["object"])
            if values["model"] not in MODES:
                raise PARAMETERS["model"].refused(values["model"])
            self.object_name = str(values["object"])
            self.mode = str(values["model"])
            self.lift_height = float(values["lift_height"])
            self.clearance = float(values["finger_clearance"])
            self.shape = object_shape(self.object_name, self.params.objects,
                                      irregular_seed=int(values["seed"]))
            self.planner = VehicleArmPlanner(self.params, self.mode,
                                             kinematics=UMLMKinematics(self.params))
        except (ConfigurationError, ModelError, ValueError) as error:
            self.destroy_node()
            if isinstance(error, ConfigurationError):
                raise
            raise ConfigurationError(f"the planner cannot be built: {error}") from error
        self.rejected = 0
        self.refused = 0
        self.plans = 0  # plan messages published
        self.health = InputHealth((TARGET_TOPIC,))
        self._last_status = ""
        self._planning_s: float | None = None  # wall time of the last plan computed
        self.last_plan: Plan | None = None
        self._last_key: tuple[float, ...] | None = None
        self._plan_pub = self.create_publisher(JointState, PLAN_TOPIC, LATCHED_QOS)
        self._status_pub = self.create_publisher(String, STATUS_TOPIC, LATCHED_QOS)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        self.create_subscription(PoseStamped, TARGET_TOPIC, self._on_target, TARGET_QOS)
        self.create_timer(DIAGNOSTICS_PERIOD_S, lambda: self.publish_diagnostics(advance=True),
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._status(f"ready: object {self.object_name!r}, mode {self.mode}, lift_height "
                     f"{self.lift_height:g} m")

    # ------------------------------------------------------------------ helpers

    def _status(self, text: str) -> None:
        self._last_status = text
        self._status_pub.publish(String(data=text))

    def _drop(self, reason: str) -> None:
        self.rejected += 1
        self.health.dropped(TARGET_TOPIC, reason)
        self._warn("target", f"{TARGET_TOPIC} dropped: {reason}")
        self._status(f"dropped: {reason}")

    def diagnostics_status(self, advance: bool = False) -> DiagnosticStatus:
        """Return the planner's health: targets received, dropped, refused, plans, last error.

        WARN while the last target was dropped or refused (the message is its status line).
        """
        last = self._last_status
        level = DiagnosticStatus.WARN if last.startswith(("dropped", "refused")) else \
            DiagnosticStatus.OK
        values = {
            **self.health.values(advance=advance),
            "refused": str(self.refused),
            "plans": str(self.plans),
            "planning_time_s": "none" if self._planning_s is None else f"{self._planning_s:.3f}",
        }
        return status(level, f"{NODE_NAME}: planner", last, values)

    def publish_diagnostics(self, advance: bool = False) -> None:
        """Publish :meth:`diagnostics_status` (every second, steady clock, and per target)."""
        publish_statuses(self, self._diagnostics_pub, [self.diagnostics_status(advance)])

    # ------------------------------------------------------------------ the target
    def _on_target(self, msg: PoseStamped) -> None:
        self.health.received(TARGET_TOPIC)
        try:
            self._plan_target(msg)
        finally:
            self.publish_diagnostics()

    def _plan_target(self, msg: PoseStamped) -> None:
        try:
            frame = msg.header.frame_id
            position = vector_of(msg.pose.position)
            quat_wxyz = quat_wxyz_of(msg.pose.orientation)
            stamp = stamp_ns_of(msg.header.stamp)
        except Exception as error:  # noqa: BLE001 - nothing escapes an executor callback
            self._drop(f"unreadable ({error!r})")
            return
        if frame != WORLD_FRAME:
            self._drop(f"frame_id {frame!r}: expected {WORLD_FRAME!r} (the object's centre in "
                       "the world frame)")
            return
        if not np.all(np.isfinite(position)):
            self._drop(f"position {position.tolist()!r} is not finite")
            return
        norm = float(np.linalg.norm(quat_wxyz))
        if not (math.isfinite(norm) and norm > 1e-6):
            self._drop(f"orientation {quat_wxyz.tolist()!r} (w, x, y, z) is not a rotation")
            return
        key = tuple(np.round(np.concatenate([position, quat_wxyz / norm]), 9).tolist())
        if key == self._last_key and self.last_plan is not None:
            # The same target again: the same plan, at once (planning takes up to a second).
            self._publish(self.last_plan, stamp)
            return
        started = time.perf_counter()
        try:
            grasp = (convex_form(self.shape, quat_wxyz / norm) if self.mode == "mechanism"
                     else None)
            plan = self.planner.plan(position, grasp, lift_height=self.lift_height,
                                     clearance=self.clearance)
        except PlanningError as error:
            self.refused += 1
            self.health.error(f"target refused: {error}")
            self._warn("refused", f"target refused: {error}")
            self._status(f"refused: {error}")
            return
        except (ModelError, ValueError) as error:
            self._drop(str(error))
            return
        self._planning_s = time.perf_counter() - started
        self._last_key, self.last_plan = key, plan
        self._publish(plan, stamp)
        deg = math.degrees
        self._status(
            f"planned: vehicle_x {plan.vehicle_x:.4f} m, theta0 {deg(plan.theta0):.2f} deg, "
            f"theta1 pre-grasp {deg(plan.theta1_pregrasp):.2f}, lock "
            f"{deg(plan.theta1_lock):.2f}, lift {deg(plan.theta1_lift):.2f} deg")

    def _publish(self, plan: Plan, stamp_ns: int) -> None:
        if stamp_ns == 0:
            stamp_ns = self.get_clock().now().nanoseconds
        self._plan_pub.publish(plan_message(
            stamp_ns, [getattr(plan, name) for name in PLAN_NAMES]))
        self.plans += 1


def main(args: list[str] | None = None) -> int:
    """Run the node until SIGINT or SIGTERM; 0 then, 2 for a refused parameter."""
    return run_nodes(args, [VehicleArmPlannerNode], NODE_NAME)


if __name__ == "__main__":
    sys.exit(main())
