"""Benchmark: the compiled Lagrange model on a batch against a Python loop over Pinocchio, same samples.

Rows (time per sample, best of several repeats; the same 10⁴ random ``(q, v, a)`` for both):

* ``inverse_dynamics``: ``LagrangeModel.inverse_dynamics`` on the batch against a loop over
  ``pin.rnea`` (bare call) and over ``Robot.inverse_dynamics`` (with input checks, what a user calls);
* ``mass_matrix`` against ``pin.crba``, ``coriolis_matrix`` against ``pin.computeCoriolisMatrix``,
  ``gravity_torques`` against ``pin.computeGeneralizedGravity``;
* the one-off cost: the sympy derivation plus code generation (no cache), and building the model
  from the disk cache.

Aim (issue 4): the batch at least as fast per sample as the RNEA loop. Each row also prints the
largest relative difference of the two results, so a fast wrong answer cannot pass unnoticed.

Run: ``python benchmarks/run_all.py --quick lagrange``.
"""

from __future__ import annotations

import tempfile
import time

import numpy as np
import pinocchio as pin

from scara.lagrange import LagrangeModel
from scara.robot import load_robot


def _best(func, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        func()
        best = min(best, time.perf_counter() - t0)
    return best


def _relative(a, b) -> float:
    a, b = np.asarray(a), np.asarray(b)
    axes = tuple(range(1, b.ndim))
    return float((np.abs(a - b) / (np.abs(b).max(axis=axes, keepdims=True) + 1e-300)).max())


def main(quick: bool = False) -> None:
    n, repeats = 10_000, (3 if quick else 7)
    robot = load_robot()
    model, data = robot.model, robot.data

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        LagrangeModel.from_robot(robot, cache_dir=tmp)
        t_derive = time.perf_counter() - t0
        t0 = time.perf_counter()
        lagrange = LagrangeModel.from_robot(robot, cache_dir=tmp)
        t_load = time.perf_counter() - t0
    assert lagrange.cache_info["cache_hit"]

    rng = np.random.default_rng(0)
    q = rng.uniform(robot.lower, robot.upper, size=(n, 5))
    v = rng.uniform(-1, 1, size=(n, 5)) * robot.velocity_limit
    a = rng.uniform(-5, 5, size=(n, 5))
    out = np.empty((n, 5))
    out_m = np.empty((n, 5, 5))

    def rnea_loop():
        for i in range(n):
            out[i] = pin.rnea(model, data, q[i], v[i], a[i])

    def robot_loop():
        for i in range(n):
            out[i] = robot.inverse_dynamics(q[i], v[i], a[i])

    def crba_loop():
        for i in range(n):
            out_m[i] = pin.crba(model, data, q[i])

    def coriolis_loop():
        for i in range(n):
            out_m[i] = pin.computeCoriolisMatrix(model, data, q[i], v[i])

    def gravity_loop():
        for i in range(n):
            out[i] = pin.computeGeneralizedGravity(model, data, q[i])

    rows = []
    results = {}

    def row(name, ours, reference, reference_result, upper_triangle=False):
        t_ours = _best(lambda: results.__setitem__(name, ours()), repeats)
        t_ref = _best(reference, repeats)
        ref = reference_result()
        if upper_triangle:  # CRBA fills the upper triangle only
            ref = np.triu(ref) + np.swapaxes(np.triu(ref, 1), 1, 2)
        rows.append((name, t_ours / n, t_ref / n, _relative(results[name], ref)))

    row("inverse_dynamics vs pin.rnea loop", lambda: lagrange.inverse_dynamics(q, v, a), rnea_loop, out.copy)
    row(
        "inverse_dynamics vs Robot.inverse_dynamics loop",
        lambda: lagrange.inverse_dynamics(q, v, a),
        robot_loop,
        out.copy,
    )
    row("mass_matrix vs pin.crba loop", lambda: lagrange.mass_matrix(q), crba_loop, out_m.copy, upper_triangle=True)
    row(
        "coriolis_matrix vs computeCoriolisMatrix loop",
        lambda: lagrange.coriolis_matrix(q, v),
        coriolis_loop,
        out_m.copy,
    )
    row(
        "gravity_torques vs computeGeneralizedGravity loop", lambda: lagrange.gravity_torques(q), gravity_loop, out.copy
    )

    width = max(len(r[0]) for r in rows)
    print(
        f"{'case (n = 10^4 samples)':<{width}}  {'Lagrange [us]':>13}  {'Pinocchio [us]':>14}"
        f"  {'ratio':>7}  {'max rel diff':>12}"
    )
    for name, ours, ref, diff in rows:
        print(f"{name:<{width}}  {ours * 1e6:13.3f}  {ref * 1e6:14.3f}  {ref / ours:6.1f}x  {diff:12.1e}")
    speedup = rows[0][2] / rows[0][1]
    verdict = "meets" if speedup >= 1 else "MISSES"
    print(
        f"\nbatch inverse dynamics: {speedup:.1f}x faster per sample than the pin.rnea loop "
        f"({verdict} the aim of >= 1x); {n} samples x {repeats} repeats (best)"
    )
    print(f"one-off: derivation + code generation {t_derive:.2f} s; model from the disk cache {t_load * 1e3:.0f} ms")


if __name__ == "__main__":
    import sys

    main(quick="--quick" in sys.argv)
