"""Graded tests of exercise 04. Columns vs Pinocchio's Jacobian; torques vs virtual work on the FK."""

import numpy as np

from scara.grading import assert_close, points

HINTS = {
    0: "(phi0 acts about z of DH frame 1)",
    1: "(phi1 acts about z of DH frame 2, through its origin)",
    2: "(phi2 acts about z of DH frame 4)",
    3: "(phi4 turns the tool about its own axis)",
    4: "(h3 enters row 7 with a minus sign: D = -(h3 - L3))",
}


def _robot():
    from scara import load_robot

    return load_robot()


@points(1)
def test_jacobian_column_home(exercise):
    ex = exercise("ex04_jacobian_statics")
    q = np.array([0.0, 0.0, 0.0, 0.0, 1.1])
    J = _robot().jacobian(q)
    for j in range(5):
        assert_close(
            np.asarray(ex.jacobian_column(q, j), dtype=float), J[:, j], 1e-9, f"Jacobian column {j}", "", HINTS[j]
        )


@points(3)
def test_jacobian_column_random(exercise):
    ex = exercise("ex04_jacobian_statics")
    robot = _robot()
    rng = np.random.default_rng(4)
    for _ in range(10):
        q = rng.uniform(robot.lower, robot.upper)
        J = robot.jacobian(q)
        for j in range(5):
            assert_close(
                np.asarray(ex.jacobian_column(q, j), dtype=float),
                J[:, j],
                1e-9,
                f"Jacobian column {j}",
                "",
                f"at q={np.round(q, 3).tolist()} {HINTS[j]}",
            )


@points(3)
def test_static_torques_press_fit(exercise):
    from scara.description import PRESS_FIT_WRENCH_TCP, task3_pose
    from scara.jacobian import joint_torques_by_virtual_work

    ex = exercise("ex04_jacobian_statics")
    robot = _robot()
    for q in robot.ik(task3_pose()):
        expected = joint_torques_by_virtual_work(robot, q, PRESS_FIT_WRENCH_TCP)
        assert_close(
            np.asarray(ex.static_torques(q, np.array(PRESS_FIT_WRENCH_TCP)), dtype=float),
            expected,
            1e-5,
            "static joint torques (press fit, task 6)",
            "N·m or N",
            f"at q={np.round(q, 4).tolist()} (rotate the wrench into frame 0 first, then τ = Jᵀ w_0)",
        )
