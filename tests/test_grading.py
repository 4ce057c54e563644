"""The grading round trip: reference solutions score full marks, untouched stubs score zero."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXERCISES = ROOT / "notebooks" / "exercises"
SOLUTIONS = ROOT / "scara" / "grading" / "solutions"
GRADED = ROOT / "scara" / "grading" / "tests"


def _grade(tmp_path, *args) -> dict:
    out = tmp_path / "results.json"
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.run(
        [sys.executable, "-m", "scara", "grade", "--json", str(out), *args],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=600,
    )
    assert out.exists(), f"scara grade wrote no results.json:\n{proc.stdout}\n{proc.stderr}"
    return json.loads(out.read_text()), proc


def test_every_exercise_has_stub_solution_and_graded_tests():
    stubs = {p.stem for p in EXERCISES.glob("ex[0-9]*.py")}
    solutions = {p.stem for p in SOLUTIONS.glob("ex[0-9]*.py")}
    graded = {p.stem.removeprefix("test_") for p in GRADED.glob("test_ex[0-9]*.py")}
    assert stubs, "no exercises found"
    assert stubs == solutions == graded, f"stubs {stubs}, solutions {solutions}, graded tests {graded}"


@pytest.mark.slow
def test_grade_solutions_score_full_marks(tmp_path):
    result, proc = _grade(tmp_path, "--solutions")
    failed = [t for t in result["tests"] if t["status"] != "passed"]
    assert not failed, f"reference solutions fail: {failed}"
    assert result["score"] == result["max_score"] > 0
    assert proc.returncode == 0
    assert "TOTAL" in proc.stdout


@pytest.mark.slow
def test_grade_untouched_stubs_score_zero(tmp_path):
    result, proc = _grade(tmp_path, "--exercises", str(EXERCISES))
    assert result["max_score"] > 0
    assert result["score"] == 0, [t["name"] for t in result["tests"] if t["score"] > 0]
    assert all(t["output"] for t in result["tests"]), "every failed test must tell the student why"
    assert any("not implemented yet" in t["output"] for t in result["tests"])
    assert proc.returncode == 1


def test_results_json_is_gradescope_format(tmp_path):
    result, _ = _grade(tmp_path, "--solutions", "-k", "ex01")
    assert set(result) >= {"score", "max_score", "tests"}
    for t in result["tests"]:
        assert set(t) >= {"name", "score", "max_score", "status", "output"}
        assert t["status"] in ("passed", "failed")


def test_wrong_student_answer_gets_a_helpful_message(tmp_path):
    """A student who forgets the minus sign of h3 in row 7 is told where and how much."""
    work = tmp_path / "ex"
    work.mkdir()
    for f in EXERCISES.glob("ex[0-9]*.py"):
        (work / f.name).write_text(f.read_text())
    (work / "ex01_dh.py").write_text(
        (SOLUTIONS / "ex01_dh.py").read_text()
        + "\n\ndef total_transform(q):\n    import numpy as np\n    q = np.array(q, float)\n"
        "    q[4] = 2 * 0.63 - q[4]\n    return dh_fk(q)\n"
    )
    result, _ = _grade(tmp_path, "--exercises", str(work), "-k", "ex01")
    by_name = {t["name"].split(" ")[0]: t for t in result["tests"]}
    assert by_name["test_dh_transform_identity"]["status"] == "passed"
    msg = by_name["test_total_transform_matches_pinocchio"]["output"]
    assert "TCP position off by" in msg and "mm" in msg and "q=" in msg


def test_grade_rejects_missing_exercise_folder(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "scara", "grade", "--exercises", str(tmp_path / "nope")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and "does not exist" in proc.stderr
