"""Benchmark: our seven-phase profile computation against Ruckig's ``calculate`` for the same inputs.

Rows (time per call, best of several repeats, same inputs for both):

* one axis, minimum time: ``seven_phase_profile(d, v, a, j)`` against ``Ruckig(1).calculate``
  with a prepared ``InputParameter`` (only the target changes), and against Ruckig including
  the set-up of the input fields (what a caller with a new move pays);
* one axis stretched to a given duration (``duration=`` / ``minimum_duration``);
* five axes synchronised: ``plan_ptp`` against ``Ruckig(5).calculate``;
* sampling 1000 times of the five-axis move: ``JointTrajectory.sample`` (vectorised) against
  ``Trajectory.at_time`` in a loop.

Aim (issue 5): our profile computation within 10× of Ruckig's ``calculate``. Ruckig is C++;
ours is Python, so the ratio is mostly the interpreter's call overhead.

Run: ``python benchmarks/run_all.py --quick trajectory``.
"""

from __future__ import annotations

import time

import numpy as np
import ruckig

from scara.trajectory import MotionLimits, plan_ptp, seven_phase_profile

V, A, J = 2.0, 5.0, 50.0  # course limits of a revolute joint [rad/s, rad/s², rad/s³]


def _best_per_call(func, n_calls: int, repeats: int) -> float:
    """Return the best time per call [s] of ``func(i)`` for i in range(n_calls), over ``repeats`` runs."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for i in range(n_calls):
            func(i)
        best = min(best, (time.perf_counter() - t0) / n_calls)
    return best


def main(quick: bool = False) -> None:
    n_calls, repeats = (2000, 3) if quick else (20000, 7)
    rng = np.random.default_rng(0)
    distances = (rng.choice([-1.0, 1.0], 256) * 10 ** rng.uniform(-3, 0.7, 256)).tolist()  # all four cases
    mins = [seven_phase_profile(d, V, A, J).duration for d in distances]
    stretched = [1.7 * t for t in mins]

    # --- one axis -------------------------------------------------------------------------------
    otg1 = ruckig.Ruckig(1)
    inp1 = ruckig.InputParameter(1)
    out1 = ruckig.Trajectory(1)
    inp1.current_position = [0.0]
    inp1.max_velocity, inp1.max_acceleration, inp1.max_jerk = [V], [A], [J]

    def ruckig_single(i):
        inp1.target_position = [distances[i & 255]]
        otg1.calculate(inp1, out1)

    def ruckig_single_with_setup(i):
        inp = ruckig.InputParameter(1)
        inp.current_position = [0.0]
        inp.target_position = [distances[i & 255]]
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = [V], [A], [J]
        otg1.calculate(inp, out1)

    def ruckig_single_stretched(i):
        inp1.target_position = [distances[i & 255]]
        inp1.minimum_duration = stretched[i & 255]
        otg1.calculate(inp1, out1)

    rows = []
    t_ours = _best_per_call(lambda i: seven_phase_profile(distances[i & 255], V, A, J), n_calls, repeats)
    t_ref = _best_per_call(ruckig_single, n_calls, repeats)
    t_ref_setup = _best_per_call(ruckig_single_with_setup, n_calls, repeats)
    rows.append(("1 axis, minimum time (Ruckig calculate only)", t_ours, t_ref))
    rows.append(("1 axis, minimum time (Ruckig incl. input set-up)", t_ours, t_ref_setup))
    t_ours = _best_per_call(
        lambda i: seven_phase_profile(distances[i & 255], V, A, J, duration=stretched[i & 255]), n_calls, repeats
    )
    t_ref = _best_per_call(ruckig_single_stretched, n_calls, repeats)
    rows.append(("1 axis, stretched to 1.7 x minimum", t_ours, t_ref))

    # --- five axes, synchronised ---------------------------------------------------------------------
    limits = MotionLimits.from_params()
    q0 = np.array([0.0, 0.0, 0.0, 0.0, 0.7])
    goals = [q0 + rng.uniform([-2.5, 0, -2.5, -3, 0], [2.5, 1.5, 2.5, 3, 0.4]) for _ in range(64)]
    otg5 = ruckig.Ruckig(5)
    inp5 = ruckig.InputParameter(5)
    out5 = ruckig.Trajectory(5)
    inp5.current_position = q0.tolist()
    inp5.max_velocity, inp5.max_acceleration, inp5.max_jerk = list(limits.v_max), list(limits.a_max), list(limits.j_max)
    goal_lists = [g.tolist() for g in goals]

    def ruckig_five(i):
        inp5.target_position = goal_lists[i & 63]
        otg5.calculate(inp5, out5)

    n5 = max(n_calls // 10, 200)
    t_ours = _best_per_call(lambda i: plan_ptp(q0, goals[i & 63], limits), n5, repeats)
    t_ref = _best_per_call(ruckig_five, n5, repeats)
    rows.append(("5 axes synchronised: plan_ptp vs Ruckig(5)", t_ours, t_ref))
    t_wrap = _best_per_call(lambda i: plan_ptp(q0, goals[i & 63], limits, method="ruckig"), n5, repeats)
    rows.append(("5 axes: plan_ptp(method='ruckig') vs Ruckig(5)", t_wrap, t_ref))

    # --- sampling ------------------------------------------------------------------------------------
    traj = plan_ptp(q0, goals[0], limits, method="ruckig")
    t = np.linspace(0.0, traj.duration, 1000)
    lib = traj.ruckig_trajectory
    n_s = 20 if quick else 100
    t_ours = _best_per_call(lambda i: traj.sample(t), n_s, repeats)
    t_ref = _best_per_call(lambda i: [lib.at_time(x) for x in t], n_s, repeats)
    rows.append(("sample 1000 times, 5 axes (ours vectorised vs at_time loop)", t_ours, t_ref))

    width = max(len(r[0]) for r in rows)
    print(f"{'case':<{width}}  {'ours [us]':>10}  {'Ruckig [us]':>11}  {'ours/Ruckig':>11}")
    for name, ours, ref in rows:
        print(f"{name:<{width}}  {ours * 1e6:10.2f}  {ref * 1e6:11.2f}  {ours / ref:10.1f}x")
    ratio = rows[0][1] / rows[0][2]
    verdict = "meets" if ratio <= 10 else "MISSES"
    print(
        f"\nprofile computation: {ratio:.1f}x Ruckig's calculate ({verdict} the aim of <= 10x); inputs: "
        f"256 distances 1e-3..5 rad (all four cases), limits v={V}, a={A}, j={J}; {n_calls} calls x {repeats} repeats"
    )


if __name__ == "__main__":
    import sys

    main(quick="--quick" in sys.argv)
