"""Graded tests of exercise 01 (DH transforms). Expected values come from Pinocchio, not the DH code."""

import numpy as np

from scara.grading import assert_close, points


def _pinocchio_reference(q):
    from scara import load_robot

    return load_robot().fk(q)


@points(1)
def test_dh_transform_identity(exercise):
    ex = exercise("ex01_dh")
    assert_close(ex.dh_transform(0.0, 0.0, 0.0, 0.0), np.eye(4), 1e-12, "A with all parameters zero")


@points(2)
def test_dh_transform_order_of_operations(exercise):
    ex = exercise("ex01_dh")
    alpha, L, D, phi = 0.3, 0.4, 0.5, 0.7
    c, s = np.cos, np.sin
    Rz = np.array([[c(phi), -s(phi), 0, 0], [s(phi), c(phi), 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    Tz = np.eye(4)
    Tz[2, 3] = D
    Tx = np.eye(4)
    Tx[0, 3] = L
    Rx = np.array([[1, 0, 0, 0], [0, c(alpha), -s(alpha), 0], [0, s(alpha), c(alpha), 0], [0, 0, 0, 1]])
    assert_close(
        ex.dh_transform(alpha, L, D, phi),
        Rz @ Tz @ Tx @ Rx,
        1e-12,
        "A(alpha=0.3, L=0.4, D=0.5, phi=0.7)",
        context="(A = Rz(phi)·Tz(D)·Tx(L)·Rx(alpha): check the order and the sign of alpha)",
    )


@points(1)
def test_total_transform_home_check(exercise):
    ex = exercise("ex01_dh")
    T = ex.total_transform(np.array([0, 0, 0, 0, 1.1]))
    assert_close(np.asarray(T)[:3, 3] * 1000, [900.0, 0.0, -40.0], 1e-6, "TCP position at home, h3 = 1.1 m", "mm")


@points(3)
def test_total_transform_matches_pinocchio(exercise):
    ex = exercise("ex01_dh")
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform([-2.6, 0, -2.9, -3.1, 0.7], [2.6, 1.57, 2.9, 3.1, 1.1])
        T = np.asarray(ex.total_transform(q))
        ref = _pinocchio_reference(q)
        ctx = f"at q={np.round(q, 3).tolist()}"
        assert_close(
            T[:3, 3] * 1000,
            ref[:3, 3] * 1000,
            1e-6,
            "TCP position",
            "mm",
            ctx + " (does h3 enter row 7 with a minus sign?)",
        )
        assert_close(T[:3, :3], ref[:3, :3], 1e-9, "TCP orientation", "", ctx)
