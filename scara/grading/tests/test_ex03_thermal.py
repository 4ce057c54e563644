"""Graded tests of exercise 03 (thermal drift). Expected values from the expanded Pinocchio model."""

import numpy as np

from scara.grading import assert_close, points


def _expected(q, delta_T, alpha=12.5e-6):
    from scara import load_robot

    robot = load_robot()
    return robot.thermally_expanded(delta_T, alpha).fk(q)[:3, 3] - robot.fk(q)[:3, 3]


@points(2)
def test_tcp_drift_task3_evening(exercise):
    from scara import load_robot
    from scara.description import task3_pose

    ex = exercise("ex03_thermal")
    q = load_robot().ik(task3_pose())[0]
    drift = np.asarray(ex.tcp_drift(q, 12.0), dtype=float)
    assert_close(
        drift * 1e3,
        _expected(q, 12.0) * 1e3,
        1e-6,
        "TCP drift at the task-3 pose, 18 °C -> 30 °C",
        "mm",
        "(did you scale every length, and not the stroke h3?)",
    )


@points(2)
def test_tcp_drift_random_configurations(exercise):
    ex = exercise("ex03_thermal")
    rng = np.random.default_rng(3)
    lower = np.array([-2.6, 0.0, -2.9, -3.1, 0.7])
    upper = np.array([2.6, 1.57, 2.9, 3.1, 1.1])
    for _ in range(10):
        q = rng.uniform(lower, upper)
        dT = rng.uniform(-20, 40)
        assert_close(
            np.asarray(ex.tcp_drift(q, dT), dtype=float) * 1e3,
            _expected(q, dT) * 1e3,
            1e-6,
            "TCP drift",
            "mm",
            f"at q={np.round(q, 3).tolist()}, delta_T={dT:.2f} K",
        )
