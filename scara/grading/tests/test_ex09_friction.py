"""Graded tests of exercise 09 (friction fit): expected values from noise-free data and the normal equations."""

import numpy as np

from scara.grading import assert_close, points


def _velocity(n=2000, seed=0):
    t = np.linspace(0, 10, n)
    return 1.5 * np.sin(2 * np.pi * 0.3 * t) + 0.4 * np.sin(2 * np.pi * 1.1 * t + 0.5)


@points(1)
def test_friction_regressor_columns(exercise):
    ex = exercise("ex09_friction")
    v = np.array([-1.0, -0.005, 0.0, 0.02, 2.0])
    Y = np.asarray(ex.friction_regressor(v, 0.01), dtype=float)
    assert Y.shape == (5, 2), f"regressor shape {Y.shape}, expected (5, 2) (one row per sample, columns [v, tanh(v/ε)])"
    assert_close(Y[:, 0], v, 1e-12, "viscous column", "rad/s", "(column 0 is the velocity itself)")
    assert_close(Y[:, 1], np.tanh(v / 0.01), 1e-12, "Coulomb column", "", "(column 1 is tanh(v/ε), not sign(v)·ε)")


@points(2)
def test_fit_friction_recovers_noise_free_parameters(exercise):
    ex = exercise("ex09_friction")
    v = _velocity()
    for F_v, F_c in [(4.0, 2.5), (0.8, 6.0), (12.0, 0.0)]:
        residual = F_v * v + F_c * np.tanh(v / 0.01)
        got = np.asarray(ex.fit_friction(v, residual, 0.01), dtype=float)
        assert_close(got, [F_v, F_c], 1e-8, "(F_v, F_c)", "", f"for noise-free data with F_v={F_v}, F_c={F_c}")


@points(2)
def test_fit_friction_matches_normal_equations_with_noise(exercise):
    ex = exercise("ex09_friction")
    rng = np.random.default_rng(3)
    v = _velocity(seed=1)
    residual = 3.0 * v + 1.2 * np.tanh(v / 0.02) + rng.normal(0, 0.5, v.shape) + 0.3  # noise and an offset
    Y = np.column_stack([v, np.tanh(v / 0.02)])
    expected = np.linalg.solve(Y.T @ Y, Y.T @ residual)
    got = np.asarray(ex.fit_friction(v, residual, 0.02), dtype=float)
    assert_close(got, expected, 1e-8, "(F_v, F_c)", "", "(least squares: minimise the sum of squared errors; use ε)")
