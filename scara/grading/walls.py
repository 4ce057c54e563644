"""The kernel's walls around one exercise child: another uid, rlimits, Landlock, seccomp, namespaces.

This module is loaded by path in the fork server (:mod:`scara.grading.forkserver`) and in the
grader (``scara grade --check-sandbox``); it imports only the standard library (and ``pyseccomp``, a
ctypes layer over the system's libseccomp, when it is installed). :func:`apply_walls` runs in the
forked child *before* any byte of the student's file, in this order:

1. mounts (mount namespace: a private ``/proc`` of the child's own PID namespace);
2. rlimits (``RLIMIT_AS``/``DATA``, ``CPU``, ``FSIZE``, ``NOFILE``, ``NPROC``, ``CORE`` 0), lowered hard;
3. ``PR_SET_NO_NEW_PRIVS``;
4. root only: ``setgroups([])``, ``setresgid``, ``setresuid`` to a fresh unprivileged uid (checked);
5. Landlock: read-only the interpreter, the standard library, numpy (scipy if allowed) and the
   package files the exercise may use; read-write its scratch folder only; TCP bind/connect refused
   (ABI >= 4); signals and abstract unix sockets scoped to the child (ABI >= 6);
6. seccomp: no new process except threads, no exec, ptrace, pidfd, mknod/mkfifo, sockets, signals or
   prlimit for other processes, no namespace, mount, io_uring, bpf or keyring calls.

Each step reports ``granted`` or why it was refused; the guarantees rest on :data:`REQUIRED`.
Landlock is driven by a small ctypes layer of our own (three syscalls; the PyPI packages lack the ABI
4-6 features); seccomp by ``pyseccomp``.
"""

from __future__ import annotations

import ctypes
import errno
import math
import os
import resource
import signal
import sys

#: the layers the guarantees rest on (``--class`` and ``--gradescope`` refuse to run without them)
REQUIRED = ("uid", "rlimits", "landlock", "seccomp")
#: what each layer stops (printed by ``scara grade --check-sandbox``)
STOPS = {
    "uid": "reading the course secret, results, other submissions and /proc/<grader>/*; writing the package",
    "rlimits": "memory and CPU bombs, huge files, fd and thread bombs (NPROC bites for the non-root uid)",
    "landlock": "reading anything but the interpreter, numpy/scipy and the allowed package files (forbidden "
    "modules, solutions, classmates); writing outside the scratch folder, also through dir_fd and symlinks",
    "landlock-scopes": "signals to the grader and connecting to abstract unix sockets outside the child",
    "landlock-net": "TCP bind and connect",
    "seccomp": "fork/vfork/clone (threads only), exec, ptrace, pidfd, prlimit/kill of other pids, sockets, "
    "mknod/mkfifo, unshare/mount, io_uring, bpf, System V IPC and POSIX message queues",
    "pid-namespace": "seeing or signalling any process outside the child; a process outliving the child",
    "net-namespace": "any network (only a down loopback)",
    "mount-namespace": "the host's /proc (a private /proc shows the child only)",
    "ipc-namespace": "System V shared memory and semaphores of other processes",
}
HOW_TO_GET = {
    "uid": "run the grader as root (Gradescope does; locally: sudo)",
    "rlimits": "run on Linux",
    "landlock": "a Linux kernel >= 5.13 with Landlock enabled (lsm=...,landlock; in Docker a seccomp profile that "
    "allows landlock_* syscalls)",
    "seccomp": "Linux with libseccomp2 (apt-get install libseccomp2) and the pinned pyseccomp",
}

_libc = ctypes.CDLL(None, use_errno=True) if sys.platform.startswith("linux") else None

# ------------------------------------------------------------------------------------------ Landlock

_SYS_LANDLOCK = {"x86_64": (444, 445, 446), "aarch64": (444, 445, 446), "riscv64": (444, 445, 446)}
_CREATE_RULESET_VERSION = 1
_RULE_PATH_BENEATH = 1
_FS = {  # LANDLOCK_ACCESS_FS_* and the ABI that introduced them
    "execute": (1 << 0, 1),
    "write_file": (1 << 1, 1),
    "read_file": (1 << 2, 1),
    "read_dir": (1 << 3, 1),
    "remove_dir": (1 << 4, 1),
    "remove_file": (1 << 5, 1),
    "make_char": (1 << 6, 1),
    "make_dir": (1 << 7, 1),
    "make_reg": (1 << 8, 1),
    "make_sock": (1 << 9, 1),
    "make_fifo": (1 << 10, 1),
    "make_block": (1 << 11, 1),
    "make_sym": (1 << 12, 1),
    "refer": (1 << 13, 2),
    "truncate": (1 << 14, 3),
    "ioctl_dev": (1 << 15, 5),
}
_FILE_RIGHTS = ("execute", "write_file", "read_file", "truncate", "ioctl_dev")
_NET_ALL = 1 | 2  # BIND_TCP | CONNECT_TCP (ABI 4)
_SCOPE_ALL = 1 | 2  # ABSTRACT_UNIX_SOCKET | SIGNAL (ABI 6)


class _RulesetAttr(ctypes.Structure):
    _fields_ = [
        ("handled_access_fs", ctypes.c_uint64),
        ("handled_access_net", ctypes.c_uint64),
        ("scoped", ctypes.c_uint64),
    ]


class _PathBeneath(ctypes.Structure):
    _pack_ = 1
    _fields_ = [("allowed_access", ctypes.c_uint64), ("parent_fd", ctypes.c_int32)]


def _landlock_syscalls():
    import platform

    return _SYS_LANDLOCK.get(platform.machine())


def landlock_abi() -> int:
    """The Landlock ABI version the kernel grants (0: none), e.g. 7 on Linux 6.15."""
    numbers = _landlock_syscalls()
    if _libc is None or numbers is None:
        return 0
    v = _libc.syscall(numbers[0], None, ctypes.c_size_t(0), ctypes.c_uint32(_CREATE_RULESET_VERSION))
    return max(int(v), 0)


def _rights(abi: int, names=None) -> int:
    return sum(bit for name, (bit, since) in _FS.items() if since <= abi and (names is None or name in names))


def apply_landlock(read_only, read_write, abi: int | None = None) -> dict:
    """Restrict this process (and its threads to come) to reading ``read_only`` and writing ``read_write``.

    Returns ``{"landlock": "granted (ABI n)" | reason, "landlock-scopes": ..., "landlock-net": ...}``.
    Paths that do not exist are skipped; a file gets only file rights; ``folder/.`` gets the right to
    list ``folder`` (and the folders below it), not to read its files.
    """
    abi = landlock_abi() if abi is None else abi
    if abi <= 0:
        return {"landlock": "refused: the kernel has no Landlock (or it is disabled)"}
    create, add_rule, restrict = _landlock_syscalls()
    attr = _RulesetAttr(_rights(abi), _NET_ALL if abi >= 4 else 0, _SCOPE_ALL if abi >= 6 else 0)
    size = 24 if abi >= 6 else 16 if abi >= 4 else 8
    fd = _libc.syscall(create, ctypes.byref(attr), ctypes.c_size_t(size), ctypes.c_uint32(0))
    if fd < 0:
        return {"landlock": f"refused: landlock_create_ruleset: {os.strerror(ctypes.get_errno())}"}
    try:
        ro = _rights(abi, ("execute", "read_file", "read_dir"))
        rw = _rights(abi)
        for paths, access in ((read_only, ro), (read_write, rw)):
            for path in paths:
                try:
                    pfd = os.open(path, os.O_PATH | os.O_CLOEXEC)
                except OSError:
                    continue
                try:
                    allowed = access
                    if path.endswith("/."):  # the folder's listing only, none of its files
                        allowed = _rights(abi, ("read_dir",))
                    elif not os.path.isdir(f"/proc/self/fd/{pfd}"):
                        allowed &= _rights(abi, _FILE_RIGHTS)
                    rule = _PathBeneath(allowed, pfd)
                    if _libc.syscall(
                        add_rule, ctypes.c_int(fd), ctypes.c_int(_RULE_PATH_BENEATH), ctypes.byref(rule), 0
                    ):
                        return {"landlock": f"refused: landlock_add_rule({path}): {os.strerror(ctypes.get_errno())}"}
                finally:
                    os.close(pfd)
        if _libc.prctl(38, 1, 0, 0, 0):  # PR_SET_NO_NEW_PRIVS (needed without CAP_SYS_ADMIN)
            return {"landlock": f"refused: no_new_privs: {os.strerror(ctypes.get_errno())}"}
        if _libc.syscall(restrict, ctypes.c_int(fd), ctypes.c_uint32(0)):
            return {"landlock": f"refused: landlock_restrict_self: {os.strerror(ctypes.get_errno())}"}
    finally:
        os.close(fd)
    return {
        "landlock": f"granted (ABI {abi})",
        "landlock-net": "granted" if abi >= 4 else f"refused: needs Landlock ABI 4 (kernel has {abi})",
        "landlock-scopes": "granted" if abi >= 6 else f"refused: needs Landlock ABI 6 (kernel has {abi})",
    }


# ------------------------------------------------------------------------------------------ seccomp

_CLONE_THREAD = 0x00010000
#: denied outright (EPERM); names libseccomp does not know on this system are skipped
_DENIED = (
    "fork vfork execve execveat ptrace process_vm_readv process_vm_writev kcmp pidfd_open pidfd_getfd "
    "pidfd_send_signal tkill mknod mknodat socket unshare setns mount umount2 pivot_root chroot move_mount "
    "open_tree fsopen fsmount fsconfig fspick mount_setattr io_uring_setup io_uring_enter io_uring_register bpf "
    "perf_event_open userfaultfd keyctl add_key request_key name_to_handle_at open_by_handle_at kexec_load "
    "kexec_file_load init_module finit_module delete_module reboot swapon swapoff acct quotactl syslog "
    "process_madvise "
    # kernel objects that outlive the child and are shared by name, not by path (no Landlock rule covers
    # them; the IPC namespace hides them only where the kernel grants it): System V IPC, POSIX queues
    "shmget shmat shmctl shmdt msgget msgsnd msgrcv msgctl semget semop semtimedop semctl "
    "mq_open mq_unlink mq_timedsend mq_timedreceive mq_notify mq_getsetattr"
).split()


#: libseccomp by its soname: the dynamic loader finds it (ld.so.cache, the default folders) without a
#: subprocess; ``ctypes.util.find_library`` (which pyseccomp calls) runs ``/sbin/ldconfig -p`` instead
SECCOMP_LIBRARY = "libseccomp.so.2"
_seccomp_state: list = []  # [reason or None] once tried in this process (inherited by every forked child)


def _import_pyseccomp() -> str | None:
    """Load :data:`SECCOMP_LIBRARY` and import pyseccomp over it; ``None`` or why it failed (one line)."""
    try:
        ctypes.CDLL(SECCOMP_LIBRARY)
    except OSError as exc:
        return (
            f"refused: the system library {SECCOMP_LIBRARY} could not be loaded ({exc}); "
            "install it (Debian/Ubuntu: apt-get install libseccomp2; Fedora: dnf install libseccomp)"
        )
    from ctypes import util

    find = util.find_library
    # pyseccomp resolves its libraries at import through find_library, i.e. a subprocess (ldconfig), which
    # fails silently when the process cannot fork (load, a pids limit, no /sbin/ldconfig) and then makes
    # pyseccomp raise "Unable to find libseccomp". Hand it the names instead: libseccomp by soname, and
    # None for the C library (ctypes.CDLL(None): this process's own symbols, which include libc's free()).
    names = {"seccomp": SECCOMP_LIBRARY, "c": None}
    util.find_library = lambda name: names[name] if name in names else find(name)
    try:
        import pyseccomp  # noqa: F401
    except ImportError as exc:
        return f"refused: the pinned pyseccomp is not installed ({exc}; pip install -r requirements-grading.lock)"
    except Exception as exc:  # RuntimeError of pyseccomp, OSError of ctypes
        return f"refused: pyseccomp could not load {SECCOMP_LIBRARY} ({type(exc).__name__}: {exc})"
    finally:
        util.find_library = find
    return None


def load_seccomp() -> str | None:
    """Load libseccomp and pyseccomp once in this process: ``None`` if a filter can be loaded, else why not.

    The fork server calls it before its first child, while the whole file system is still readable; a
    child inherits the outcome and never tries again behind its walls (where nothing can be executed).
    """
    if not _seccomp_state:
        if not sys.platform.startswith("linux"):
            _seccomp_state.append("refused: seccomp is Linux only")
        else:
            _seccomp_state.append(_import_pyseccomp())
    return _seccomp_state[0]


def _seccomp_filter(me: int):
    """The child's filter (pyseccomp): default allow, :data:`_DENIED` EPERM, signals only to pid ``me``."""
    import pyseccomp as seccomp

    eperm = seccomp.ERRNO(errno.EPERM)
    f = seccomp.SyscallFilter(seccomp.ALLOW)
    for name in _DENIED:
        try:
            f.add_rule(eperm, name)
        except (OSError, ValueError, RuntimeError):
            continue
    # threads only: clone without CLONE_THREAD is a new process; clone3 hides its flags in memory,
    # so it reports ENOSYS and the C library falls back to clone
    f.add_rule(eperm, "clone", seccomp.Arg(0, seccomp.MASKED_EQ, _CLONE_THREAD, 0))
    with _suppress():
        f.add_rule(seccomp.ERRNO(errno.ENOSYS), "clone3")
    # signals and limits: this process only
    for name in ("kill", "tgkill", "rt_sigqueueinfo", "rt_tgsigqueueinfo"):
        f.add_rule(eperm, name, seccomp.Arg(0, seccomp.NE, me))
    f.add_rule(eperm, "prlimit64", seccomp.Arg(0, seccomp.NE, 0))
    f.add_rule(eperm, "socketpair", seccomp.Arg(0, seccomp.NE, 1))  # AF_UNIX pairs only (no address)
    return f


#: pids that cannot exist (pid_max <= 2**22) stand for the child's own in the precompiled program
_PID_MARKS = (0x7FFFFF37, 0x7FFFFF3B)
_compiled: list = []  # [BPF program with _PID_MARKS[0] for the pid] once compiled (see compile_seccomp)


def _bpf(me: int) -> bytes:
    import tempfile

    with tempfile.TemporaryFile() as fh:
        _seccomp_filter(me).export_bpf(fh)
        fh.seek(0)
        return fh.read()


def _with_pid(program: bytes, mark: int, pid: int) -> bytes:
    """``program`` (8-byte ``struct sock_filter``: u16 code, u8 jt, u8 jf, u32 k) with every k == mark set to pid."""
    out = bytearray(program)
    for i in range(0, len(out) - 7, 8):
        if int.from_bytes(out[i + 4 : i + 8], sys.byteorder) == mark:
            out[i + 4 : i + 8] = pid.to_bytes(4, sys.byteorder)
    return bytes(out)


def compile_seccomp() -> str | None:
    """In the fork server, once: compile the child's filter to BPF with a mark for its pid (libseccomp's
    compiler takes ~4 ms per child otherwise). Used only if marking is exact here: the program compiled
    for pid P equals both marked programs with P put in. ``None``, or why the children compile their own."""
    if load_seccomp() is not None:
        return "no libseccomp"
    try:
        marked = [_bpf(m) for m in _PID_MARKS]
        probe = os.getpid()
        direct = _bpf(probe)
    except Exception as exc:  # the children compile their own filter (same rules)
        return f"{type(exc).__name__}: {exc}"
    if len(direct) % 8 or any(_with_pid(p, m, probe) != direct for p, m in zip(marked, _PID_MARKS, strict=True)):
        return "the compiled program does not mark the pid exactly"
    _compiled.append(marked[0])
    return None


class _SockFprog(ctypes.Structure):
    _fields_ = (("len", ctypes.c_ushort), ("filter", ctypes.c_void_p))


def apply_seccomp() -> dict:
    """Load the child's syscall filter (default allow; the calls of :data:`_DENIED` fail with EPERM)."""
    reason = load_seccomp()
    if reason:
        return {"seccomp": reason}
    me = os.getpid()
    if _compiled and _libc is not None:  # the fork server's program, this pid put in; no_new_privs is set
        program = ctypes.create_string_buffer(_with_pid(_compiled[0], _PID_MARKS[0], me))
        prog = _SockFprog(len(program.raw) // 8, ctypes.cast(program, ctypes.c_void_p))
        zero = ctypes.c_ulong(0)
        if _libc.prctl(22, ctypes.c_ulong(2), ctypes.byref(prog), zero, zero) == 0:  # PR_SET_SECCOMP, MODE_FILTER
            return {"seccomp": "granted"}
    _seccomp_filter(me).load()
    return {"seccomp": "granted"}


class _suppress:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return exc[0] is not None and issubclass(exc[0], (OSError, ValueError, RuntimeError))


# ------------------------------------------------------------------------------------------ rlimits, uid

#: The wall clock a child may take per second of its CPU limit, and on top. A limit in wall seconds
#: would fail honest files on a busy machine: the children of one grading run, the other graders of a
#: class and everything else on the host share the cores, so the time limit is the child's own CPU
#: time (``RLIMIT_CPU``) and the wall clock is only the backstop for a child that waits or sleeps.
WALL_PER_CPU = 3.0
WALL_SLACK = 10.0  # [s]


def cpu_limit(time_limit: float) -> int:
    """``RLIMIT_CPU`` of a child [whole s]: ``time_limit`` rounded up (the kernel counts whole seconds)."""
    return max(1, math.ceil(float(time_limit)))


#: how the backstop reads in help texts
WALL_RULE = f"wall clock: {WALL_PER_CPU:g} x + {WALL_SLACK:g} s"


def wall_limit(time_limit: float) -> float:
    """The wall-clock backstop [s] of a child whose CPU limit is ``time_limit`` seconds."""
    return WALL_PER_CPU * float(time_limit) + WALL_SLACK


#: The share of its CPU limit a SIGKILLed child must have used for the kill to count as the limit's.
CPU_KILL_SHARE = 0.75


def over_cpu_limit(time_limit: float, status: int, cpu: float) -> bool:
    """Whether a child that ended with exit ``status`` after ``cpu`` seconds was stopped by its CPU limit.

    The kernel sends SIGKILL (soft and hard limit are equal) the tick its CPU count (the tick-sampled user +
    system time) reaches the limit; ``cpu`` is ``wait4``'s reading (the scheduler's precise time), which is
    less at that moment, the more so the busier the machine. Measured for an endless loop under a 5 s limit:
    4.87-4.92 s on a quiet machine, down to 4.78 s beside two running test suites, and below 4.75 s (the old
    margin of 0.25 s) in the suites' own runs. So a SIGKILL that the monitor did not send counts as the CPU
    limit's once the child used :data:`CPU_KILL_SHARE` of it. (A soft limit below the hard one would not tell
    more: its SIGXCPU is ignored by the child, the init of its PID namespace.)
    """
    return status in (-signal.SIGKILL, -signal.SIGXCPU) and cpu >= CPU_KILL_SHARE * cpu_limit(time_limit)


def apply_rlimits(memory: int, cpu_seconds: float, file_bytes: int, nproc: int, nofile: int = 256) -> dict:
    """Lower soft and hard limits of this process (a limit can be lowered, never raised).

    Every limit is tried; the report names those the system refused (macOS refuses ``RLIMIT_AS``).
    """
    cpu = cpu_limit(cpu_seconds)
    refused = []
    for name, value in (
        ("RLIMIT_AS", memory),
        ("RLIMIT_DATA", memory),
        ("RLIMIT_CPU", cpu),
        ("RLIMIT_FSIZE", file_bytes),
        ("RLIMIT_NOFILE", nofile),
        ("RLIMIT_NPROC", nproc),
        ("RLIMIT_CORE", 0),
    ):
        res = getattr(resource, name, None)
        try:
            _soft, hard = resource.getrlimit(res)
            v = value if hard == resource.RLIM_INFINITY else min(value, hard)
            resource.setrlimit(res, (v, v))
        except (OSError, ValueError, TypeError):
            refused.append(name)
    return {"rlimits": f"refused: {', '.join(refused)}" if refused else "granted"}


def drop_privileges(uid: int | None) -> dict:
    """Root: become ``uid``/``uid`` with no supplementary groups (and check it stuck)."""
    if os.getuid() != 0:
        return {"uid": f"refused: the grader is not root (runs as uid {os.getuid()})"}
    if uid is None:
        return {"uid": "refused: no uid given"}
    try:
        os.setgroups([])
        os.setresgid(uid, uid, uid)
        os.setresuid(uid, uid, uid)
    except OSError as exc:
        return {"uid": f"refused: {exc}"}
    if os.getresuid() != (uid, uid, uid) or os.getresgid() != (uid, uid, uid) or os.getgroups():
        os._exit(70)  # never run student code with privileges left
    return {"uid": f"granted (uid {uid})"}


def set_parent_death_signal() -> None:
    """SIGKILL this process when its parent dies (reset by a uid change: call after :func:`drop_privileges`)."""
    if _libc is not None:
        _libc.prctl(1, 9, 0, 0, 0)  # PR_SET_PDEATHSIG, SIGKILL


# ------------------------------------------------------------------------------------------ namespaces

NAMESPACES = {
    "pid-namespace": 0x20000000,
    "net-namespace": 0x40000000,
    "mount-namespace": 0x00020000,
    "ipc-namespace": 0x08000000,
}


def unshare_namespaces(wanted=tuple(NAMESPACES)) -> dict:
    """Enter new namespaces (the PID namespace applies to the next child of this process)."""
    report = {}
    for name, flag in NAMESPACES.items():
        if name not in wanted:
            report[name] = "off (switched off)"
            continue
        if _libc is None:
            report[name] = "refused: Linux only"
        elif os.getuid() != 0:
            report[name] = "refused: needs root (user namespaces are not used)"
        elif _libc.unshare(flag):
            report[name] = f"refused: {os.strerror(ctypes.get_errno())}"
        else:
            report[name] = "granted"
    return report


def mount_private_proc() -> str:
    """In a new mount (and PID) namespace: make mounts private and mount a /proc of this PID namespace."""
    _libc.mount.argtypes = (ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_ulong, ctypes.c_void_p)
    ms_rec, ms_private = 16384, 1 << 18
    if _libc.mount(None, b"/", None, ms_rec | ms_private, None):
        return f"refused: making / private: {os.strerror(ctypes.get_errno())}"
    if _libc.mount(b"proc", b"/proc", b"proc", 2 | 4 | 8, None):  # nosuid, nodev, noexec
        return f"refused: mounting /proc: {os.strerror(ctypes.get_errno())}"
    return "granted"


def closed_folders(paths) -> list[list]:
    """``[[folder, [entries]], ...]``: the folders above ``paths`` that other users cannot pass through
    (e.g. ``/root``, mode 700, above a pyenv Python), each with its entries on the way to ``paths``,
    shallowest first. Computed once by the grader (:func:`expose_paths` mounts them in each child).
    """
    modes: dict[str, int] = {}
    covers: dict[str, set[str]] = {}
    for path in paths:
        parts = os.path.abspath(path).strip("/").split("/")
        current = "/"
        for name in parts[:-1] if len(parts) > 1 else []:
            if current not in modes:
                try:
                    modes[current] = os.stat(current).st_mode
                except OSError:
                    modes[current] = 0o777
            if not modes[current] & 0o001:
                covers.setdefault(current, set()).add(name)
            current = os.path.join(current, name)
    return [[f, sorted(n)] for f, n in sorted(covers.items(), key=lambda kv: (kv[0].count("/"), kv[0]))]


def expose_paths(covers) -> str:
    """In the child's mount namespace: make the paths behind ``covers`` (:func:`closed_folders`) reachable
    for another uid. Each closed folder is covered by an empty tmpfs holding only bind mounts of the
    entries on the way: the rest of it stays hidden.
    """
    _libc.mount.argtypes = (ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_ulong, ctypes.c_void_p)
    ms_bind, ms_rec, ms_nosuid, ms_nodev = 4096, 16384, 2, 4
    for folder, names in covers:
        keep = {}
        for name in names:
            try:
                keep[name] = os.open(os.path.join(folder, name), os.O_PATH)
            except OSError:
                continue
        if _libc.mount(b"tmpfs", folder.encode(), b"tmpfs", ms_nosuid | ms_nodev, b"mode=0755,size=1m"):
            return f"refused: covering {folder}: {os.strerror(ctypes.get_errno())}"
        for name, fd in keep.items():
            target = os.path.join(folder, name)
            if os.path.isdir(f"/proc/self/fd/{fd}"):
                os.mkdir(target)
            else:
                os.close(os.open(target, os.O_CREAT | os.O_WRONLY, 0o644))
            if _libc.mount(f"/proc/self/fd/{fd}".encode(), target.encode(), None, ms_bind | ms_rec, None):
                return f"refused: bind {target}: {os.strerror(ctypes.get_errno())}"
            os.close(fd)
    return "granted"


def missing(report: dict) -> list[str]:
    """The layers of :data:`REQUIRED` that ``report`` does not show granted."""
    return [name for name in REQUIRED if not str(report.get(name, "")).startswith("granted")]


def apply_walls(job: dict, namespaces: dict) -> dict:
    """Apply every wall to this (forked, not yet student) process; return ``{layer: granted | reason}``.

    ``job`` holds ``uid``, ``scratch``, ``read_only``, ``cover`` (:func:`closed_folders`), ``memory``,
    ``time_limit``, ``file_bytes``, ``nproc`` and ``off`` (layers switched off, for tests and
    --insecure). ``namespaces`` is what the monitor's :func:`unshare_namespaces` granted.
    """
    off = set(job.get("off", ()))
    report = dict(namespaces)
    mount_ns = str(namespaces.get("mount-namespace", "")).startswith("granted")
    if "mount-namespace" in off:  # unshared only to reach the interpreter (see expose_paths), no private /proc
        report["mount-namespace"] = "off (switched off)"
    elif mount_ns and str(namespaces.get("pid-namespace", "")).startswith("granted"):
        report["mount-namespace"] = mount_private_proc()
    root = os.getuid() == 0
    drop = root and "uid" not in off
    covers = job.get("cover", [])
    if drop and covers:
        if mount_ns:
            exposed = expose_paths(covers)
            if exposed != "granted":
                report["mount-namespace"] = exposed
        else:  # another uid could not even start: stay root (and say so)
            report["uid"] = f"refused: {covers[0][0]} is closed to other users and there is no mount namespace"
            drop = False
    nproc = job["nproc"] if drop else job["nproc"] + _user_tasks()
    report.update(apply_rlimits(job["memory"], job["time_limit"], job["file_bytes"], nproc))
    if _libc is not None:
        _libc.prctl(38, 1, 0, 0, 0)  # PR_SET_NO_NEW_PRIVS
    if "uid" in off:
        report["uid"] = "off (switched off)"
    elif drop or not root:
        report.update(drop_privileges(job.get("uid")))
    set_parent_death_signal()
    if "landlock" in off:
        report["landlock"] = "off (switched off)"
    else:
        report.update(apply_landlock([*job["read_only"], "/dev/zero"], [job["scratch"], "/dev/null"]))
    report.update({"seccomp": "off (switched off)"} if "seccomp" in off else apply_seccomp())
    return report


def _user_tasks() -> int:
    """Processes and threads of this uid (RLIMIT_NPROC counts them all; 0 without /proc)."""
    uid, n = os.getuid(), 0
    try:
        entries = os.listdir("/proc")
    except OSError:
        return 0
    for d in entries:
        if d.isdigit():
            try:
                if os.stat(f"/proc/{d}").st_uid == uid:
                    n += len(os.listdir(f"/proc/{d}/task"))
            except OSError:
                continue
    return n
