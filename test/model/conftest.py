"""Fixtures shared by the model tests: the packaged parameters and kinematics."""

import math

import pytest

from umlm_ros.model import UMLMKinematics, load_parameters

# Pre-grasp motor angle used throughout (../shared/notes/paper-errata.md: theta0 = 56.4 deg).
PREGRASP_THETA1 = math.radians(153.8)


@pytest.fixture(scope="session")
def params():
    """Parameters from config/umlm.yaml (gripper group B)."""
    return load_parameters()


@pytest.fixture(scope="session")
def kin(params):
    """The whole kinematic chain for group B."""
    return UMLMKinematics(params)


@pytest.fixture(scope="session")
def arm(kin):
    """Arm kinematics."""
    return kin.arm


@pytest.fixture(scope="session")
def pregrasp_theta1():
    """Motor angle of the pre-grasp pose, rad."""
    return PREGRASP_THETA1


@pytest.fixture(scope="session")
def pregrasp_theta0(arm):
    """theta0 of the pre-grasp pose, rad."""
    return float(arm.solve_lifting(PREGRASP_THETA1).theta0)
