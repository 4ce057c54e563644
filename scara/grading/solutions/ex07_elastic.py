"""Reference solution of exercise 07 (elastic links): thin wrappers over the library."""

import numpy as np

from scara.elastic.beam import characteristic_roots
from scara.elastic.models import linearized_eigenvalues


def first_characteristic_root(length, mass_per_length, tip_mass=0.0, tip_inertia=0.0):
    return float(characteristic_roots(length, mass_per_length, tip_mass, tip_inertia, modes=1)[0])


def logarithmic_decrement(peaks):
    peaks = np.asarray(peaks, dtype=float)
    xi = float(np.log(peaks[0] / peaks[-1]) / (len(peaks) - 1))
    return xi, float(xi / np.sqrt(4 * np.pi**2 + xi**2))


def first_flexible_eigenvalue(M, K):
    ev = linearized_eigenvalues(M, K)
    return complex(ev[np.abs(ev) > 0][0])
