"""Benchmark: closed-form IK against an iterative Pinocchio IK on the same random reachable poses.

Poses come from the FK of random joint vectors within the limits (half with a vertical quill,
phi1 = 0, the usual SCARA case with two elbow branches; half with a tilted tool axis). Rows:

* ``closed form`` — ``Robot.ik`` per pose: every branch, each checked with Pinocchio's FK inside;
* ``Pinocchio DLS`` — damped least squares on ``log6`` of the pose error (the Pinocchio IK
  example, frame Jacobian and ``Jlog6``), joint limits by clipping, from the middle of the joint
  ranges, stopping at ``‖log6‖ < 1e-10`` or after the iteration budget; one branch per pose;
* ``batch closed form`` — ``inverse_kinematics_batch`` on all poses at once.

Success: a solution within the limits whose pose error is below 1e-9 (closed form, checked again
here with the DH product) or whose ``‖log6‖ < 1e-10`` (DLS). Aim (issue 3): ≥ 20× faster, 100 %.

Run: ``python benchmarks/run_all.py --quick ik``.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from scara.dh import dh_fk
from scara.ik import inverse_kinematics_batch, pose_errors, tcp_poses_from_joints
from scara.robot import load_robot


def dls_ik(robot, oMdes: pin.SE3, q0, eps: float = 1e-10, it_max: int = 200, damp: float = 1e-12):
    """Return ``(q, success, iterations)`` of damped least squares on log6 (Pinocchio's example).

    Joints with a full-turn range (phi4) are wrapped into it, the others clipped to their limits.
    """
    model, data, fid = robot.model, robot.data, robot.tcp_frame_id
    full_turn = (robot.upper - robot.lower) >= 2 * np.pi - 1e-9
    q = q0.copy()
    for i in range(it_max):
        pin.framesForwardKinematics(model, data, q)
        iMd = data.oMf[fid].actInv(oMdes)
        err = pin.log6(iMd).vector
        if np.linalg.norm(err) < eps:
            return q, robot.within_limits(q, tol=1e-12), i
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)
        J = -pin.Jlog6(iMd.inverse()) @ J
        v = -J.T @ np.linalg.solve(J @ J.T + damp * np.eye(6), err)
        q = pin.integrate(model, q, v)
        q[full_turn] = robot.lower[full_turn] + np.mod(q[full_turn] - robot.lower[full_turn], 2 * np.pi)
        q = np.clip(q, robot.lower, robot.upper)
    return q, False, it_max


def dls_ik_with_restarts(robot, oMdes: pin.SE3, rng, restarts: int = 10):
    """DLS from the middle of the joint ranges, then from up to ``restarts`` random starts."""
    q0 = 0.5 * (robot.lower + robot.upper)
    total = 0
    for k in range(restarts + 1):
        q, ok, it = dls_ik(robot, oMdes, q0)
        total += it
        if ok:
            return q, True, total, k
        q0 = rng.uniform(robot.lower, robot.upper)
    return q, False, total, restarts


def main(quick: bool = False) -> None:
    robot = load_robot()
    n = 200 if quick else 2000
    rng = np.random.default_rng(0)
    qs = rng.uniform(robot.lower, robot.upper, (n, 5))
    qs[: n // 2, 1] = 0.0
    Ts = tcp_poses_from_joints(qs, robot.params)

    closed, times_closed = [], []
    for T in Ts:
        t0 = time.perf_counter()
        closed.append(robot.ik(T))
        times_closed.append(time.perf_counter() - t0)
    t_closed = float(np.mean(times_closed))
    ok_closed = [
        bool(sols) and all(robot.within_limits(q) and pose_errors(dh_fk(q), T) < 1e-9 for q in sols)
        for sols, T in zip(closed, Ts)
    ]
    n_branches = sum(len(s) for s in closed)

    rng_dls = np.random.default_rng(1)
    dls, times_dls = [], []
    for T in Ts:
        t0 = time.perf_counter()
        dls.append(dls_ik_with_restarts(robot, pin.SE3(T), rng_dls))
        times_dls.append(time.perf_counter() - t0)
    t_dls = float(np.mean(times_dls))
    ok_dls = [s for _, s, _, _ in dls]
    iters = np.array([i for _, _, i, _ in dls])
    restarts = np.array([k for *_, k in dls])

    m = 20_000 if quick else 200_000
    Tb = tcp_poses_from_joints(rng.uniform(robot.lower, robot.upper, (m, 5)), robot.params)
    t0 = time.perf_counter()
    res = inverse_kinematics_batch(robot, Tb)
    t_batch = (time.perf_counter() - t0) / m

    print(f"{n} random reachable poses ({n // 2} with a vertical quill), same poses for both solvers")
    print(f"{'solver':<24} {'mean/pose':>12} {'median':>11} {'success':>9} {'solutions':>10}  note")
    rows = [
        (
            "closed form (Robot.ik)",
            t_closed,
            np.median(times_closed),
            np.mean(ok_closed),
            n_branches,
            "every branch, FK-checked",
        ),
        (
            "Pinocchio DLS on log6",
            t_dls,
            np.median(times_dls),
            np.mean(ok_dls),
            sum(ok_dls),
            f"one branch; iterations median {int(np.median(iters))}, max {int(iters.max())}; "
            f"{int((restarts > 0).sum())} poses needed restarts",
        ),
        (
            "batch closed form",
            t_batch,
            t_batch,
            res.reachable.mean(),
            int(res.valid.sum()),
            f"{m:,} poses, {1 / t_batch:,.0f}/s",
        ),
    ]
    for name, t, t_med, success, count, note in rows:
        print(f"{name:<24} {t * 1e6:9.2f} µs {t_med * 1e6:8.2f} µs {success * 100:8.1f}% {count:10d}  {note}")
    print(
        f"speed-up closed form vs DLS: {t_dls / t_closed:.1f}x (mean), "
        f"{np.median(times_dls) / np.median(times_closed):.1f}x (median); batch vs DLS: {t_dls / t_batch:.0f}x"
    )
