"""The paper's printed Eq. 5 against the corrected form and finite differences (errata)."""

import math

import pytest

from umlm_ros.model import Topology
from umlm_ros.model.paper_printed import grasping_acceleration_as_printed

THETA1 = math.radians(150.8)  # the errata note's example, omega1 = 1 rad/s


@pytest.fixture(scope="module")
def example(arm, pregrasp_theta0):
    """Pose and rates of the errata example in topology 2."""
    pose = arm.solve_grasping(THETA1, pregrasp_theta0)
    return pose, arm.velocities(pose, 1.0, Topology.GRASPING)


def _fd_beta4(arm, theta0, step=2e-3):
    """Richardson-extrapolated second difference of theta4 along theta1 = THETA1 + t."""

    def central(h):
        def theta4(t):
            return float(arm.solve_grasping(THETA1 + t, theta0).theta4)

        return (theta4(h) - 2 * theta4(0.0) + theta4(-h)) / h**2

    return (4 * central(step / 2) - central(step)) / 3


def test_printed_eq5_disagrees_with_finite_differences(arm, pregrasp_theta0, example):
    pose, rates = example
    _, printed_beta4 = grasping_acceleration_as_printed(arm.geometry, pose, rates)
    assert float(printed_beta4) == pytest.approx(-0.757, abs=0.01)
    assert abs(float(printed_beta4) - _fd_beta4(arm, pregrasp_theta0)) > 0.3


def test_corrected_eq5_agrees_with_finite_differences(arm, pregrasp_theta0, example):
    pose, rates = example
    ours = arm.accelerations(pose, rates, Topology.GRASPING)
    assert float(ours.beta4) == pytest.approx(-0.343, abs=0.005)
    assert float(ours.beta4) == pytest.approx(_fd_beta4(arm, pregrasp_theta0), rel=1e-6)
