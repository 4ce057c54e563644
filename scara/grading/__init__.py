"""Graded exercises: points per test, timeouts, messages that tell the student what is wrong.

Layout (one exercise = three files with the same stem ``exNN_topic``):

* ``notebooks/exercises/exNN_topic.py`` — the student's file: typed stubs raising
  ``NotImplementedError``;
* ``scara/grading/solutions/exNN_topic.py`` — the reference solution (thin wrappers over the
  library);
* ``scara/grading/tests/test_exNN_topic.py`` — the graded tests. Each test takes the fixture
  ``exercise`` (``exercise("exNN_topic")`` returns the module under test) and carries
  ``@points(n)`` (and optionally ``timeout=`` seconds).

``scara grade`` (:mod:`scara.grading.runner`) runs the graded tests against the student's files,
or against the reference solutions with ``--solutions``, prints a score table and writes a
Gradescope ``results.json``.
"""

from __future__ import annotations

import pytest

DEFAULT_TIMEOUT = 30.0  # [s] per graded test


def points(n: float, timeout: float = DEFAULT_TIMEOUT):
    """Decorator: the test is worth ``n`` points and fails after ``timeout`` seconds."""

    def deco(func):
        func = pytest.mark.points(n)(func)
        return pytest.mark.timeout(timeout)(func)

    return deco


def assert_close(actual, expected, atol: float, what: str, unit: str = "", context: str = "") -> None:
    """Assert two arrays agree to ``atol`` with a message a student can act on.

    Example message: ``TCP position off by 3.2 mm (allowed 0.001 mm) at q=[...]``.
    """
    import numpy as np

    a = np.asarray(actual, dtype=float)
    e = np.asarray(expected, dtype=float)
    if a.shape != e.shape:
        raise AssertionError(f"{what}: expected an array of shape {e.shape}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise AssertionError(f"{what}: your result contains NaN or inf {context}")
    err = float(np.max(np.abs(a - e))) if a.size else 0.0
    if err > atol:
        idx = np.unravel_index(int(np.argmax(np.abs(a - e))), a.shape) if a.ndim else ()
        raise AssertionError(
            f"{what} off by {err:.3g} {unit} (allowed {atol:.3g} {unit}) {context}; "
            f"largest error at index {tuple(int(i) for i in idx)}: yours {a[idx]:.6g}, expected {e[idx]:.6g}"
        )
