"""Shared fixtures: the course robot and its Lagrange model, built once per test session (not at import)."""

from __future__ import annotations

import pytest

from scara.lagrange import LagrangeModel
from scara.robot import Robot, load_robot

#: the exercises' reference solutions are inputs of the grading tests (graded in a sandbox), not modules to
#: collect: their doctest collection would import them, and the files of any_robot/ share their names
collect_ignore = ["grading_solutions"]


@pytest.fixture(scope="session")
def robot() -> Robot:
    """The course robot loaded from ``robots/scara.urdf`` (shared: tests must not mutate it)."""
    return load_robot()


@pytest.fixture(scope="session")
def lagrange_model(robot: Robot) -> LagrangeModel:
    """The compiled Lagrange model of :func:`robot`, from the default disk cache as a user gets it."""
    return LagrangeModel.from_robot(robot)


# ---------------------------------------------------------------- who signals whom (tests/signal_audit.py)
_AUDIT = pytest.StashKey()  # the running SignalAudit of the controller
_AUDIT_LINES = pytest.StashKey()  # what the end of the run says about it


def pytest_configure(config):
    """The run's controller (not an xdist worker) records its process tree and every fatal signal."""
    if hasattr(config, "workerinput"):
        return
    import signal_audit

    reason = signal_audit.unavailable()
    if reason is None:
        try:
            config.stash[_AUDIT] = signal_audit.SignalAudit().start()
        except OSError as exc:
            reason = f"off ({exc})"
    if reason is not None:
        config.stash[_AUDIT_LINES] = [f"signal audit: {reason}"]


def pytest_sessionfinish(session, exitstatus):
    """A fatal signal that came neither from its target nor from an ancestor fails the run."""
    audit = session.config.stash.get(_AUDIT, None)
    if audit is None:
        return
    ledger = audit.stop()
    session.config.stash[_AUDIT_LINES] = ledger.summary()
    if ledger.failed() and session.exitstatus == pytest.ExitCode.OK:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter, config):
    for line in config.stash.get(_AUDIT_LINES, []):
        terminalreporter.write_line(line)
