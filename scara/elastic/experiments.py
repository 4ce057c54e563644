"""Simulated lab experiments on the elastic models: the measurements the procedures work on.

Each function runs a :class:`scara.elastic.OneLinkArm` (hub driven by a joint torque) through
one experiment of the identification campaign and returns what the lab would record, sampled at
``T = 0.01 s`` with seeded Gaussian noise. The *truth* the procedures should recover comes from
the linearised model (:func:`closed_loop_modes`), independently of the simulation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scara.elastic.models import OneLinkArm
from scara.elastic.procedures import LAB_SAMPLE_TIME, DCMotor, chebyshev_lowpass

FAST_TOLERANCES = {"rtol": 1e-7, "atol": 1e-10}  # integration tolerances of the experiments


def root_curvature(arm: OneLinkArm, q) -> np.ndarray:
    """Return the bending curvature at the hub ``w''(0) = sum_j phi_j''(0) delta_j`` [1/m] (strain ~ curvature)."""
    q = np.atleast_2d(q)
    return q[:, 1:] @ arm.shapes.derivative(0.0, 2)[0]


def structural_damping(arm: OneLinkArm, damping_ratio: float) -> np.ndarray:
    """Return ``D = diag(0, 2 zeta omega_j m_j)`` [N s/m] with ``m_j`` the diagonal of ``M(0)``, elastic block."""
    M = arm.mass_matrix(np.zeros(arm.n))
    d = np.zeros(arm.n)
    d[1:] = 2 * damping_ratio * arm.shapes.omega * np.diag(M)[1:]
    return np.diag(d)


@dataclass(frozen=True)
class ClosedLoopModes:
    """Linearised hub-under-PD model: ``frequencies`` [rad/s] and ``damping_ratios`` of its modes,
    ``mode_vectors`` (n, k) the generalized coordinates of each mode (real parts, tip-normalised)."""

    frequencies: np.ndarray
    damping_ratios: np.ndarray
    mode_vectors: np.ndarray


def closed_loop_modes(arm: OneLinkArm, kp: float, kd: float, damping=None) -> ClosedLoopModes:
    """Eigen-analysis of ``M ddq + (D + kd e0 e0^T) dq + (K + kp e0 e0^T) q = 0`` at ``q = 0``."""
    n = arm.n
    M = arm.mass_matrix(np.zeros(n))
    K = arm.stiffness_matrix().copy()
    D = np.zeros((n, n)) if damping is None else np.array(damping, dtype=float)
    K[0, 0] += kp
    D[0, 0] += kd
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, D)]])
    lam, vec = np.linalg.eig(A)
    upper = lam.imag > 0
    lam, vec = lam[upper], vec[:n, upper]
    order = np.argsort(np.abs(lam))
    lam, vec = lam[order], vec[:, order]
    vec = vec / vec[np.argmax(np.abs(vec), axis=0), np.arange(vec.shape[1])]
    return ClosedLoopModes(np.abs(lam), -lam.real / np.abs(lam), vec.real)


def _sample(sim_t, values, noise_std, rng):
    return values + noise_std * rng.standard_normal(values.shape)


def sine_excitation(
    arm: OneLinkArm,
    frequency: float,
    amplitude: float = 0.01,
    kp: float = 50.0,
    kd: float = 2.0,
    damping=None,
    duration: float = 6.0,
    noise_std: float = 0.002,
    gauge_gain: float = 1.0,
    rng=None,
) -> tuple[np.ndarray, np.ndarray]:
    """The joint follows ``amplitude sin(frequency t)`` [rad] under PD control; return ``(t, strain)``.

    The strain-gauge signal is ``gauge_gain * w''(0)`` plus noise, passed through the lab's
    2nd-order Chebyshev low-pass (cutoff 20 Hz).
    """
    rng = np.random.default_rng(0) if rng is None else rng
    t = np.arange(0.0, duration, LAB_SAMPLE_TIME)

    def torque(time, q, v):
        return [
            kp * (amplitude * np.sin(frequency * time) - q[0])
            + kd * (amplitude * frequency * np.cos(frequency * time) - v[0])
        ]

    sim = arm.simulate(t, torque=torque, damping=damping, **FAST_TOLERANCES)
    strain = _sample(t, gauge_gain * root_curvature(arm, sim.q), noise_std, rng)
    return t, chebyshev_lowpass(strain, LAB_SAMPLE_TIME, 20.0)


def free_decay(
    arm: OneLinkArm,
    kp: float,
    kd: float,
    damping,
    deflection: float = 0.01,
    duration: float = 3.0,
    noise_std=5e-4,
    rng=None,
) -> tuple[np.ndarray, np.ndarray]:
    """Release the link from a deflection in its first closed-loop mode (hub held by PD); return ``(t, strain)``."""
    rng = np.random.default_rng(1) if rng is None else rng
    mode = closed_loop_modes(arm, kp, kd, damping).mode_vectors[:, 0]
    tip = arm.shapes.tip @ mode[1:]
    q0 = mode * deflection / tip
    t = np.arange(0.0, duration, LAB_SAMPLE_TIME)
    sim = arm.simulate(t, q0=q0, torque=lambda _, q, v: [-kp * q[0] - kd * v[0]], damping=damping, **FAST_TOLERANCES)
    return t, _sample(t, root_curvature(arm, sim.q), noise_std, rng)


def limit_cycle_run(
    arm: OneLinkArm,
    motor: DCMotor,
    kd: float,
    kp: float = 20.0,
    viscous_friction: float = 0.1,
    coulomb_friction: float = 0.002,
    voltage_limit: float = 10.0,
    initial_angle: float = 0.05,
    duration: float = 6.0,
    noise_std: float = 1e-4,
    rng=None,
) -> tuple[np.ndarray, np.ndarray]:
    """One record of the limit-cycle experiment: voltage ``U = sat(-kp theta - kd thetadot)``; return ``(t, theta)``.

    The joint torque is the motor's (:class:`DCMotor`, reflected inertia counted in the arm's hub
    inertia) minus viscous and Coulomb (smoothed) friction.
    """
    rng = np.random.default_rng(2) if rng is None else rng

    def torque(_, q, v):
        U = np.clip(-kp * q[0] - kd * v[0], -voltage_limit, voltage_limit)
        friction = viscous_friction * v[0] + coulomb_friction * np.tanh(v[0] / 1e-3)
        return [motor.joint_torque(U, v[0]) - friction]

    t = np.arange(0.0, duration, LAB_SAMPLE_TIME)
    q0 = np.zeros(arm.n)
    q0[0] = initial_angle
    sim = arm.simulate(t, q0=q0, torque=torque, **FAST_TOLERANCES)
    return t, _sample(t, sim.q[:, 0], noise_std, rng)


def marker_recording(
    arm: OneLinkArm,
    marker_x,
    kp: float = 50.0,
    kd: float = 2.0,
    deflection: float = 0.01,
    duration: float = 1.5,
    noise_std: float = 2e-5,
    rng=None,
):
    """Free oscillation in the first closed-loop mode filmed by markers at ``marker_x`` [m].

    Returns ``(t, theta, marker_positions (N, K, 2), q)``: world positions with noise, and the simulated
    generalized coordinates (for the strain-gauge reference).
    """
    rng = np.random.default_rng(3) if rng is None else rng
    mode = closed_loop_modes(arm, kp, kd).mode_vectors[:, 0]
    q0 = mode * deflection / (arm.shapes.tip @ mode[1:])
    t = np.arange(0.0, duration, LAB_SAMPLE_TIME)
    sim = arm.simulate(t, q0=q0, torque=lambda _, q, v: [-kp * q[0] - kd * v[0]], **FAST_TOLERANCES)
    marker_x = np.asarray(marker_x, dtype=float)
    w = sim.q[:, 1:] @ arm.shapes.phi(marker_x).T  # (N, K) deflection in the link frame
    th = sim.q[:, 0][:, None]
    P = np.stack([np.cos(th) * marker_x - np.sin(th) * w, np.sin(th) * marker_x + np.cos(th) * w], axis=-1)
    P = P + noise_std * rng.standard_normal(P.shape)
    return t, sim.q[:, 0] + 1e-5 * rng.standard_normal(len(t)), P, sim.q


def motor_step(
    arm: OneLinkArm,
    motor: DCMotor,
    voltage: float = 2.0,
    viscous_friction: float = 0.1,
    duration: float = 3.0,
    noise_std: float = 1e-5,
    rng=None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Voltage step on the motor driving the arm; return ``(t, U, theta)`` (theta with noise)."""
    rng = np.random.default_rng(4) if rng is None else rng
    t = np.arange(0.0, duration, LAB_SAMPLE_TIME)
    U = np.full_like(t, voltage)
    sim = arm.simulate(
        t, torque=lambda _, q, v: [motor.joint_torque(voltage, v[0]) - viscous_friction * v[0]], **FAST_TOLERANCES
    )
    return t, U, _sample(t, sim.q[:, 0], noise_std, rng)
