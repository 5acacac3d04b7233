"""The particle swarm: API, bounds, determinism, convergence, stepping."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from umlm_ros.model.pso import ParticleSwarm, SwarmOptions, minimize


def sphere(x):
    return np.sum((x - 0.3) ** 2, axis=-1)


def rosenbrock(x):
    return np.sum(100.0 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1.0 - x[:, :-1]) ** 2, axis=1)


def test_minimize_finds_the_sphere_minimum_and_reports_success():
    result = minimize(sphere, [(-5.0, 5.0)] * 7, n_particles=100, max_iter=500, rng=1)
    assert result.success and "over 20 generations" in result.message
    np.testing.assert_allclose(result.x, 0.3, atol=1e-3)
    assert result.fun == pytest.approx(sphere(result.x))
    assert result.nfev == 100 * (result.nit + 1)
    assert result.history.shape == (result.nit + 1,)
    assert np.all(np.diff(result.history) <= 0.0)  # the best never gets worse


def test_minimize_solves_rosenbrock():
    result = minimize(rosenbrock, [(-2.0, 2.0)] * 4, n_particles=200, max_iter=3000, tol=1e-12,
                      rng=3)
    np.testing.assert_allclose(result.x, 1.0, atol=2e-2)


def test_one_seed_gives_the_same_result_twice_and_another_seed_another():
    runs = [minimize(rosenbrock, [(-2.0, 2.0)] * 3, n_particles=30, max_iter=50, rng=seed)
            for seed in (7, 7, 8)]
    np.testing.assert_array_equal(runs[0].x, runs[1].x)
    np.testing.assert_array_equal(runs[0].history, runs[1].history)
    assert not np.array_equal(runs[0].history, runs[2].history)


def test_running_out_of_iterations_is_reported_not_raised():
    result = minimize(rosenbrock, [(-2.0, 2.0)] * 6, n_particles=10, max_iter=5, tol=0.0, rng=0)
    assert not result.success
    assert result.message == "maximum number of iterations (5) reached"
    assert result.nit == 5


def test_stepping_the_swarm_equals_minimize():
    swarm = ParticleSwarm(sphere, [(-1.0, 1.0)] * 3, n_particles=20, rng=5)
    for _ in range(10):
        generation = swarm.step()
    result = minimize(sphere, [(-1.0, 1.0)] * 3, n_particles=20, max_iter=10, tol=0.0, rng=5)
    assert generation.iteration == 10
    np.testing.assert_array_equal(generation.best_x, result.x)
    assert generation.nfev == result.nfev


def test_callback_sees_every_generation_and_can_stop_the_run():
    seen = []

    def callback(generation):
        seen.append(generation.iteration)
        return generation.iteration == 3

    result = minimize(sphere, [(-1.0, 1.0)] * 2, n_particles=10, max_iter=50, rng=0,
                      callback=callback)
    assert seen == [1, 2, 3]
    assert result.message == "stopped by the callback" and not result.success


def test_vectorized_and_per_particle_objectives_agree():
    vectorized = minimize(sphere, [(-1.0, 1.0)] * 3, n_particles=15, max_iter=20, rng=2)
    looped = minimize(lambda x: float(sphere(x)), [(-1.0, 1.0)] * 3, n_particles=15,
                      max_iter=20, rng=2, vectorized=False)
    np.testing.assert_array_equal(vectorized.x, looped.x)


def test_nan_counts_as_infinitely_bad():
    def half_nan(x):
        value = sphere(x)
        return np.where(x[:, 0] < 0.0, np.nan, value)

    result = minimize(half_nan, [(-1.0, 1.0)] * 2, n_particles=30, max_iter=100, rng=0)
    assert result.x[0] >= 0.0 and np.isfinite(result.fun)


def _wall_problem(low, width):
    """A box whose optimum lies outside, beyond the upper corner: particles press the walls."""
    lower = np.array(low, dtype=float)
    upper = lower + width
    centre = upper + 3.0 * width
    return (lambda x: np.sum((x - centre) ** 2, axis=1)), lower, upper


@given(
    seed=st.integers(0, 2**32 - 1),
    low=st.lists(st.floats(-10.0, 0.0), min_size=1, max_size=5),
    width=st.floats(0.01, 20.0),
    restitution=st.sampled_from([0.0, 0.5, 1.0]),
)
def test_property_particles_never_leave_the_bounds(seed, low, width, restitution):
    fun, lower, upper = _wall_problem(low, width)
    swarm = ParticleSwarm(fun, (lower, upper), n_particles=12, rng=seed,
                          options=SwarmOptions(wall_restitution=restitution))
    for _ in range(15):
        swarm.step()
        assert np.all(swarm.position >= lower) and np.all(swarm.position <= upper)
        assert np.all(swarm.personal_best >= lower) and np.all(swarm.personal_best <= upper)


def test_a_swarm_pressing_a_wall_reaches_the_corner_exactly():
    # The optimum of the box is its upper corner; a clamped particle sits exactly on the face.
    fun, lower, upper = _wall_problem([-3.0, -1.0, 0.0, 2.0, -7.0], 2.5)
    swarm = ParticleSwarm(fun, (lower, upper), n_particles=12, rng=11)
    for _ in range(100):
        swarm.step()
    np.testing.assert_array_equal(swarm.best_x, upper)


# The example hypothesis found (issue 8): with absorbing walls this swarm collapses onto
# (0, 1, 1, 1, 1), the lower wall of x0 where the objective is worst along x0, and every
# particle stops there for good (position = own best = global best, velocity 0).
FROZEN_SEED, FROZEN_LOW, FROZEN_WIDTH = 487052, [0.0] * 5, 1.0


def test_absorbing_walls_freeze_this_swarm_on_the_wrong_face():
    fun, lower, upper = _wall_problem(FROZEN_LOW, FROZEN_WIDTH)
    swarm = ParticleSwarm(fun, (lower, upper), n_particles=12, rng=FROZEN_SEED,
                          options=SwarmOptions(wall_restitution=0.0))
    for _ in range(200):
        swarm.step()
    assert np.all(swarm.velocity == 0.0)
    np.testing.assert_array_equal(swarm.best_x, [0.0, 1.0, 1.0, 1.0, 1.0])


def test_damped_reflection_lets_the_same_swarm_find_the_corner():
    fun, lower, upper = _wall_problem(FROZEN_LOW, FROZEN_WIDTH)
    swarm = ParticleSwarm(fun, (lower, upper), n_particles=12, rng=FROZEN_SEED)
    for _ in range(200):
        swarm.step()
    np.testing.assert_array_equal(swarm.best_x, upper)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"bounds": [(1.0, 0.0)]}, "lb < ub"),
        ({"bounds": [(0.0, np.inf)]}, "finite"),
        ({"bounds": [0.0, 1.0, 2.0]}, "must be"),
        ({"n_particles": 1}, "n_particles = 1"),
        ({"max_iter": 0}, "max_iter = 0"),
        ({"tol": -1.0}, "tol = -1.0"),
    ],
)
def test_bad_arguments_are_refused_by_name(kwargs, message):
    arguments = {"bounds": [(0.0, 1.0)]} | kwargs
    with pytest.raises(ValueError, match=message):
        minimize(sphere, **arguments)


def test_bad_options_are_refused_by_name():
    with pytest.raises(ValueError, match="inertia = -0.1"):
        SwarmOptions(inertia=-0.1)
    with pytest.raises(ValueError, match="stall_iterations = 0"):
        SwarmOptions(stall_iterations=0)
    with pytest.raises(ValueError, match=r"wall_restitution = 1.5 must be in \[0, 1\]"):
        SwarmOptions(wall_restitution=1.5)


def test_objective_with_the_wrong_shape_is_refused():
    with pytest.raises(ValueError, match=r"returned shape \(1,\) for 5 particles"):
        minimize(lambda x: np.zeros(1), [(0.0, 1.0)], n_particles=5)
