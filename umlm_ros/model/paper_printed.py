"""The paper's equations exactly as printed, where they differ from what we implement.

Kept for comparison only (tests and docs/model.md's errata table show how far they are from
the corrected forms and from finite differences). Nothing in the package uses them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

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


def contact_forces_as_printed(
    tau1: ArrayLike, tau2: ArrayLike, tau3: ArrayLike, alpha2: ArrayLike, alpha3: ArrayLike,
    d: ArrayLike, l18: float, l19: float,
) -> FloatArray:
    """Return the paper's simplified closed form, Eq. 36 (f1, f2, f3), exactly as printed, N.

    In the paper's sign convention (closing torques give negative forces). Its f2 and f3 are
    the negatives of :func:`umlm_ros.model.kinetostatics.corrected_closed_form`; its f1 has
    ``- tau3 l19 cos(alpha3) / d3 - tau3`` where the derivation gives ``- tau2`` (errata).
    """
    d = np.asarray(d, dtype=float)
    d1, d2, d3 = d[..., 0], d[..., 1], d[..., 2]
    tau1, tau2, tau3 = (np.asarray(value, dtype=float) for value in (tau1, tau2, tau3))
    c2, c3 = np.cos(alpha2), np.cos(alpha3)
    c23 = np.cos(np.asarray(alpha2) + np.asarray(alpha3))
    f1 = -(1.0 / d1) * (
        tau1 - l18 * c2 * (tau2 / d2 - tau3 * l19 * c3 / (d3 * d2) - tau3 / d2)
        - tau3 * l18 * c23 / d3 - tau3 * l19 * c3 / d3 - tau3
    )
    f2 = -(1.0 / d2) * (tau2 - tau3 - tau3 * l19 * c3 / d3)
    f3 = -tau3 / d3
    return np.stack(np.broadcast_arrays(f1, f2, f3), axis=-1)


def spring_torques_as_printed(
    alpha2_deg: ArrayLike, alpha3_deg: ArrayLike, k1: float, k2: float,
    tau_s1: float, tau_s2: float,
) -> tuple[FloatArray, FloatArray]:
    """Return the paper's spring torques (Eq. 37), angles in degrees times pi / 180, N*m."""
    alpha2_deg = np.asarray(alpha2_deg, dtype=float)
    alpha3_deg = np.asarray(alpha3_deg, dtype=float)
    return (
        -(k1 * alpha2_deg * np.pi / 180.0 + tau_s1),
        -(k2 * alpha3_deg * np.pi / 180.0 + tau_s2),
    )
