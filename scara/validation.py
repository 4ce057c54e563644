"""Input checks shared by every stage: clear ``ValueError`` messages instead of silent NaN."""

from __future__ import annotations

import math

import numpy as np

from scara.description import JOINT_NAMES, N_JOINTS


def _numeric_array(x, name: str) -> np.ndarray:
    """Return ``x`` as a float array, or raise ``ValueError`` saying it is not numeric."""
    if x is None or isinstance(x, (str, bytes)):
        raise ValueError(f"{name} must be numeric, got {x!r}")
    try:
        return np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {x!r}") from exc


def as_joint_vector(q, name: str = "q", n: int = N_JOINTS) -> np.ndarray:
    """Return ``q`` as a float array of shape ``(n,)`` or raise ``ValueError`` naming the problem.

    Examples
    --------
    >>> as_joint_vector([0, 0, 0, 0, 0.7])
    array([0. , 0. , 0. , 0. , 0.7])
    >>> as_joint_vector([0, 0, 0])
    Traceback (most recent call last):
    ...
    ValueError: q must have 5 entries [phi0, phi1, phi2, phi4, h3], got shape (3,)
    """
    arr = _numeric_array(q, name)
    if arr.shape != (n,):
        order = f" [{', '.join(JOINT_NAMES)}]" if n == N_JOINTS else ""
        raise ValueError(f"{name} must have {n} entries{order}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = [JOINT_NAMES[i] if n == N_JOINTS else str(i) for i in np.flatnonzero(~np.isfinite(arr))]
        raise ValueError(f"{name} contains NaN or inf at {', '.join(bad)}")
    return arr


def as_joint_batch(q, name: str = "q", n: int = N_JOINTS) -> tuple[np.ndarray, bool]:
    """Return ``(array of shape (m, n), was_single)`` for one sample ``(n,)`` or a batch ``(m, n)``."""
    arr = _numeric_array(q, name)
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != n:
        raise ValueError(f"{name} must have shape ({n},) or (m, {n}), got {np.shape(q)}")
    if not np.all(np.isfinite(arr)):
        rows = np.flatnonzero(~np.all(np.isfinite(arr), axis=1))
        raise ValueError(f"{name} contains NaN or inf (first bad sample: row {rows[0]})")
    return arr, single


def as_transform(T, name: str = "T", tol: float = 1e-6) -> np.ndarray:
    """Return ``T`` as a proper homogeneous transform, shape (4, 4), or raise ``ValueError``.

    The rotation block must be orthonormal with determinant +1 (to ``tol``), the last row
    ``[0, 0, 0, 1]`` and every entry finite.
    """
    try:
        arr = np.asarray(T, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric 4x4 matrix, got {T!r}") from exc
    if arr.shape != (4, 4):
        raise ValueError(f"{name} must have shape (4, 4), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    if not np.allclose(arr[3], [0, 0, 0, 1], atol=tol):
        raise ValueError(f"{name} last row must be [0, 0, 0, 1], got {arr[3].tolist()}")
    R = arr[:3, :3]
    err = np.abs(R.T @ R - np.eye(3)).max()
    if err > tol or np.linalg.det(R) < 0:
        raise ValueError(
            f"{name} rotation block is not a rotation matrix (orthonormality error {err:.2e}, "
            f"det {np.linalg.det(R):+.3f}; allowed error {tol:g})"
        )
    return arr


def require_positive(value, name: str, allow_zero: bool = False) -> float:
    """Return ``value`` as float if finite and > 0 (or >= 0), else raise ``ValueError``."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {bound}, got {value!r}")
    return v
