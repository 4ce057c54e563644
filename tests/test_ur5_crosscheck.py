"""Independent check of the DH -> URDF machinery on a robot we did not write: the UR5.

We generate a URDF from the UR5's published standard DH parameters with the same generator that
writes the course robot (``scara.urdf.urdf_from_dh_chain``) and compare its forward kinematics
with the UR5 URDF shipped by ``example-robot-data`` (written by Universal Robots / ROS-Industrial,
with its own link frames). The two agree up to constant transforms ``B`` (base) and ``E`` (tool):
``T_urdf(q) = B · T_dh(q) · E``. The test determines ``B`` and ``E`` by hand-eye calibration
(AX = XB with Procrustes), then checks the relation on thousands of random configurations and
states what ``B`` and ``E`` are (see ``test_ur5_constant_transforms_are_the_documented_frames``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from scara.description import DHRow
from scara.urdf import DHChainSpec, JointLimits, urdf_from_dh_chain

# Universal Robots' published standard DH parameters of the UR5 [m, rad].
UR5_D = (0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823)
UR5_A = (0.0, -0.425, -0.39225, 0.0, 0.0, 0.0)
UR5_ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)


def ur5_urdf_path() -> Path:
    """Locate ur5_robot.urdf inside the example-robot-data wheel (files only, no Python module)."""
    import site
    import sys

    roots = [Path(p) for p in site.getsitepackages()] + [Path(sys.prefix) / "lib"]
    for root in roots:
        hits = list(root.glob("**/cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"))
        if hits:
            return hits[0]
    pytest.fail("example-robot-data is not installed: ur5_robot.urdf not found (make test installs it)")


def ur5_dh_urdf() -> str:
    rows = tuple(
        DHRow(alpha=UR5_ALPHA[i], L=UR5_A[i], D_offset=UR5_D[i], phi_offset=0.0, joint=i, kind="revolute")
        for i in range(6)
    )
    return urdf_from_dh_chain(
        DHChainSpec(
            robot_name="ur5_dh",
            rows=rows,
            joint_names={i: f"q{i + 1}" for i in range(6)},
            limits={i: JointLimits(-2 * math.pi, 2 * math.pi, 3.0, 150.0) for i in range(6)},
            body_names={i: f"link{i + 1}" for i in range(6)},
            tcp_name="tool",
        )
    )


def _placements(model, data, frame, qs):
    fid = model.getFrameId(frame)
    out = []
    for q in qs:
        pin.framesForwardKinematics(model, data, q)
        out.append(data.oMf[fid].homogeneous.copy())
    return np.array(out)


def hand_eye(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Solve ``A_i Z = Z B_i`` for the rigid transform Z (Park & Martin, Procrustes + least squares)."""
    alpha = np.array([pin.log3(a[:3, :3]) for a in A])
    beta = np.array([pin.log3(b[:3, :3]) for b in B])
    U, _, Vt = np.linalg.svd(alpha.T @ beta)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    R = U @ D @ Vt
    lhs = np.concatenate([a[:3, :3] - np.eye(3) for a in A])
    rhs = np.concatenate([R @ b[:3, 3] - a[:3, 3] for a, b in zip(A, B)])
    t = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
    Z = np.eye(4)
    Z[:3, :3], Z[:3, 3] = R, t
    return Z


@pytest.fixture(scope="module")
def ur5_pair():
    ref = pin.buildModelFromUrdf(str(ur5_urdf_path()))
    ours = pin.buildModelFromXML(ur5_dh_urdf())
    assert ref.nq == ours.nq == 6
    rng = np.random.default_rng(5)
    qs = rng.uniform(-math.pi, math.pi, size=(2000, 6))
    Y = _placements(ref, ref.createData(), "tool0", qs)
    X = _placements(ours, ours.createData(), "tool", qs)
    # relative motions between pairs of configurations: Y_i^-1 Y_j = E^-1 (X_i^-1 X_j) E
    A = np.array([np.linalg.inv(Y[i]) @ Y[i + 1] for i in range(20)])
    Bm = np.array([np.linalg.inv(X[i]) @ X[i + 1] for i in range(20)])
    E_inv = hand_eye(A, Bm)
    E = np.linalg.inv(E_inv)
    base = Y[0] @ E_inv @ np.linalg.inv(X[0])
    return X, Y, base, E


def test_ur5_fk_equals_example_robot_data_up_to_constant_transforms(ur5_pair):
    X, Y, B, E = ur5_pair
    predicted = B @ X @ E
    pos_err = np.abs(predicted[:, :3, 3] - Y[:, :3, 3]).max()
    rot_err = np.abs(predicted[:, :3, :3] - Y[:, :3, :3]).max()
    assert pos_err < 1e-9, f"UR5 TCP position differs by {pos_err:.3e} m"
    assert rot_err < 1e-9, f"UR5 TCP orientation differs by {rot_err:.3e}"


def test_ur5_constant_transforms_are_the_documented_frames(ur5_pair):
    """B is a rotation by π about z (the URDF's ``base`` frame is the DH base); E is the identity:
    the URDF's ``tool0`` frame is the DH frame 6 of the published table."""
    _, _, B, E = ur5_pair
    Rz_pi = np.diag([-1.0, -1.0, 1.0, 1.0])
    np.testing.assert_allclose(B, Rz_pi, atol=1e-9)
    np.testing.assert_allclose(E, np.eye(4), atol=1e-9)


def test_ur5_crosscheck_detects_a_wrong_dh_parameter(ur5_pair):
    """The comparison can fail: a 1 mm error in d4 shows up far above the tolerance."""
    X, Y, B, E = ur5_pair
    global UR5_D
    saved = UR5_D
    try:
        UR5_D = (saved[0], 0.0, 0.0, saved[3] + 0.001, saved[4], saved[5])
        model = pin.buildModelFromXML(ur5_dh_urdf())
    finally:
        UR5_D = saved
    rng = np.random.default_rng(5)
    qs = rng.uniform(-math.pi, math.pi, size=(50, 6))
    X_bad = _placements(model, model.createData(), "tool", qs)
    err = np.abs((B @ X_bad @ E)[:, :3, 3] - Y[:50, :3, 3]).max()
    assert err > 5e-4
