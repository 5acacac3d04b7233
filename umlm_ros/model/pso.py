"""A vectorised particle-swarm optimiser with a scipy-like API (global-best PSO).

Update rule (Kennedy and Eberhart 1995, with the inertia weight of Shi and Eberhart 1998)::

    v <- w v + c1 r1 (p_best - x) + c2 r2 (g_best - x),   x <- x + v

with r1, r2 uniform in [0, 1) per particle and dimension. The defaults w = 0.7298 and
c1 = c2 = 1.49618 are Clerc and Kennedy's constriction coefficients (2002), chi = 0.7298 for
phi = 4.1, written as an equivalent inertia weight. MATLAB's ``particleswarm``, which the paper
used, has the same self and social weights, 1.49. The swarm keeps a single global best: a
full topology.

Bounds: a particle that leaves the box is put back on the nearest face, so the face itself is
evaluated (optima on a bound, like l16 = 30 mm in the gripper design, are reached exactly), and
the offending velocity component is reversed and damped, v <- -wall_restitution * v (Clerc's
"deterministic back", 2006, with his 0.5; compared with other bound handlings by Helwig,
Branke and Mostaghim, IEEE TEC 2013). ``wall_restitution = 0`` gives the absorbing walls of
MATLAB's ``particleswarm`` (velocity set to zero), which can freeze the swarm for good: every
particle clamped onto the same face point, its own best and the global best, with zero
velocity, so no term of the update moves it again, even where the face is the worst side of
the box (``test/model/test_pso.py`` keeps such a case). With the damped reflection a clamped
particle leaves the face on its next step and the search goes on.
Velocities are limited to ``velocity_limit * (ub - lb)`` per dimension.

Convergence: the run succeeds when the best value has changed by at most
``tol * max(1, |best|)`` over the last ``stall_iterations`` generations, as in MATLAB's
FunctionTolerance / MaxStallIterations. Reaching ``max_iter`` first is reported with
``success = False``, not raised.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from umlm_ros.model.planar import FloatArray


@dataclass(frozen=True)
class SwarmOptions:
    """Coefficients of the swarm (see the module docstring for their sources)."""

    inertia: float = 0.7298
    cognitive: float = 1.49618
    social: float = 1.49618
    velocity_limit: float = 0.5
    stall_iterations: int = 20
    wall_restitution: float = 0.5

    def __post_init__(self) -> None:
        for name in ("inertia", "cognitive", "social", "velocity_limit", "wall_restitution"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} = {value!r} must be a finite number >= 0")
        if not self.wall_restitution <= 1.0:
            raise ValueError(
                f"wall_restitution = {self.wall_restitution!r} must be in [0, 1]"
            )
        if self.velocity_limit <= 0.0:
            raise ValueError(f"velocity_limit = {self.velocity_limit!r} must be > 0")
        if int(self.stall_iterations) != self.stall_iterations or self.stall_iterations < 1:
            raise ValueError(f"stall_iterations = {self.stall_iterations!r} must be an int >= 1")


@dataclass(frozen=True)
class Generation:
    """The swarm's state after one generation (what a callback or progress bar sees)."""

    iteration: int
    best_x: FloatArray
    best_fun: float
    mean_fun: float
    nfev: int


@dataclass(frozen=True)
class PSOResult:
    """Outcome of :func:`minimize`, shaped like ``scipy.optimize.OptimizeResult``.

    ``history`` holds the best value after every generation (index 0: the initial swarm).
    """

    x: FloatArray
    fun: float
    success: bool
    message: str
    nit: int
    nfev: int
    history: FloatArray


def _check_bounds(bounds: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Accept a sequence of (low, high) pairs (scipy style) or a tuple of two arrays (lb, ub)."""
    if (
        isinstance(bounds, tuple) and len(bounds) == 2
        and all(isinstance(item, np.ndarray) for item in bounds)
    ):
        lower, upper = (np.asarray(item, dtype=float).reshape(-1) for item in bounds)
        if lower.shape != upper.shape:
            raise ValueError(f"bounds lb and ub must match, got {lower.shape} and {upper.shape}")
    else:
        array = np.asarray(bounds, dtype=float)
        if array.ndim != 2 or array.shape[1] != 2:
            raise ValueError(
                "bounds must be a sequence of (low, high) pairs or a tuple (lb, ub) of arrays, "
                f"got shape {array.shape}"
            )
        lower, upper = array[:, 0].copy(), array[:, 1].copy()
    if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
        raise ValueError(f"bounds must be finite, got lb = {lower}, ub = {upper}")
    if not np.all(lower < upper):
        raise ValueError(f"bounds need lb < ub in every dimension, got lb = {lower}, ub = {upper}")
    return lower, upper


class ParticleSwarm:
    """A swarm that can be advanced one generation at a time (``step`` or iteration).

    Parameters
    ----------
    fun : callable
        Objective. With ``vectorized=True`` it maps an (n, d) array to n values, otherwise a
        (d,) array to one value. NaN counts as +inf.
    bounds : sequence of (low, high), or tuple (lb, ub) of numpy arrays
        Search box.
    n_particles : int
        Swarm size (the paper used 1000).
    rng : numpy.random.Generator, int or None
        Passed to :func:`numpy.random.default_rng`; one seed gives the same run twice.
    options : SwarmOptions
        Coefficients.
    vectorized : bool
        Whether ``fun`` takes the whole swarm at once.
    """

    def __init__(
        self,
        fun: Callable[[FloatArray], ArrayLike],
        bounds: ArrayLike,
        *,
        n_particles: int = 1000,
        rng: np.random.Generator | int | None = None,
        options: SwarmOptions | None = None,
        vectorized: bool = True,
    ) -> None:
        if int(n_particles) != n_particles or n_particles < 2:
            raise ValueError(f"n_particles = {n_particles!r} must be an int >= 2")
        self.lower, self.upper = _check_bounds(bounds)
        self.options = options or SwarmOptions()
        self.rng = np.random.default_rng(rng)
        self._fun = fun
        self._vectorized = vectorized
        self.n_particles = int(n_particles)
        span = self.upper - self.lower
        self.velocity_max = self.options.velocity_limit * span
        dims = self.lower.size
        self.position = self.lower + self.rng.random((self.n_particles, dims)) * span
        self.velocity = (2.0 * self.rng.random((self.n_particles, dims)) - 1.0) * self.velocity_max
        self.nfev = 0
        self.iteration = 0
        values = self._evaluate(self.position)
        self.personal_best = self.position.copy()
        self.personal_best_fun = values
        best = int(np.argmin(values))
        self.best_x = self.position[best].copy()
        self.best_fun = float(values[best])
        self.history: list[float] = [self.best_fun]
        self._last_mean = float(np.mean(values[np.isfinite(values)])) if np.any(
            np.isfinite(values)) else np.inf

    def _evaluate(self, positions: FloatArray) -> FloatArray:
        if self._vectorized:
            values = np.asarray(self._fun(positions), dtype=float).reshape(-1)
        else:
            values = np.array([float(self._fun(row)) for row in positions])
        if values.shape != (positions.shape[0],):
            raise ValueError(
                f"the objective returned shape {values.shape} for {positions.shape[0]} particles"
            )
        self.nfev += positions.shape[0]
        return np.where(np.isnan(values), np.inf, values)

    @property
    def generation(self) -> Generation:
        """The current state as a :class:`Generation`."""
        return Generation(self.iteration, self.best_x.copy(), self.best_fun, self._last_mean,
                          self.nfev)

    def step(self) -> Generation:
        """Advance the swarm by one generation and return its state."""
        o = self.options
        shape = self.position.shape
        r1, r2 = self.rng.random(shape), self.rng.random(shape)
        self.velocity = (
            o.inertia * self.velocity
            + o.cognitive * r1 * (self.personal_best - self.position)
            + o.social * r2 * (self.best_x - self.position)
        )
        np.clip(self.velocity, -self.velocity_max, self.velocity_max, out=self.velocity)
        self.position += self.velocity
        outside = (self.position < self.lower) | (self.position > self.upper)
        np.clip(self.position, self.lower, self.upper, out=self.position)
        self.velocity[outside] *= -o.wall_restitution
        values = self._evaluate(self.position)
        improved = values < self.personal_best_fun
        self.personal_best[improved] = self.position[improved]
        self.personal_best_fun[improved] = values[improved]
        best = int(np.argmin(self.personal_best_fun))
        if self.personal_best_fun[best] < self.best_fun:
            self.best_fun = float(self.personal_best_fun[best])
            self.best_x = self.personal_best[best].copy()
        finite = values[np.isfinite(values)]
        self._last_mean = float(np.mean(finite)) if finite.size else np.inf
        self.iteration += 1
        self.history.append(self.best_fun)
        return self.generation

    def stalled(self, tol: float) -> bool:
        """Whether the best value moved by at most tol * max(1, |best|) over the stall window."""
        window = self.options.stall_iterations
        if len(self.history) <= window:
            return False
        change = abs(self.history[-1 - window] - self.history[-1])
        return bool(change <= tol * max(1.0, abs(self.history[-1])))

    def __iter__(self) -> Iterator[Generation]:
        while True:
            yield self.step()


def minimize(
    fun: Callable[[FloatArray], ArrayLike],
    bounds: ArrayLike,
    *,
    n_particles: int = 1000,
    max_iter: int = 200,
    tol: float = 1e-6,
    rng: np.random.Generator | int | None = None,
    callback: Callable[[Generation], bool | None] | None = None,
    vectorized: bool = True,
    options: SwarmOptions | None = None,
) -> PSOResult:
    """Minimise ``fun`` over a box with a particle swarm.

    Parameters
    ----------
    fun, bounds, n_particles, rng, vectorized, options
        As for :class:`ParticleSwarm`.
    max_iter : int
        Largest number of generations after the initial one.
    tol : float
        Relative stall tolerance (see the module docstring).
    callback : callable, optional
        Called with each :class:`Generation`; returning True stops the run.

    Returns
    -------
    PSOResult
        ``success`` is True only when the stall criterion was met.
    """
    if int(max_iter) != max_iter or max_iter < 1:
        raise ValueError(f"max_iter = {max_iter!r} must be an int >= 1")
    if not (np.isfinite(tol) and tol >= 0.0):
        raise ValueError(f"tol = {tol!r} must be a finite number >= 0")
    swarm = ParticleSwarm(fun, bounds, n_particles=n_particles, rng=rng, options=options,
                          vectorized=vectorized)
    success, message = False, f"maximum number of iterations ({max_iter}) reached"
    for generation in swarm:
        if callback is not None and callback(generation):
            message = "stopped by the callback"
            break
        if swarm.stalled(tol):
            success = True
            message = (
                f"best value changed by at most tol = {tol:g} (relative) over "
                f"{swarm.options.stall_iterations} generations"
            )
            break
        if generation.iteration >= max_iter:
            break
    return PSOResult(
        x=swarm.best_x.copy(),
        fun=swarm.best_fun,
        success=success,
        message=message,
        nit=swarm.iteration,
        nfev=swarm.nfev,
        history=np.asarray(swarm.history),
    )
