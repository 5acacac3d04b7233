"""Figures of a recorded loading cycle: ``ros2 run umlm_ros plot_bag BAG [BAG2]``.

A bag of ``loading_cycle`` (``bag_recorder``'s rosbag2 directory, MCAP) is read into numpy time
series by :func:`read_bag` (reusable without the plots), and drawn as PNGs (matplotlib, Agg):

- ``fig3b_bag.png``: θ1, θ0, θ4 (change from the start) and the slider travel over time, the
  phases shaded and labelled (the recorded counterpart of Fig. 3b).
- ``forces_one_finger.png``: the left finger's three phalanges, estimated (dashed) against
  simulated (solid) pressing force (Figs. 16 and 18).
- ``forces_both_fingers.png``: one row per phalanx, left and right finger, estimated against
  simulated (Figs. 17 and 19).
- ``vehicle_x.png``: the vehicle's x (``odom``) against the plan's ``vehicle_x``.
- ``grasp_uniformity.png``: the estimator's ``grasp_uniformity`` over time, beside the same
  measure of the simulated forces.

With two bags (group A and group B, as the paper compares them) every figure has one column per
bag, side by side. The bag does not record the gripper group (no parameter events, nothing in
the metadata), so the columns are titled with ``--labels`` (default: the bag directories' names).

**Time** is simulation time, s: the header stamps of ``joint_states``, the wrenches and
``odom``. ``phase`` has no stamp: its bag time (reception) is mapped to simulation time through
the force estimator's ``/diagnostics``, whose stamps are those of the joint states they describe
(about one a simulated second and at every change). Not through ``/clock`` or the joint states:
under load the recorder falls behind on those 100 Hz topics while a rare ``phase`` message gets
through at once, so their bag times lag (a RELEASE drawn 1.4 s early was measured).
``grasp_uniformity`` (no stamp either) comes right after the six estimated wrenches of each
estimate: it is aligned with them in sequence, at the offset where its values equal the
uniformity of the estimated forces.

**Pressing force** of a phalanx is the force along its inward normal, ``-F . n`` (N,
docs/interfaces.md: a wrench's force is minus the pressing force times the inward normal). The
normal is fixed in the phalanx frame; it is read from the bag itself as minus the direction of
the estimated force (the estimator writes ``-f n`` with ``f >= 0``), so that no parameters are
needed. The simulated force also has friction: its component along the normal is what is drawn.

Exit code 0 once the PNGs are written, 2 for a bag that cannot be read or lacks a topic (the
message names it).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from umlm_ros.model.estimator import FORCE_EPSILON, grasp_uniformity
from umlm_ros.tools.figures import save_png

NS_PER_S = 1_000_000_000
SIDES = ("left", "right")
PHALANX_LABELS = ("proximal", "middle", "distal")
PHALANX_NAMES: tuple[str, ...] = tuple(f"{side}_{index}" for side in SIDES
                                       for index in (1, 2, 3))
"""The phalanges in the order of the wrench topics' names (1 proximal, 2 middle, 3 distal)."""

JOINT_STATES = "/umlm/joint_states"
PHASE = "/umlm/phase"
PLAN = "/umlm/plan"
UNIFORMITY = "/umlm/grasp_uniformity"
ODOM = "/umlm/odom"
DIAGNOSTICS = "/diagnostics"
CLOCK = "/clock"
"""The simulator's clock: when the bag has it, it times the phases (100 Hz)."""
ESTIMATOR_STATUS = "force_estimator: "
"""The force estimator's /diagnostics statuses start with this; they carry sim-time stamps."""
ESTIMATED = "/umlm/estimated_wrench/"
SIMULATED = "/umlm/sim/contact_wrench/"
REQUIRED_TOPICS: tuple[str, ...] = (
    JOINT_STATES, PHASE, PLAN, UNIFORMITY, ODOM, DIAGNOSTICS,
    *(ESTIMATED + name for name in PHALANX_NAMES),
    *(SIMULATED + name for name in PHALANX_NAMES),
)
"""Topics :func:`read_bag` needs, each with at least one message."""
PLOTTED_JOINTS = ("theta1", "theta0", "theta4", "slider")
"""The ``joint_states`` names :func:`read_bag` needs (those of Fig. 3b)."""

MATCHED_UNIFORMITY = 0.99
"""Least fraction of ``grasp_uniformity`` messages that must equal the uniformity of the
estimated forces they are aligned with (else the bag is refused)."""

TOUCHING_N = 1.0
"""A simulated pressing force above this counts as a contact for the simulated uniformity, N."""

FIGURE_NAMES: tuple[str, ...] = (
    "fig3b_bag.png", "forces_one_finger.png", "forces_both_fingers.png", "vehicle_x.png",
    "grasp_uniformity.png")
"""The PNGs :func:`main` writes, in ``--output-dir``."""


class BagReadError(Exception):
    """A bag that cannot be read into :class:`CycleSeries`; the message says why."""


@dataclass(frozen=True)
class Series:
    """A time series: ``time`` (n,) s of simulation time, ``values`` (n,) or (n, k)."""

    time: np.ndarray
    values: np.ndarray


@dataclass(frozen=True)
class PhaseSpan:
    """One entry into a phase: its name and the simulation times it lasted, s."""

    phase: str
    start: float
    end: float


@dataclass(frozen=True)
class CycleSeries:
    """What :func:`read_bag` extracts from a recorded loading cycle (SI units).

    Attributes
    ----------
    path : Path
        The bag directory.
    joints : dict of str to Series
        Position of each ``joint_states`` name (rad, m) over its header stamps.
    phases : tuple of PhaseSpan
        The phases in the order entered; each lasts until the next starts, the last until the
        end of ``joint_states``.
    plan : dict of str to float
        The last ``plan`` (``PLAN_NAMES``: m, rad).
    vehicle_x : Series
        ``odom`` pose x, m.
    estimated, simulated : dict of str to Series
        Pressing force per phalanx (``left_1`` ... ``right_3``), N, along ``normals``.
    normals : dict of str to ndarray (3,)
        Each phalanx's inward normal in its own frame, from the estimated forces.
    uniformity : Series
        The estimator's ``grasp_uniformity`` (NaN where nothing touches).
    simulated_uniformity : Series
        The same measure of the simulated forces above :data:`TOUCHING_N`.
    """

    path: Path
    joints: dict[str, Series]
    phases: tuple[PhaseSpan, ...]
    plan: dict[str, float]
    vehicle_x: Series
    estimated: dict[str, Series]
    simulated: dict[str, Series]
    normals: dict[str, np.ndarray]
    uniformity: Series
    simulated_uniformity: Series

    def phase_at(self, time: float) -> str:
        """Return the phase at simulation time ``time``, s (the first one before it starts)."""
        current = self.phases[0].phase
        for span in self.phases:
            if span.start <= time:
                current = span.phase
        return current


# ---------------------------------------------------------------------- reading
def _stamp_s(header: object) -> float:
    return (int(header.stamp.sec) * NS_PER_S + int(header.stamp.nanosec)) / NS_PER_S


def _collect(bag: Path) -> dict[str, list[tuple[int, object]]]:
    """Every message of the required topics: {topic: [(bag time ns, message)]}."""
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.rosbag2 import ReaderError

    from umlm_ros.nodes.bag_storage import jazzy_typestore

    if not bag.exists():
        raise BagReadError(f"{bag} does not exist")
    try:
        with AnyReader([bag], default_typestore=jazzy_typestore()) as reader:
            counts = {topic: 0 for topic in REQUIRED_TOPICS}
            for connection in reader.connections:
                if connection.topic in counts:
                    counts[connection.topic] += connection.msgcount
            missing = [topic for topic, count in counts.items() if count == 0]
            if missing:
                raise BagReadError(
                    f"{bag} lacks {len(missing)} topic(s) a recorded loading cycle has (or has "
                    f"no message on them): {', '.join(missing)}")
            wanted = [c for c in reader.connections if c.topic in counts or c.topic == CLOCK]
            out: dict[str, list[tuple[int, object]]] = {
                topic: [] for topic in (*REQUIRED_TOPICS, CLOCK)}
            for connection, timestamp, raw in reader.messages(connections=wanted):
                out[connection.topic].append(
                    (timestamp, reader.deserialize(raw, connection.msgtype)))
    except BagReadError:
        raise
    except (AnyReaderError, ReaderError, OSError, ValueError, KeyError) as error:
        raise BagReadError(f"cannot read {bag} as a rosbag2 bag: {error}") from error
    return out


def _wrench_forces(messages: list[tuple[int, object]]) -> tuple[np.ndarray, np.ndarray]:
    time = np.array([_stamp_s(msg.header) for _, msg in messages])
    force = np.array([(msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z)
                      for _, msg in messages], dtype=float).reshape(-1, 3)
    return time, force


def _inward_normal(estimated: np.ndarray, simulated: np.ndarray) -> np.ndarray:
    """Minus the direction of the summed estimated force (the simulated one if it is zero)."""
    for force in (estimated, simulated):
        total = -np.sum(force, axis=0)
        norm = float(np.linalg.norm(total))
        if norm > 0.0 and np.isfinite(norm):
            return total / norm
    return np.full(3, np.nan)


def _simulated_uniformity(simulated: dict[str, Series]) -> Series:
    """:func:`grasp_uniformity` of the simulated forces at the stamps every phalanx has."""
    common, forces = _common_forces(simulated)
    values = np.array([grasp_uniformity(row[row > TOUCHING_N]) for row in forces])
    return Series(common, values)


def _common_forces(series: dict[str, Series]) -> tuple[np.ndarray, np.ndarray]:
    """Return the stamps every phalanx has and the (n, 6) forces there."""
    common = series[PHALANX_NAMES[0]].time
    for name in PHALANX_NAMES[1:]:
        common = np.intersect1d(common, series[name].time)
    forces = np.stack([series[name].values[np.searchsorted(series[name].time, common)]
                       for name in PHALANX_NAMES], axis=1)
    return common, forces


def _aligned_uniformity(bag: Path, recorded: np.ndarray,
                        estimated: dict[str, Series]) -> Series:
    """Stamp each ``grasp_uniformity`` with the estimate it follows, matched by value."""
    stamps, forces = _common_forces(estimated)
    expected = np.array([grasp_uniformity(row[row > FORCE_EPSILON]) for row in forces])
    best_offset, best_match = 0, -1.0
    for offset in range(-len(recorded) + 1, len(expected)):  # expected[i + offset] ~ recorded[i]
        low, high = max(0, -offset), min(len(recorded), len(expected) - offset)
        if high - low < max(10, len(recorded) // 2):
            continue
        ours, theirs = expected[low + offset:high + offset], recorded[low:high]
        same = np.isclose(ours, theirs, rtol=1e-9, atol=1e-12) | (np.isnan(ours)
                                                                 & np.isnan(theirs))
        if same.mean() > best_match:
            best_offset, best_match = offset, float(same.mean())
    if best_match < MATCHED_UNIFORMITY:
        raise BagReadError(
            f"{bag}: {UNIFORMITY} does not follow the estimated wrenches (at best "
            f"{100 * max(best_match, 0.0):.0f} % of its values are the estimates' uniformity)")
    low = max(0, -best_offset)
    high = min(len(recorded), len(stamps) - best_offset)
    return Series(stamps[low + best_offset:high + best_offset], recorded[low:high])


def read_bag(bag: Path | str) -> CycleSeries:
    """Read a recorded loading cycle into numpy time series.

    Parameters
    ----------
    bag : path-like
        The bag directory (``metadata.yaml`` and one MCAP file, as ``bag_recorder`` writes).

    Returns
    -------
    CycleSeries
        Joint positions, phases, plan, vehicle x, pressing forces, uniformity; time in s of
        simulation time.

    Raises
    ------
    BagReadError
        If the bag cannot be read, lacks one of :data:`REQUIRED_TOPICS` or one of
        :data:`PLOTTED_JOINTS`, or holds a message that does not decode as the suite's (a
        ``plan`` with other names).
    """
    from umlm_ros.nodes.conversions import plan_values
    from umlm_ros.nodes.errors import CommandError

    bag = Path(bag)
    messages = _collect(bag)

    # Bag (reception) time against simulation time: /clock, 100 Hz, when the bag has it; else
    # the force estimator's diagnostics (1 Hz of wall time, stamped with its last estimate: it
    # reads early by the estimator's lag, which on a loaded CI machine put GRASP 1 s early).
    pairs = [(t, m.clock.sec + 1e-9 * m.clock.nanosec) for t, m in messages[CLOCK]]
    if len(pairs) < 2:
        pairs = [(t, _stamp_s(m.header)) for t, m in messages[DIAGNOSTICS]
                 if any(status.name.startswith(ESTIMATOR_STATUS) for status in m.status)]
    if len(pairs) < 2:
        raise BagReadError(f"{bag}: {DIAGNOSTICS} has {len(pairs)} status(es) of the force "
                           "estimator, which time the phases; at least 2 are needed")
    pair_bag = np.array([t for t, _ in pairs], dtype=float)
    pair_sim = np.array([stamp for _, stamp in pairs])

    def sim_time(bag_times_ns: Sequence[int]) -> np.ndarray:
        """Bag (reception) times to simulation times (through /clock or the diagnostics), s."""
        return np.interp(np.asarray(bag_times_ns, dtype=float), pair_bag, pair_sim)

    joint_msgs = [m for _, m in messages[JOINT_STATES]]
    joint_time = np.array([_stamp_s(m.header) for m in joint_msgs])
    names = list(joint_msgs[0].name)
    positions = np.array([np.asarray(m.position, dtype=float) for m in joint_msgs
                          if list(m.name) == names])
    if positions.shape[0] != len(joint_msgs):
        raise BagReadError(f"{bag}: {JOINT_STATES} changes its names during the recording")
    absent = [name for name in PLOTTED_JOINTS if name not in names]
    if absent:
        raise BagReadError(f"{bag}: {JOINT_STATES} lacks {', '.join(absent)}")
    joints = {name: Series(joint_time, positions[:, index])
              for index, name in enumerate(names)}

    phase_starts = sim_time([t for t, _ in messages[PHASE]])
    phase_starts[0] = min(phase_starts[0], float(joint_time[0]))  # before the first status
    phase_names = [str(m.data) for _, m in messages[PHASE]]
    ends = [*phase_starts[1:], max(float(joint_time[-1]), float(phase_starts[-1]))]
    phases = tuple(PhaseSpan(name, float(start), float(end))
                   for name, start, end in zip(phase_names, phase_starts, ends, strict=True))

    try:
        plan = plan_values(messages[PLAN][-1][1])
    except CommandError as error:
        raise BagReadError(f"{bag}: {PLAN}: {error}") from error

    odom = [m for _, m in messages[ODOM]]
    vehicle_x = Series(np.array([_stamp_s(m.header) for m in odom]),
                       np.array([float(m.pose.pose.position.x) for m in odom]))

    estimated, simulated, normals = {}, {}, {}
    for name in PHALANX_NAMES:
        est_time, est_force = _wrench_forces(messages[ESTIMATED + name])
        truth_time, truth_force = _wrench_forces(messages[SIMULATED + name])
        normal = _inward_normal(est_force, truth_force)
        normals[name] = normal
        estimated[name] = Series(est_time, -est_force @ normal)
        simulated[name] = Series(truth_time, -truth_force @ normal)

    uniformity = _aligned_uniformity(
        bag, np.array([float(m.data) for _, m in messages[UNIFORMITY]]), estimated)
    return CycleSeries(
        path=bag, joints=joints, phases=phases, plan=plan, vehicle_x=vehicle_x,
        estimated=estimated, simulated=simulated, normals=normals, uniformity=uniformity,
        simulated_uniformity=_simulated_uniformity(simulated))


# ---------------------------------------------------------------------- plotting
PHASE_COLOURS = {
    "IDLE": "#ffffff", "APPROACH": "#e8eef8", "DESCEND": "#d6e4f5", "GRASP": "#fde7cf",
    "LOCKED": "#fbd3a6", "LIFT": "#dff2d8", "HOLD": "#c6e8bb", "RELEASE": "#f7dcdc",
    "RETRACT": "#ece0f3", "FAULT": "#f4a6a6",
}
PHALANX_COLOURS = ("tab:blue", "tab:orange", "tab:green")
SIDE_COLOURS = {"left": "tab:blue", "right": "tab:red"}
SIDE_WIDTHS = {"left": 2.6, "right": 1.0}  # the fingers press alike: the left one shows under


def _shade_phases(axis: object, cycle: CycleSeries, label: bool) -> None:
    """Shade each phase span; with ``label``, write the phase names along the top."""
    for index, span in enumerate(cycle.phases):
        axis.axvspan(span.start, span.end, color=PHASE_COLOURS.get(span.phase, "#eeeeee"),
                     alpha=0.8, linewidth=0, zorder=0)
        if index:
            axis.axvline(span.start, color="0.6", linewidth=0.5, zorder=0.5)
        if label and span.end > span.start:
            axis.text((span.start + span.end) / 2, 0.99, span.phase.lower(), rotation=90,
                      transform=axis.get_xaxis_transform(), ha="center", va="top",
                      fontsize=7, color="0.3", clip_on=True)


def _columns(plt: object, cycles: Sequence[tuple[str, CycleSeries]], rows: int,
             height: float) -> tuple[object, np.ndarray]:
    fig, axes = plt.subplots(rows, len(cycles), figsize=(6.4 * len(cycles), height),
                             sharex="col", sharey="row", squeeze=False)
    return fig, axes


def _save(fig: object, path: Path, legend_from: object = None, ncol: int = 6) -> None:
    """Write the PNG; with ``legend_from`` (an axis), one legend of its lines under the axes."""
    if legend_from is None:
        fig.tight_layout()
    else:
        handles, labels = legend_from.get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False)
        fig.tight_layout(rect=(0.0, 0.07 * 4.0 / fig.get_figheight(), 1.0, 1.0))
    save_png(fig, path)


def plot_fig3b(path: Path, cycles: Sequence[tuple[str, CycleSeries]]) -> None:
    """Plot θ1, θ0, θ4 changes and the slider travel over time, phases shaded (cf. Fig. 3b)."""
    import matplotlib.pyplot as plt

    fig, axes = _columns(plt, cycles, 2, 6.5)
    for column, (label, cycle) in enumerate(cycles):
        top, bottom = axes[0, column], axes[1, column]
        for name, text in (("theta1", r"$\Delta\theta_1$ (motor)"),
                           ("theta0", r"$\Delta\theta_0$ (arm)"),
                           ("theta4", r"$\Delta\theta_4$ (slider link)")):
            series = cycle.joints[name]
            top.plot(series.time, np.degrees(series.values - series.values[0]), label=text)
        slider = cycle.joints["slider"]
        bottom.plot(slider.time, slider.values * 1e3, color="tab:purple",
                    label="slider travel")
        for axis in (top, bottom):
            _shade_phases(axis, cycle, label=axis is top)
            axis.grid(alpha=0.3)
        top.set_title(f"{label}: recorded loading cycle (cf. Fig. 3b)")
        bottom.set_xlabel("simulation time [s]")
    axes[0, 0].set_ylabel("angle change [deg]")
    axes[1, 0].set_ylabel("slider travel [mm]")
    _save(fig, path, legend_from=axes[0, 0], ncol=3)
    plt.close(fig)


def _force_lines(axis: object, cycle: CycleSeries, name: str, colour: str, text: str,
                 width: float = 1.0) -> None:
    simulated, estimated = cycle.simulated[name], cycle.estimated[name]
    axis.plot(simulated.time, simulated.values, color=colour, linewidth=width,
              label=f"{text} simulated")
    axis.plot(estimated.time, estimated.values, color=colour, linewidth=width + 0.2,
              linestyle="--", label=f"{text} estimated")


def grasp_window(cycle: CycleSeries, margin: float = 1.0) -> tuple[float, float]:
    """From ``margin`` before GRASP to ``margin`` after RELEASE ends (else the whole bag), s."""
    first, last = cycle.phases[0].start, cycle.phases[-1].end
    starts = [span.start for span in cycle.phases if span.phase == "GRASP"]
    ends = [span.end for span in cycle.phases if span.phase == "RELEASE"]
    return (max(first, min(starts) - margin) if starts else first,
            min(last, max(ends) + margin) if ends else last)


def force_range(cycles: Sequence[tuple[str, CycleSeries]], names: Sequence[str]) -> float:
    """Return the top of the force axis, N: the largest simulated force or estimate's P99.

    Over the grasp windows of ``cycles`` and the phalanges ``names``. A brief excursion of the
    estimate (group A losing the cylinder: about 650 N for a few samples, against 50 N
    simulated) would otherwise flatten every other curve; it is cut off.
    """
    top = 1.0
    for _, cycle in cycles:
        start, end = grasp_window(cycle)
        for name in names:
            for series, reach in ((cycle.simulated[name], 100.0), (cycle.estimated[name], 99.0)):
                inside = series.values[(series.time >= start) & (series.time <= end)]
                if inside.size:
                    top = max(top, float(np.nanpercentile(inside, reach)))
    return top


def _force_axis(axis: object, top: float) -> None:
    """Force limits from 0 to ``top`` with room above the curves for the phase names."""
    axis.set_ylim(-0.03 * top, 1.15 * top)


def plot_forces_one_finger(path: Path, cycles: Sequence[tuple[str, CycleSeries]]) -> None:
    """Plot the left finger's pressing forces, estimated and simulated (cf. Figs. 16, 18)."""
    import matplotlib.pyplot as plt

    fig, axes = _columns(plt, cycles, 1, 4.2)
    for column, (label, cycle) in enumerate(cycles):
        axis = axes[0, column]
        _shade_phases(axis, cycle, label=True)
        for index, colour in enumerate(PHALANX_COLOURS):
            _force_lines(axis, cycle, f"left_{index + 1}", colour, f"$f_{{L{index + 1}}}$")
        axis.set_xlim(*grasp_window(cycle))
        axis.set_title(f"{label}: left finger (cf. Figs. 16, 18)")
        axis.set_xlabel("simulation time [s]")
        axis.grid(alpha=0.3)
    _force_axis(axes[0, 0], force_range(cycles, [f"left_{i}" for i in (1, 2, 3)]))
    axes[0, 0].set_ylabel("pressing force [N]")  # the rows share y: set once a row
    _save(fig, path, legend_from=axes[0, 0])
    plt.close(fig)


def plot_forces_both_fingers(path: Path, cycles: Sequence[tuple[str, CycleSeries]]) -> None:
    """Plot each phalanx of both fingers, estimated and simulated (cf. Figs. 17, 19)."""
    import matplotlib.pyplot as plt

    fig, axes = _columns(plt, cycles, 3, 8.0)
    for column, (label, cycle) in enumerate(cycles):
        for row in range(3):
            axis = axes[row, column]
            _shade_phases(axis, cycle, label=row == 0)
            for side in SIDES:
                _force_lines(axis, cycle, f"{side}_{row + 1}", SIDE_COLOURS[side],
                             f"{side} finger", SIDE_WIDTHS[side])
            axis.set_xlim(*grasp_window(cycle))
            axis.grid(alpha=0.3)
            axis.set_title(f"{label}: {PHALANX_LABELS[row]} phalanges, both fingers",
                           fontsize=9)
        axes[2, column].set_xlabel("simulation time [s]")
    for row in range(3):
        _force_axis(axes[row, 0], force_range(cycles, [f"{side}_{row + 1}" for side in SIDES]))
        axes[row, 0].set_ylabel(f"pressing force {row + 1} [N]")
    fig.suptitle("Contact forces of bilateral knuckles (cf. Figs. 17, 19)", fontsize=10)
    _save(fig, path, legend_from=axes[0, 0], ncol=4)
    plt.close(fig)


def plot_vehicle_x(path: Path, cycles: Sequence[tuple[str, CycleSeries]]) -> None:
    """Plot the vehicle's x (odom) against the plan's vehicle_x."""
    import matplotlib.pyplot as plt

    fig, axes = _columns(plt, cycles, 1, 3.8)
    for column, (label, cycle) in enumerate(cycles):
        axis = axes[0, column]
        _shade_phases(axis, cycle, label=True)
        axis.plot(cycle.vehicle_x.time, cycle.vehicle_x.values * 1e3, color="tab:blue",
                  label="vehicle x (odom)")
        axis.axhline(cycle.plan["vehicle_x"] * 1e3, color="tab:red", linestyle="--",
                     label="plan vehicle_x")
        axis.set_title(f"{label}: vehicle x against the plan's "
                       f"{cycle.plan['vehicle_x'] * 1e3:.2f} mm (Eq. 29)")
        axis.set_xlabel("simulation time [s]")
        axis.grid(alpha=0.3)
    axes[0, 0].set_ylabel("vehicle x [mm]")
    _save(fig, path, legend_from=axes[0, 0], ncol=2)
    plt.close(fig)


def plot_uniformity(path: Path, cycles: Sequence[tuple[str, CycleSeries]]) -> None:
    """Plot ``grasp_uniformity`` over time, the estimator's and the simulated forces'."""
    import matplotlib.pyplot as plt

    fig, axes = _columns(plt, cycles, 1, 3.8)
    for column, (label, cycle) in enumerate(cycles):
        axis = axes[0, column]
        _shade_phases(axis, cycle, label=True)
        axis.plot(cycle.simulated_uniformity.time, cycle.simulated_uniformity.values,
                  color="0.3", linewidth=1.0, label=f"simulated (forces > {TOUCHING_N:g} N)")
        axis.plot(cycle.uniformity.time, cycle.uniformity.values, color="tab:green",
                  linestyle="--", linewidth=1.2, label="estimated (grasp_uniformity)")
        axis.set_xlim(*grasp_window(cycle))
        axis.set_ylim(-1.05, 1.3)
        axis.set_title(f"{label}: grasp uniformity, 1 - (max - min)/mean")
        axis.set_xlabel("simulation time [s]")
        axis.grid(alpha=0.3)
    axes[0, 0].set_ylabel("grasp uniformity")
    _save(fig, path, legend_from=axes[0, 0], ncol=2)
    plt.close(fig)


PLOTTERS = dict(zip(FIGURE_NAMES, (plot_fig3b, plot_forces_one_finger,
                                   plot_forces_both_fingers, plot_vehicle_x, plot_uniformity),
                    strict=True))


def write_figures(output_dir: Path, cycles: Sequence[tuple[str, CycleSeries]]) -> list[Path]:
    """Write every figure of :data:`FIGURE_NAMES` into ``output_dir``; return the paths."""
    import matplotlib

    matplotlib.use("Agg")
    output_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, plot in PLOTTERS.items():
        plot(output_dir / name, cycles)
        paths.append(output_dir / name)
    return paths


# ---------------------------------------------------------------------- command line
def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="plot_bag",
        description="Figures of one or two recorded loading cycles (Fig. 3b from the bag, the "
                    "contact forces of Figs. 16-19, vehicle x against the plan, uniformity).",
    )
    parser.add_argument("bags", type=Path, nargs="+", metavar="BAG",
                        help="one or two bag directories (two: side by side, e.g. groups A, B)")
    parser.add_argument("--labels", nargs="+", default=None, metavar="LABEL",
                        help="column titles, one per bag (the bag does not record the gripper "
                             "group; default: the bag directories' names)")
    parser.add_argument("--output-dir", type=Path, default=Path("build/figures"),
                        help="where the PNGs go (default: build/figures)")
    return parser


def main(args: Sequence[str] | None = None) -> int:
    """Read the bags and write the figures; return the exit code (2 for a bad bag)."""
    parser = _parser()
    options = parser.parse_args(args)
    if len(options.bags) > 2:
        parser.error(f"at most two bags, got {len(options.bags)}")
    labels = options.labels or [bag.resolve().name for bag in options.bags]
    if len(labels) != len(options.bags):
        parser.error(f"--labels has {len(labels)} label(s) for {len(options.bags)} bag(s)")
    cycles = []
    for label, bag in zip(labels, options.bags, strict=True):
        try:
            cycles.append((label, read_bag(bag)))
        except BagReadError as error:
            print(f"plot_bag: {error}", file=sys.stderr)
            return 2
    for label, cycle in cycles:
        print(f"{label}: {cycle.path}: phases {' '.join(s.phase for s in cycle.phases)}")
    for path in write_figures(options.output_dir, cycles):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
