"""Who sends a fatal signal to whom while the tests run: the suite's own audit, from the kernel's records.

A process of a test run may signal itself and the processes it started (its descendants), nothing else.
Everything else is a bug of the suite or a disturbance from the machine, and the audit names it, with sender
and target, at the end of the run (and fails the run):

* a test that signals a pid it looked up earlier, which by then belonged to another process (pid_max can
  be 32768): another test's notebook kernel, or a process outside the run;
* a process outside the run (another user's ``pkill``) signalling one of the run's processes;
* the kernel's OOM killer choosing one of them.

Signals a process sends itself (a crash: SIGSEGV, SIGABRT; its CPU limit: SIGKILL, SIGXCPU) are counted,
never a finding. "Started" follows creation, not the current parent: a grandchild adopted by init is still
its grandparent's descendant.

How: a tracefs instance of its own (``/sys/kernel/tracing/instances/scara-audit-<pid>``) records the kernel
tracepoints ``task:task_newtask`` (every process and thread created, by whom), ``sched:sched_process_exec``
(what it runs), ``signal:signal_generate`` (every fatal signal, sender and target) and ``oom:mark_victim``.
A thread reads them while the run goes on, so a pid that is reused later is a new process to the audit, and
the instance is removed at the end. It needs Linux, root and a mounted tracefs (``.ci/run`` mounts it);
otherwise it is off and the run says why in one line. ``SCARA_SIGNAL_AUDIT=0`` turns it off.

Written for issue 21: a notebook kernel died once under a busy machine shared by several root sessions, and
nothing recorded who ended it.
"""

from __future__ import annotations

import contextlib
import os
import re
import select
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

#: signals whose default action ends a process and that another process can send (SIGALRM left out: the
#: kernel raises it from a timer interrupt, in the context of whatever task happens to run)
FATAL_SIGNALS = tuple(
    int(getattr(signal, name))
    for name in ("SIGHUP", "SIGINT", "SIGQUIT", "SIGABRT", "SIGBUS", "SIGKILL", "SIGUSR1", "SIGSEGV", "SIGUSR2")
    + ("SIGTERM", "SIGXCPU", "SIGXFSZ")
)
CLONE_THREAD = 0x00010000
#: a process whose command line carries this text declares that a non-ancestor signals it on purpose (the
#: audit's own live test): its finding is listed as expected and does not fail the run
EXPECTED_MARK = "signal-audit: expected"
_SIGNAL_IGNORED = 1  # trace_signal_result: the target ignores it (or is already exiting)
EVENTS = ("task/task_newtask", "sched/sched_process_exec", "signal/signal_generate", "oom/mark_victim")
TRACEFS_MOUNTS = (Path("/sys/kernel/tracing"), Path("/sys/kernel/debug/tracing"))

_LINE = re.compile(r"^\s*(?P<task>.*?)-(?P<tid>\d+)\s+\[\d+\]\s+\S+\s+(?P<ts>\d+\.\d+): (?P<event>\w+): (?P<rest>.*)$")
_NEWTASK = re.compile(r"pid=(\d+) comm=(.*) clone_flags=([0-9a-fA-F]+) oom_score_adj=(-?\d+)$")
_EXEC = re.compile(r"filename=(.*) pid=(\d+) old_pid=(\d+)$")
_SIGNAL = re.compile(r"sig=(\d+) errno=(-?\d+) code=(-?\d+) comm=(.*) pid=(\d+) grp=(\d+) res=(\d+)$")
_VICTIM = re.compile(r"pid=(\d+)")


@dataclass
class Process:
    """A thread group as the audit knows it: who created it, what it runs, whether it belongs to the run."""

    pid: int
    creator: int | None  # the pid (thread group) that created it; None: it existed before the audit began
    name: str
    in_run: bool


@dataclass
class Finding:
    """One fatal signal that did not come from its target or one of the target's ancestors."""

    seconds: float  # since the audit began
    signal: str
    sender: Process
    target: Process
    oom: bool  # the target had just been chosen by the OOM killer
    expected: bool = False  # the target's command line carries EXPECTED_MARK

    def describe(self) -> str:
        def who(p: Process) -> str:
            return f"pid {p.pid} ({p.name}, {'this run' if p.in_run else 'outside this run'})"

        source = "the OOM killer (allocating: " + who(self.sender) + ")" if self.oom else who(self.sender)
        note = " [expected: a test of the audit]" if self.expected else ""
        return f"{self.seconds:8.1f} s: {self.signal} to {who(self.target)} from {source}{note}"


@dataclass
class SignalLedger:
    """The process tree and the fatal signals of one run, built from the tracepoint lines in time order.

    ``root`` is the run's first process (the pytest controller); ``resolve(tid)`` returns ``(tgid, name)``
    of a task the audit did not see created (it existed before; read from ``/proc``), or None if gone;
    ``cmdline(pid)`` the command line of a process that has just exec'd (else the file it exec'd names it).
    """

    root: int
    resolve: Callable[[int], tuple[int, str] | None] | None = None
    cmdline: Callable[[int], str | None] | None = None  # names a process that exec'd (None: it has ended)
    procs: dict[int, Process] = field(default_factory=dict)
    tgid: dict[int, int] = field(default_factory=dict)
    findings: list[Finding] = field(default_factory=list)
    signals: int = 0  # fatal signals to the run's processes that were allowed
    self_signals: dict[str, int] = field(default_factory=dict)  # of those, sent by the target to itself
    unparsed: int = 0
    lost: int = 0  # events the ring buffer dropped: then the tree has gaps and findings may be wrong
    _oom: set[int] = field(default_factory=set)
    _t0: float | None = None

    def __post_init__(self) -> None:
        self.procs[self.root] = Process(self.root, None, "the test run", True)
        self.tgid[self.root] = self.root

    # -- the process tree ------------------------------------------------------------------------------
    def _process_of(self, tid: int) -> Process | None:
        if tid in self.tgid:
            return self.procs.get(self.tgid[tid])
        found = self.resolve(tid) if self.resolve is not None else None
        if found is None:
            return None
        tgid, name = found
        self.tgid[tid] = tgid
        if tgid not in self.procs:
            self.procs[tgid] = Process(tgid, None, name, tgid == self.root)
        return self.procs[tgid]

    def _is_ancestor(self, older: Process, younger: Process) -> bool:
        p = younger
        for _ in range(10_000):  # creation never loops; the bound only guards against a corrupt record
            if p is None or p.creator is None:
                return False
            if p.creator == older.pid:
                return True
            p = self.procs.get(p.creator)
        return False

    # -- the events ------------------------------------------------------------------------------------
    def feed(self, line: str) -> None:
        """Take one line of the instance's ``trace_pipe`` (comment lines and other events are skipped)."""
        if not line or line.startswith("#"):
            return
        m = _LINE.match(line)
        if not m:
            self.unparsed += 1
            return
        ts, tid, event, rest = float(m["ts"]), int(m["tid"]), m["event"], m["rest"]
        if self._t0 is None:
            self._t0 = ts
        if event == "task_newtask":
            self._newtask(tid, rest)
        elif event == "sched_process_exec":
            e = _EXEC.match(rest)
            if e:
                p = self._process_of(int(e[2]))
                if p is not None:
                    p.name = (self.cmdline(p.pid) if self.cmdline is not None else None) or e[1]
        elif event == "signal_generate":
            self._signal(ts, tid, rest)
        elif event == "mark_victim":
            v = _VICTIM.search(rest)
            if v:
                self._oom.add(int(v[1]))
        else:
            self.unparsed += 1

    def _newtask(self, tid: int, rest: str) -> None:
        m = _NEWTASK.match(rest)
        if not m:
            self.unparsed += 1
            return
        child, comm, flags = int(m[1]), m[2], int(m[3], 16)
        creator = self._process_of(tid)
        if flags & CLONE_THREAD:
            self.tgid[child] = creator.pid if creator is not None else child
            return
        self.tgid[child] = child  # a reused pid is a new process from here on
        in_run = creator is not None and creator.in_run
        name = creator.name if creator is not None and creator.pid != self.root else comm
        self.procs[child] = Process(child, creator.pid if creator is not None else None, name, in_run)
        self._oom.discard(child)

    def _signal(self, ts: float, tid: int, rest: str) -> None:
        m = _SIGNAL.match(rest)
        if not m:
            self.unparsed += 1
            return
        sig, target_tid, result = int(m[1]), int(m[5]), int(m[7])
        if sig not in FATAL_SIGNALS or result == _SIGNAL_IGNORED:
            return
        target, sender = self._process_of(target_tid), self._process_of(tid)
        if target is None:
            target = Process(target_tid, None, m[4], False)
        if sender is None:
            sender = Process(tid, None, "a task that has ended", False)
        if not (target.in_run or sender.in_run):
            return
        name = signal.Signals(sig).name
        oom = target.pid in self._oom  # never allowed, even when the victim's own allocation set it off
        if not oom and (sender.pid == target.pid or (target.in_run and self._is_ancestor(sender, target))):
            self.signals += 1
            if sender.pid == target.pid:
                self.self_signals[name] = self.self_signals.get(name, 0) + 1
            return
        expected = EXPECTED_MARK in target.name
        self.findings.append(Finding(ts - (self._t0 or ts), name, sender, target, oom, expected))

    # -- the report ------------------------------------------------------------------------------------
    def summary(self) -> list[str]:
        """Lines for the end of the run: what was checked, then one line per finding."""
        run = sum(p.in_run for p in self.procs.values())
        own = ", ".join(f"{n} {k}" for k, n in sorted(self.self_signals.items())) or "none"
        expected = sum(f.expected for f in self.findings)
        lines = [
            f"signal audit: {self.signals} fatal signals to the run's {run} processes came from the target or an "
            f"ancestor (sent to itself: {own}); {len(self.findings) - expected} did not"
            + (f" ({expected} more expected by the audit's own test)" if expected else "")
        ]
        lines += ["  " + f.describe() for f in self.findings]
        if self.unparsed:
            lines.append(f"  ({self.unparsed} trace lines not understood)")
        if self.lost:
            lines.append(f"  the record is incomplete ({self.lost} events lost): its findings are not trusted")
        return lines

    def failed(self) -> bool:
        """Whether the run must fail: a finding on a complete record."""
        return any(not f.expected for f in self.findings) and not self.lost


def _cmdline(pid: int) -> str | None:
    """The command line of a running process (its first 160 characters), None if it has ended."""
    try:
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
    except OSError:
        return None
    return " ".join(cmd.split())[:160] or None


def _resolve_from_proc(tid: int) -> tuple[int, str] | None:
    """``(tgid, command line)`` of a running task from ``/proc``; None if it has ended."""
    try:
        status = Path(f"/proc/{tid}/status").read_text()
        tgid = int(re.search(r"^Tgid:\s*(\d+)", status, re.M)[1])
    except (OSError, TypeError, ValueError):
        return None
    return tgid, (_cmdline(tgid) or re.search(r"^Name:\s*(.*)$", status, re.M)[1])


def tracefs() -> Path | None:
    """The mounted tracefs with instances, or None."""
    for path in TRACEFS_MOUNTS:
        if (path / "instances").is_dir():
            return path
    return None


def unavailable() -> str | None:
    """Why the audit cannot run here (None: it can)."""
    if os.environ.get("SCARA_SIGNAL_AUDIT") == "0":
        return "off (SCARA_SIGNAL_AUDIT=0)"
    if not os.uname().sysname == "Linux":
        return "off (Linux only)"
    if os.geteuid() != 0:
        return "off (needs root for the kernel's tracepoints)"
    if tracefs() is None:
        return "off (tracefs is not mounted: mount -t tracefs nodev /sys/kernel/tracing)"
    return None


class SignalAudit:
    """Record the run's process tree and fatal signals in a tracefs instance of its own.

    ``start()`` creates the instance and the reading thread; ``stop()`` returns the :class:`SignalLedger`
    and removes the instance (also at interpreter exit if ``stop`` is never called).
    """

    def __init__(self, root: int | None = None, name: str | None = None, buffer_kb: int = 4096):
        base = tracefs()
        if base is None:
            raise RuntimeError(unavailable() or "tracefs not found")
        self.root = os.getpid() if root is None else root
        self.instance = base / "instances" / (name or f"scara-audit-{os.getpid()}")
        self.buffer_kb = buffer_kb
        self.ledger = SignalLedger(self.root, resolve=_resolve_from_proc, cmdline=_cmdline)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._fd: int | None = None

    def start(self) -> SignalAudit:
        _remove_stale_instances(self.instance.parent)
        self.instance.mkdir()
        try:
            (self.instance / "tracing_on").write_text("0")
            (self.instance / "buffer_size_kb").write_text(str(self.buffer_kb))
            fatal = " || ".join(f"sig == {s}" for s in FATAL_SIGNALS)
            (self.instance / "events/signal/signal_generate/filter").write_text(f"({fatal}) && result != 1")
            for event in EVENTS:
                (self.instance / "events" / event / "enable").write_text("1")
            for task in os.listdir(f"/proc/{self.root}/task"):  # the run's threads from before the audit
                self.ledger.tgid[int(task)] = self.root
            self._fd = os.open(self.instance / "trace_pipe", os.O_RDONLY | os.O_NONBLOCK)
            (self.instance / "tracing_on").write_text("1")
        except OSError:
            self._remove()
            raise
        import atexit

        atexit.register(self._remove)
        self._thread = threading.Thread(target=self._read, name="signal-audit", daemon=True)
        self._thread.start()
        return self

    def _read(self) -> None:
        pending = b""
        while True:
            select.select([self._fd], [], [], 0.2)
            try:
                chunk = os.read(self._fd, 1 << 16)
            except BlockingIOError:
                chunk = b""
            if chunk:
                pending += chunk
                *lines, pending = pending.split(b"\n")
                for line in lines:
                    self.ledger.feed(line.decode("utf-8", "replace"))
            elif self._stop.is_set():
                return

    def dropped(self) -> int:
        """Events the instance's ring buffer dropped (the reader fell behind): 0 when the record is whole."""
        lost = 0
        for stats in self.instance.glob("per_cpu/cpu*/stats"):
            with contextlib.suppress(OSError, ValueError):
                lost += int(re.search(r"^overrun:\s*(\d+)", stats.read_text(), re.M)[1])
        return lost

    def stop(self) -> SignalLedger:
        """Stop recording, read what is left, remove the instance; the ledger of the whole run."""
        with contextlib.suppress(OSError):
            (self.instance / "tracing_on").write_text("0")
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=30)
        self.ledger.lost = self.dropped()
        self._remove()
        return self.ledger

    def _remove(self) -> None:
        if self._fd is not None:
            with contextlib.suppress(OSError):
                os.close(self._fd)
            self._fd = None
        for _ in range(50):
            try:
                self.instance.rmdir()
                return
            except FileNotFoundError:
                return
            except OSError:  # busy for a moment after the last reader closed
                time.sleep(0.1)


def _remove_stale_instances(instances: Path) -> None:
    """Remove the instances of audits whose process has ended without removing them (a killed run)."""
    for path in instances.glob("scara-audit-*"):
        pid = path.name.rsplit("-", 1)[-1]
        if pid.isdigit() and not Path(f"/proc/{pid}").exists():
            with contextlib.suppress(OSError):
                path.rmdir()
