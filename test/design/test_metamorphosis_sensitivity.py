"""design/metamorphosis_sensitivity.py: the table of docs/simulation.md is what the ramp gives.

Four ramps (about 10 s): the defaults (55 N m at G, 4 kg, right stop 27 deg), a friction far
too low (35 N m), and a one-way clutch and a latch at G in place of the friction. Each row the
script prints for them must be the docs table's row, to the table's precision; at the defaults
the paper's order holds, at 35 N m and with the one-way clutch the arm lifts first.
"""

import math
from dataclasses import replace
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / 'design' / 'metamorphosis_sensitivity.py'
SECTION = '## The three tuned constants: sensitivity and what to buy'


@pytest.fixture(scope='module')
def script(load_script):
    return load_script(SCRIPT)


@pytest.fixture(scope='module')
def docs_rows():
    """The sensitivity table's rows in docs/simulation.md, by (constant label, value cell)."""
    text = (ROOT / 'docs' / 'simulation.md').read_text()
    assert SECTION in text
    section = text.split(SECTION, 1)[1].split('\n## ', 1)[0]
    rows = {}
    for line in section.splitlines():
        cells = [cell.strip() for cell in line.strip().strip('|').split('|')]
        if line.startswith('| ') and len(cells) == 9 and cells[2] != 'stroke (mm)':
            rows[cells[0], cells[1]] = line.strip()
    return rows


@pytest.fixture(scope='module')
def default_case(script):
    return script.run_case(script.CONSTANTS['friction'], 55.0)


@pytest.fixture(scope='module')
def low_friction_case(script):
    return script.run_case(script.CONSTANTS['friction'], 35.0)


def _docs_row(script, docs_rows, case):
    cells = script.table_row(case).strip('|').split('|')
    key = cells[0].strip(), cells[1].strip()
    assert key in docs_rows, f'docs/simulation.md has no row for {key}'
    return docs_rows[key]


def test_the_defaults_are_the_values_the_table_marks(script):
    from umlm_ros.model import load_parameters
    from umlm_ros.sim.scene_options import SceneOptions

    constants = script.CONSTANTS
    assert constants['friction'].default == SceneOptions().arm_pivot_friction == 55.0
    assert constants['ballast'].default == SceneOptions().arm_ballast_mass == 4.0
    stop = math.degrees(load_parameters().arm.theta4_right_stop)
    assert constants['stop'].default == pytest.approx(stop) == 27.0
    for constant in constants.values():
        assert constant.default in constant.values


def test_at_the_defaults_the_paper_order_holds(default_case):
    found = default_case.thresholds
    assert default_case.order_holds
    assert found.lock_at_stop
    assert found.start_torque < found.lock_torque < found.lift_torque
    assert found.theta0_drift < math.radians(0.1)


def test_the_default_rows_of_the_table_are_the_ramp(script, docs_rows, default_case):
    """One run is every constant's default row: the docs show the same figures in all three."""
    assert _docs_row(script, docs_rows, default_case) == script.table_row(default_case)
    figures = script.table_row(default_case).split('|')[3:]
    for name in ('ballast', 'stop'):
        constant = script.CONSTANTS[name]
        case = replace(default_case, constant=constant, value=constant.default)
        assert _docs_row(script, docs_rows, case).split('|')[3:] == figures


def test_at_35_n_m_the_arm_lifts_before_the_slider_locks(script, docs_rows, low_friction_case):
    found = low_friction_case.thresholds
    assert not low_friction_case.order_holds
    assert found.lock_torque is None  # the slider was still travelling when the arm rose
    assert found.start_torque < found.lift_torque
    assert low_friction_case.slider_at_lift < low_friction_case.stroke / 2
    assert _docs_row(script, docs_rows, low_friction_case) == script.table_row(
        low_friction_case)


def test_a_right_stop_past_the_gripper_input_dead_point_is_reported(script, docs_rows):
    case = script.run_case(script.CONSTANTS['stop'], 25.0)  # fails before any simulation
    assert case.thresholds is None and not case.order_holds
    assert 'dead point' in case.error
    assert _docs_row(script, docs_rows, case) == script.table_row(case)


def test_a_one_way_clutch_against_descent_lets_the_arm_lift_first(script, docs_rows):
    case = script.run_mechanism(script.MECHANISMS['one-way'], 4.0)
    found = case.thresholds
    assert not case.order_holds
    assert found.start_torque is None and found.lift_torque < 12.6  # before the slider moves
    assert _docs_row(script, docs_rows, case) == script.table_row(case)


def test_a_latch_released_by_the_slider_keeps_the_order_and_lifts_at_the_lock(script, docs_rows):
    case = script.run_mechanism(script.MECHANISMS['latch'], 4.0)
    found = case.thresholds
    assert case.order_holds and found.lock_at_stop
    assert found.lift_torque - found.lock_torque < 0.5  # nothing left to overcome
    assert _docs_row(script, docs_rows, case) == script.table_row(case)


def test_case_settings_vary_one_constant_alone(script):
    from umlm_ros.model import load_parameters

    defaults = load_parameters(gripper_group='B')
    params, options = script.case_settings(script.CONSTANTS['stop'], 28.0)
    assert options == {}
    assert params.arm.theta4_right_stop == pytest.approx(math.radians(28.0))
    assert params.arm.theta4_left_stop == defaults.arm.theta4_left_stop
    assert params.gripper_group == 'B'
    params, options = script.case_settings(script.CONSTANTS['ballast'], 2.0)
    assert options == {'arm_ballast_mass': 2.0}
    assert params == defaults
    with pytest.raises(ValueError, match='not finite'):
        script.case_settings(script.CONSTANTS['friction'], math.nan)


def test_the_markdown_option_prints_the_table(script, capsys, monkeypatch):
    stop = script.CONSTANTS['stop']
    monkeypatch.setitem(script.CONSTANTS, 'stop', replace(stop, values=(25.0, stop.default)))
    assert script.main(['--markdown', '--constant', 'stop', '--max-torque', '1']) == 0
    lines = capsys.readouterr().out.splitlines()
    assert '\n'.join(lines[:2]) == script.TABLE_HEADER.format(first='constant')
    assert len(lines) == 4
    assert 'does not assemble' in lines[2]
    assert '**27°**' in lines[3] and 'the slider never moved' in lines[3]
