"""Reference solution of exercise 06 (jerk-limited motion): thin wrappers over the library."""

import numpy as np

from scara.trajectory import profile_from_phases, seven_phase_profile


def phase_durations(distance: float, v_max: float, a_max: float, j_max: float) -> np.ndarray:
    return seven_phase_profile(distance, v_max, a_max, j_max).durations


def sample_profile(durations: np.ndarray, jerks: np.ndarray, t: np.ndarray):
    s, v, a, _ = profile_from_phases(durations, jerks).sample(t)
    return s, v, a
