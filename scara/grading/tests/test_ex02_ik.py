"""Graded tests of exercise 02 (IK of one branch). Checked with Pinocchio's FK, not with the IK code."""

import numpy as np

from scara.grading import assert_close, points


def _robot():
    from scara import load_robot

    return load_robot()


def _check(ex, q_true, elbow):
    robot = _robot()
    T = robot.fk(q_true)
    q = np.asarray(ex.ik_vertical_quill(T, elbow), dtype=float)
    ctx = f"for the pose of q={np.round(q_true, 4).tolist()}, elbow={elbow:+d}"
    assert q.shape == (5,), f"expected a joint vector of shape (5,), got {q.shape} {ctx}"
    T_yours = robot.fk(q)
    assert_close(T_yours[:3, 3] * 1e3, T[:3, 3] * 1e3, 1e-6, "TCP position", "mm", ctx)
    assert_close(T_yours[:3, :3], T[:3, :3], 1e-9, "TCP orientation", "", ctx + " (does phi0 + phi2 + phi4 fit?)")
    assert (q[2] >= 0) == (elbow > 0), f"phi2 = {np.degrees(q[2]):.3f}° is not on the elbow={elbow:+d} branch {ctx}"
    bad = robot.limit_violations(q, tol=1e-9)
    assert not bad, f"outside the joint limits: {bad} {ctx} (wrap the angles into the ranges)"


@points(2)
def test_ik_task3_pose_both_branches(exercise):
    from scara.description import task3_pose

    ex = exercise("ex02_ik")
    robot = _robot()
    for q in robot.ik(task3_pose()):
        _check(ex, q, 1 if q[2] >= 0 else -1)


@points(3)
def test_ik_random_vertical_poses(exercise):
    ex = exercise("ex02_ik")
    robot = _robot()
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = rng.uniform(robot.lower, robot.upper)
        q[1] = 0.0
        q[2] = np.sign(q[2]) * max(abs(q[2]), 0.05)
        _check(ex, q, 1 if q[2] >= 0 else -1)
