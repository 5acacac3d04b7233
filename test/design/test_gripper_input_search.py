"""design/gripper_input_search.py reproduces the configured bell crank (docs/model.md)."""

import math
from pathlib import Path

import numpy as np
import pytest

from umlm_ros.model import load_parameters

SCRIPT = Path(__file__).resolve().parents[2] / 'design' / 'gripper_input_search.py'


@pytest.fixture(scope='module')
def search(load_script):
    return load_script(SCRIPT)


@pytest.fixture(scope='module')
def params():
    return load_parameters()


def test_the_configured_bell_crank_is_the_search_design_for_its_lengths(search, params):
    configured = params.gripper_input
    derived = search.design(params, configured.l11, configured.l12, configured.l13)
    assert math.degrees(derived.alpha) == pytest.approx(math.degrees(configured.alpha), abs=0.005)
    assert derived.l14 == pytest.approx(configured.l14, abs=1e-5)


def test_the_configured_bell_crank_achieves_what_docs_model_md_states(search, params):
    candidate = search.evaluate(params, params.gripper_input)
    assert math.degrees(candidate.theta9_rise) == pytest.approx(59.2, abs=0.05)
    assert math.degrees(candidate.bell_crank_angle) >= 62.6
    assert math.degrees(candidate.drive_angle) >= 56.9


def test_a_small_grid_finds_the_configured_design_among_its_best(search, params):
    found = search.search(params, math.radians(60.0), np.array([0.084, 0.086, 0.088]),
                          np.array([0.028, 0.030, 0.032]))
    lengths = [(round(c.gripper_input.l11, 4), round(c.gripper_input.l12, 4),
                round(c.gripper_input.l13, 4)) for c in found]
    assert (0.086, 0.030, 0.054) in lengths
    assert all(math.degrees(c.score) > 50.0 for c in found)


def test_a_design_that_does_not_assemble_is_dropped(search, params):
    broken = search.design(params, 0.040, 0.058, 0.020)
    assert search.evaluate(params, broken) is None
