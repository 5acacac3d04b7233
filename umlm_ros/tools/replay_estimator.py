"""Run the force estimator offline over a recorded bag: ``ros2 run umlm_ros replay_estimator BAG``.

Reads the bag (``loading_cycle``'s or ``bringup --record``'s) with rosbags' ``AnyReader``,
turns the raw CDR of ``joint_states`` and the estimator's target topic into real messages with
rclpy's ``deserialize_message``, and feeds them through
:class:`~umlm_ros.nodes.estimation.StampedEstimator`, the very code the ``force_estimator``
node runs on each message. Then:

1. **Reproduction.** Each recorded ``estimated_wrench`` message is matched by stamp (each
   carries its joint state's stamp) with the replayed estimate of that joint state and compared
   bit for bit (the float64 bytes of force and torque, and the frame). It prints how many
   estimates were reproduced exactly, how many differ (with the largest difference), how many
   have no joint state in the bag (outside the recorded joint states: the recorder subscribed
   to the topics at different times), and how many joint states have no recorded estimate
   (the node did not receive them, or withheld the estimate: an input torque unknown on the
   slider's stop). Those are not fed: the estimator keeps the last observable input torque,
   so the replay follows only the samples the node estimated (a withheld estimate changes
   nothing in it). A replayed estimate with an unknown input torque is not published either,
   as in the node.
   Targets are fed in stamp order; the estimator pairs each joint state with the newest target
   stamped before it, as the node does. The node's own count of targets that came too late
   (``late_target_pose`` of its last ``/diagnostics``) is printed beside.
2. **Error table.** Per phase (GRASP, LOCKED, LIFT, HOLD, from the recorded ``phase`` by bag
   time) and phalanx, the median and 95th percentile of the absolute and relative error of the
   recorded pressing force against the simulator's ``sim/contact_wrench`` of the same stamp
   (the force along the phalanx's inward normal, N). The relative error only where the
   simulated force is at least :data:`MIN_RELATIVE_FORCE_N`.

The estimator's settings must be those of the recording's node: the same params files, gripper
group and object (``loading_cycle``'s ``--gripper-group`` and ``--object``; its estimator's
``target_pose`` is ``sim/object_pose``, this tool's default ``--target-topic``).

Exit code 0 when every recorded estimate within the recorded joint states was reproduced
exactly; 1 when one differs or has no joint state, or none could be compared; 2 for refused
arguments (no bag, a params file that cannot be read, a refused parameter).
"""

from __future__ import annotations

import argparse
import bisect
import math
import re
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from umlm_ros.model import ModelError, UMLMParameters, load_parameters
from umlm_ros.model.errors import MeasurementError
from umlm_ros.model.estimator import EstimatorOptions
from umlm_ros.model.parameters import default_config_path
from umlm_ros.model.phases import Phase
from umlm_ros.nodes.bag_storage import jazzy_typestore
from umlm_ros.nodes.conversions import stamp_ns_of, vector_of
from umlm_ros.nodes.errors import ConfigurationError
from umlm_ros.nodes.estimation import StampedEstimator
from umlm_ros.nodes.force_estimator import (
    ESTIMATED_WRENCH_TOPIC,
    JOINT_STATES_TOPIC,
    NODE_NAME,
    PARAMETERS,
    WRENCH_NAMES,
    estimator_options,
)

PROCESS_NAME = "replay_estimator"
TABLE_PHASES = (Phase.GRASP, Phase.LOCKED, Phase.LIFT, Phase.HOLD)
MIN_RELATIVE_FORCE_N = 1.0
"""Simulated pressing force below which no relative error is taken (N)."""
GROUND_TRUTH_TOPIC = "sim/contact_wrench/{name}"
PHASE_TOPIC = "phase"
DIAGNOSTICS_TOPIC = "/diagnostics"
ESTIMATOR_STATUS = f"{NODE_NAME}: estimator"
LATE_TARGETS_KEY = "late_target_pose"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROCESS_NAME,
        description="Run the force estimator over a recorded bag's joint states, check that it "
                    "reproduces the recorded estimates exactly and print its error against "
                    "the simulator's contact wrenches per phase and phalanx.")
    parser.add_argument("bag", type=Path, help="the bag directory (or its .mcap file)")
    parser.add_argument("--params-file", type=Path, action="append", default=None,
                        help="ROS 2 params file(s) the recording's nodes were given, after the "
                             "packaged config/umlm.yaml (repeatable; later files win)")
    parser.add_argument("--gripper-group", default=None,
                        help="gripper group of the recording (default: the params files', B)")
    parser.add_argument("--object", default=None,
                        help="the estimator's object parameter (default: the params files', "
                             "sphere)")
    parser.add_argument("--namespace", default="/umlm",
                        help="the suite's namespace in the bag (default: /umlm)")
    parser.add_argument("--target-topic", default="sim/object_pose",
                        help="what the estimator's target_pose was, relative to the namespace "
                             "(default: sim/object_pose, as loading_cycle remaps it; "
                             "target_pose for bringup --record)")
    return parser


# ---------------------------------------------------------------------- settings
def _node_pattern(key: str) -> re.Pattern:
    """Return a params file's node key (``/**``, ``/umlm/name``, ``/**/name``) as a regex."""
    key = key if key.startswith("/") else "/" + key
    text = re.escape(key).replace(r"/\*\*", "(?:/[^/]+)*").replace(r"\*", "[^/]+")
    return re.compile(text)


def estimator_values(paths: Iterable[Path], node_name: str,
                     object_name: str | None = None) -> dict[str, object]:
    """Return the estimator node's own parameters as ``paths`` set them for ``node_name``.

    Defaults of :data:`~umlm_ros.nodes.force_estimator.PARAMETERS`, then each file's entries
    that match the node's fully qualified name (``/**`` and other wildcards before the node's
    own entry, as ROS applies them), then ``object_name``.

    Raises
    ------
    ConfigurationError
        For a file that cannot be read or a value outside its range.
    """
    values = {name: spec.default for name, spec in PARAMETERS.items()}
    for path in paths:
        try:
            document = yaml.safe_load(Path(path).read_text())
        except (OSError, yaml.YAMLError) as error:
            raise ConfigurationError(f"cannot read parameters from {path}: {error}") from error
        if not isinstance(document, Mapping):
            raise ConfigurationError(f"{path}: not a ROS 2 parameters file")
        keys = sorted((key for key in document if _node_pattern(str(key)).fullmatch(node_name)),
                      key=lambda key: "*" not in str(key))
        for key in keys:
            entry = document[key]
            given = entry.get("ros__parameters", {}) if isinstance(entry, Mapping) else {}
            values.update({name: value for name, value in given.items() if name in PARAMETERS})
    if object_name is not None:
        values["object"] = object_name
    for name, spec in PARAMETERS.items():
        if spec.low is not None and isinstance(values[name], int) and not spec.integer:
            values[name] = float(values[name])
        spec.check(values[name])
    return values


def replay_settings(options: argparse.Namespace) -> tuple[UMLMParameters, EstimatorOptions]:
    """Return the UMLM parameters and estimator options for the bag's estimator.

    Raises
    ------
    ConfigurationError
        As :func:`estimator_values`, or for UMLM parameters the model refuses.
    """
    files = list(options.params_file or [])
    node_name = f"{options.namespace.rstrip('/')}/{NODE_NAME}"
    values = estimator_values(files, node_name, options.object)
    try:
        params = load_parameters([default_config_path(), *files], options.gripper_group)
    except (ModelError, KeyError, ValueError) as error:
        raise ConfigurationError(f"the UMLM parameters are refused: {error}") from error
    return params, estimator_options(values)


# ---------------------------------------------------------------------- the bag
@dataclass
class Recording:
    """What the replay reads from a bag; stamps and bag times in ns."""

    joint_states: list[tuple[int, JointState]] = field(default_factory=list)  # (bag time, msg)
    targets: list[PoseStamped] = field(default_factory=list)
    estimates: dict[int, dict[str, list[WrenchStamped]]] = field(default_factory=dict)
    ground_truth: dict[int, dict[str, WrenchStamped]] = field(default_factory=dict)
    phases: list[tuple[int, str]] = field(default_factory=list)  # (bag time, phase)
    late_targets: str | None = None  # the node's last diagnostics' late_target_pose


def read_recording(bag: Path, namespace: str, target_topic: str) -> Recording:
    """Read the topics the replay needs from ``bag``, deserialised by rclpy."""
    prefix = namespace.rstrip("/") + "/"
    joints, target = prefix + JOINT_STATES_TOPIC, prefix + target_topic
    estimated = {prefix + ESTIMATED_WRENCH_TOPIC.format(name=name): name
                 for name in WRENCH_NAMES}
    simulated = {prefix + GROUND_TRUTH_TOPIC.format(name=name): name for name in WRENCH_NAMES}
    wanted = {joints, target, prefix + PHASE_TOPIC, DIAGNOSTICS_TOPIC, *estimated, *simulated}
    out = Recording()
    with AnyReader([bag], default_typestore=jazzy_typestore()) as reader:
        connections = [c for c in reader.connections if c.topic in wanted]
        for connection, bag_time, raw in reader.messages(connections=connections):
            topic, data = connection.topic, bytes(raw)
            if topic == joints:
                out.joint_states.append((bag_time, deserialize_message(data, JointState)))
            elif topic == target:
                out.targets.append(deserialize_message(data, PoseStamped))
            elif topic in estimated:
                msg = deserialize_message(data, WrenchStamped)
                out.estimates.setdefault(stamp_ns_of(msg.header.stamp), {}).setdefault(
                    estimated[topic], []).append(msg)
            elif topic in simulated:
                msg = deserialize_message(data, WrenchStamped)
                out.ground_truth.setdefault(stamp_ns_of(msg.header.stamp), {})[
                    simulated[topic]] = msg
            elif topic == DIAGNOSTICS_TOPIC:
                for status in deserialize_message(data, DiagnosticArray).status:
                    if status.name == ESTIMATOR_STATUS:
                        values = {item.key: item.value for item in status.values}
                        out.late_targets = values.get(LATE_TARGETS_KEY, out.late_targets)
            else:
                out.phases.append((bag_time, deserialize_message(data, String).data))
    return out


# ---------------------------------------------------------------------- the replay
@dataclass
class Reproduction:
    """How the replayed estimates compare with the recorded ones (counts of estimates)."""

    reproduced: int = 0
    differing: int = 0
    outside: int = 0  # recorded, before or after the recorded joint states
    unmatched: int = 0  # recorded, within them, but no joint state of its stamp
    not_estimated: int = 0  # joint states without a recorded estimate (not fed)
    refused: int = 0  # joint states the estimator refused
    largest_force_n: float = 0.0
    largest_torque_nm: float = 0.0
    first_differing_ns: int | None = None

    @property
    def exact(self) -> bool:
        """Whether every recorded estimate that can be compared was reproduced exactly."""
        return self.reproduced > 0 and self.differing == 0 and self.unmatched == 0


def _bits(msg: WrenchStamped) -> bytes:
    return np.array([*vector_of(msg.wrench.force), *vector_of(msg.wrench.torque)]).tobytes()


def replay(recording: Recording, params: UMLMParameters,
           options: EstimatorOptions) -> Reproduction:
    """Feed the recorded inputs through :class:`StampedEstimator` and compare (see module)."""
    stamped = StampedEstimator(params, options)
    result = Reproduction()
    estimated = [(stamp_ns_of(msg.header.stamp), msg) for _, msg in recording.joint_states]
    fed = [(stamp, msg) for stamp, msg in estimated if stamp in recording.estimates]
    result.not_estimated = len(estimated) - len(fed)
    targets = sorted(recording.targets, key=lambda msg: stamp_ns_of(msg.header.stamp))
    next_target = 0
    replayed: dict[int, list[WrenchStamped]] = {}
    for stamp, msg in fed:
        while next_target < len(targets) and stamp_ns_of(
                targets[next_target].header.stamp) <= stamp:
            try:
                stamped.add_target(targets[next_target])
            except MeasurementError:
                pass  # the node dropped it too
            next_target += 1
        try:
            estimate = stamped.estimate(msg)
        except MeasurementError:
            result.refused += 1
            continue
        if estimate.estimate.known:  # the node publishes nothing for an unknown input torque
            replayed[stamp] = stamped.wrench_messages(estimate)
    stamps = [stamp for stamp, _ in estimated]
    first, last = (min(stamps), max(stamps)) if stamps else (0, -1)
    for stamp, by_name in sorted(recording.estimates.items()):
        if stamp not in replayed:
            if first <= stamp <= last:
                result.unmatched += 1
            else:
                result.outside += 1
            continue
        mine = dict(zip(WRENCH_NAMES, replayed[stamp], strict=True))
        same = True
        for name, messages in by_name.items():
            for recorded in messages:
                if (recorded.header.frame_id == mine[name].header.frame_id
                        and _bits(recorded) == _bits(mine[name])):
                    continue
                same = False
                result.largest_force_n = max(result.largest_force_n, float(np.max(np.abs(
                    vector_of(recorded.wrench.force) - vector_of(mine[name].wrench.force)))))
                result.largest_torque_nm = max(result.largest_torque_nm, float(np.max(np.abs(
                    vector_of(recorded.wrench.torque) - vector_of(mine[name].wrench.torque)))))
        if same:
            result.reproduced += 1
        else:
            result.differing += 1
            if result.first_differing_ns is None:
                result.first_differing_ns = stamp
    return result


# ---------------------------------------------------------------------- the error table
@dataclass(frozen=True)
class ErrorRow:
    """Errors of one phalanx's pressing force in one phase: N, and fractions."""

    phase: Phase
    phalanx: str
    samples: int
    abs_median: float
    abs_p95: float
    relative_samples: int
    rel_median: float
    rel_p95: float


def error_table(recording: Recording, normals: np.ndarray) -> list[ErrorRow]:
    """Return the errors of the recorded pressing force, per phase and phalanx (see module).

    ``normals``: (6, 3) inward normals of the phalanges in their frames.
    """
    bag_time_of = {stamp_ns_of(msg.header.stamp): bag_time
                   for bag_time, msg in recording.joint_states}
    phase_times = [bag_time for bag_time, _ in recording.phases]
    pairs: dict[tuple[Phase, str], list[tuple[float, float]]] = {}
    for stamp, by_name in recording.estimates.items():
        truth = recording.ground_truth.get(stamp)
        if truth is None or stamp not in bag_time_of:
            continue
        index = bisect.bisect_right(phase_times, bag_time_of[stamp]) - 1
        if index < 0:
            continue
        try:
            phase = Phase(recording.phases[index][1])
        except ValueError:
            continue
        for row, name in enumerate(WRENCH_NAMES):
            if name in by_name and name in truth:
                estimated = -float(vector_of(by_name[name][0].wrench.force) @ normals[row])
                simulated = -float(vector_of(truth[name].wrench.force) @ normals[row])
                pairs.setdefault((phase, name), []).append((estimated, simulated))
    rows = []
    for phase in TABLE_PHASES:
        for name in WRENCH_NAMES:
            values = np.array(pairs.get((phase, name), []), dtype=float).reshape(-1, 2)
            errors = np.abs(values[:, 0] - values[:, 1])
            pressed = values[:, 1] >= MIN_RELATIVE_FORCE_N
            relative = errors[pressed] / values[pressed, 1]

            def stat(data: np.ndarray, q: float) -> float:
                return float(np.percentile(data, q)) if data.size else math.nan

            rows.append(ErrorRow(phase, name, len(values), stat(errors, 50), stat(errors, 95),
                                 int(pressed.sum()), stat(relative, 50), stat(relative, 95)))
    return rows


def _percent(value: float) -> str:
    return "    -" if math.isnan(value) else f"{100.0 * value:5.1f}"


def format_table(rows: Sequence[ErrorRow]) -> str:
    """Return the error table as printed."""
    lines = [f"pressing force against sim/contact_wrench (relative where the simulated force "
             f">= {MIN_RELATIVE_FORCE_N:g} N)",
             "  phase   phalanx  samples  |error| N median    p95  relative % median    p95"
             "  (samples)"]
    for row in rows:
        absolute = ("        -       -" if row.samples == 0 else
                    f"{row.abs_median:17.2f} {row.abs_p95:6.2f}")
        lines.append(f"  {row.phase.value:7s} {row.phalanx:8s} {row.samples:7d} {absolute}"
                     f"   {_percent(row.rel_median):>16s} {_percent(row.rel_p95):>6s}"
                     f"  ({row.relative_samples})")
    return "\n".join(lines)


def main(args: Sequence[str] | None = None) -> int:
    """Replay, compare and print; return the exit code (0 reproduced, 1 not, 2 bad input)."""
    options = _parser().parse_args(args)
    bag: Path = options.bag
    if not bag.exists():
        print(f"{PROCESS_NAME}: {bag} does not exist", file=sys.stderr)
        return 2
    try:
        params, estimator = replay_settings(options)
    except ConfigurationError as error:
        print(f"{PROCESS_NAME}: {error}", file=sys.stderr)
        return 2
    try:
        recording = read_recording(bag, options.namespace, options.target_topic)
    except Exception as error:  # noqa: BLE001 - rosbags raises several kinds; one line, code 2
        print(f"{PROCESS_NAME}: cannot read {bag}: {error}", file=sys.stderr)
        return 2
    result = replay(recording, params, estimator)
    print(f"{PROCESS_NAME}: {bag}, gripper group {params.gripper_group}, "
          f"{estimator.contact_model} contacts ({estimator.object_name}), targets from "
          f"{options.namespace.rstrip('/')}/{options.target_topic} "
          f"({len(recording.targets)})")
    print(f"  joint states: {len(recording.joint_states)} in the bag, "
          f"{len(recording.joint_states) - result.not_estimated} with a recorded estimate "
          f"replayed ({result.refused} refused), {result.not_estimated} without one (not fed)")
    print(f"  recorded estimates: {result.reproduced} reproduced exactly, {result.differing} "
          f"differ (largest difference {result.largest_force_n:.3g} N, "
          f"{result.largest_torque_nm:.3g} N*m), {result.unmatched} without their joint state, "
          f"{result.outside} outside the recorded joint states")
    if result.first_differing_ns is not None:
        print(f"  first differing estimate: stamp {result.first_differing_ns / 1e9:.3f} s")
    if recording.late_targets is not None:
        print(f"  the node's last diagnostics: {recording.late_targets} target(s) arrived after "
              "an estimate that would have used them")
    stamped = StampedEstimator(params, estimator)
    print(format_table(error_table(recording, stamped.estimator.normals)))
    if result.exact:
        print(f"{PROCESS_NAME}: every recorded estimate reproduced exactly")
        return 0
    print(f"{PROCESS_NAME}: not every recorded estimate was reproduced", flush=True)
    return 1


if __name__ == "__main__":
    sys.exit(main())
