"""Reference solution of exercise 05 (Lagrange dynamics): thin wrappers over ``scara.lagrange``."""

import functools

import numpy as np

from scara.lagrange import LagrangeModel


@functools.cache
def _model() -> LagrangeModel:
    return LagrangeModel.from_params()


def elbow_arm_com_jacobian(q: np.ndarray) -> np.ndarray:
    return _model().com_jacobian(q, "elbow_arm")


def shoulder_kinetic_energy(q: np.ndarray, v: np.ndarray) -> float:
    return _model().body_kinetic_energy(q, v, "shoulder")


def gravity_vector(q: np.ndarray) -> np.ndarray:
    return _model().gravity_torques(q)
