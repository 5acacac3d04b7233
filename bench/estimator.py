"""Benchmark: one force estimate, the scalar fast route against the model functions.

Both estimate the same samples (a grasp of the sphere by the model's chain, both fingers,
``object`` contacts): ``fast=False`` evaluates the chain with the vectorised model functions
(``ArmKinematics.velocities``, ``GripperInputKinematics.solve`` and ``rates``,
``FingerKinematics.solve`` and ``transmission_matrix``, ``contact_jacobian`` ...) on one
sample, as the estimator did before the fast route; ``fast=True`` in scalar closed form. The
non-negative least squares and the contact geometry are the same code in both. Prints the time
per estimate of each, their ratio, and the largest difference between the two estimates.
``kin.grasp`` alone, for comparison, is timed too. Run: ``python bench/estimator.py`` or
``make bench``.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from umlm_ros.model import UMLMKinematics, load_parameters
from umlm_ros.model.estimator import GripperForceEstimator, JointSample, ObjectGeometry
from umlm_ros.model.kinetostatics import slider_start_torque

PREGRASP_THETA1 = math.radians(153.8)


def samples(kin: UMLMKinematics, count: int) -> list[tuple[JointSample, ObjectGeometry]]:
    """Return samples over the grasp: the stroke, the fingers closing, a sphere between them."""
    params = kin.params
    theta0 = float(kin.arm.solve_lifting(PREGRASP_THETA1).theta0)
    low, high = kin.arm.grasping_interval(theta0)
    theta1 = np.linspace(high, low + 1e-3, count)
    state = kin.grasp(theta1, theta0)
    closing = np.linspace(0.0, math.radians(35.0), count)
    motor = slider_start_torque(kin, state, 200.0) + 2.0 * kin.grasp_input_ratio(state)
    estimator = GripperForceEstimator(params)
    out = []
    for k in range(count):
        alpha = (float(state.alpha1_free[k]), float(closing[k]), float(closing[k]))
        sample = JointSample(
            theta1=float(theta1[k]), theta0=theta0, theta2=float(state.arm.theta2[k]),
            theta4=float(state.arm.theta4[k]), slider_travel=float(state.slider_travel[k]),
            vehicle_x=0.0, motor_torque=float(motor[k]), slider_force=200.0,
            left_alpha=alpha, right_alpha=alpha)
        origin, x_axis, y_axis, _ = estimator.finger_frames(theta0, 0.0)[0]
        centre = origin + 0.07 * x_axis - 0.05 * y_axis
        out.append((sample, ObjectGeometry.from_pose("sphere", params.objects, centre,
                                                     [1.0, 0.0, 0.0, 0.0])))
    return out


def per_call(repeats: int, function, items) -> float:
    """Best time per item over ``repeats`` passes, s."""
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        for item in items:
            function(item)
        best = min(best, (time.perf_counter() - start) / len(items))
    return best


def main() -> None:
    """Run the benchmark and print the figures side by side."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=200, help="samples per pass")
    parser.add_argument("--repeats", type=int, default=5)
    options = parser.parse_args()

    params = load_parameters()
    kin = UMLMKinematics(params)
    items = samples(kin, options.samples)
    model = GripperForceEstimator(params, fast=False)
    fast = GripperForceEstimator(params, fast=True)
    model_s = per_call(options.repeats, lambda item: model.estimate(*item), items)
    fast_s = per_call(options.repeats, lambda item: fast.estimate(*item), items)
    theta0 = items[0][0].theta0
    grasp_s = per_call(options.repeats, lambda item: kin.grasp(item[0].theta1, theta0), items)
    model.reset()
    fast.reset()
    difference = max(
        float(np.max(np.abs(model.estimate(*item).forces - fast.estimate(*item).forces)))
        for item in items)
    print("Gripper force estimator: one estimate (both fingers, object contacts)")
    print(f"{'method':45s} {'samples':>8s} {'us/estimate':>12s}")
    print(f"{'model functions (before the fast route)':45s} {len(items):8d} "
          f"{model_s * 1e6:12.1f}")
    print(f"{'scalar closed form (fast route)':45s} {len(items):8d} {fast_s * 1e6:12.1f}")
    print(f"{'kin.grasp alone (for comparison)':45s} {len(items):8d} {grasp_s * 1e6:12.1f}")
    print(f"ratio model functions / fast route: {model_s / fast_s:.1f}x")
    print(f"largest difference between the two: {difference:.2e} N")


if __name__ == "__main__":
    main()
