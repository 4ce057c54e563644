"""Reference solution of exercise 01 (DH transforms): thin wrappers over the library."""

import numpy as np

from scara.dh import dh_fk
from scara.dh import dh_transform as _dh_transform


def dh_transform(alpha: float, L: float, D: float, phi: float) -> np.ndarray:
    return _dh_transform(alpha, L, D, phi)


def total_transform(q: np.ndarray) -> np.ndarray:
    return dh_fk(q)
