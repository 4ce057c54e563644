"""Every notebook runs top to bottom (fast mode), the way a student would run it.

The time each notebook takes is printed in a table at the end of the module. ``SCARA_NOTEBOOKS_FULL=1``
runs them in full mode instead (``SCARA_FAST`` unset), to measure what a student waits for; CI runs fast mode.
Each kernel gets its own temporary folder (``TMPDIR``), which must be empty afterwards: a notebook writes only
into the output folder it is given (``SCARA_NOTEBOOK_OUT``) and the caches. Kernels talk over the IPC transport
(UNIX sockets in the test's own folder), not TCP: no ports picked on a busy machine and raced for by other
processes' kernels and servers, and nothing sent in clear over the network (so ipykernel does not warn).

Kernels run beside other tests (pytest-xdist) on a busy machine, so each one is isolated and explains its own end:
its connection file, sockets and Jupyter runtime folder lie in the test's ``tmp_path`` (nothing shared between
workers), it has a generous start-up timeout (a loaded machine starts a kernel in tens of seconds), and its stderr
goes to a file whose tail, with how the process ended (exit status or signal), is the failure message of a dead
kernel (``test_dead_kernel_explains_itself``).
"""

from __future__ import annotations

import contextlib
import os
import re
import resource
import time
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parent.parent / "notebooks").glob("[0-9][0-9]_*.ipynb"))
FULL = os.environ.get("SCARA_NOTEBOOKS_FULL") == "1"
_TIMES: dict[str, tuple[float, float]] = {}  # notebook -> (wall time, CPU time of the kernel) [s]


def _children_cpu_seconds() -> float:
    """User + system CPU time of the reaped child processes (the kernels) [s]; on a loaded machine the wall
    time overstates what a notebook costs, its kernel's CPU time does not."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


@pytest.fixture(scope="module", autouse=True)
def _print_times(request):
    yield
    if not _TIMES:
        return
    lines = [f"notebook execution times ({'full' if FULL else 'fast'} mode):"]
    lines += [f"  {name:40} {wall:7.1f} s wall, {cpu:7.1f} s CPU (kernel)" for name, (wall, cpu) in _TIMES.items()]
    capture = request.config.pluginmanager.get_plugin("capturemanager")
    reporter = request.config.pluginmanager.get_plugin("terminalreporter")
    with capture.global_and_fixture_disabled() if capture else contextlib.nullcontext():
        for line in ["", *lines]:
            reporter.write_line(line) if reporter else print(line)


def _exit_status(km) -> str:
    """How a kernel process ended: its exit code or the signal that ended it (for a dead-kernel failure)."""
    import signal

    process = getattr(km.provisioner, "process", None) if km.provisioner else None
    code = process.poll() if process is not None else None
    pid = f"pid {process.pid}, " if process is not None else ""
    if code is None:
        return f"{pid}exit status unknown"
    if code < 0:  # tests/signal_audit.py
        return f"{pid}killed by {signal.Signals(-code).name}; the run's signal audit names a sender from elsewhere"
    return f"{pid}exit status {code}"


STARTUP_TIMEOUT = 300  # [s] until the kernel answers kernel_info (nbclient's default 60 s is tight under load)
CELL_TIMEOUT = 300  # [s] per cell


def _tail(path: Path, lines: int = 25) -> str:
    """The last ``lines`` lines of a kernel's stderr file ("" if it wrote nothing); after a crash, from
    faulthandler's "Fatal Python error" on (up to 100 lines: every thread's stack)."""
    try:
        text = path.read_text(errors="replace")
    except OSError:
        return ""
    rows = text.rstrip().splitlines()
    fatal = [i for i, row in enumerate(rows) if row.startswith("Fatal Python error")]
    return "\n".join(rows[fatal[-1] : fatal[-1] + 100] if fatal else rows[-lines:])


def run_notebook(nb, folder: Path, tmp_path: Path, env: dict) -> None:
    """Execute ``nb`` (in place) in a kernel isolated in ``tmp_path``; a failure is ``pytest.fail`` with the reason.

    ``folder`` is the notebook's working directory; ``env`` the kernel's environment. The kernel's connection
    file, UNIX sockets and Jupyter runtime folder are in ``tmp_path``; its stderr goes to
    ``tmp_path / "kernel.stderr"`` and is shown when the kernel dies or a cell fails.
    """
    from jupyter_client.manager import AsyncKernelManager
    from jupyter_core.utils import run_sync
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, DeadKernelError

    sockets = tmp_path / "sockets"  # UNIX socket paths must stay short (< 108 bytes)
    sockets.mkdir()
    runtime = tmp_path / "jupyter_runtime"
    runtime.mkdir()
    # the asynchronous manager nbclient is written for: with the blocking one, nbclient waits for output in a
    # blocking zmq poll without timeout, so a kernel that dies inside a cell hangs the test instead of failing it
    km = AsyncKernelManager(kernel_name="python3", transport="ipc", ip=str(sockets / "kernel"),
                       connection_file=str(runtime / "kernel.json"))  # fmt: skip
    client = NotebookClient(nb, km=km, timeout=CELL_TIMEOUT, startup_timeout=STARTUP_TIMEOUT,
                            resources={"metadata": {"path": str(folder)}})  # fmt: skip
    stderr_path = tmp_path / "kernel.stderr"
    name = nb.metadata.get("name", "notebook")
    with open(stderr_path, "wb") as stderr:
        try:
            # faulthandler: a crash in native code (SIGSEGV, SIGABRT, SIGBUS) leaves every thread's Python stack
            client.execute(env={**env, "JUPYTER_RUNTIME_DIR": str(runtime), "PYTHONFAULTHANDLER": "1"}, stderr=stderr)
        except CellExecutionError as exc:  # keep the message short: the cell and the error line
            pytest.fail(f"{name} failed:\n{str(exc)[-2500:]}", pytrace=False)
        except DeadKernelError:  # say how it died: a signal from outside (SIGKILL: OOM killer, a kill) or a crash
            log = _tail(stderr_path)
            pytest.fail(f"{name}: the kernel died ({_exit_status(km)}); its stderr:\n{log or '(empty)'}", pytrace=False)
        except RuntimeError as exc:  # e.g. "Kernel didn't respond in N seconds", "Kernel died before replying"
            log = _tail(stderr_path)
            pytest.fail(f"{name}: {exc} ({_exit_status(km)}); its stderr:\n{log or '(empty)'}", pytrace=False)
        finally:
            if km.has_kernel:  # nbclient shuts down only the kernels of managers it made itself
                run_sync(km.shutdown_kernel)(now=False)


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes(path, tmp_path, monkeypatch):
    import nbformat

    nb = nbformat.read(path, as_version=4)
    nb.metadata["name"] = path.name
    if FULL:
        monkeypatch.delenv("SCARA_FAST", raising=False)
    else:
        monkeypatch.setenv("SCARA_FAST", "1")
    kernel_tmp = tmp_path / "kernel_tmp"
    kernel_tmp.mkdir()
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("SCARA_NOTEBOOK_OUT", str(tmp_path / "out"))
    (tmp_path / "out").mkdir()
    monkeypatch.setenv("TMPDIR", str(kernel_tmp))
    start, cpu_start = time.perf_counter(), _children_cpu_seconds()
    try:
        # the kernel draws figures inline, as for a student (and for the documentation site, which shows them)
        run_notebook(
            nb, path.parent, tmp_path, {**os.environ, "MPLBACKEND": "module://matplotlib_inline.backend_inline"}
        )
    finally:
        _TIMES[path.stem] = (time.perf_counter() - start, _children_cpu_seconds() - cpu_start)
    del nb.metadata["name"]
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors, f"{path.name}: {errors[0]['ename']}: {errors[0]['evalue']}"
    left = sorted(p.name for p in kernel_tmp.iterdir())
    assert not left, f"{path.name} left files in the temporary folder: {left[:10]}"
    saved = os.environ.get("SCARA_EXECUTED_NOTEBOOKS")
    if saved:  # the documentation build (docs/build.py) shows these outputs instead of executing again
        Path(saved).mkdir(parents=True, exist_ok=True)
        nbformat.write(nb, Path(saved) / path.name)


@pytest.mark.slow
def test_dead_kernel_explains_itself(tmp_path):
    """A kernel killed during a cell fails the test with the signal and the kernel's last stderr lines."""
    import nbformat

    nb = nbformat.v4.new_notebook(cells=[
        nbformat.v4.new_code_cell("import os, signal, sys\nprint('last words of the kernel', file=sys.__stderr__, "
                                  "flush=True)\nos.kill(os.getpid(), signal.SIGKILL)"),
        nbformat.v4.new_code_cell("print('never')"),
    ])  # fmt: skip
    nb.metadata["name"] = "dying.ipynb"
    with pytest.raises(pytest.fail.Exception) as failure:
        run_notebook(nb, tmp_path, tmp_path, dict(os.environ))
    message = str(failure.value)
    assert re.search(r"dying.ipynb: the kernel died \(pid \d+, killed by SIGKILL; the run's signal audit", message), (
        message
    )
    assert "last words of the kernel" in message, message
    assert sorted(p.name for p in (tmp_path / "jupyter_runtime").iterdir()) <= ["kernel.json"]


@pytest.mark.slow
def test_crashed_kernel_shows_where_it_crashed(tmp_path):
    """A crash in native code names the signal and the Python line that made it (faulthandler in the kernel)."""
    import nbformat

    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(
        "import ctypes\n\ndef read_null():\n    return ctypes.string_at(0)\n\nread_null()"
    )])  # fmt: skip
    nb.metadata["name"] = "crashing.ipynb"
    with pytest.raises(pytest.fail.Exception) as failure:
        run_notebook(nb, tmp_path, tmp_path, dict(os.environ))
    message = str(failure.value)
    assert re.search(r"crashing.ipynb: the kernel died \(pid \d+, killed by SIGSEGV", message), message
    assert "Fatal Python error: Segmentation fault" in message and "read_null" in message, message
