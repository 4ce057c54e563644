"""Jacobian (task 5) three ways and statics (task 6) checked by virtual work."""

from __future__ import annotations

import numpy as np
import pytest

from scara import load_robot
from scara.description import PRESS_FIT_WRENCH_TCP, task3_pose
from scara.dh import dh_fk
from scara.jacobian import (
    jacobian_by_finite_differences,
    jacobian_from_dh_frames,
    joint_torques_by_virtual_work,
    wrench_in_base_frame,
)

ROBOT = load_robot()


def _random_configurations(n, seed):
    return np.random.default_rng(seed).uniform(ROBOT.lower, ROBOT.upper, (n, 5))


@pytest.mark.parametrize("column", range(5), ids=list(ROBOT.joint_names))
def test_jacobian_from_dh_frames_equals_pinocchio_and_finite_differences(column):
    for q in _random_configurations(40, seed=11 + column):
        J_dh = jacobian_from_dh_frames(q)
        J_pin = ROBOT.jacobian(q)
        J_fd = jacobian_by_finite_differences(dh_fk, q)
        np.testing.assert_allclose(J_dh[:, column], J_pin[:, column], atol=1e-12)
        np.testing.assert_allclose(J_dh[:, column], J_fd[:, column], atol=1e-8)


def test_jacobian_stroke_column_is_minus_tool_axis():
    for q in _random_configurations(20, seed=2):
        a = ROBOT.fk(q)[:3, 2]
        np.testing.assert_allclose(ROBOT.jacobian(q)[:, 4], np.concatenate([-a, np.zeros(3)]), atol=1e-12)


def test_jacobian_finite_differences_of_pinocchio_fk():
    q = np.array([0.4, 0.7, -1.2, 2.0, 0.95])
    np.testing.assert_allclose(jacobian_by_finite_differences(ROBOT.fk, q), ROBOT.jacobian(q), atol=1e-8)


def test_joint_torques_from_wrench_press_fit_matches_virtual_work():
    for q in ROBOT.ik(task3_pose()):
        tau = ROBOT.joint_torques_from_wrench(q, PRESS_FIT_WRENCH_TCP)
        tau_vw = joint_torques_by_virtual_work(ROBOT, q, PRESS_FIT_WRENCH_TCP)
        np.testing.assert_allclose(tau, tau_vw, atol=1e-6)
        # vertical quill at task 3: the stroke carries the axial force, phi4 the torque about the axis
        w0 = wrench_in_base_frame(ROBOT.fk(q)[:3, :3], PRESS_FIT_WRENCH_TCP)
        np.testing.assert_allclose([tau[4], tau[3]], [-w0[2], w0[5]], atol=1e-12)
        np.testing.assert_allclose([tau[4], tau[3]], [75.0, -100.0], atol=1e-12)


def test_joint_torques_from_wrench_random_matches_virtual_work():
    rng = np.random.default_rng(5)
    for q in _random_configurations(15, seed=6):
        w = rng.normal(0, 50, 6)
        np.testing.assert_allclose(
            ROBOT.joint_torques_from_wrench(q, w), joint_torques_by_virtual_work(ROBOT, q, w), atol=1e-6
        )


def test_joint_torques_from_wrench_rejects_bad_wrench():
    with pytest.raises(ValueError, match="wrench_tcp"):
        ROBOT.joint_torques_from_wrench(np.zeros(5) + [0, 0, 0, 0, 0.8], [1, 2, 3])
    with pytest.raises(ValueError, match="wrench_tcp"):
        joint_torques_by_virtual_work(ROBOT, [0, 0, 0, 0, 0.8], [np.nan] * 6)
