"""Fixtures of the graded tests: which exercise files are graded comes from the runner."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest

SOLUTIONS_DIR = Path(__file__).resolve().parent.parent / "solutions"


def _target_dir() -> Path:
    target = os.environ.get("SCARA_GRADE_TARGET", "solutions")
    return SOLUTIONS_DIR if target == "solutions" else Path(target)


@pytest.fixture
def exercise():
    """Return a loader: ``exercise("ex01_dh")`` imports that file from the graded folder."""

    def load(stem: str):
        path = _target_dir() / f"{stem}.py"
        if not path.is_file():
            pytest.fail(f"exercise file {path} is missing (copy it back from the repository)", pytrace=False)
        spec = importlib.util.spec_from_file_location(f"graded_{stem}_{abs(hash(str(path)))}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    return load
