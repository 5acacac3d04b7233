"""The paper's equations exactly as printed, where they differ from what we implement.

Kept for comparison only (tests and docs/model.md's errata table show how far they are from
the corrected forms and from finite differences). Nothing in the package uses them.
"""

from __future__ import annotations

import numpy as np

from umlm_ros.model.arm import ArmPose, ArmRates
from umlm_ros.model.parameters import ArmGeometry
from umlm_ros.model.planar import FloatArray


def grasping_acceleration_as_printed(
    geometry: ArmGeometry, pose: ArmPose, rates: ArmRates
) -> tuple[FloatArray, FloatArray]:
    """Eq. 5 as printed: (beta2, beta4) in rad/s^2, topology 2 with beta1 = 0.

    The first right-hand vector is printed as
    ``[-l2 w1 cos t1 + l3 (w1 + w2) sin(t1 + t2), -l2 w1 sin t1 - l3 (w1 + w2) cos(t1 + t2)] w1``;
    differentiating Eq. 2 gives cos in row x and +sin in row y (see
    :meth:`umlm_ros.model.arm.ArmKinematics.accelerations`).
    """
    g = geometry
    t1, t0, t2, t4 = pose.theta1, pose.theta0, pose.theta2, pose.theta4
    w1, w2, w4 = rates.omega1, rates.omega2, rates.omega4
    s12, c12 = np.sin(t1 + t2), np.cos(t1 + t2)
    s04, c04 = np.sin(t0 - t4), np.cos(t0 - t4)
    w12 = w1 + w2
    v0 = (-g.l2 * w1 * np.cos(t1) + g.l3 * w12 * s12) * w1
    v1 = (-g.l2 * w1 * np.sin(t1) - g.l3 * w12 * c12) * w1
    r0 = v0 - (-g.l3 * w12 * c12 * w2 - g.l7 * w4 * s04 * w4)
    r1 = v1 - (-g.l3 * w12 * s12 * w2 + g.l7 * w4 * c04 * w4)
    m00, m01, m10, m11 = -g.l3 * s12, -g.l7 * c04, g.l3 * c12, -g.l7 * s04
    det = m00 * m11 - m01 * m10
    return (r0 * m11 - m01 * r1) / det, (m00 * r1 - r0 * m10) / det
