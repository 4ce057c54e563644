"""The suite's signal audit (tests/signal_audit.py): every fatal signal to a process of the run comes from the
process itself or from an ancestor; a sibling's stale pid, an outside ``pkill`` and the OOM killer are named.

The ledger is checked on trace lines written here (the kernel's formats), then live on the kernel's own record
of processes started by this test (Linux, root, a mounted tracefs).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
import signal_audit
from signal_audit import CLONE_THREAD, SignalLedger

ROOT = 100


def _line(comm: str, tid: int, ts: float, event: str, payload: str) -> str:
    return f"          {comm}-{tid:<7d} [001] d..2. {ts:.6f}: {event}: {payload}"


class Trace:
    """Feeds a ledger with tracepoint lines in the kernel's formats."""

    def __init__(self, preexisting: dict[int, tuple[int, str]] | None = None):
        known = dict(preexisting or {})
        self.ledger = SignalLedger(ROOT, resolve=known.get)
        self.ts = 1000.0

    def _feed(self, comm, tid, event, payload):
        self.ts += 0.001
        self.ledger.feed(_line(comm, tid, self.ts, event, payload))

    def spawn(self, parent: int, child: int, comm: str = "python", thread: bool = False):
        flags = 0x3D0F00 if thread else 0x1200011
        assert bool(flags & CLONE_THREAD) == thread
        self._feed(comm, parent, "task_newtask", f"pid={child} comm={comm} clone_flags={flags:x} oom_score_adj=0")

    def exec(self, pid: int, filename: str):
        self._feed("python", pid, "sched_process_exec", f"filename={filename} pid={pid} old_pid={pid}")

    def kill(self, sender: int, target: int, sig: int = 9, result: int = 0, comm: str = "python"):
        self._feed("killer", sender, "signal_generate",
                   f"sig={sig} errno=0 code=0 comm={comm} pid={target} grp=1 res={result}")  # fmt: skip

    def oom(self, victim: int):
        self._feed("python", victim, "mark_victim", f"pid={victim} comm=python total-vm=1kB anon-rss=1kB "
                   "file-rss:0kB shmem-rss:0kB uid=0 pgtables=4kB oom_score_adj=0")  # fmt: skip


def test_signals_from_the_target_and_its_ancestors_are_allowed():
    t = Trace()
    t.spawn(ROOT, 101)  # an xdist worker
    t.spawn(101, 102)  # its notebook kernel
    t.spawn(102, 103)  # the kernel's child, adopted by init later: still the worker's descendant
    t.spawn(101, 150, thread=True)  # a thread of the worker (a test's killer thread)
    t.kill(101, 102, signal.SIGTERM)
    t.kill(150, 103)  # the worker's thread kills its grandchild
    t.kill(ROOT, 101)
    t.kill(103, 103, signal.SIGSEGV)  # a crash: sent to itself
    t.kill(102, 103, signal.SIGCHLD)  # not fatal: not counted
    t.kill(101, 102, result=1)  # ignored by the target: not counted
    assert t.ledger.findings == [] and not t.ledger.failed()
    assert t.ledger.signals == 4 and t.ledger.self_signals == {"SIGSEGV": 1}
    assert "4 fatal signals" in t.ledger.summary()[0] and "0 did not" in t.ledger.summary()[0]


def test_a_sibling_killing_a_kernel_is_named():
    t = Trace()
    t.spawn(ROOT, 101)
    t.spawn(ROOT, 201)
    t.spawn(101, 102)
    t.exec(102, "/venv/bin/python -m ipykernel_launcher")
    t.kill(201, 102)  # another worker's stale pid
    (finding,) = t.ledger.findings
    assert finding.signal == "SIGKILL" and finding.target.pid == 102 and finding.sender.pid == 201
    assert "ipykernel_launcher" in finding.describe() and "this run" in finding.describe()
    assert t.ledger.failed()


def test_a_descendant_signalling_its_ancestor_is_named():
    t = Trace()
    t.spawn(ROOT, 101)
    t.spawn(101, 102)
    t.kill(102, 101)  # e.g. a student's file killing its grader
    assert [f.target.pid for f in t.ledger.findings] == [101]


def test_a_kill_from_outside_the_run_is_named_with_its_command_line():
    t = Trace(preexisting={7: (7, "pkill -f ipykernel")})
    t.spawn(ROOT, 101)
    t.kill(7, 101)
    (finding,) = t.ledger.findings
    assert not finding.sender.in_run and finding.target.in_run
    assert "pid 7 (pkill -f ipykernel, outside this run)" in finding.describe()


def test_a_reused_pid_belongs_to_its_new_process():
    """A pid of the run that ended and was taken by a process outside it is outside the run from then on."""
    t = Trace(preexisting={7: (7, "bash")})
    t.spawn(ROOT, 101)
    t.spawn(101, 102)
    t.kill(101, 102)  # allowed: the worker's own child
    t.spawn(7, 102)  # pid 102 reused by a child of an outside shell
    t.kill(101, 102)  # the worker's stale pid now hits somebody else's process
    (finding,) = t.ledger.findings
    assert finding.sender.pid == 101 and not finding.target.in_run
    assert "outside this run" in finding.describe()


def test_signals_between_processes_outside_the_run_are_not_its_business():
    t = Trace(preexisting={7: (7, "bash"), 8: (8, "sleep")})
    t.kill(7, 8)
    t.spawn(7, 300)
    t.kill(7, 300)
    assert t.ledger.findings == [] and t.ledger.signals == 0


def test_the_oom_killer_is_named():
    t = Trace()
    t.spawn(ROOT, 101)
    t.spawn(ROOT, 201)
    t.oom(101)
    t.kill(201, 101)  # sent in the context of the task whose allocation failed
    (finding,) = t.ledger.findings
    assert finding.oom and "the OOM killer" in finding.describe()
    t.spawn(ROOT, 301)
    t.oom(301)
    t.kill(301, 301)  # the victim's own allocation set it off: still the OOM killer, not a self-signal
    assert len(t.ledger.findings) == 2 and t.ledger.findings[1].oom and not t.ledger.self_signals


def test_a_thread_of_an_outside_process_resolves_to_its_process():
    t = Trace(preexisting={71: (7, "systemd-oomd")})
    t.spawn(ROOT, 101)
    t.kill(71, 101)
    assert t.ledger.findings[0].sender.pid == 7


def test_comm_with_dashes_and_spaces_and_unknown_lines():
    t = Trace(preexisting={101: (101, "firefox")})
    t.ledger.feed(_line("Web Content-x", 101, 5.0, "task_newtask",
                        "pid=102 comm=Web Content-x clone_flags=1200011 oom_score_adj=0"))  # fmt: skip
    assert t.ledger.procs[102].creator == 101 and not t.ledger.procs[102].in_run
    t.ledger.feed("# tracer: nop")
    t.ledger.feed("garbage")
    assert t.ledger.unparsed == 1


def test_an_incomplete_record_does_not_fail_the_run():
    t = Trace()
    t.spawn(ROOT, 101)
    t.spawn(ROOT, 201)
    t.kill(201, 101)
    t.ledger.lost = 12
    assert t.ledger.findings and not t.ledger.failed()
    assert any("incomplete (12 events lost)" in line for line in t.ledger.summary())


#: the victim of the live test: catches SIGTERM (so it is delivered, not ignored) and lives 2 s longer, so the
#: readers (this test's and the run's) find its command line, which declares the kill as expected
_VICTIM = f"""# the victim ({signal_audit.EXPECTED_MARK})
import signal, sys, time
hit = []
signal.signal(signal.SIGTERM, lambda *a: hit.append(1))
print("ready", flush=True)
end = time.monotonic() + 60
while not hit and time.monotonic() < end:
    time.sleep(0.05)
time.sleep(2)
sys.exit(3 if hit else 4)
"""


@pytest.mark.skipif(signal_audit.unavailable() is not None, reason=str(signal_audit.unavailable()))
def test_live_the_kernel_record_names_a_stale_pid_kill():
    """Processes started here: a victim, a sibling that signals it by pid, and the test's own kill of its
    child. Only the sibling's signal is a finding, named with both command lines (and, by the victim's
    mark, expected: the run's own audit lists it without failing)."""
    audit = signal_audit.SignalAudit(name=f"scara-audit-test-{os.getpid()}", buffer_kb=512).start()
    try:
        own = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
        victim = subprocess.Popen([sys.executable, "-c", _VICTIM], stdout=subprocess.PIPE, text=True)
        assert victim.stdout.readline().strip() == "ready"
        killer = subprocess.run(
            [sys.executable, "-c", f"import os, signal, time; time.sleep(1); os.kill({victim.pid}, signal.SIGTERM)"
             "; time.sleep(1)  # the killer"],
            timeout=60,
        )  # fmt: skip
        assert killer.returncode == 0
        own.kill()
        assert own.wait(timeout=30) == -signal.SIGKILL and victim.wait(timeout=30) == 3
        time.sleep(0.5)  # the reader's next poll
    finally:
        ledger = audit.stop()
    assert not (audit.instance).exists(), "the tracefs instance is removed"
    assert ledger.lost == 0
    (finding,) = [f for f in ledger.findings if f.target.pid in (own.pid, victim.pid)]
    assert finding.target.pid == victim.pid and finding.signal == "SIGTERM", ledger.summary()
    assert "the killer" in finding.sender.name and "the victim" in finding.target.name, finding.describe()
    assert finding.sender.in_run and finding.target.in_run and finding.expected and not ledger.failed()
    assert ledger.signals >= 1  # the test's own kill of its child
