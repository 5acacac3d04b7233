"""Gripper kinematics: slider input, cross-section and finger loops (Eqs. 9-26).

The paper leaves this part under-determined (docs/model.md, "Errata"); what is implemented:

* **Slider input** (frame O2: origin at the slider pin's foot on the slider line, x2 along the
  arm towards the gripper, y2 perpendicular to it, towards the arm). The slider carries the pin
  (0, l10). The bell crank l12-l13 pivots on the arm at (l9, 0). Because the pivot is fixed
  on the arm while the slider moves towards it, ``l9 = l9_open - slider_travel``; so
  l8 + l6 + l9 is constant and the gripper does not move along the arm during a grasp.
  Eq. 10 is solved as a circle intersection for theta5, theta6; h follows from Eq. 13.
* **Cross-section** (frame O3: origin at the bell-crank pivot, x3 across the arm towards the
  right finger, y3 = y2). The bell-crank tip drives a pusher through a pin in a slot, our
  reading of the "approximated prismatic pair": the pusher follows only the y-component h of
  the tip, so Eq. 17 holds with the x-term of l13 replaced by the pusher axis x3 = 0 and
  theta7 = 0 (the stem l14 along -y3), and l17 is the fixed palm vector (omega10 = 0). These two
  are the constraints Eq. 17 lacks. Coupler l15 joins the pusher's drive pin (0, h - l14) to the
  middle of a finger's input link l16 (hence the paper's l16 / 2).
* **Fingers**: each finger is described in its own frame, the frame of the paper's Fig. 10
  (origin at the MCP joint, axes parallel to O3, object on the +x side for the left finger); the
  right finger is its mirror image in x3 = 0. A link at angle ``a`` points along
  ``e(a) = -(cos a, sin a)`` (Sec. 4: P1 = -d1 (cos alpha1, sin alpha1)); the paper's
  Eqs. 20-25 write the same vectors with angles larger by pi. The proximal phalanx l18 is at
  alpha1, the middle l19 at alpha1 + alpha2, the distal l20 at alpha1 + alpha2 + alpha3; the
  finger closes as the alphas grow. Loop 1 (Eq. 20): input link l16 at the MCP joint O (angle
  theta9), coupler l23 to the point N of link l21, which turns about the PIP joint M. Loop 2
  (Eq. 23): l21, coupler l24 from N to S, link l22 (R to S) rigid with the distal phalanx at the
  fixed ``distal_link_angle`` from it (the rigid triangle l20-l22-l25 of Eq. 26).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from umlm_ros.model.errors import KinematicsError, OutOfReachError
from umlm_ros.model.parameters import FingerGeometry, GripperGroup, GripperInput
from umlm_ros.model.planar import FloatArray, circle_intersection, dot


def transmission_angle(first: FloatArray, second: FloatArray) -> FloatArray:
    """Return the acute angle between two links (rad): 0 at a dead point, pi/2 at best."""
    cosine = dot(first, second) / (
        np.linalg.norm(first, axis=-1) * np.linalg.norm(second, axis=-1)
    )
    return np.arcsin(np.sqrt(np.clip(1.0 - cosine**2, 0.0, 1.0)))

# Assembly modes (planar.circle_intersection), chosen with the geometry in docs/model.md.
BELL_CRANK_BRANCH = 1  # Q left of (slider pin -> bell-crank pivot)
DRIVE_BRANCH = 1  # input-link midpoint left of (pusher pin -> left MCP)
LOOP2_BRANCH = 1  # N left of (M -> S), in the finger frame
LOOP1_BRANCH = 1  # K left of (O -> N), in the finger frame


def link_direction(angle: ArrayLike) -> FloatArray:
    """Return the unit vector ``e(a) = -(cos a, sin a)`` of a finger link at angle ``a``."""
    angle = np.asarray(angle, dtype=float)
    return -np.stack([np.cos(angle), np.sin(angle)], axis=-1)


def link_direction_derivative(angle: ArrayLike) -> FloatArray:
    """Return the derivative of e(a) with respect to a, ``(sin a, -cos a)``."""
    angle = np.asarray(angle, dtype=float)
    return np.stack([np.sin(angle), -np.cos(angle)], axis=-1)


def link_angle(vector: FloatArray) -> FloatArray:
    """Inverse of :func:`link_direction`: angle ``a`` with ``vector`` parallel to e(a)."""
    return np.arctan2(-vector[..., 1], -vector[..., 0])


@dataclass(frozen=True)
class GripperInputState:
    """Slider-input and cross-section solution for one or many slider travels.

    Lengths in m, angles in rad; points are (..., 2) arrays in O2 (``bell_crank_joint``) or O3
    (the others), for the left finger.
    """

    slider_travel: FloatArray
    l9: FloatArray
    theta5: FloatArray
    theta6: FloatArray
    h: FloatArray
    theta8: FloatArray
    theta9: FloatArray
    bell_crank_joint: FloatArray
    drive_pin: FloatArray
    input_link_middle: FloatArray


@dataclass(frozen=True)
class GripperInputRates:
    """Rates of the gripper input for a slider velocity: rad/s and m/s (Eqs. 11, 14)."""

    slider_velocity: FloatArray
    omega5: FloatArray
    omega6: FloatArray
    h_dot: FloatArray
    omega9: FloatArray


def left_mcp_position(gripper_input: GripperInput) -> FloatArray:
    """Return the left finger's MCP joint in O3, m: (-l17 cos theta10, -l17 sin theta10)."""
    g = gripper_input
    return np.array([-g.l17 * math.cos(g.theta10), -g.l17 * math.sin(g.theta10)])


def solve_gripper_input(
    gripper_input: GripperInput, l16: ArrayLike, slider_travel: ArrayLike
) -> tuple[GripperInputState, FloatArray]:
    """Solve Eqs. 10, 13 and the cross-section for slider travel(s); broadcasts l16 (m).

    For n designs against m travels pass l16 of shape (n, 1) and travels of shape (m,).
    theta9 is unwrapped along the last axis. Returns the state and where it closes.
    """
    g = gripper_input
    travel, l16 = np.broadcast_arrays(np.asarray(slider_travel, dtype=float),
                                      np.asarray(l16, dtype=float))
    l9 = g.l9_open - travel
    zeros = np.zeros_like(l9)
    slider_pin = np.stack([zeros, np.full_like(l9, g.l10)], axis=-1)
    pivot = np.stack([l9, zeros], axis=-1)
    joint, ok1 = circle_intersection(slider_pin, g.l11, pivot, g.l12, BELL_CRANK_BRANCH)
    # Eq. 10: l11 (sin theta5, -cos theta5) from the slider pin, l12 (-cos, sin) theta6.
    coupler = joint - slider_pin
    theta5 = np.arctan2(coupler[..., 0], -coupler[..., 1])
    rocker = joint - pivot
    theta6 = np.arctan2(rocker[..., 1], -rocker[..., 0])
    h = g.l13 * np.sin(math.pi - theta6 - g.alpha)  # Eq. 13
    drive_pin = np.stack([zeros, h - g.l14], axis=-1)
    mcp = left_mcp_position(g)
    middle, ok2 = circle_intersection(drive_pin, g.l15, mcp, 0.5 * l16, DRIVE_BRANCH)
    drive = middle - drive_pin  # l15 (-sin theta8, -cos theta8), Eq. 17
    theta8 = np.arctan2(-drive[..., 0], -drive[..., 1])
    theta9 = link_angle(middle - mcp)
    if theta9.ndim:
        theta9 = np.unwrap(theta9, axis=-1)
    state = GripperInputState(travel, l9, theta5, theta6, h, theta8, theta9, joint, drive_pin,
                              middle)
    return state, ok1 & ok2


class GripperInputKinematics:
    """Slider travel -> bell crank theta6 -> pusher height h -> finger input angle theta9.

    Parameters
    ----------
    gripper_input : GripperInput
        Lengths (m) and angles (rad) of the slider input and the palm.
    group : GripperGroup
        The gripper design group (uses l16).
    slider_stroke : float, m
        Slider travel between its stops (from :class:`~umlm_ros.model.arm.ArmKinematics`).

    Raises
    ------
    KinematicsError
        If the mechanism cannot be assembled, or theta9 is not monotonic, over the stroke.
    """

    def __init__(
        self, gripper_input: GripperInput, group: GripperGroup, slider_stroke: float
    ) -> None:
        self.geometry = gripper_input
        self.group = group
        self.slider_stroke = float(slider_stroke)
        self.left_mcp = left_mcp_position(gripper_input)
        grid = np.linspace(0.0, self.slider_stroke, 201)
        state, valid = self._solve_raw(grid)
        if not np.all(valid):
            bad = grid[~valid][0]
            raise KinematicsError(
                f"the gripper input cannot be assembled at slider_travel = {bad * 1e3:.3f} mm; "
                "check gripper_input.* and the group's l16 (docs/model.md)"
            )
        if not np.all(np.diff(state.theta9) > 0.0):
            raise KinematicsError(
                "theta9 must grow monotonically with the slider travel over the stroke; "
                "check gripper_input.* (a linkage passes a dead point)"
            )

    def _solve_raw(self, slider_travel: FloatArray) -> tuple[GripperInputState, FloatArray]:
        return solve_gripper_input(self.geometry, self.group.l16, slider_travel)

    def solve(self, slider_travel: ArrayLike) -> GripperInputState:
        """Solve the gripper input for slider travel(s) in [0, slider_stroke], m.

        Raises
        ------
        OutOfReachError
            If a travel lies outside the slider's stroke.
        """
        travel = np.asarray(slider_travel, dtype=float)
        bad = ~((travel >= -1e-12) & (travel <= self.slider_stroke + 1e-12))
        if np.any(bad):
            raise OutOfReachError(
                "slider_travel", travel[bad].flat[0], (0.0, self.slider_stroke), "m",
                "(the slider stops)",
            )
        state, _ = self._solve_raw(np.clip(travel, 0.0, self.slider_stroke))
        return state

    def rates(self, state: GripperInputState, slider_velocity: ArrayLike) -> GripperInputRates:
        """Velocities of the input mechanism for a slider velocity (m/s).

        omega5, omega6 from Eq. 11 with dl9/dt = -slider_velocity; dh/dt from Eq. 14; omega9
        from differentiating |middle - drive_pin| = l15 with the MCP joint fixed.
        """
        g = self.geometry
        velocity = np.broadcast_to(np.asarray(slider_velocity, dtype=float), state.h.shape)
        l9_dot = -velocity
        c5, s5 = np.cos(state.theta5), np.sin(state.theta5)
        c6, s6 = np.cos(state.theta6), np.sin(state.theta6)
        # Eq. 11: [[l11 c5, -l12 s6], [l11 s5, -l12 c6]] [w5, w6] = [1, 0] dl9/dt
        det = (g.l11 * c5) * (-g.l12 * c6) - (-g.l12 * s6) * (g.l11 * s5)
        omega5 = (-g.l12 * c6) * l9_dot / det
        omega6 = -(g.l11 * s5) * l9_dot / det
        h_dot = -g.l13 * omega6 * np.cos(math.pi - state.theta6 - g.alpha)  # Eq. 14
        drive = state.input_link_middle - state.drive_pin
        tangent = 0.5 * self.group.l16 * link_direction_derivative(state.theta9)
        omega9 = drive[..., 1] * h_dot / dot(drive, tangent)
        return GripperInputRates(velocity, omega5, omega6, h_dot, omega9)

    def transmission_angles(self, state: GripperInputState) -> dict[str, FloatArray]:
        """Acute angles (rad) between the links meeting at each moving joint.

        ``bell_crank``: coupler l11 against rocker l12 at their joint; ``drive``: coupler l15
        against the input link l16 at its middle. Small values mean poor force transmission.
        """
        slider_pin = np.stack([np.zeros_like(state.l9), np.full_like(state.l9, self.geometry.l10)],
                              axis=-1)
        pivot = np.stack([state.l9, np.zeros_like(state.l9)], axis=-1)
        joint = state.bell_crank_joint
        middle = state.input_link_middle
        return {
            "bell_crank": transmission_angle(joint - slider_pin, joint - pivot),
            "drive": transmission_angle(middle - state.drive_pin, middle - self.left_mcp),
        }

    def slider_input_points(self, state: GripperInputState) -> dict[str, FloatArray]:
        """Points of the slider input in O2, m.

        ``slider_pin`` (0, l10), where l11 starts; ``bell_crank_pivot`` (l9, 0);
        ``bell_crank_joint`` (l11 on l12); ``bell_crank_tip``, the end of l13 at theta6 + alpha
        (Eq. 13: its y2 coordinate is h).
        """
        g = self.geometry
        zeros = np.zeros_like(state.l9)
        tip_angle = state.theta6 + g.alpha
        return {
            "slider_pin": np.stack([zeros, np.full_like(state.l9, g.l10)], axis=-1),
            "bell_crank_pivot": np.stack([state.l9, zeros], axis=-1),
            "bell_crank_joint": state.bell_crank_joint,
            "bell_crank_tip": np.stack(
                [state.l9 - g.l13 * np.cos(tip_angle), g.l13 * np.sin(tip_angle)], axis=-1),
        }

    def pusher_points(self, state: GripperInputState) -> dict[str, FloatArray]:
        """Points of the cross-section in O3, m.

        Left and right MCP, the pusher's slot (0, h) and drive pin (0, h - l14), the input
        links' middles.
        """
        mirror = np.array([-1.0, 1.0])
        return {
            "left_mcp": np.broadcast_to(self.left_mcp, state.drive_pin.shape),
            "right_mcp": np.broadcast_to(self.left_mcp * mirror, state.drive_pin.shape),
            "pusher_slot": np.stack([np.zeros_like(state.h), state.h], axis=-1),
            "drive_pin": state.drive_pin,
            "left_input_middle": state.input_link_middle,
            "right_input_middle": state.input_link_middle * mirror,
        }


@dataclass(frozen=True)
class FingerLinkage:
    """Solution of the two finger loops for relative angles (alpha2, alpha3), rad.

    ``psi1`` is the input link's angle relative to the proximal phalanx (theta9 - alpha1),
    ``psi2`` that of link l21; the points are in the proximal phalanx's frame (alpha1 = 0), m.
    """

    alpha2: FloatArray
    alpha3: FloatArray
    psi1: FloatArray
    psi2: FloatArray
    points: dict[str, FloatArray]


def _column(value: ArrayLike) -> FloatArray:
    """Return a length (scalar or array) shaped to scale (..., 2) vectors."""
    return np.asarray(value, dtype=float)[..., None]


def solve_finger_loops(
    finger: FingerGeometry,
    l16: ArrayLike,
    l21: ArrayLike,
    l22: ArrayLike,
    alpha2: ArrayLike,
    alpha3: ArrayLike,
) -> tuple[FingerLinkage, FloatArray]:
    """Close both finger loops (Eqs. 20-21, 23-24) in closed form; broadcasts over every argument.

    The design lengths l16, l21, l22 (m) may be arrays, e.g. shape (n, 1) for n PSO particles
    against poses alpha2, alpha3 (rad) of shape (m,). Returns the linkage (points in the
    proximal phalanx's frame) and where both loops close.
    """
    alpha2, alpha3, l16, l21, l22 = np.broadcast_arrays(
        *(np.asarray(value, dtype=float) for value in (alpha2, alpha3, l16, l21, l22))
    )
    origin = np.zeros(alpha2.shape + (2,))
    pip = origin + finger.l18 * link_direction(0.0)
    dip = pip + finger.l19 * link_direction(alpha2)
    distal = alpha2 + alpha3
    tip = dip + finger.l20 * link_direction(distal)
    s = dip + _column(l22) * link_direction(distal + finger.distal_link_angle)
    n, ok2 = circle_intersection(pip, l21, s, finger.l24, LOOP2_BRANCH)
    k, ok1 = circle_intersection(origin, l16, n, finger.l23, LOOP1_BRANCH)
    points = {"O": origin, "M": pip, "R": dip, "tip": tip, "S": s, "N": n, "K": k}
    linkage = FingerLinkage(alpha2, alpha3, link_angle(k), link_angle(n - pip), points)
    return linkage, ok1 & ok2


def finger_transmission_ratios(
    finger: FingerGeometry,
    l16: ArrayLike,
    l21: ArrayLike,
    l22: ArrayLike,
    linkage: FingerLinkage,
) -> tuple[FloatArray, FloatArray]:
    """Return (d psi1 / d alpha2, d psi1 / d alpha3) of a solved linkage; broadcasts.

    Loop 2: |N - S| = l24 with N = M + l21 e(psi2), S = R + l22 e(alpha2 + alpha3 + phi);
    loop 1: |K - N| = l23 with K = l16 e(psi1). Differentiating both gives the ratios.
    """
    p = linkage.points
    a2, a3 = linkage.alpha2, linkage.alpha3
    ns = p["N"] - p["S"]
    de_n = _column(l21) * link_direction_derivative(linkage.psi2)
    de_s = _column(l22) * link_direction_derivative(a2 + a3 + finger.distal_link_angle)
    de_r = finger.l19 * link_direction_derivative(a2)
    denominator2 = dot(ns, de_n)
    dpsi2_da3 = dot(ns, de_s) / denominator2
    dpsi2_da2 = dot(ns, de_s + de_r) / denominator2
    kn = p["K"] - p["N"]
    dpsi1_dpsi2 = dot(kn, de_n) / dot(kn, _column(l16) * link_direction_derivative(linkage.psi1))
    return dpsi1_dpsi2 * dpsi2_da2, dpsi1_dpsi2 * dpsi2_da3


class FingerKinematics:
    """Loop closure and transmission of one underactuated finger (Eqs. 20-26).

    Parameters
    ----------
    finger : FingerGeometry
        Fixed finger lengths (m) and angles (rad).
    group : GripperGroup
        The design group (l16, l21, l22 in m).

    Raises
    ------
    KinematicsError
        If a loop cannot be assembled, or the input fails to close both joints, anywhere on
        the working range alpha2, alpha3 in [0, alpha_max].
    """

    def __init__(self, finger: FingerGeometry, group: GripperGroup) -> None:
        self.geometry = finger
        self.group = group
        grid = np.linspace(0.0, finger.alpha_max, 25)
        alpha2, alpha3 = np.meshgrid(grid, grid, indexing="ij")
        linkage, valid = self._solve_raw(alpha2, alpha3)
        if not np.all(valid):
            index = np.argwhere(~valid)[0]
            raise KinematicsError(
                "the finger loops cannot be assembled at alpha2 = "
                f"{math.degrees(alpha2[tuple(index)]):.1f} deg, alpha3 = "
                f"{math.degrees(alpha3[tuple(index)]):.1f} deg; check finger.l23, "
                "finger.distal_link_angle and the group's l16, l21, l22"
            )
        d_alpha2, d_alpha3 = self.transmission_ratios(linkage)
        if not (np.all(d_alpha2 > 0.0) and np.all(d_alpha3 > 0.0)):
            raise KinematicsError(
                "with the proximal phalanx blocked, turning the input link must close both the "
                "PIP and DIP joints over [0, finger.alpha_max]; this geometry does not"
            )
        self.psi1_rest = float(self.solve(0.0, 0.0).psi1)

    @property
    def l25(self) -> float:
        """Third side l25 of the distal triangle, m (Eq. 26 solved for l25)."""
        f, g = self.geometry, self.group
        return math.sqrt(
            f.l20**2 + g.l22**2 - 2.0 * f.l20 * g.l22 * math.cos(f.distal_link_angle)
        )

    def _solve_raw(self, alpha2: ArrayLike, alpha3: ArrayLike) -> tuple[FingerLinkage, FloatArray]:
        g = self.group
        return solve_finger_loops(self.geometry, g.l16, g.l21, g.l22, alpha2, alpha3)

    def solve(self, alpha2: ArrayLike, alpha3: ArrayLike) -> FingerLinkage:
        """Close both loops for relative angles alpha2, alpha3 in [0, alpha_max], rad.

        Raises
        ------
        OutOfReachError
            If an angle lies outside the working range.
        """
        limit = (0.0, self.geometry.alpha_max)
        for name, value in (("alpha2", alpha2), ("alpha3", alpha3)):
            value = np.asarray(value, dtype=float)
            bad = ~((value >= -1e-12) & (value <= limit[1] + 1e-12))
            if np.any(bad):
                raise OutOfReachError(name, value[bad].flat[0], limit, "rad", "of the finger")
        linkage, _ = self._solve_raw(alpha2, alpha3)
        return linkage

    def loop_residuals(self, linkage: FingerLinkage) -> tuple[FloatArray, FloatArray]:
        """Residuals of Eq. 20 (l16 + l23 = l18 + l21) and Eq. 23 (l21 + l24 = l19 + l22), m.

        Every link vector is rebuilt from its angle, as the paper's Eqs. 21 and 24 write it.
        """
        f, g = self.geometry, self.group
        p = linkage.points
        a2, a3 = linkage.alpha2, linkage.alpha3
        theta14 = link_angle(p["N"] - p["K"])
        theta16 = link_angle(p["S"] - p["N"])
        theta15 = linkage.psi2
        theta17 = a2 + a3 + f.distal_link_angle
        loop1 = (
            g.l16 * link_direction(linkage.psi1) + f.l23 * link_direction(theta14)
            - f.l18 * link_direction(np.zeros_like(a2)) - g.l21 * link_direction(theta15)
        )
        loop2 = (
            g.l21 * link_direction(theta15) + f.l24 * link_direction(theta16)
            - f.l19 * link_direction(a2) - g.l22 * link_direction(theta17)
        )
        return loop1, loop2

    def transmission_ratios(self, linkage: FingerLinkage) -> tuple[FloatArray, FloatArray]:
        """Partial derivatives d psi1 / d alpha2 and d psi1 / d alpha3 (dimensionless).

        From differentiating the loops (Eqs. 22, 25): with the proximal phalanx held, the
        input link turns by d psi1 when the PIP and DIP joints turn by d alpha2, d alpha3.
        """
        g = self.group
        return finger_transmission_ratios(self.geometry, g.l16, g.l21, g.l22, linkage)

    def transmission_angles(self, linkage: FingerLinkage) -> dict[str, FloatArray]:
        """Acute angles (rad) between the links meeting at each joint of the two loops.

        ``K``: input l16 / coupler l23; ``N_loop1``: l23 / l21; ``N_loop2``: l21 / l24;
        ``S``: l24 / l22. Each is 0 where its circle intersection degenerates.
        """
        p = linkage.points
        return {
            "K": transmission_angle(p["K"] - p["O"], p["N"] - p["K"]),
            "N_loop1": transmission_angle(p["N"] - p["K"], p["N"] - p["M"]),
            "N_loop2": transmission_angle(p["N"] - p["M"], p["S"] - p["N"]),
            "S": transmission_angle(p["S"] - p["N"], p["S"] - p["R"]),
        }

    def transmission_matrix(self, linkage: FingerLinkage) -> FloatArray:
        """T with (theta9_dot, alpha2_dot, alpha3_dot) = T (alpha1_dot, alpha2_dot, alpha3_dot).

        The actuated and spring coordinates from the phalanx rates; T has shape (..., 3, 3).
        Used by the force transmission f = J^-T T^-T t (Birglen et al. 2008).
        """
        d2, d3 = self.transmission_ratios(linkage)
        out = np.zeros(np.shape(d2) + (3, 3))
        out[..., 0, 0] = 1.0
        out[..., 0, 1] = d2
        out[..., 0, 2] = d3
        out[..., 1, 1] = 1.0
        out[..., 2, 2] = 1.0
        return out

    def input_angle(self, alpha1: ArrayLike, alpha2: ArrayLike, alpha3: ArrayLike) -> FloatArray:
        """Input link angle theta9 = alpha1 + psi1(alpha2, alpha3), rad."""
        return np.asarray(alpha1, dtype=float) + self.solve(alpha2, alpha3).psi1

    def free_alpha1(self, theta9: ArrayLike) -> FloatArray:
        """alpha1 of a finger without contact (springs hold alpha2 = alpha3 = 0), rad."""
        return np.asarray(theta9, dtype=float) - self.psi1_rest

    def linkage_points(
        self, alpha1: ArrayLike, alpha2: ArrayLike, alpha3: ArrayLike
    ) -> tuple[dict[str, FloatArray], FloatArray]:
        """Every joint of the finger in the finger frame (left finger), m, and where it closes.

        ``mcp`` (O), ``pip`` (M), ``dip`` (R), ``tip``, ``K`` (end of the input link l16),
        ``N`` (l21-l23-l24), ``S`` (l24-l22) and ``input_middle`` (where l15 drives l16): the
        loops of :func:`solve_finger_loops` (Eqs. 20-21, 23-24) for alpha2, alpha3 turned by
        alpha1 (rad). Unlike :meth:`solve` the angles are not checked against the working
        range (a measured alpha may pass a stop by a hair); NaN where a loop cannot close.
        """
        g = self.group
        alpha1, alpha2, alpha3 = np.broadcast_arrays(
            *(np.asarray(value, dtype=float) for value in (alpha1, alpha2, alpha3)))
        linkage, closes = solve_finger_loops(self.geometry, g.l16, g.l21, g.l22, alpha2, alpha3)
        c, s = np.cos(alpha1)[..., None], np.sin(alpha1)[..., None]

        def turned(xy: FloatArray) -> FloatArray:
            return np.concatenate([c * xy[..., :1] - s * xy[..., 1:],
                                   s * xy[..., :1] + c * xy[..., 1:]], axis=-1)

        local = linkage.points
        points = {name: turned(local[key]) for name, key in (
            ("mcp", "O"), ("pip", "M"), ("dip", "R"), ("tip", "tip"), ("K", "K"), ("N", "N"),
            ("S", "S"))}
        points["input_middle"] = 0.5 * points["K"]  # l15 drives l16 at its middle
        return points, closes

    def phalanx_points(
        self, alpha1: ArrayLike, alpha2: ArrayLike, alpha3: ArrayLike
    ) -> dict[str, FloatArray]:
        """MCP, PIP, DIP joints and fingertip in the finger frame (left finger), m."""
        f = self.geometry
        alpha1 = np.asarray(alpha1, dtype=float)
        alpha2, alpha3 = np.asarray(alpha2, dtype=float), np.asarray(alpha3, dtype=float)
        alpha1, alpha2, alpha3 = np.broadcast_arrays(alpha1, alpha2, alpha3)
        mcp = np.zeros(alpha1.shape + (2,))
        pip = mcp + f.l18 * link_direction(alpha1)
        dip = pip + f.l19 * link_direction(alpha1 + alpha2)
        tip = dip + f.l20 * link_direction(alpha1 + alpha2 + alpha3)
        return {"mcp": mcp, "pip": pip, "dip": dip, "tip": tip}
