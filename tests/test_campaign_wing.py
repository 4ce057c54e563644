"""The discrepancy wing's seams: robot variants built through one constructor, the one campaign writer,
the one ``open_campaign``, and one-line errors naming the argument for the bad inputs of issue 20."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from scara.campaign import CampaignError, campaign_folder, load_campaign, write_run, zero_phase_lowpass
from scara.cli import main
from scara.description import JOINT_NAMES
from scara.discrepancy.generator import generate_campaign
from scara.discrepancy.steps.load import lock_unmeasured_joints, open_campaign
from scara.robot import lock_joints

TINY = {"runs": 2, "duration": 0.5, "dt": 5e-3}
ROOT = Path(__file__).resolve().parent.parent


def _masses(robot) -> dict:
    """Body masses [kg] by the name of the joint that carries the body."""
    return {robot.model.names[i]: robot.model.inertias[i].mass for i in range(1, robot.model.njoints)}


def _measured_campaign(folder: Path, runs: int = 2) -> Path:
    """A measured (not generated) campaign: runs that move, no workbench marker."""
    folder.mkdir(parents=True, exist_ok=True)
    t = np.arange(200) * 1e-3
    q = 0.2 * np.sin(np.outer(t, [1.0, 2.0, 3.0, 4.0, 5.0])) + np.array([0, 0.5, 0, 0, 0.9])
    for k in range(runs):
        write_run(folder, f"run_{k:03d}", t, q, q, np.cos(q), JOINT_NAMES, {"robot": "scara", "format": 1})
    return folder


def _snapshot(folder: Path) -> dict:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.rglob("*") if p.is_file()
    }


# ------------------------------------------------------------------------------ robot variants
def test_locked_with_payload_keeps_the_lock_and_the_masses_by_body(robot):
    full = _masses(robot)
    a = robot.locked(["phi1"]).with_payload(2.0, (0.0, 0.0, 0.05))
    b = robot.with_payload(2.0, (0.0, 0.0, 0.05)).locked(["phi1"])
    assert a.nq == b.nq == 4 and "phi1" not in a.joint_names
    expected = {"phi0": full["phi0"] + full["phi1"], "phi2": full["phi2"], "phi4": full["phi4"], "h3": full["h3"] + 2.0}
    for variant in (a, b):
        got = _masses(variant)
        assert got.keys() == expected.keys()
        for name, mass in expected.items():
            assert got[name] == pytest.approx(mass, abs=1e-9), (name, got)
    q, v = np.array([0.3, -0.4, 0.2, 0.5]), np.array([0.1, 0.2, -0.3, 0.4])
    np.testing.assert_allclose(a.inverse_dynamics(q, v, v), b.inverse_dynamics(q, v, v), rtol=1e-12, atol=1e-9)
    # the lock at zero with the payload equals the full robot with the payload at phi1 = 0
    full_q = np.insert(q, 1, 0.0)
    np.testing.assert_allclose(a.fk(q), robot.with_payload(2.0, (0.0, 0.0, 0.05)).fk(full_q), atol=1e-12)


def test_locked_and_lock_joints_leave_the_robot_unchanged(robot):
    before = (robot.nq, robot.joint_names, robot.source, _masses(robot))
    locked = lock_joints(robot, ["phi4"])
    twice = locked.locked(["phi1"]).with_payload(1.0).with_payload(-0.5)
    assert (robot.nq, robot.joint_names, robot.source, _masses(robot)) == before
    assert locked is not robot and locked.nq == 4 and twice.nq == 3
    assert [name for name, _ in twice.locked_joints] == ["phi4", "phi1"]
    assert _masses(twice)["h3"] == pytest.approx(before[3]["h3"] + before[3]["phi4"] + 0.5)
    assert len(twice.payloads) == 2 and twice.payload[0] == -0.5


def test_locked_names_the_argument(robot):
    with pytest.raises(ValueError, match="names must be joints of"):
        robot.locked(["elbow"])
    assert robot.locked([]) is robot


def test_lock_unmeasured_joints_returns_a_new_robot(robot):
    new, names = lock_unmeasured_joints(robot, ["phi0", "phi1", "phi2", "h3"])
    assert names == ["phi4"] and new.nq == 4 and robot.nq == 5


# ------------------------------------------------------------------------------ the one writer
def test_make_lab_campaign_force_never_replaces_measurements(tmp_path, capsys):
    campaign = _measured_campaign(tmp_path / "measured")
    before = _snapshot(campaign)
    for extra in ([], ["--force"]):
        code = main(["make-lab-campaign", str(campaign), "--runs", "2", "--duration", "1", *extra])
        err = capsys.readouterr().err
        assert code == 2 and "Traceback" not in err, err
        assert err.startswith("scara make-lab-campaign: error: out_dir"), err
    assert _snapshot(campaign) == before


def test_make_lab_campaign_force_replaces_its_own_campaign_whole(tmp_path):
    out = tmp_path / "lab"
    assert main(["make-lab-campaign", str(out), "--runs", "2", "--duration", "1", "--seed", "1"]) == 0
    first = _snapshot(out)
    assert main(["make-lab-campaign", str(out), "--runs", "2", "--duration", "1", "--seed", "1"]) == 2  # no --force
    assert main(["make-lab-campaign", str(out), "--runs", "2", "--duration", "1", "--seed", "2", "--force"]) == 0
    second = _snapshot(out)
    assert first.keys() == second.keys() and first["run_000.csv"] != second["run_000.csv"]
    assert {".scara-output", ".truth/truth.json", "run_001.json"} <= set(second)


def test_campaign_folder_refuses_a_measured_campaign_with_force(tmp_path):
    campaign = _measured_campaign(tmp_path / "measured")
    before = _snapshot(campaign)
    with pytest.raises(ValueError, match="out_dir"):
        with campaign_folder(campaign, force=True, purpose="test"):
            pass
    assert _snapshot(campaign) == before


# ------------------------------------------------------------------------------ open_campaign
def test_open_campaign_finds_the_model_and_loads_once(tmp_path):
    folder = tmp_path / "c"
    generate_campaign(folder, seed=3, **TINY)
    nominal, campaign = open_campaign(folder)
    assert nominal.joint_names == campaign.joint_names == JOINT_NAMES
    urdf_nominal, urdf_campaign = open_campaign(folder, urdf=ROOT / "robots" / "scara.urdf")
    assert urdf_nominal.joint_names == urdf_campaign.joint_names


@pytest.mark.parametrize("folder", [None, "", 3])
def test_open_campaign_and_load_campaign_name_the_argument(folder):
    with pytest.raises(ValueError, match="folder must name a campaign folder"):
        open_campaign(folder)
    with pytest.raises(ValueError, match="path must name a campaign folder"):
        load_campaign(folder)


def test_load_campaign_none_is_a_value_error_not_a_type_error():
    with pytest.raises(ValueError, match="path must name a campaign folder"):
        load_campaign(None)
    assert issubclass(CampaignError, ValueError)


# ------------------------------------------------------------------------------ the residue
def test_fk_batch_of_no_configuration_names_qs(robot):
    with pytest.raises(ValueError, match=r"qs must hold at least one configuration"):
        robot.fk_batch(np.zeros((0, 5)))


@pytest.mark.parametrize(("n_t", "n_x"), [(100, 99), (100, 101), (50, 1)])
def test_zero_phase_lowpass_of_different_lengths_names_x(n_t, n_x):
    t = np.arange(n_t) * 1e-3
    with pytest.raises(ValueError, match=r"^x must have one row per time stamp of t"):
        zero_phase_lowpass(t, np.zeros(n_x), 10.0)


def test_zero_phase_lowpass_names_t_when_it_is_not_increasing():
    with pytest.raises(ValueError, match="^t must be finite and strictly increasing"):
        zero_phase_lowpass(np.array([0.0, 2e-3, 1e-3] * 30), np.zeros(90), 10.0)


def test_diagnose_urdf_given_a_folder_names_urdf(tmp_path, capsys):
    folder = tmp_path / "c"
    generate_campaign(folder, seed=3, **TINY)
    assert main(["diagnose", str(folder), "--out", str(tmp_path / "r"), "--urdf", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--urdf" in err and "folder" in err and "does not exist" not in err


@pytest.mark.parametrize("command", ["make-campaign", "make-lab-campaign"])
def test_negative_seed_names_seed(tmp_path, capsys, command):
    assert main([command, str(tmp_path / "c"), "--seed", "-3"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"scara {command}: error: --seed must be an integer"), err
    assert not (tmp_path / "c").exists()


#: Ctrl-C in a terminal: what Python sets at start-up unless it inherits SIGINT ignored, as every process
#: started in the background by a shell without job control does (``cd x && (nohup make test &)``)
_CTRL_C_ARMED = "import signal; signal.signal(signal.SIGINT, signal.default_int_handler); "


def test_ctrl_c_in_the_first_seconds_of_diagnose_is_one_line_and_exit_130(tmp_path):
    folder = tmp_path / "c"
    generate_campaign(folder, seed=3, **TINY)
    driver = (
        f"{_CTRL_C_ARMED}import sys, scara.cli; print('ready', flush=True); "
        f"sys.exit(scara.cli.main(['diagnose', {str(folder)!r}, '--out', {str(tmp_path / 'r')!r}, '--no-progress']))"
    )
    env = {**os.environ, "MPLBACKEND": "Agg"}
    for delay in (0.05, 0.5):
        proc = subprocess.Popen(
            [sys.executable, "-c", driver], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
        )
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 130, err
        assert "Traceback" not in err and err.strip().splitlines() == ["scara: interrupted"], err
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize(
    "turned_into, where", [("SystemError", "command"), ("ValueError", "command"), ("ImportError", "parser")]
)
def test_ctrl_c_that_a_library_turns_into_another_exception_is_still_an_interrupt(turned_into, where):
    """A C extension interrupted while it initialises reports ImportError/SystemError instead of the
    KeyboardInterrupt (seen: scipy's HiGHS, "ImportError: initialization failed", while the command line's
    optional commands are imported): the user pressed Ctrl-C all the same (one line, exit 130)."""
    interrupted = (
        "def interrupted(*args):\n"
        "    try:\n"
        "        os.kill(os.getpid(), signal.SIGINT)\n"
        "        time.sleep(5)\n"
        "    except KeyboardInterrupt:\n"
        f"        raise {turned_into}('initialization failed')\n"
    )
    hook = {  # inside the command, or while the parser imports its sub-commands
        "command": "scara.cli_data._cmd_data_fetch = interrupted\n",
        "parser": "scara.cli._add_optional_commands = interrupted\n",
    }[where]
    driver = (
        _CTRL_C_ARMED
        + "import os, signal, sys, time, scara.cli, scara.cli_data\n"
        + interrupted
        + hook
        + "sys.exit(scara.cli.main(['data', 'fetch', 'panda']))\n"
    )
    proc = subprocess.run([sys.executable, "-c", driver], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 130, proc.stderr
    assert proc.stderr.strip().splitlines() == ["scara: interrupted"], proc.stderr


def test_report_reads_the_thresholds_that_were_used(tmp_path):
    import json

    folder = tmp_path / "c"
    generate_campaign(folder, seed=3, **TINY)
    out = tmp_path / "r"
    args = ["diagnose", str(folder), "--out", str(out), "--no-progress", "--effects", "viscous_friction"]
    assert main([*args, "--min-heldout-reduction", "0.25"]) == 0
    text = (out / "report.md").read_text()
    assert "by at least 25 %" in text and "at least 10 %" not in text  # the rule's sentence, from the values used
    assert json.loads((out / "report.json").read_text())["thresholds"]["heldout_reduction"] == 0.25


def test_nominal_models_satisfy_the_declared_protocol(robot):
    from scara.discrepancy.diagnose import diagnose
    from scara.discrepancy.lab_nominal import LabNominalModel
    from scara.discrepancy.nominal import NominalModel, SelfContainedNominalModel, is_pinocchio_model

    lab = LabNominalModel()
    assert isinstance(lab, SelfContainedNominalModel) and not is_pinocchio_model(lab)
    assert isinstance(robot, NominalModel) and is_pinocchio_model(robot)
    with pytest.raises(ValueError, match="^robot must be a scara.robot.Robot or a nominal model"):
        diagnose("no-such-folder", robot=object())
