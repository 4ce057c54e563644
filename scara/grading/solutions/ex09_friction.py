"""Reference solution of exercise 09 (friction fit): thin wrappers over the library."""

import numpy as np

from scara.discrepancy.friction import fit_joint_friction
from scara.discrepancy.friction import friction_regressor as _friction_regressor


def friction_regressor(v: np.ndarray, epsilon: float = 0.01) -> np.ndarray:
    return _friction_regressor(v, epsilon)


def fit_friction(v: np.ndarray, residual: np.ndarray, epsilon: float = 0.01) -> tuple[float, float]:
    fit = fit_joint_friction(v, residual, epsilon)
    return fit["F_v"], fit["F_c"]
