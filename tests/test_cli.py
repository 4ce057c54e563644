"""The command line: help, `python -m scara`, the demo report and its output-folder safety."""

from __future__ import annotations

import subprocess
import sys

import pytest

from scara.output import MARKER, OutputFolderError, prepare_output_dir, safe_child


def _run(*args, **kw):
    return subprocess.run([sys.executable, "-m", "scara", *args], capture_output=True, text=True, timeout=900, **kw)


def test_help_lists_the_commands():
    proc = _run("--help")
    assert proc.returncode == 0
    for cmd in ("demo", "grade", "urdf"):
        assert cmd in proc.stdout


def test_urdf_check_reports_up_to_date():
    proc = _run("urdf", "--check")
    assert proc.returncode == 0 and "up to date" in proc.stdout


def test_prepare_output_dir_refuses_foreign_files(tmp_path):
    (tmp_path / "thesis.tex").write_text("my data")
    with pytest.raises(OutputFolderError, match="--force"):
        prepare_output_dir(tmp_path)
    assert (tmp_path / "thesis.tex").read_text() == "my data"
    prepare_output_dir(tmp_path, force=True)
    assert (tmp_path / MARKER).exists()


def test_prepare_output_dir_reuses_its_own_folder_and_refuses_forbidden(tmp_path):
    out = prepare_output_dir(tmp_path / "out")
    (out / "report.md").write_text("old")
    assert prepare_output_dir(out) == out  # made by us: may be written again
    campaign = tmp_path / "campaign"
    campaign.mkdir()
    with pytest.raises(OutputFolderError, match="inside"):
        prepare_output_dir(campaign / "out", forbidden=(campaign,))


def test_safe_child_stays_inside(tmp_path):
    with pytest.raises(OutputFolderError, match="outside"):
        safe_child(tmp_path, "../escape.png")


@pytest.mark.slow
def test_demo_writes_the_report_without_viewer(tmp_path):
    out = tmp_path / "demo"
    proc = _run("demo", "--out", str(out), "--no-viewer", "--fast", stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    report = (out / "report.md").read_text()
    assert "# SCARA workbench" in report and "FAILED" not in report
    for line in report.splitlines():
        if "](figures/" in line:
            name = line.split("](", 1)[1].split(")", 1)[0]
            assert (out / name).is_file(), f"report links a missing figure {name}"
    outside = {p.name for p in tmp_path.iterdir()}
    assert outside == {"demo"}, f"demo wrote outside its folder: {outside}"


def test_demo_refuses_a_foreign_folder(tmp_path):
    (tmp_path / "notes.txt").write_text("keep me")
    proc = _run("demo", "--out", str(tmp_path), "--no-viewer", "--only", "none")
    assert proc.returncode == 2 and "--force" in proc.stderr
    assert (tmp_path / "notes.txt").read_text() == "keep me"
