"""Joint friction fitted to a torque residual by linear least squares (exercise 09, notebook 09).

``τ_f = F_v q̇ + F_c tanh(q̇ / ε)``: the regressor has the columns ``[q̇, tanh(q̇/ε)]``; the fit is
the least-squares solution with the parameters' standard deviations from ``s² (YᵀY)⁻¹``.

Examples
--------
>>> import numpy as np
>>> v = np.linspace(-2, 2, 401)
>>> tau = 3.0 * v + 1.5 * np.tanh(v / 0.01)
>>> fit = fit_joint_friction(v, tau)
>>> round(fit["F_v"], 9), round(fit["F_c"], 9)
(3.0, 1.5)
"""

from __future__ import annotations

import numpy as np

from scara.discrepancy.effects.coulomb_friction import EPSILON


def friction_regressor(v, epsilon: float = EPSILON) -> np.ndarray:
    """Return the friction regressor ``[q̇, tanh(q̇/ε)]``, shape (n, 2), for velocities ``v`` of shape (n,)."""
    v = np.asarray(v, dtype=float)
    if v.ndim != 1 or not np.all(np.isfinite(v)):
        raise ValueError(f"v must be a finite 1-D array of velocities, got shape {v.shape}")
    if not (np.isfinite(epsilon) and epsilon > 0):
        raise ValueError(f"epsilon must be finite and > 0, got {epsilon!r}")
    return np.column_stack([v, np.tanh(v / epsilon)])


def fit_joint_friction(v, residual, epsilon: float = EPSILON) -> dict:
    """Fit ``residual ≈ F_v v + F_c tanh(v/ε)`` by least squares; return values and standard deviations.

    Parameters
    ----------
    v : ndarray, shape (n,), joint velocity [rad/s or m/s]
    residual : ndarray, shape (n,), torque residual τ_meas − τ_model [N·m or N]
    epsilon : float, velocity scale of the smooth sign [rad/s or m/s]

    Returns
    -------
    dict with ``F_v``, ``F_c``, ``sd_F_v``, ``sd_F_c``, ``rms_before``, ``rms_after``
    """
    Y = friction_regressor(v, epsilon)
    r = np.asarray(residual, dtype=float)
    if r.shape != (len(Y),) or not np.all(np.isfinite(r)):
        raise ValueError(f"residual must be finite with shape ({len(Y)},), got {r.shape}")
    theta, *_ = np.linalg.lstsq(Y, r, rcond=None)
    e = r - Y @ theta
    dof = max(len(r) - 2, 1)
    cov = (e @ e) / dof * np.linalg.pinv(Y.T @ Y)
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    return {
        "F_v": float(theta[0]),
        "F_c": float(theta[1]),
        "sd_F_v": float(sd[0]),
        "sd_F_c": float(sd[1]),
        "rms_before": float(np.sqrt(np.mean(r**2))),
        "rms_after": float(np.sqrt(np.mean(e**2))),
    }
