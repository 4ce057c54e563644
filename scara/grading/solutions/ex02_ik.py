"""Reference solution of exercise 02 (IK of one elbow branch): a thin wrapper over the library."""

import numpy as np

from scara import load_robot


def ik_vertical_quill(T: np.ndarray, elbow: int) -> np.ndarray:
    solutions = load_robot().ik(T)
    return next(q for q in solutions if (q[2] >= 0) == (elbow > 0))
