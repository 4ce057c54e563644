"""Reference solution of exercise 04 (Jacobian column, static torques): thin wrappers over the library."""

import numpy as np

from scara import load_robot
from scara.jacobian import jacobian_from_dh_frames


def jacobian_column(q: np.ndarray, joint: int) -> np.ndarray:
    return jacobian_from_dh_frames(q)[:, joint]


def static_torques(q: np.ndarray, wrench_tcp: np.ndarray) -> np.ndarray:
    return load_robot().joint_torques_from_wrench(q, wrench_tcp)
