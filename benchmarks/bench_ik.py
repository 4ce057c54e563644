"""Benchmark: closed-form IK against an iterative Pinocchio IK on the same random reachable poses.

Poses come from the FK of random joint vectors within the limits (half with a vertical quill,
phi1 = 0, the usual SCARA case with two elbow branches; half with a tilted tool axis). Rows:

* ``closed form`` — ``scara.ik.inverse_kinematics(robot, T)`` per pose: every branch, each
  checked with Pinocchio's FK inside (and ``Robot.ik``, the same through the method);
* ``Pinocchio DLS`` — damped least squares on ``log6`` of the pose error (the Pinocchio IK
  example: LOCAL frame Jacobian, ``Jlog6``, damping 1e-12, full step), joint limits by clipping
  (phi4 wrapped into its full turn), stopping at ``‖log6‖ < 1e-10``; one branch per pose.
  Initial guess: the middle of the joint ranges; if that start does not converge within 200
  iterations (or ends outside the limits), up to 10 restarts from uniform random joint vectors
  within the limits (seeded per pose). The loop has no avoidable overhead (constants hoisted,
  one FK per iteration shared by the error and the Jacobian), so the ratio is not flattered;
* ``batch closed form`` — ``inverse_kinematics_batch`` on many poses at once.

Timing: ``repeats`` rounds (the machine may be shared); in each round every solver solves all
poses in turn; a pose's time is its fastest round, for every solver alike. Success: at least one
solution within the limits whose pose error is below 1e-9 (closed form; checked again here with
the DH product, independent of Pinocchio) or ``‖log6‖ < 1e-10`` within the limits and a DH pose
error below 1e-9 (DLS). Aim (issue 3): ≥ 20× faster per pose, 100 % success.

Run: ``python benchmarks/run_all.py --quick ik``.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from scara.dh import dh_fk
from scara.ik import inverse_kinematics, inverse_kinematics_batch, pose_errors, tcp_poses_from_joints
from scara.robot import load_robot

DLS_EPS = 1e-10
DLS_IT_MAX = 200
DLS_RESTARTS = 10
DLS_DAMP = 1e-12


class DLS:
    """Damped least squares on log6 (Pinocchio's IK example) with the robot's constants hoisted."""

    def __init__(self, robot, eps: float = DLS_EPS, it_max: int = DLS_IT_MAX, damp: float = DLS_DAMP):
        self.robot, self.eps2, self.it_max = robot, eps * eps, it_max
        self.model, self.data, self.fid = robot.model, robot.data, robot.tcp_frame_id
        self.lower, self.upper = robot.lower.copy(), robot.upper.copy()
        self.wrap = np.flatnonzero((robot.upper - robot.lower) >= 2 * np.pi - 1e-9)  # phi4: full turn
        self.damp_eye = damp * np.eye(6)
        self.mid = 0.5 * (robot.lower + robot.upper)

    def solve_from(self, oMdes: pin.SE3, q0: np.ndarray):
        """Return ``(q, success, iterations)`` from one initial guess."""
        model, data, fid, lower, upper, wrap = self.model, self.data, self.fid, self.lower, self.upper, self.wrap
        q = q0.copy()
        for i in range(self.it_max):
            pin.computeJointJacobians(model, data, q)  # forward kinematics and joint Jacobians
            iMd = pin.updateFramePlacement(model, data, fid).actInv(oMdes)
            err = pin.log6(iMd).vector
            if err @ err < self.eps2:
                return q, bool(np.all(q >= lower - 1e-12) and np.all(q <= upper + 1e-12)), i
            J = -pin.Jlog6(iMd.inverse()) @ pin.getFrameJacobian(model, data, fid, pin.LOCAL)
            v = -J.T @ np.linalg.solve(J @ J.T + self.damp_eye, err)
            q = pin.integrate(model, q, v)
            q[wrap] = lower[wrap] + np.mod(q[wrap] - lower[wrap], 2 * np.pi)
            np.clip(q, lower, upper, out=q)
        return q, False, self.it_max

    def __call__(self, T: np.ndarray, seed: int, restarts: int = DLS_RESTARTS):
        """Return ``(q, success, total iterations, restarts used)`` for pose ``T`` (4, 4)."""
        oMdes = pin.SE3(T)
        rng = None
        q0, total = self.mid, 0
        for k in range(restarts + 1):
            q, ok, it = self.solve_from(oMdes, q0)
            total += it
            if ok:
                return q, True, total, k
            rng = rng or np.random.default_rng([1, seed])
            q0 = rng.uniform(self.lower, self.upper)
        return q, False, total, restarts


def main(quick: bool = False) -> None:
    robot = load_robot()
    n, repeats = (200, 3) if quick else (1000, 3)
    rng = np.random.default_rng(0)
    qs = rng.uniform(robot.lower, robot.upper, (n, 5))
    qs[: n // 2, 1] = 0.0
    Ts = tcp_poses_from_joints(qs, robot.params)
    dls = DLS(robot)
    for T in Ts[:5]:  # warm-up (per-robot caches, first calls)
        inverse_kinematics(robot, T), robot.ik(T), dls(T, 0)

    solvers = {
        "closed": lambda T, i: inverse_kinematics(robot, T),
        "method": lambda T, i: robot.ik(T),
        "dls": dls,
    }
    times = {name: np.full(n, np.inf) for name in solvers}
    results = {}
    for _ in range(repeats):  # rounds; in each round every solver solves every pose in turn
        for name, solve in solvers.items():
            out, t = [], times[name]
            for i, T in enumerate(Ts):
                t0 = time.perf_counter()
                out.append(solve(T, i))
                t[i] = min(t[i], time.perf_counter() - t0)
            results[name] = out
    closed, dls_out = results["closed"], results["dls"]
    t_closed, t_method, t_dls = times["closed"], times["method"], times["dls"]

    def good(q, T) -> bool:
        return robot.within_limits(q) and pose_errors(dh_fk(q), T) < 1e-9

    ok_closed = [bool(sols) and all(good(q, T) for q in sols) for sols, T in zip(closed, Ts)]
    ok_dls = [s and good(q, T) for (q, s, _, _), T in zip(dls_out, Ts)]
    iters = np.array([it for _, _, it, _ in dls_out])
    restarts = np.array([k for *_, k in dls_out])
    n_sols = np.array([len(s) for s in closed])

    m = 20_000 if quick else 200_000
    Tb = tcp_poses_from_joints(rng.uniform(robot.lower, robot.upper, (m, 5)), robot.params)
    t0 = time.perf_counter()
    res = inverse_kinematics_batch(robot, Tb)
    t_batch = (time.perf_counter() - t0) / m

    print(
        f"{n} random reachable poses ({n // 2} with a vertical quill), the same poses for every solver; "
        f"time per pose = fastest of {repeats} rounds (each round runs every solver on every pose)"
    )
    print(
        f"DLS: start from the middle of the joint ranges, then up to {DLS_RESTARTS} restarts from random joint "
        f"vectors; {DLS_IT_MAX} iterations per start, damping {DLS_DAMP:g}, full step, stop at ‖log6‖ < {DLS_EPS:g}"
    )
    print(f"{'solver':<28} {'mean/pose':>12} {'median':>11} {'success':>9} {'solutions':>10}  note")
    rows = [
        (
            "closed form (ik.inverse_kin.)",
            t_closed,
            ok_closed,
            int(n_sols.sum()),
            f"every branch (1-{n_sols.max()} per pose), each FK-checked by Pinocchio",
        ),
        ("closed form (Robot.ik)", t_method, ok_closed, int(n_sols.sum()), "the same through the Robot method"),
        (
            "Pinocchio DLS on log6",
            t_dls,
            ok_dls,
            int(sum(ok_dls)),
            f"one branch; iterations median {int(np.median(iters))}, max {int(iters.max())}; "
            f"{int((restarts > 0).sum())} poses needed restarts (max {int(restarts.max())})",
        ),
    ]
    for name, t, success, count, note in rows:
        print(
            f"{name:<28} {np.mean(t) * 1e6:9.2f} µs {np.median(t) * 1e6:8.2f} µs {np.mean(success) * 100:8.1f}% "
            f"{count:10d}  {note}"
        )
    print(
        f"{'batch closed form':<28} {t_batch * 1e6:9.2f} µs {'':>11} {res.reachable.mean() * 100:8.1f}% "
        f"{int(res.valid.sum()):10d}  {m:,} poses in one call, {1 / t_batch:,.0f} poses/s"
    )
    vertical, tilted = slice(0, n // 2), slice(n // 2, n)
    print(
        f"speed-up closed form vs DLS: {np.median(t_dls) / np.median(t_closed):.1f}x (median), "
        f"{np.mean(t_dls) / np.mean(t_closed):.1f}x (mean); Robot.ik: {np.median(t_dls) / np.median(t_method):.1f}x "
        f"(median); per-pose ratio median {np.median(t_dls / t_closed):.1f}x "
        f"(vertical quill {np.median(t_dls[vertical] / t_closed[vertical]):.1f}x, "
        f"tilted {np.median(t_dls[tilted] / t_closed[tilted]):.1f}x); "
        f"batch vs DLS: {np.mean(t_dls) / t_batch:.0f}x (mean)"
    )
    print(
        f"DLS without restarts (first start converged, {int((restarts == 0).sum())} poses): median "
        f"{np.median(t_dls[restarts == 0]) * 1e6:.2f} µs, "
        f"{np.median(t_dls[restarts == 0]) / np.median(t_closed[restarts == 0]):.1f}x the closed form on those poses"
    )
