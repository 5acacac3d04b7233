"""Shared simulation fixtures: the calibrated torque-ramp experiment (issue 4).

The experiment itself is :func:`umlm_ros.sim.calibration.run_torque_ramp`, shared with
design/metamorphosis_sensitivity.py.
"""

import pytest

from umlm_ros.sim.calibration import run_torque_ramp


@pytest.fixture(scope="session")
def torque_ramp():
    """The calibrated experiment with the sphere (Table 1) and group B."""
    return run_torque_ramp()
