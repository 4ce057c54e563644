"""Reference solution of exercise 03 (thermal drift): a thin wrapper over the library."""

import numpy as np

from scara import load_robot
from scara.thermal import tcp_drift as _tcp_drift


def tcp_drift(q: np.ndarray, delta_T: float, alpha: float = 12.5e-6) -> np.ndarray:
    return _tcp_drift(load_robot(), q, delta_T, alpha)
