"""docs/interfaces.md stays true to the code: executables, tool options, parameters."""

import importlib
import re
from pathlib import Path

from umlm_ros.model.parameters import flatten, load_parameters

ROOT = Path(__file__).resolve().parents[1]
INTERFACES = (ROOT / "docs" / "interfaces.md").read_text()


def _console_scripts():
    text = (ROOT / "setup.py").read_text()
    block = re.search(r"CONSOLE_SCRIPTS = \[(.*?)\]", text, re.S).group(1)
    return re.findall(r"'(\w+) = ", block)


def _entry_modules():
    text = (ROOT / "setup.py").read_text()
    block = re.search(r"CONSOLE_SCRIPTS = \[(.*?)\]", text, re.S).group(1)
    return dict(re.findall(r"'(\w+) = ([\w.]+):main'", block))


def test_every_executable_is_documented():
    scripts = _console_scripts()
    assert scripts
    for name in scripts:
        assert f"| `{name}` |" in INTERFACES, name


def test_every_tool_option_is_documented_in_its_section():
    tools = {name: importlib.import_module(module) for name, module in _entry_modules().items()}
    assert "kinematics_report" in tools
    for name, module in tools.items():
        if not hasattr(module, "_parser"):
            continue  # a ROS node: its parameters are checked elsewhere
        section = INTERFACES.split(f"### `{name}`", 1)
        assert len(section) == 2, f"docs/interfaces.md has no section for {name}"
        body = section[1].split("\n### ", 1)[0]
        for action in module._parser()._actions:
            for option in action.option_strings:
                if option.startswith("--") and option != "--help":
                    assert f"`{option}" in body, f"{name} {option}"


def test_every_parameter_is_documented():
    for name in flatten(load_parameters()):
        section, _, rest = name.partition(".")
        leaf = rest.rsplit(".", 1)[-1] if rest else section
        assert f"`{section}" in INTERFACES, section
        assert re.search(rf"(?<![\w.]){re.escape(leaf)}(?![\w])", INTERFACES), name


def test_gripper_design_table_matches_the_code():
    """docs/gripper_design.md quotes these figures for the paper's groups A and B."""
    import numpy as np

    from umlm_ros.model.gripper_design import (
        DesignProblem,
        design_vector,
        paper_objective,
        printed_objective,
        robust_score,
    )

    text = (ROOT / "docs" / "gripper_design.md").read_text()
    params = load_parameters()
    problem = DesignProblem.from_parameters(params)
    x = np.stack([design_vector(params.gripper_groups[name]) for name in ("A", "B")])
    printed = printed_objective(x, problem)
    ours = paper_objective(x, problem)
    score = robust_score(x, problem)
    row = text.split("| Φ, paper's printed formulas [N] |", 1)[1].split("\n", 1)[0]
    assert f"{printed[0]:.1f}" in row and f"{printed[1]:.1f}" in row
    row = text.split("| Φ, our force model [N] |", 1)[1].split("\n", 1)[0]
    assert f" {ours[0]:.1f} | {ours[1]:.1f} |" in row
    row = text.split("| robust objective |", 1)[1].split("\n", 1)[0]
    assert f" {score.value[0]:.0f} | {score.value[1]:.0f} |" in row
    row = text.split("| scenarios with a force below the floor |", 1)[1].split("\n", 1)[0]
    assert f" {100 * score.ejecting_fraction[0]:.1f} % |" in row


PLANNER_HEIGHTS = (0.10, 0.15, 0.20, 0.25, 0.30, 0.35, 0.40, 0.45, 0.50, 0.55)


def planner_mode_rows():
    """Rows of docs/model.md's paper-vs-mechanism table (the 100 mm sphere, target x = 0)."""
    import math

    import numpy as np

    from umlm_ros.model import (
        ConvexObject,
        UMLMKinematics,
        UnreachableTargetError,
        VehicleArmPlanner,
        grasp_depth,
    )

    params = load_parameters()
    kinematics = UMLMKinematics(params)
    depth = grasp_depth(kinematics, ConvexObject.sphere(params.objects.sphere_diameter), 1.0)
    mechanism = VehicleArmPlanner(params, kinematics=kinematics)
    paper = VehicleArmPlanner(params, "paper", kinematics=kinematics)

    def attempt(planner, target, *grasp):
        try:
            return planner.plan(target, *grasp), ""
        except UnreachableTargetError as error:
            return None, f"refused: {error.limit}"

    rows = []
    for z in PLANNER_HEIGHTS:
        target = (0.0, 0.0, z)
        ours, our_refusal = attempt(mechanism, target, depth)
        theirs, their_refusal = attempt(paper, target)
        cells = [f"{z:.2f}",
                 f"{math.degrees(ours.theta0):.2f}" if ours else our_refusal,
                 f"{math.degrees(theirs.theta0):.2f}" if theirs else their_refusal,
                 f"{(theirs.vehicle_x - ours.vehicle_x) * 1e3:+.1f}" if ours and theirs else "—"]
        if theirs:
            reached = mechanism.grasp_point(theirs.theta0, theirs.vehicle_x, depth)
            miss = (reached - np.array(target)) * 1e3
            cells.append(f"{miss[0]:+.1f}, {miss[2]:+.1f}")
        else:
            cells.append("—")
        rows.append("| " + " | ".join(cells) + " |")
    return rows


def test_planner_mode_table_matches_the_code():
    text = (ROOT / "docs" / "model.md").read_text()
    for row in planner_mode_rows():
        assert row in text, row


def test_grasp_depth_table_matches_the_code():
    """docs/model.md quotes the model's grasp depth of each object at its grasp pose."""
    import math

    from umlm_ros.model import UMLMKinematics
    from umlm_ros.model.grasp import grasp_depth
    from umlm_ros.model.grasp_poses import GRASP_POSES
    from umlm_ros.sim.placement import grasped_object, scene_object_shape
    from umlm_ros.sim.scene_options import scene_options

    text = (ROOT / "docs" / "model.md").read_text()
    params = load_parameters()
    kinematics = UMLMKinematics(params)
    for name, label in (("sphere", "sphere"), ("cylinder", "cylinder"), ("prism", "prism"),
                        ("irregular", "irregular (seed 0)")):
        options = scene_options(object_name=name)
        theta0 = float(kinematics.arm.solve_lifting(GRASP_POSES[name].theta1_pregrasp).theta0)
        grasped = grasped_object(scene_object_shape(params, options), options.object_quat_wxyz)
        depth = grasp_depth(kinematics, grasped, theta0, options.finger_clearance)
        row = text.split(f"| {label} |", 1)[1].split("\n", 1)[0]
        assert row.startswith(f" {math.degrees(theta0):.2f}° | {depth * 1e3:.1f} mm |"), row


def test_model_md_grasp_figures_match_the_code():
    """docs/model.md ("Reachable intervals") quotes where along the descent a grasp exists."""
    import math

    import numpy as np

    from umlm_ros.model import ArmKinematics, GraspEnd

    text = (ROOT / "docs" / "model.md").read_text()
    paragraph = text.split("Topology 2 starts from the **pre-grasp pose**", 1)[1]
    paragraph = paragraph.split("![Topology 2 along the descent", 1)[0]
    arm = ArmKinematics(load_parameters().arm)

    def deg(value):
        return f"{math.degrees(value):.2f}°"

    low, high = arm.grasping_theta0_interval()
    assert f"θ0 ∈ [{deg(low)[:-1]}°, {deg(high)}]" in paragraph
    assert f"pre-grasp θ1 from {deg(arm.pregrasp_theta1(high))} to " \
        f"{deg(arm.pregrasp_theta1(low))}" in paragraph
    assert f"Below\nθ0 = {deg(low)} (pre-grasp θ1 above {deg(arm.pregrasp_theta1(low))})" \
        in paragraph
    assert f"(θ0 above {deg(high)})" in paragraph and f"(θ0 below {deg(low)})" in paragraph
    assert f"the interval [{math.degrees(low):.3f}, {math.degrees(high):.3f}] deg" in paragraph

    theta0 = float(arm.solve_lifting(math.radians(153.8)).theta0)
    grasp = arm.grasping_interval(theta0)
    assert f"θ0 = {deg(theta0)} this is θ1 ∈ [{deg(grasp[0])}, {deg(grasp[1])}]" in paragraph

    top = arm.grasp_reach(math.radians(83.0))
    assert top.theta1_falls and top.end is GraspEnd.ALIGNMENT
    assert math.cos(float(arm._grasping_raw(np.array(top.theta1_end * (1 - 1e-9)),
                                            top.theta0, top.branch)[0].theta2)) < 0
    assert f"At θ0 = 83.00°, θ4 falls only to {deg(top.theta4_end)}, at θ1 = " \
        f"{deg(top.theta1_end)}" in paragraph

    bottom = arm.grasp_reach(math.radians(40.2))
    assert bottom.branch == 1 and not bottom.theta1_falls and bottom.end is GraspEnd.ALIGNMENT
    assert f"At θ0 = 40.20° (pre-grasp θ1 = {deg(bottom.pregrasp_theta1)}) θ4 falls to " \
        f"{deg(bottom.theta4_end)}, at\n  θ1 = {deg(bottom.theta1_end)}" in paragraph
    other, _ = arm._grasping_raw(np.linspace(0, 2 * math.pi, 100001), bottom.theta0, -1)
    closes = np.isfinite(other.theta4) & (other.theta2 > 0) & (other.theta2 < math.pi)
    largest = float(other.theta4[closes].max())
    assert largest < arm.geometry.theta4_right_stop
    assert f"(branch −1) there is {deg(largest)}, below the right stop" in paragraph


def _doc_cells(text, first_cells):
    """The cells of the Markdown table row of ``text`` that starts with ``first_cells``."""
    start = "| " + " | ".join(first_cells) + " |"
    row = text.split("\n" + start, 1)[1].split("\n", 1)[0]
    return [*first_cells, *(cell.strip() for cell in row.strip(" |").split("|"))]


def test_the_committed_pso_group_is_the_robust_best_design():
    """config/pso_robust.yaml holds docs/gripper_design.md's "robust best" column."""
    import numpy as np

    from umlm_ros.model.gripper_design import (
        DESIGN_NAMES,
        PAPER_UNIT_FACTOR,
        DesignProblem,
        design_vector,
        paper_objective,
        printed_objective,
        robust_score,
    )
    from umlm_ros.model.parameters import default_config_path

    text = (ROOT / "docs" / "gripper_design.md").read_text()
    assert "`config/pso_robust.yaml`" in text
    params = load_parameters([default_config_path(), ROOT / "config" / "pso_robust.yaml"],
                             gripper_group="pso_robust")
    x = design_vector(params.group)
    header = [cell.strip() for cell in text.split("\n| design |", 1)[1].split("\n", 1)[0]
              .strip(" |").split("|")]
    column = header.index("robust best") + 1
    labels = {"l16": "l16 [mm]", "l21": "l21 [mm]", "l22": "l22 [mm]", "k1": "k1 [N·mm/rad]",
              "k2": "k2 [N·mm/rad]", "tau_s1": "τs1 [N·mm]", "tau_s2": "τs2 [N·mm]"}
    for index, name in enumerate(DESIGN_NAMES):
        quoted = _doc_cells(text, [labels[name]])[column]
        decimals = len(quoted.split(".")[1])
        assert f"{x[index] / PAPER_UNIT_FACTOR[index]:.{decimals}f}" == quoted, name
    problem = DesignProblem.from_parameters(params)
    for label, value in (("Φ, paper's printed formulas [N]", printed_objective(x, problem)),
                         ("Φ, our force model [N]", paper_objective(x, problem)),
                         ("robust objective", robust_score(x, problem).value)):
        quoted = _doc_cells(text, [label])[column].strip("*")
        assert f"{float(np.ravel(value)[0]):.1f}" == quoted, label


def _agree_to_last_digit(measured: str, quoted: str) -> bool:
    """Whether two table cells agree to within one unit of the quoted numbers' last digit.

    The text between the numbers must be equal. One unit rather than equal once rounded: a
    figure on a rounding edge flips with an ulp of the model's numbers (another CPU, a
    refactoring of the scene builder), a real change moves it further.
    """
    number = r"-?\d+(?:\.\d+)?"
    if re.split(number, measured) != re.split(number, quoted):
        return False
    for got, want in zip(re.findall(number, measured), re.findall(number, quoted), strict=True):
        digits = len(want.split(".")[1]) if "." in want else 0
        if abs(float(got) - float(want)) > 10.0 ** -digits + 1e-9:
            return False
    return True


def test_grasp_uniformity_table_matches_the_bench(load_script):
    """docs/gripper_design.md's simulator table: the GRASP figures of two rows, recomputed."""
    from umlm_ros.model.parameters import default_config_path

    bench = load_script(ROOT / "bench" / "grasp_uniformity.py")
    text = (ROOT / "docs" / "gripper_design.md").read_text()
    section = text.split("## Uniformity in the simulator", 1)[1].split("\n## ", 1)[0]
    names = [f"{top} {bottom}".strip() for top, bottom, _ in bench.COLUMNS]
    # Everything up to the lock: a shorter hold does not change it.
    compared = [names.index(name) for name in (
        "spread GRASP end", "est. error GRASP p / m / d %", "slider mm lock/lowest")]
    files = [default_config_path(), bench.PSO_PARAMS_FILE]
    hold_time, period = 0.3, 0.01
    for object_name, group in (("sphere", "B"), ("cylinder", "pso_robust")):
        result = bench.grasp(bench.group_parameters(files, group), object_name,
                             hold_time=hold_time, period=period)
        cells = bench.row_cells(result, hold_time, period)
        quoted = _doc_cells(section, [object_name, group])
        assert len(quoted) == len(names)
        for index in compared:
            assert _agree_to_last_digit(cells[index], quoted[index]), (
                object_name, group, names[index], cells[index], quoted[index])
        touching = names.index("touching GRASP/HOLD")
        assert cells[touching].split("/")[0] == quoted[touching].split("/")[0]
    assert quoted[names.index("held")] == cells[names.index("held")] == "NO"  # it drops it


def test_the_qos_table_lists_every_topic_of_every_node():
    from umlm_ros.nodes import (
        force_estimator,
        hardware_sim,
        markers,
        phase_manager,
        vehicle_arm_planner,
    )

    table = INTERFACES.split("## Topics, services", 1)[1].split("\n## ", 1)[0]
    for module in (hardware_sim, force_estimator, phase_manager, vehicle_arm_planner, markers):
        for key, value in vars(module).items():
            if key.endswith("_TOPIC"):
                shown = value.replace("{name}", "{left,right}_{1,2,3}")
                assert f"| `{shown}` |" in table, (module.__name__, value)


def test_every_image_the_readme_shows_is_in_the_repository():
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", (ROOT / "README.md").read_text())
    assert "docs/figures/sphere/forces_one_finger.png" in images
    for image in images:
        assert (ROOT / image).is_file(), image


def test_grasp_envelope_rows_match_the_simulator(load_script):
    """docs/simulation.md's irregular seeds: four rows rerun, and the summary counts them."""
    from umlm_ros.model.parameters import default_config_path
    from umlm_ros.sim.envelope import EnvelopeCase, run_case

    bench = load_script(ROOT / "bench" / "grasp_envelope.py")
    text = (ROOT / "docs" / "simulation.md").read_text()
    section = text.split("## The grasp envelope", 1)[1].split("\n## ", 1)[0]
    params = load_parameters(default_config_path())
    mass = params.objects.irregular_mass
    # Where the object leaves the hand its motion is chaotic (an ulp of its placement moves a
    # dropped object's figures by millimetres): the outcome, the reason and the slider's travel
    # at the lift are compared, and a held row's figures to their last digit.
    columns = {name: bench.HEADER.index(name) for name in ("outcome", "slider at lift mm", "why")}
    for seed in (0, 1, 3, 27):  # held, missed, slid out between the fingers, ejected
        cells = bench.row(run_case(params, EnvelopeCase("irregular", mass, seed=seed)))
        quoted = _doc_cells(section, [cells[0]])
        assert len(quoted) == len(cells) == len(bench.HEADER)
        assert cells[columns["outcome"]] == quoted[columns["outcome"]], seed
        assert re.sub(r"[\d.]+", "#", cells[columns["why"]]) == re.sub(
            r"[\d.]+", "#", quoted[columns["why"]]), seed
        slider = columns["slider at lift mm"]
        assert abs(float(cells[slider]) - float(quoted[slider])) <= 0.5, seed
        if cells[columns["outcome"]] == "held":
            for index, (got, want) in enumerate(zip(cells, quoted, strict=True)):
                assert _agree_to_last_digit(got, want), (seed, bench.HEADER[index], got, want)
    rows = re.findall(r"^\| irregular seed (\d+) [\d.]+ kg \| ([a-z ]+) \|", section, re.M)
    assert [int(seed) for seed, _ in rows] == list(range(32))
    held = [seed for seed, outcome in rows if outcome == "held"]
    assert f"{len(held)} of 32" in section and f"seeds {' and '.join(held)}" in section
