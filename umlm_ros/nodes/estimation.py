"""What ``force_estimator`` does with each message, without a ROS graph.

:class:`StampedEstimator` takes the node's input messages (``joint_states``, ``target_pose``)
and returns each estimate with the ``WrenchStamped`` messages the node publishes. The node
(:mod:`umlm_ros.nodes.force_estimator`) calls it from its callbacks, and ``replay_estimator``
(:mod:`umlm_ros.tools.replay_estimator`) calls it over a recorded bag: one code path, so a
replay reproduces the recorded estimates bit for bit.

**Which target a joint state is paired with.** The estimate of a joint state stamped t uses
the newest ``target_pose`` stamped strictly before t among the targets received; none
(midpoint contacts) if no target received is stamped before t. The choice depends on the
stamps only, not on which message happened to arrive first, so a replay that knows every
target makes the same choice. "Strictly before" because hardware_sim publishes
``sim/object_pose`` microseconds after ``joint_states`` of the same stamp: whether that pose is
there when the joint state is estimated is a race (measured over a recorded cycle: absent at
221 of 1669 estimates, present at the others; the node before, which used the latest pose
received, used it for 0 of 559 estimates with contact, and the pose two periods old for 91),
while the pose one period (10 ms of simulation) earlier is there (1668 of 1668). The node
takes every target waiting in its queue before it estimates a joint state. A target stamped
before an estimate already made, which that estimate would have used, arrived too late for
it: :attr:`StampedEstimator.late_targets` counts them (the node reports it in its
diagnostics); such estimates, and those of a target the node never received, differ from a
replay. A target's stamp must be on the joint states' clock (simulation time under
hardware_sim); a stamp of 0 (unstamped) always counts as before.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import PoseStamped, WrenchStamped
from sensor_msgs.msg import JointState

from umlm_ros.model.errors import MeasurementError
from umlm_ros.model.estimator import (
    JOINT_NAMES,
    PHALANX_FRAMES,
    EstimatorOptions,
    ForceEstimate,
    GripperForceEstimator,
    JointSample,
    ObjectGeometry,
)
from umlm_ros.model.parameters import UMLMParameters
from umlm_ros.nodes.conversions import (
    joint_state_by_name,
    pose_from_message,
    stamp_ns_of,
    wrench_stamped_message,
)

WORLD_FRAME = "world"
TARGET_HISTORY = 256
"""Most targets kept to pair joint states with: more than the node's ``target_pose`` queue
holds (200), so that after a stall the target stamped before a joint state is still here.
Targets received before the one the latest estimate used are let go (joint states come in
stamp order), so it holds the target in use and those stamped after it."""


@dataclass(frozen=True)
class StampedTarget:
    """One received target: its stamp (ns) and the object it places."""

    stamp_ns: int
    geometry: ObjectGeometry


@dataclass(frozen=True)
class StampedEstimate:
    """The estimate of one joint state, with what it was made from.

    Attributes
    ----------
    stamp_ns : int
        The joint state's stamp, ns (the estimate's messages carry it).
    estimate : ForceEstimate
        The model's estimate.
    target_stamp_ns : int or None
        Stamp of the target it used, ns; None for none (midpoint contacts).
    force, torque : array (6, 3), N and N*m
        The contact wrench on each phalanx in its own frame
        (:meth:`~umlm_ros.model.estimator.GripperForceEstimator.wrenches`).
    """

    stamp_ns: int
    estimate: ForceEstimate
    target_stamp_ns: int | None
    force: np.ndarray
    torque: np.ndarray


class StampedEstimator:
    """The force estimator over messages: targets kept by stamp, one estimate per joint state.

    Parameters
    ----------
    params : UMLMParameters
        The UMLM (the selected gripper group's springs, the objects' sizes).
    options : EstimatorOptions
        The estimator's settings (the node's parameters).

    Attributes
    ----------
    estimator : GripperForceEstimator
        The model; it keeps the last observable input torque of each finger, so joint states
        must come in stamp order (a replay feeds them as recorded).
    late_targets : int
        Targets that arrived after an estimate that would have used them had been made.
    """

    def __init__(self, params: UMLMParameters, options: EstimatorOptions) -> None:
        self.params = params
        self.options = options
        self.estimator = GripperForceEstimator(params, options)
        self.late_targets = 0
        self._targets: collections.deque[StampedTarget] = collections.deque(
            maxlen=TARGET_HISTORY)
        self._last_estimate: tuple[int, int | None] | None = None  # (stamp, target stamp)

    @property
    def target(self) -> ObjectGeometry | None:
        """The target received last (None before the first)."""
        return self._targets[-1].geometry if self._targets else None

    def read_target(self, msg: PoseStamped) -> ObjectGeometry:
        """Return the object that a ``target_pose`` message places (frame ``world``).

        A cylinder where ``options`` names it, else a sphere: only the shaped objects'
        contacts read it.

        Raises
        ------
        MeasurementError
            For another frame, a non-finite value or a zero quaternion.
        """
        position, quat_wxyz = pose_from_message(msg, WORLD_FRAME)
        name = self.options.object_name if self.options.shaped else "sphere"
        return ObjectGeometry.from_pose(name, self.params.objects, position, quat_wxyz)

    def add_target(self, msg: PoseStamped) -> StampedTarget:
        """Keep a ``target_pose`` message for the joint states stamped after it.

        Raises
        ------
        MeasurementError
            As :meth:`read_target`; nothing is kept then.
        """
        target = StampedTarget(stamp_ns_of(msg.header.stamp), self.read_target(msg))
        last = self._last_estimate
        if last is not None and target.stamp_ns < last[0] and (
                last[1] is None or target.stamp_ns > last[1]):
            self.late_targets += 1
        self._targets.append(target)
        return target

    def target_for(self, stamp_ns: int) -> StampedTarget | None:
        """Return the newest target stamped strictly before ``stamp_ns`` (None if none is)."""
        chosen = None
        for target in self._targets:
            if target.stamp_ns < stamp_ns and (chosen is None
                                               or target.stamp_ns >= chosen.stamp_ns):
                chosen = target
        return chosen

    def estimate(self, msg: JointState) -> StampedEstimate:
        """Estimate one ``joint_states`` message with the target stamped before it.

        Raises
        ------
        MeasurementError
            For a message the estimator cannot use (names, lengths, non-finite values,
            angles or travel out of range, a stamp before the last estimate's); the model's
            state is unchanged then.
        """
        stamp = stamp_ns_of(msg.header.stamp)
        fields = joint_state_by_name(msg, JOINT_NAMES)
        sample = JointSample.from_joints(fields["position"], fields["effort"])
        last = self._last_estimate
        if last is not None and stamp < last[0]:
            # Stamped before the estimate already made: a stale or foreign message (checked
            # after the fields, so that a message bad in itself is dropped for what is wrong
            # in it, and before the model, whose state it would change).
            raise MeasurementError(f"joint_states stamp {stamp / 1e9:.4f} s goes back from "
                                   f"{last[0] / 1e9:.4f} s")
        target = self.target_for(stamp)
        estimate = self.estimator.estimate(sample, None if target is None else target.geometry)
        force, torque = self.estimator.wrenches(estimate)
        target_stamp = None if target is None else target.stamp_ns
        while target is not None and self._targets[0].stamp_ns < target.stamp_ns:
            self._targets.popleft()
        self._last_estimate = (stamp, target_stamp)
        return StampedEstimate(stamp, estimate, target_stamp, force, torque)

    @staticmethod
    def wrench_messages(
        result: StampedEstimate, out: list[WrenchStamped] | None = None
    ) -> list[WrenchStamped]:
        """Return the six ``estimated_wrench`` messages (:data:`PHALANX_FRAMES` order).

        ``out``: six messages to fill in place (the node reuses its own).
        """
        out = out if out is not None else [WrenchStamped() for _ in PHALANX_FRAMES]
        for row, (frame, msg) in enumerate(zip(PHALANX_FRAMES, out, strict=True)):
            wrench_stamped_message(result.stamp_ns, frame, result.force[row],
                                   result.torque[row], msg)
        return out
