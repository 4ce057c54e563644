"""Benchmark: real-time factor of ``scara.simulate`` for the course move at 1 kHz.

Rows (best of several repeats, the whole ``simulate`` call: reference sampling, the integration
loop, saturation check and the records; the TCP path is computed lazily and not timed):

* both controllers (computed torque, PD + gravity compensation) with every integrator:
  ``rk4`` (controller evaluated at every stage: 4 controller calls + 4 ABA per step; the accurate
  default), ``rk4_zoh`` (1 kHz digital controller, torque held over the step, plant by RK4: 1 + 4)
  and ``semi_implicit_euler`` (held controller, one ABA: 1 + 1);
* the CPU-time column divides by this process's CPU time instead of the wall time (less sensitive
  to other processes on a shared machine; the wall-time column is the real-time factor);
* the floor set by Pinocchio alone: the same number of bare ``rnea`` and ``aba`` calls per step
  with no NumPy arithmetic, i.e. the best any Python loop around Pinocchio could do.

Aim (issue 5): at least 200× real time for the computed-torque course move, i.e. <= 5 µs per
1 ms step. One ``pin.rnea`` call costs ~0.9 µs and one ``pin.aba`` ~1.6 µs from Python (mostly
binding overhead for this 5-joint model), so four ABA per step alone need ~6.5 µs: a fourth-order
Runge–Kutta loop in Python cannot reach 200× (its floor is ~150× for ``rk4_zoh``, ~100× for
``rk4``); only a one-ABA-per-step scheme can. Tracking errors are printed alongside so that speed is
never read without accuracy.

Run: ``python benchmarks/run_all.py --quick simulation``.
"""

from __future__ import annotations

import os
import time

import numpy as np
import pinocchio as pin

import scara
from scara.simulation import INTEGRATORS, simulate


def _course(robot):
    from scara.trajectory import course_move, plan_ptp

    try:
        return course_move(robot=robot), "course move (home -> task-3 IK pose)"
    except ModuleNotFoundError as exc:  # scara.ik not merged yet
        goal = [0.9, 0.4, -1.2, 0.5, 0.9]
        return plan_ptp([0, 0, 0, 0, 0.7], goal), f"STAND-IN move home -> {goal} ({exc})"


def _best(func, repeats: int) -> tuple[float, float, object]:
    """Return the best wall time, the best CPU time of this process [s] and the last result."""
    best, best_cpu, out = float("inf"), float("inf"), None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = func()
        best, best_cpu = min(best, time.perf_counter() - t0), min(best_cpu, time.process_time() - c0)
    return best, best_cpu, out


def _bare_pinocchio(robot, n_steps: int, rnea_calls: int, aba_calls: int) -> float:
    """Time ``n_steps`` steps of ``rnea_calls`` bare ``pin.rnea`` and ``aba_calls`` bare ``pin.aba`` [s]."""
    model, data = robot.model, robot.data
    q, v, a = np.array([0.3, 0.5, -0.8, 0.2, 0.9]), np.full(5, 0.1), np.ones(5)
    rnea, aba = pin.rnea, pin.aba
    rneas, abas = range(rnea_calls), range(aba_calls)
    t0 = time.perf_counter()
    for _ in range(n_steps):
        for _ in rneas:
            tau = rnea(model, data, q, v, a)
        for _ in abas:
            aba(model, data, q, v, tau)
    return time.perf_counter() - t0


def main(quick: bool = False) -> None:
    repeats = 3 if quick else 7
    robot = scara.load_robot()
    trajectory, label = _course(robot)
    dt = 1e-3
    n_steps = int(np.ceil(trajectory.duration / dt))
    print(f"{label}: duration {trajectory.duration:.4f} s, dt = {dt * 1e3:g} ms ({n_steps} steps)")
    header = (
        f"{'controller':<16} {'integrator':<26} {'wall [ms]':>10} {'µs/step':>9} {'× real time':>12} "
        f"{'(CPU time)':>11} {'max |e| [rad|m]':>16}"
    )
    print(header)
    print("-" * len(header))
    for controller in ("computed_torque", "pd_gravity"):
        for integrator in INTEGRATORS:
            wall, cpu, result = _best(
                lambda c=controller, i=integrator: simulate(robot, trajectory, c, integrator=i), repeats
            )
            error = np.abs(result.tracking_error).max()
            print(
                f"{controller:<16} {integrator:<26} {wall * 1e3:>10.1f} {wall / n_steps * 1e6:>9.2f} "
                f"{trajectory.duration / wall:>12.0f} {trajectory.duration / cpu:>11.0f} {error:>16.2e}"
            )
    for integrator, calls in (("rk4", (4, 4)), ("rk4_zoh", (1, 4)), ("semi_implicit_euler", (1, 1))):
        wall, cpu, _ = _best(lambda c=calls: _bare_pinocchio(robot, n_steps, *c), repeats)
        label = f"{integrator} ({calls[0]}+{calls[1]})"
        print(
            f"{'bare pinocchio':<16} {label:<26} {wall * 1e3:>10.1f} {wall / n_steps * 1e6:>9.2f} "
            f"{trajectory.duration / wall:>12.0f} {trajectory.duration / cpu:>11.0f} {'(floor)':>16}"
        )
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"aim: >= 200x real time for computed torque at 1 kHz; machine load average {load:.2f} on {os.cpu_count()} CPUs"
    )
