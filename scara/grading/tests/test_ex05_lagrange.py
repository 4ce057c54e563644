"""Graded tests of exercise 05 (Lagrange dynamics). Expected values come from Pinocchio, not scara.lagrange."""

import numpy as np

from scara.grading import assert_close, points

ROTATE_HINT = "(is the COM offset rotated with its body, r = p_b + R_b c_b?)"


def _robot():
    from scara import load_robot

    return load_robot()


def _samples(n: int, seed: int):
    robot = _robot()
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.lower, robot.upper, size=(n, 5))
    v = rng.uniform(-2.0, 2.0, size=(n, 5)) * np.array([1, 1, 1, 1, 0.25])
    return q, v


def _body_reference(robot, q, v, body: str):
    """Return (COM Jacobian (3, 5), kinetic energy [J]) of one body from Pinocchio."""
    import pinocchio as pin

    model, data = robot.model, robot.data
    joint = model.frames[model.getFrameId(body)].parentJoint
    pin.forwardKinematics(model, data, q, v)
    pin.computeJointJacobians(model, data, q)
    J = pin.getJointJacobian(model, data, joint, pin.LOCAL_WORLD_ALIGNED)
    r = data.oMi[joint].rotation @ model.inertias[joint].lever
    J_T = J[:3] - np.cross(r, J[3:].T).T
    energy = 0.5 * model.inertias[joint].vtiv(data.v[joint])
    return J_T, float(energy)


@points(1)
def test_com_jacobian_shape_and_stroke_column(exercise):
    ex = exercise("ex05_lagrange")
    J = np.asarray(ex.elbow_arm_com_jacobian(np.array([0.3, 0.4, 0.5, 0.6, 0.9])))
    assert_close(
        J[:, 3:],
        np.zeros((3, 2)),
        1e-12,
        "columns phi4 and h3 of the elbow arm's COM Jacobian",
        "m",
        "(the quill's joints do not move the elbow arm)",
    )


@points(3)
def test_com_jacobian_matches_pinocchio(exercise):
    ex = exercise("ex05_lagrange")
    robot = _robot()
    q, v = _samples(20, 5)
    for qi, vi in zip(q, v):
        J_ref, _ = _body_reference(robot, qi, vi, "elbow_arm")
        ctx = f"at q={np.round(qi, 3).tolist()} {ROTATE_HINT}"
        assert_close(np.asarray(ex.elbow_arm_com_jacobian(qi)), J_ref, 1e-9, "elbow arm COM Jacobian", "m/rad", ctx)


@points(3)
def test_shoulder_kinetic_energy_matches_pinocchio(exercise):
    ex = exercise("ex05_lagrange")
    robot = _robot()
    q, v = _samples(20, 6)
    for qi, vi in zip(q, v):
        _, T_ref = _body_reference(robot, qi, vi, "shoulder")
        ctx = f"at q={np.round(qi, 3).tolist()}, v={np.round(vi, 3).tolist()} {ROTATE_HINT}"
        assert_close(
            float(ex.shoulder_kinetic_energy(qi, vi)), T_ref, 1e-9 * (1 + T_ref), "shoulder kinetic energy", "J", ctx
        )


@points(1)
def test_gravity_vector_stroke_entry(exercise):
    ex = exercise("ex05_lagrange")
    q = np.array([0.0, 0.0, 0.0, 0.0, 0.9])  # quill vertical: the stroke carries the quill's weight
    expected = -_robot().params.quill_mass * 9.81
    assert_close(
        np.asarray(ex.gravity_vector(q))[4],
        expected,
        1e-9,
        "gravity force on the stroke h3 at home",
        "N",
        "(h3 enters DH row 7 with a minus sign: a longer stroke lowers the quill)",
    )


@points(3)
def test_gravity_vector_matches_pinocchio(exercise):
    ex = exercise("ex05_lagrange")
    robot = _robot()
    q, _ = _samples(30, 7)
    for qi in q:
        assert_close(
            np.asarray(ex.gravity_vector(qi)),
            robot.gravity_torques(qi),
            1e-8,
            "gravity torques",
            "N·m",
            f"at q={np.round(qi, 3).tolist()} {ROTATE_HINT}",
        )
