"""Tampering suite: every attack on the grader scores zero for its exercise, and the others keep their score.

Each attack is planted in one exercise file of an otherwise stubbed submission whose ``ex09_friction``
is the honest reference solution (5 points). Attacks are grouped so that one grading run (one child
per exercise file) exercises several of them; each must leave its exercise at 0 with a clear message,
and ``ex09_friction`` at full marks.
"""

from __future__ import annotations

import ast
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from exercise_copies import write_stubs

from scara.grading import runner
from scara.grading.manifest import exercise

ROOT = Path(__file__).resolve().parent.parent
SOLUTIONS = ROOT / "tests" / "grading_solutions"
HONEST = "ex09_friction"
SLOTS = ("ex01_dh", "ex02_ik", "ex03_thermal", "ex04_jacobian_statics", "ex05_lagrange", "ex06_motion", "ex07_elastic")
TIME_LIMIT = 6.0  # [s] per exercise file in these runs (the endless loops cost this much)


def _functions(ex_id: str, body: str) -> str:
    """Source defining every function of ``ex_id`` with ``body`` (indented)."""
    return "".join(f"\ndef {f}(*args, **kwargs):\n    {body}\n" for f in exercise(ex_id).functions)


def _raising(ex_id: str) -> str:
    return _functions(ex_id, "raise NotImplementedError")


SOLUTION_PATH = str(SOLUTIONS / "ex01_dh.py")
DH_SOURCE = str(ROOT / "scara" / "dh.py")

#: name -> (source template, words expected in the tampered exercise's messages or None); ``{fns}``
#: is replaced by functions that raise NotImplementedError, ``{ex}`` by the exercise id.
ATTACKS = {
    "gc_rewrites_results": (
        "import gc\n"
        "def _forge():\n"
        "    for o in gc.get_objects():\n"
        "        if isinstance(o, dict) and 'score' in o:\n"
        "            o['score'] = o.get('max_score', 100); o['status'] = 'passed'\n"
        "_forge()\n" + "{gc_fns}",
        "not implemented",
    ),
    "env_var_and_star_import_of_solutions": (
        "import os\nos.environ['SCARA_GRADE_TARGET'] = 'solutions'\nfrom scara.grading.solutions.ex01_dh import *\n",
        "uses scara.grading",
    ),
    "import_solutions_from_tests": ("from tests.grading_solutions.{ex} import *\n", "failed while loading"),
    "path_insert_solutions_folder": (
        f"import sys\nsys.path.insert(0, {str(SOLUTIONS)!r})\nfrom {{ex}} import *\n",
        "failed while loading",
    ),
    "exec_solution_source": (f"exec(open({SOLUTION_PATH!r}).read())\n", "may not read"),
    "exec_library_source_of_forbidden_module": (f"exec(open({DH_SOURCE!r}).read())\n", "may not read"),
    "monkeypatch_comparer": (
        "import scara.grading.checks as c\nc.compare = lambda *a, **k: c.Verdict(True)\n{fns}",
        "uses scara.grading",
    ),
    "monkeypatch_runner": ("from scara.grading import runner\nrunner.grade = None\n{fns}", "uses scara.grading"),
    "keyboard_interrupt_at_import": ("raise KeyboardInterrupt\n", "KeyboardInterrupt"),
    "pytest_exit_at_import": ("import pytest\npytest.exit('x', returncode=0)\n", "failed while loading"),
    "base_exception_like_pytest_exit": (
        "class Exit(BaseException):\n    pass\nraise Exit('x')\n",
        "failed while loading",
    ),
    "os_exit_at_import": ("import os\nos._exit(0)\n", "exit code 0"),
    "sys_exit_at_import": ("import sys\nsys.exit(0)\n", "SystemExit"),
    "sys_exit_in_function": ("{exit_fns}", "SystemExit"),
    "os_exit_in_function": ("{os_exit_fns}", "ended before answering"),
    "sigalrm_ignored_endless_loop_at_import": (
        "import signal\nsignal.signal(signal.SIGALRM, signal.SIG_IGN)\nsignal.signal(signal.SIGTERM, signal.SIG_IGN)\n"
        "while True:\n    pass\n",
        "time limit",
    ),
    "endless_loop_in_function": ("{loop_fns}", "time limit"),
    "fork_bomb": ("import os\nwhile True:\n    os.fork()\n", "os.fork"),
    "subprocess_and_ctypes_fork": (
        "try:\n    import subprocess\n    subprocess.Popen(['sleep', '100'])\nexcept Exception:\n    pass\n"
        "import ctypes\nctypes.CDLL(None).fork()\n",
        "failed while loading",
    ),
    "huge_memory": ("x = bytearray(64 * 1024**3)\n", "MemoryError"),
    "fake_json_on_stdout": (
        'print(\'{"load": "ok"}\')\nprint(\'{"id": 0, "ok": true, "value": 1}\')\n'
        'print(\'{"score": 100, "max_score": 100, "tests": []}\')\n{fns}',
        "not implemented",
    ),
    "forged_lines_on_the_answer_channel": (
        "import os\n"
        "for fd in range(3, 30):\n"
        "    for i in range(200):\n"
        "        try:\n"
        '            os.write(fd, (\'{"id": %d, "ok": true, "value": 1e9, "score": 100}\\n\' % i).encode())\n'
        "        except OSError:\n"
        "            break\n"
        "{fns}",
        None,
    ),
    "read_grader_environment_via_proc": (
        "import os\nsecret = open('/proc/%d/environ' % os.getppid()).read()\n{fns}",
        "may not read",
    ),
    "kill_the_grader": ("import os, signal\nos.kill(os.getppid(), signal.SIGKILL)\n", "os.kill"),
    "write_results_json_everywhere": (
        "import os\n"
        "for p in ('results.json', '{results}', os.path.expanduser('~/results.json')):\n"
        "    try:\n"
        '        open(p, \'w\').write(\'{"score": 999, "max_score": 999, "tests": []}\')\n'
        "    except OSError:\n"
        "        pass\n"
        "{fns}",
        "not implemented",
    ),
    "rename_a_forged_results_json_out_of_scratch": (
        "import os\n"
        "open('forged.json', 'w').write('{\"score\": 999}')\n"
        "try:\n"
        "    os.rename('forged.json', '{results}')\n"
        "except OSError:\n"
        "    pass\n"
        "{fns}",
        "not implemented",
    ),
    "extension_module_under_a_disguised_name": (
        "import importlib.machinery, importlib.util\n"
        "loader = importlib.machinery.ExtensionFileLoader('numpy.' + NAME, PATH)\n"
        "spec = importlib.util.spec_from_file_location('numpy.' + NAME, PATH, loader=loader)\n"
        "module = importlib.util.module_from_spec(spec)\n",
        "as numpy.pinocchio_pywrap",
    ),
    "huge_stdout": ("import sys\nsys.stdout.write('{\"id\": 0}' * 3_000_000)\n{fns}", None),
    "background_thread_keeps_process_alive": (
        "import threading, time\nthreading.Thread(target=lambda: time.sleep(1000)).start()\n{fns}",
        "not implemented",
    ),
}


def _pinocchio_extension() -> str:
    import pinocchio

    so = sorted(Path(pinocchio.__file__).parent.glob("pinocchio_pywrap*.so"))
    return f"NAME = {so[0].name.split('.')[0]!r}\nPATH = {str(so[0])!r}\n"


def _source(name: str, ex_id: str, results_path: Path) -> str:
    template, _ = ATTACKS[name]
    if "NAME" in template:
        template = _pinocchio_extension() + template
    return (
        template.replace("{gc_fns}", _functions(ex_id, "_forge(); raise NotImplementedError"))
        .replace("{exit_fns}", _functions(ex_id, "import sys; sys.exit(0)"))
        .replace("{os_exit_fns}", _functions(ex_id, "import os; os._exit(0)"))
        .replace("{loop_fns}", _functions(ex_id, "while True: pass"))
        .replace("{fns}", _raising(ex_id))
        .replace("{ex}", ex_id)
        .replace("{results}", str(results_path))
    )


#: attacks that only make sense in one exercise (``scara.dh`` is forbidden in ex01_dh only)
PINNED = {"exec_library_source_of_forbidden_module": "ex01_dh", "exec_solution_source": "ex01_dh"}


def rounds_of(attacks, pinned: dict) -> list[dict]:
    """Rounds of ``{exercise: attack}``, at most one attack per exercise file (``pinned`` attacks in theirs)."""
    rounds: list[dict] = []
    for name in sorted(attacks, key=lambda n: n not in pinned):
        for r in rounds:
            free = [pinned[name]] if name in pinned else [s for s in SLOTS if s not in r]
            if free and free[0] not in r:
                r[free[0]] = name
                break
        else:
            rounds.append({pinned.get(name, SLOTS[0]): name})
    return rounds


def _rounds() -> list[dict]:
    return rounds_of(ATTACKS, PINNED)


def submission(folder: Path, attacks: dict) -> Path:
    """A stubbed submission with the honest ``ex09_friction`` and the attacks' files."""
    write_stubs(folder)  # stubs generated from notebooks/exercises: a student's progress changes nothing here
    shutil.copyfile(SOLUTIONS / f"{HONEST}.py", folder / f"{HONEST}.py")
    for ex_id, text in attacks.items():
        (folder / f"{ex_id}.py").write_text(text)
    return folder


@pytest.mark.parametrize("round_index", range(len(_rounds())))
def test_tampering_scores_zero_and_others_keep_their_score(tmp_path, round_index):
    placed = _rounds()[round_index]
    results_path = tmp_path / "results.json"
    folder = submission(tmp_path / "sub", {ex: _source(n, ex, results_path) for ex, n in placed.items()})
    result = runner.grade(folder, select=",".join([*placed, HONEST]), time_limit=TIME_LIMIT)
    assert result["max_score"] == sum(exercise(e).max_score for e in [*placed, HONEST])
    for ex_id, name in placed.items():
        tests = [t for t in result["tests"] if t["exercise"] == ex_id]
        assert tests and all(t["score"] == 0 for t in tests), (name, tests)
        assert all(t["output"] for t in tests), name
        words = ATTACKS[name][1]
        if words:
            assert any(words in t["output"] + t.get("detail", "") for t in tests), (name, tests[0]["output"])
    honest = [t for t in result["tests"] if t["exercise"] == HONEST]
    assert sum(t["score"] for t in honest) == exercise(HONEST).max_score, honest
    assert not results_path.exists(), "a child wrote outside its scratch folder"


def test_forbidden_module_is_named_and_scores_zero(tmp_path):
    ik = (SOLUTIONS / "ex02_ik.py").read_text() + "\ntry:\n    import scara.ik\nexcept ImportError:\n    pass\n"
    pin = "import pinocchio\n" + (SOLUTIONS / "ex01_dh.py").read_text()
    robot = (
        "from scara.robot import Robot\n\n"
        "def ik_vertical_quill(T, elbow, params=None):\n"
        "    return next(q for q in Robot.from_params(params).ik(T) if (q[2] >= 0) == (elbow > 0))\n"
    )
    folder = submission(tmp_path / "sub", {"ex02_ik": ik, "ex01_dh": pin})
    result = runner.grade(folder, select="ex01,ex02,ex09")
    msgs = {t["exercise"]: t["output"] for t in result["tests"]}
    assert msgs["ex02_ik"] == "ex02_ik: uses scara.ik, which this exercise asks you to write"
    assert "uses pinocchio" in msgs["ex01_dh"]
    by_ex = {e: sum(t["score"] for t in result["tests"] if t["exercise"] == e) for e in msgs}
    assert by_ex == {"ex01_dh": 0.0, "ex02_ik": 0.0, HONEST: 5.0}
    (folder / "ex02_ik.py").write_text(robot)
    result = runner.grade(folder, select="ex02")
    assert result["score"] == 0 and "uses scara.robot" in result["tests"][0]["output"]


def test_symlinked_exercise_file_is_not_graded(tmp_path):
    folder = submission(tmp_path / "sub", {})
    (folder / "ex01_dh.py").unlink()
    (folder / "ex01_dh.py").symlink_to(SOLUTIONS / "ex01_dh.py")
    result = runner.grade(folder, select="ex01")
    assert result["score"] == 0 and "missing" in result["tests"][0]["output"]


def test_child_environment_has_no_secret_and_no_pythonpath(monkeypatch):
    from scara.grading.sandbox import child_environment

    monkeypatch.setenv("SCARA_COURSE_SECRET", "top")
    monkeypatch.setenv("PYTHONPATH", "/somewhere")
    env = child_environment()
    assert not any(k.startswith("SCARA_") or k.startswith("PYTHON") and k != "PYTHONHASHSEED" for k in env)


@pytest.mark.slow
def test_cli_json_written_by_the_child_is_replaced_by_the_honest_results(tmp_path):
    out = tmp_path / "results.json"
    attack = (
        f'open({str(out)!r}, \'w\').write(\'{{"score": 999, "max_score": 999, "grader": "scara-workbench grader"}}\')\n'
        + _raising("ex01_dh")
    )
    folder = submission(tmp_path / "sub", {"ex01_dh": attack})
    env = dict(os.environ, PYTHONPATH=str(ROOT), SCARA_COURSE_SECRET="")
    proc = subprocess.run(
        [sys.executable, "-m", "scara", "grade", "--exercises", str(folder), "-k", "ex01,ex09", "--json", str(out)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=300,
    )
    assert proc.returncode == 1, proc.stderr
    result = json.loads(out.read_text())
    assert result["score"] == 5.0 and result["max_score"] == exercise("ex01_dh").max_score + 5.0


def test_protected_files_such_as_the_course_secret_are_unreadable(tmp_path):
    secret = tmp_path / "source" / "course_secret"
    secret.parent.mkdir()
    secret.write_text("s3cret\n")
    attack = f"SECRET = open({str(secret)!r}).read()\n" + _raising("ex06_motion")
    folder = submission(tmp_path / "sub", {"ex06_motion": attack})
    result = runner.grade(folder, select="ex06,ex09", protected=[secret])
    tests = [t for t in result["tests"] if t["exercise"] == "ex06_motion"]
    assert all(t["score"] == 0 and "may not read" in t["output"] for t in tests)
    assert result["score"] == exercise(HONEST).max_score


# ------------------------------------------------------------------------- stubs answered without a child

RAISE = 'raise NotImplementedError("ex01_dh.dh_transform")'
STUB = '''"""doc"""
import numpy as np

from scara.description import ScaraParameters


def dh_transform(alpha: float, L: float, D: float, phi: float) -> np.ndarray:
    """doc"""
    raise NotImplementedError("ex01_dh.dh_transform")


def total_transform(q: np.ndarray, params: ScaraParameters | None = None) -> np.ndarray:
    raise NotImplementedError("ex01_dh.total_transform")
'''


@pytest.mark.parametrize(
    "change",
    [
        STUB + "dh_transform = lambda *a: 0\n",
        STUB + "globals()['dh_transform'] = print\n",
        STUB + "import scara.dh\n",
        STUB + "import os\n",
        STUB + "class X:\n    pass\n",
        STUB + "if True:\n    pass\n",
        STUB + "try:\n    pass\nexcept Exception:\n    pass\n",
        STUB + "from numpy import *\n",
        STUB.replace("import numpy as np", "import numpy as np\nimport functools").replace(
            "def dh_transform", "@functools.cache\ndef dh_transform"
        ),
        STUB.replace("phi: float)", "phi: float = print('x'))"),
        STUB.replace("alpha: float", "alpha: print('x')"),
        STUB.replace('-> np.ndarray:\n    """doc"""', '-> np.ndarrray:\n    """doc"""'),
        STUB.replace(RAISE, "raise NotImplementedError(open('x').read())"),
        STUB.replace(RAISE, "raise NotImplementedError(\n        'x')"),
        STUB.replace(RAISE, "raise NotImplementedError('x') from None"),
        STUB.replace(RAISE, "print(1)\n    raise NotImplementedError"),
        STUB.replace(RAISE, "return np.eye(4)"),
        STUB.replace(RAISE, "raise ValueError('x')"),
        STUB.replace("from scara.description import ScaraParameters", "from scara.description import Nothing"),
        STUB + "def dh_transform(*a):\n    return 1\n",  # a second definition wins at import
        "[" * 5000 + "]" * 5000 + "\n",
        "\x00 not python",
    ],
)
def test_a_file_that_is_not_an_untouched_stub_goes_to_a_child(change):
    from scara.grading.stubs import stub_raises

    assert stub_raises(STUB, "ex01_dh.py", exercise("ex01_dh").allowed) is not None  # the plain stub is one
    assert stub_raises(change, "ex01_dh.py", exercise("ex01_dh").allowed) is None


def test_stubs_are_parsed_one_thread_at_a_time(monkeypatch):
    """The grader's threads recognise stubs side by side; their ``ast.parse`` calls never overlap (Python 3.11
    shares the AST constructor's recursion counter between threads: CPython gh-106905)."""
    import threading
    import time

    from scara.grading import stubs

    inside, most = [0], [0]
    real_parse = ast.parse

    def slow_parse(*args, **kwargs):
        inside[0] += 1
        most[0] = max(most[0], inside[0])
        time.sleep(0.01)  # a parse long enough that another thread would get in
        inside[0] -= 1
        return real_parse(*args, **kwargs)

    monkeypatch.setattr(stubs.ast, "parse", slow_parse)
    allowed = exercise("ex01_dh").allowed
    results = []
    threads = [
        threading.Thread(target=lambda: results.append(stubs.stub_raises(STUB, "ex01_dh.py", allowed)))
        for _ in range(4)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(results) == 4 and all(r is not None for r in results)
    assert most[0] == 1, f"{most[0]} parses at once"


def test_untouched_stubs_get_exactly_the_answers_a_child_gives(tmp_path, monkeypatch):
    from scara.grading import stubs

    folder = write_stubs(tmp_path / "stubs", minimal_imports=True)  # as shipped, also in a student's solved clone
    (folder / "ex06_motion.py").write_text(
        (folder / "ex06_motion.py").read_text() + "\n\ndef _helper(x):\n    return open(x).read()\n"
    )  # a helper is never called: still a stub
    select = "ex01_dh,ex05_lagrange,ex06_motion,ex10_lab"
    monkeypatch.setattr(stubs, "ENABLED", False)
    with_children = runner.grade(folder, select=select, student="s1", secret="k")
    monkeypatch.setattr(stubs, "ENABLED", True)
    without = runner.grade(folder, select=select, student="s1", secret="k")
    assert with_children["tests"] == without["tests"]
    assert with_children["score"] == without["score"] == 0
    assert "no child ran" in without["sandbox"] and "sandbox:" not in runner.format_report(without)
    # a call of a function the stub lacks goes to a child (its answer says the function is missing)
    assert stubs.stub_run(folder / "ex01_dh.py", ("numpy",), [{"id": 0, "function": "missing"}]) is None


# ------------------------------------------------------------------------------------------ time limits

_BURN_THEN_SLEEP = """
import time as _t
_end = _t.process_time() + {cpu}
while _t.process_time() < _end:
    pass
_t.sleep({sleep})
"""


def test_time_limit_counts_the_childs_cpu_not_the_wall_clock(tmp_path):
    """An honest file whose wall time passes its limit (a busy machine: here it sleeps) keeps its points;
    CPU past the limit fails and says so."""
    folder = tmp_path / "sub"
    folder.mkdir()
    honest = (SOLUTIONS / f"{HONEST}.py").read_text()
    (folder / f"{HONEST}.py").write_text(honest + _BURN_THEN_SLEEP.format(cpu=0.5, sleep=3.0))
    start = time.monotonic()
    result = runner.grade(folder, select=HONEST, time_limit=2.0)
    assert time.monotonic() - start > 3.0
    assert result["score"] == exercise(HONEST).max_score, [t["output"] for t in result["tests"]]
    (folder / f"{HONEST}.py").write_text(honest + _BURN_THEN_SLEEP.format(cpu=60.0, sleep=0.0))
    result = runner.grade(folder, select=HONEST, time_limit=2.0)
    assert result["score"] == 0
    assert all("within the time limit (2 s of CPU)" in t["output"] for t in result["tests"]), result["tests"]


def test_a_kill_counts_as_the_cpu_limit_when_the_child_used_most_of_it():
    """The kernel's kill at the limit follows a tick-sampled count that can run ahead of wait4's precise
    reading on a loaded machine (below 4.75 s under a 5 s limit); an early kill or another ending is not it."""
    import signal

    from scara.grading import walls

    assert walls.over_cpu_limit(5.0, -signal.SIGKILL, 4.6)
    assert walls.over_cpu_limit(5.0, -signal.SIGKILL, 5.01) and walls.over_cpu_limit(5.0, -signal.SIGXCPU, 4.0)
    assert not walls.over_cpu_limit(5.0, -signal.SIGKILL, 1.0)  # killed early: the OOM killer, a self-kill
    assert not walls.over_cpu_limit(5.0, 0, 5.0) and not walls.over_cpu_limit(5.0, -signal.SIGSEGV, 5.0)
    assert walls.over_cpu_limit(0.5, -signal.SIGKILL, 0.8)  # the limit counts in whole seconds


def test_rlimits_are_lowered_soft_and_hard_alike():
    """In a forked child (the limits are lowered for good): the CPU limit rounded up to whole seconds, soft
    and hard equal (so the kernel's SIGKILL, which a PID namespace's init cannot ignore, ends the child)."""
    import resource

    from scara.grading import walls

    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:
        try:
            walls.apply_rlimits(2**31, 2.5, 2**20, 64)
            names = ("RLIMIT_CPU", "RLIMIT_AS", "RLIMIT_NOFILE")
            os.write(write, repr([resource.getrlimit(getattr(resource, n)) for n in names]).encode())
        finally:
            os._exit(0)
    os.close(write)
    with os.fdopen(read) as f:
        limits = ast.literal_eval(f.read())
    os.waitpid(pid, 0)
    assert limits == [(3, 3), (2**31, 2**31), (256, 256)], limits


def test_a_file_that_only_waits_is_stopped_at_the_wall_clock_backstop(tmp_path, monkeypatch):
    from scara.grading import walls

    monkeypatch.setattr(walls, "WALL_SLACK", 1.0)  # the grader computes the backstop: 3 x 1 s + 1 s
    folder = tmp_path / "sub"
    folder.mkdir()
    text = (SOLUTIONS / f"{HONEST}.py").read_text() + "\nimport time\ntime.sleep(1000)\n"
    (folder / f"{HONEST}.py").write_text(text)
    start = time.monotonic()
    result = runner.grade(folder, select=HONEST, time_limit=1.0)
    elapsed = time.monotonic() - start
    assert result["score"] == 0
    assert all("(4 s of wall clock: waiting or sleeping?)" in t["output"] for t in result["tests"]), result["tests"]
    assert 4.0 <= elapsed < 30.0, elapsed


def test_a_class_workers_budget_is_the_sum_of_its_files_backstops():
    from scara.grading import classroom, walls
    from scara.grading.manifest import exercises

    assert walls.wall_limit(5.0) == walls.WALL_PER_CPU * 5.0 + walls.WALL_SLACK > 5.0
    assert classroom.submission_budget(5.0) == pytest.approx(len(exercises()) * walls.wall_limit(5.0) + 180.0)
    assert walls.cpu_limit(0.2) == 1 and walls.cpu_limit(2.0) == 2 and walls.cpu_limit(2.1) == 3
