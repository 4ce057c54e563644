"""Jerk-limited point-to-point motion (course task 9): the seven-phase profile, synchronised PTP, Ruckig.

The seven phases of a rest-to-rest move over a distance ``D > 0`` with limits ``v_max, a_max, j_max``::

    phase      1        2          3        4        5        6          7
    jerk     +j_max     0        -j_max     0      -j_max     0        +j_max
    meaning  jerk up  const. acc  jerk down cruise  jerk down const. dec jerk up

Every profile of this module is fixed by its *peak velocity* ``v`` (``0 < v <= v_max``):
the jerk phases last ``t_j = min(a_max/j_max, sqrt(v/j_max))`` (so the peak acceleration is
``a_p = j_max·t_j``), the constant-acceleration phases ``t_a = v/a_p - t_j`` and the cruise
``t_v = D/v - (2·t_j + t_a)``. The case analysis of the course follows:

* the minimum-time peak velocity is ``v_max`` if the move is long enough to cruise, otherwise the
  velocity at which ``t_v = 0``;
* ``a_max`` is reached (``t_a > 0``) only if that peak velocity exceeds ``a_max²/j_max``.

Case names (:attr:`Profile.case`): ``"both_limits_reached"`` (a_max and v_max reached),
``"a_max_not_reached"`` (v_max reached, a_max not), ``"v_max_not_reached"`` (a_max reached,
v_max not), ``"no_limit_reached"`` (neither) and ``"zero_distance"``.

Synchronisation ("stretch to a longer duration keeping the limits"): of the many profiles of a
given duration ``T`` we pick the family above with a *reduced peak velocity* ``v < v_max`` and
unchanged ``a_max``, ``j_max`` (same family as Ruckig's time synchronisation for rest-to-rest
moves). The duration ``T(v) = D/v + v/a_max + a_max/j_max`` (if ``v >= a_max²/j_max``) or
``T(v) = D/v + 2·sqrt(v/j_max)`` (otherwise) decreases strictly with ``v`` wherever the cruise
exists, so every ``T`` at or above the minimum has exactly one ``v``: the quadratic root in the
first branch, the small root of a cubic in ``sqrt(v)`` in the second. A stretched profile
therefore cruises below ``v_max`` and its case reads ``"v_max_not_reached"`` or ``"no_limit_reached"``.

Comparison with Ruckig (``tests/test_trajectory_ruckig.py``): Ruckig synchronises to the largest
of the joints' minimum durations unless that duration falls into a *blocked interval* of another
joint (a range of durations no profile can realise, which appears for moves starting or ending in
motion). Rest-to-rest moves have none, since ``T(v)`` above covers every duration from the
minimum up, so Ruckig's synchronised duration equals ours. For course-like limits its
synchronised profiles of the faster joints are the same reduced-velocity profiles (positions
agree to ~1e-13); over limits spanning five decades it picks, in ~4 % of random moves, another
profile of the same duration (e.g. a lower jerk without a cruise). Ruckig also refuses
synchronised moves longer than 7.6e3 s and its synchronisation step can fail for very long
stretches; this module has no such limits. One more difference: Ruckig takes a distance of at
most about ``1e-14`` (10·eps, absolute) as already reached (duration 0); we plan it like any
other move (duration ``(32·D/j_max)^(1/3)``).

Examples
--------
>>> p = seven_phase_profile(0.5, v_max=2.0, a_max=5.0, j_max=50.0)
>>> p.case, round(p.duration, 6)
('v_max_not_reached', 0.740312)
>>> [round(float(t), 6) for t in p.durations]
[0.1, 0.170156, 0.1, 0.0, 0.1, 0.170156, 0.1]
>>> s, v, a, j = p.sample([0.0, p.duration / 2, 10.0])
>>> s.round(6).tolist(), float(a[2])
([0.0, 0.25, 0.5], 0.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from scara.description import JOINT_NAMES, JOINT_UNITS, N_JOINTS, ScaraParameters
from scara.validation import as_joint_vector

CASE_BOTH_LIMITS_REACHED = "both_limits_reached"
CASE_A_MAX_NOT_REACHED = "a_max_not_reached"
CASE_V_MAX_NOT_REACHED = "v_max_not_reached"
CASE_NO_LIMIT_REACHED = "no_limit_reached"
CASE_ZERO_DISTANCE = "zero_distance"
CASES = (
    CASE_BOTH_LIMITS_REACHED,
    CASE_A_MAX_NOT_REACHED,
    CASE_V_MAX_NOT_REACHED,
    CASE_NO_LIMIT_REACHED,
    CASE_ZERO_DISTANCE,
)

#: Relative tolerance for "limit reached" and for a requested duration below the minimum by rounding only.
_REL_TOL = 1e-12


_CASE_FROM_FLAGS = {
    (True, True): CASE_BOTH_LIMITS_REACHED,
    (False, True): CASE_A_MAX_NOT_REACHED,
    (True, False): CASE_V_MAX_NOT_REACHED,
    (False, False): CASE_NO_LIMIT_REACHED,
}


def _case_from_limits_reached(a_max_reached: bool, v_max_reached: bool) -> str:
    """Return the case name of the course's analysis from the two flags."""
    return _CASE_FROM_FLAGS[(a_max_reached, v_max_reached)]


def _positive(value, name: str, allow_zero: bool = False) -> float:
    """Return ``value`` as a float if finite and > 0 (>= 0), else raise ``ValueError`` naming ``name``."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {bound}, got {value!r}")
    return x


def _read_only(arr: np.ndarray) -> np.ndarray:
    arr.flags.writeable = False
    return arr


class Profile:
    """A seven-phase jerk profile of one axis, starting at rest at ``s = 0``.

    Made by :func:`seven_phase_profile` (planning) or :func:`profile_from_phases` (given phases).

    Attributes
    ----------
    durations : ndarray, shape (7,), [s]
        Phase durations.
    jerks : ndarray, shape (7,), [unit/s³]
        Constant jerk of each phase (signs include the direction of motion).
    duration : float, [s]
        Total duration (sum of ``durations``).
    distance : float, [unit]
        Signed distance travelled (the end position relative to the start).
    case : str
        One of :data:`CASES` (see the module docstring).
    v_max, a_max, j_max : float
        The limits the profile was planned with.
    peak_velocity, peak_acceleration : float
        Largest ``|v|`` and ``|a|`` along the profile.
    boundaries : ndarray, shape (8,), [s]
        Start times of the phases and the end time (``boundaries[0] = 0``).
    """

    def __init__(self, durations, jerks, distance: float, v_max: float, a_max: float, j_max: float, case: str):
        # plain tuples here; the arrays are built on first use (planning stays a few microseconds)
        self._durations = tuple(float(x) for x in durations)
        self._jerks = tuple(float(x) for x in jerks)
        if len(self._durations) != 7 or len(self._jerks) != 7:
            raise ValueError(
                f"durations and jerks must have 7 entries, got {len(self._durations)} and {len(self._jerks)}"
            )
        self.distance = float(distance)
        self.v_max, self.a_max, self.j_max = float(v_max), float(a_max), float(j_max)
        self.case = case
        self.duration = sum(self._durations)

    @classmethod
    def _from_floats(cls, durations: tuple, jerks: tuple, distance, v_max, a_max, j_max, case) -> Profile:
        """Build without conversions or checks (inputs already 7-tuples of floats): the planner's fast path."""
        self = cls.__new__(cls)
        self._durations, self._jerks, self.distance, self.case = durations, jerks, distance, case
        self.v_max, self.a_max, self.j_max = v_max, a_max, j_max
        self.duration = sum(durations)
        return self

    @cached_property
    def durations(self) -> np.ndarray:
        """Phase durations, shape (7,), [s] (read-only)."""
        return _read_only(np.array(self._durations))

    @cached_property
    def jerks(self) -> np.ndarray:
        """Jerk of each phase, shape (7,), [unit/s³] (read-only)."""
        return _read_only(np.array(self._jerks))

    @cached_property
    def _integrated(self) -> tuple[np.ndarray, np.ndarray]:
        """Boundary times (8,) and boundary states ``[s, v, a]`` (3, 8) by exact integration of the jerk."""
        t = s = v = a = 0.0
        ts, ss, vs, as_ = [0.0], [0.0], [0.0], [0.0]
        for dt, j in zip(self._durations, self._jerks):
            s += dt * (v + dt * (a / 2 + dt * j / 6))
            v += dt * (a + dt * j / 2)
            a += dt * j
            t += dt
            ts.append(t)
            ss.append(s)
            vs.append(v)
            as_.append(a)
        return _read_only(np.array(ts)), _read_only(np.array([ss, vs, as_]))

    @property
    def boundaries(self) -> np.ndarray:
        """Start times of the phases and the end time, shape (8,), [s] (``boundaries[0] = 0``)."""
        return self._integrated[0]

    @cached_property
    def peak_velocity(self) -> float:
        """Largest ``|v|`` along the profile, [unit/s] (it occurs at a phase boundary)."""
        return float(np.abs(self._integrated[1][1]).max())

    @cached_property
    def peak_acceleration(self) -> float:
        """Largest ``|a|`` along the profile, [unit/s²] (it occurs at a phase boundary)."""
        return float(np.abs(self._integrated[1][2]).max())

    def __repr__(self) -> str:
        return (
            f"Profile(distance={self.distance:.6g}, duration={self.duration:.6g} s, case={self.case!r}, "
            f"durations={np.round(self.durations, 6).tolist()})"
        )

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Return position, velocity, acceleration and jerk at times ``t``.

        Parameters
        ----------
        t : float or array_like, [s]
            Times from the start of the move. Before 0 the axis is at rest at 0, after
            :attr:`duration` at rest at :attr:`distance`.

        Returns
        -------
        s, v, a, j : ndarrays of the shape of ``t``, [unit, unit/s, unit/s², unit/s³]
        """
        t = np.asarray(t, dtype=float)
        if np.isnan(t).any():
            raise ValueError("t must not contain NaN")
        boundaries, state = self._integrated
        k = np.clip(np.searchsorted(boundaries, t, side="right") - 1, 0, 6)
        dt = t - boundaries[k]
        j = self.jerks[k]
        s0, v0, a0 = state[0, k], state[1, k], state[2, k]
        a = a0 + j * dt
        v = v0 + dt * (a0 + dt * j / 2)
        s = s0 + dt * (v0 + dt * (a0 / 2 + dt * j / 6))
        before, after = t < 0, t >= self.duration
        rest = before | after
        s = np.where(before, 0.0, np.where(after, self.distance, s))
        v, a, j = (np.where(rest, 0.0, x) for x in (v, a, j))
        return s, v, a, j


def _durations_from_peak_velocity(distance: float, v: float, a_max: float, j_max: float) -> tuple[float, float, float]:
    """Return ``(t_j, t_a, t_v)`` of the profile with peak velocity ``v`` over ``distance > 0``."""
    if v * j_max < a_max * a_max:  # a_max not reached: triangular acceleration
        t_j, t_a = math.sqrt(v / j_max), 0.0
    else:
        t_j = a_max / j_max
        t_a = max(v / a_max - t_j, 0.0)
    t_v = max(distance / v - (2 * t_j + t_a), 0.0)
    return t_j, t_a, t_v


def _minimum_time_peak_velocity(distance: float, v_max: float, a_max: float, j_max: float) -> float:
    """Return the peak velocity of the minimum-time profile over ``distance > 0``."""
    t_j = a_max / j_max  # duration of a full jerk ramp
    if distance >= 2 * a_max * t_j * t_j:  # = 2·a³/j²: without a velocity limit, a_max would be reached
        v_free = a_max / 2 * (math.sqrt(t_j * t_j + 4 * distance / a_max) - t_j)  # root of v²/a + v·t_j = D
    else:  # D = 2·v·sqrt(v/j)
        v_free = (distance * math.sqrt(j_max) / 2) ** (2 / 3)  # no underflow of D² for tiny D
    return min(v_max, v_free)


def _stretched_peak_velocity(distance: float, duration: float, v_min_time: float, a_max: float, j_max: float) -> float:
    """Return the peak velocity ``v <= v_min_time`` of the profile lasting exactly ``duration``."""
    v_star = a_max**2 / j_max  # below it, a_max is not reached
    if v_min_time > v_star and duration <= distance / v_star + 2 * a_max / j_max:
        # T = D/v + v/a + a/j  ->  v²/a - (T - a/j)·v + D = 0, smaller root (the one with a cruise)
        b = duration - a_max / j_max
        disc = max(b * b - 4 * distance / a_max, 0.0)
        return 2 * distance / (b + math.sqrt(disc))  # = a/2·(b - sqrt(disc)), without cancellation
    # T = D/u² + 2u/sqrt(j) with u = sqrt(v), i.e. f(u) = (2u/sqrt(j) - T)·u² + D = 0. On the bracket
    # [sqrt(D/T), T·sqrt(j)/4] (f > 0 at the left end; f <= 0 at the right end, the no-cruise limit,
    # for every T above the minimum) f decreases and has exactly the root we want. The fixed point
    # u = sqrt(D/(T - 2u/sqrt(j))) contracts with rate u/(T·sqrt(j) - 2u) <= 1/2 and is exact for long
    # stretches; two of its steps start a bracketed Newton iteration. (The trigonometric formula for
    # the cubic's middle root loses all digits when u << T·sqrt(j), so it is not used.)
    sj = math.sqrt(j_max)
    lo, hi = math.sqrt(distance / duration), duration * sj / 4
    u = lo
    for _ in range(2):
        u = math.sqrt(distance / (duration - 2 * u / sj))
    for _ in range(100):
        f = (2 * u / sj - duration) * u * u + distance
        if f > 0:
            lo = u
        else:
            hi = u
        u_new = u - f / (2 * u * (3 * u / sj - duration))
        if not lo <= u_new <= hi:
            u_new = (lo + hi) / 2
        if abs(u_new - u) <= 4e-16 * u:
            u = u_new
            break
        u = u_new
    return min(u * u, v_min_time)


def seven_phase_profile(distance, v_max, a_max, j_max, duration=None) -> Profile:
    """Return the seven-phase jerk-limited rest-to-rest profile of one axis.

    Parameters
    ----------
    distance : float, [m or rad]
        Signed distance (goal minus start); zero and negative are allowed.
    v_max, a_max, j_max : float, > 0, [unit/s, unit/s², unit/s³]
        Velocity, acceleration and jerk limits (symmetric).
    duration : float or None, [s]
        ``None`` for the minimum-time profile; otherwise the profile is stretched to exactly
        this duration by lowering the peak velocity (``a_max``, ``j_max`` kept). Must not be
        shorter than the minimum duration.

    Returns
    -------
    Profile

    Raises
    ------
    ValueError
        For a non-finite distance, a limit that is not finite and positive, or a duration
        below the minimum.

    Examples
    --------
    >>> p = seven_phase_profile(-3.0, 2.0, 5.0, 50.0)
    >>> p.case, [round(float(t), 3) for t in p.durations], float(p.jerks[0])
    ('both_limits_reached', [0.1, 0.3, 0.1, 1.0, 0.1, 0.3, 0.1], -50.0)
    >>> q = seven_phase_profile(-3.0, 2.0, 5.0, 50.0, duration=3.0)
    >>> round(q.duration, 12), q.peak_velocity < 2.0
    (3.0, True)
    """
    try:
        d = float(distance)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"distance must be a number, got {distance!r}") from exc
    if not math.isfinite(d):
        raise ValueError(f"distance must be finite, got {distance!r}")
    v_max = _positive(v_max, "v_max")
    a_max = _positive(a_max, "a_max")
    j_max = _positive(j_max, "j_max")
    T = None if duration is None else _positive(duration, "duration", allow_zero=True)
    return _seven_phase_profile(d, v_max, a_max, j_max, T)


def _seven_phase_profile(d: float, v_max: float, a_max: float, j_max: float, T: float | None) -> Profile:
    """:func:`seven_phase_profile` without the input checks (floats, limits > 0, ``T`` None or >= 0)."""
    D, sign = abs(d), (1.0 if d >= 0 else -1.0)
    if D == 0.0:
        durations = (0.0, 0.0, 0.0, T or 0.0, 0.0, 0.0, 0.0)
        jerks = (j_max, 0.0, -j_max, 0.0, -j_max, 0.0, j_max)
        return Profile._from_floats(durations, jerks, 0.0, v_max, a_max, j_max, CASE_ZERO_DISTANCE)
    v = _minimum_time_peak_velocity(D, v_max, a_max, j_max)
    t_j, t_a, t_v = _durations_from_peak_velocity(D, v, a_max, j_max)
    t_min = 4 * t_j + 2 * t_a + t_v
    if not math.isfinite(t_min):
        raise ValueError(
            f"distance={d!r} with v_max={v_max:g}, a_max={a_max:g}, j_max={j_max:g} gives a duration "
            "that overflows; scale the units"
        )
    if T is not None:
        if T < t_min * (1 - _REL_TOL):
            raise ValueError(
                f"duration must be >= the minimum duration {t_min:.12g} s for distance={d:.6g} with "
                f"v_max={v_max:g}, a_max={a_max:g}, j_max={j_max:g}; got {T!r}"
            )
        if T > t_min:
            v = _stretched_peak_velocity(D, T, v, a_max, j_max)
            t_j, t_a, _ = _durations_from_peak_velocity(D, v, a_max, j_max)
            t_v = max(T - 4 * t_j - 2 * t_a, 0.0)  # the cruise takes the rest: the sum is T up to rounding
    case = _case_from_limits_reached(t_j * j_max >= a_max * (1 - _REL_TOL), v >= v_max * (1 - _REL_TOL))
    js = sign * j_max
    durations, jerks = (t_j, t_a, t_j, t_v, t_j, t_a, t_j), (js, 0.0, -js, 0.0, -js, 0.0, js)
    return Profile._from_floats(durations, jerks, d, v_max, a_max, j_max, case)


# ----------------------------------------------------------------------------- multi-axis PTP


@dataclass(frozen=True)
class MotionLimits:
    """Per-joint motion limits (symmetric), checked on construction.

    Attributes
    ----------
    v_max, a_max, j_max : tuple of float, length n, or float (the same for every joint)
        [rad/s or m/s], [rad/s² or m/s²], [rad/s³ or m/s³]; finite and > 0.

    Examples
    --------
    >>> MotionLimits.from_params().j_max
    (50.0, 50.0, 50.0, 50.0, 20.0)
    >>> MotionLimits(1.0, 2.0, [3.0, 0.0])
    Traceback (most recent call last):
    ...
    ValueError: limits.j_max[1] must be finite and > 0, got 0.0
    """

    v_max: tuple[float, ...] | float
    a_max: tuple[float, ...] | float
    j_max: tuple[float, ...] | float

    def __post_init__(self):
        for key in ("v_max", "a_max", "j_max"):
            value = getattr(self, key)
            if np.ndim(value) == 0:
                object.__setattr__(self, key, _positive(value, f"limits.{key}"))
                continue
            try:
                values = [float(x) for x in np.asarray(value, dtype=float).ravel()]
            except (TypeError, ValueError) as exc:
                raise ValueError(f"limits.{key} must be a number or a sequence of numbers, got {value!r}") from exc
            names = JOINT_NAMES if len(values) == N_JOINTS else tuple(str(i) for i in range(len(values)))
            for name, x in zip(names, values):
                _positive(x, f"limits.{key}[{name}]")
            object.__setattr__(self, key, tuple(values))

    @classmethod
    def from_params(cls, params: ScaraParameters | None = None) -> MotionLimits:
        """Return the course limits of spec task 9 (``ScaraParameters.v_max/a_max/j_max``)."""
        p = params or ScaraParameters()
        return cls(tuple(p.v_max), tuple(p.a_max), tuple(p.j_max))

    def for_joints(self, n: int) -> MotionLimits:
        """Return the limits with every field a tuple of length ``n`` (scalars repeated)."""
        out = {}
        for key in ("v_max", "a_max", "j_max"):
            value = getattr(self, key)
            if isinstance(value, float):
                value = (value,) * n
            elif len(value) != n:
                raise ValueError(f"limits.{key} must have {n} entries (one per joint), got {len(value)}")
            out[key] = value
        return MotionLimits(**out)


_COURSE_LIMITS = MotionLimits.from_params()


def _as_limits(limits, n: int) -> MotionLimits:
    if limits is None:
        if n != N_JOINTS:
            raise ValueError(f"limits must be given for {n} joints (the default course limits are for 5)")
        return _COURSE_LIMITS
    if isinstance(limits, dict):
        missing = {"v_max", "a_max", "j_max"} - set(limits)
        if missing:
            raise ValueError(f"limits must have keys v_max, a_max, j_max; missing {sorted(missing)}")
        limits = MotionLimits(limits["v_max"], limits["a_max"], limits["j_max"])
    elif not isinstance(limits, MotionLimits):
        raise ValueError(f"limits must be None, a MotionLimits or a dict with v_max, a_max, j_max; got {limits!r}")
    if isinstance(limits.v_max, tuple) and isinstance(limits.a_max, tuple) and isinstance(limits.j_max, tuple):
        if len(limits.v_max) == len(limits.a_max) == len(limits.j_max) == n:
            return limits
    return limits.for_joints(n)


class JointTrajectory:
    """A time-synchronised multi-joint rest-to-rest trajectory: one :class:`Profile` per joint.

    Attributes
    ----------
    q_start, q_goal : ndarray, shape (n,)
    profiles : tuple of Profile
        Per joint, positions relative to ``q_start``.
    duration : float, [s]
        Common duration; every joint finishes at it.
    limits : MotionLimits
    method : str
        ``"seven_phase"`` (this module) or ``"ruckig"``.
    minimum_durations : ndarray, shape (n,), [s]
        Each joint's own minimum duration (before synchronisation).
    ruckig_trajectory : ruckig.Trajectory or None
        The library's object when ``method == "ruckig"``.
    """

    def __init__(self, q_start, q_goal, profiles, limits, method, minimum_durations, ruckig_trajectory=None):
        self.q_start = np.asarray(q_start, dtype=float)
        self.q_goal = np.asarray(q_goal, dtype=float)
        self.profiles = tuple(profiles)
        self.limits = limits
        self.method = method
        self.minimum_durations = np.asarray(minimum_durations, dtype=float)
        self.ruckig_trajectory = ruckig_trajectory
        self.duration = max((p.duration for p in self.profiles), default=0.0)
        self.joint_names = JOINT_NAMES if len(self.q_start) == N_JOINTS else tuple(f"q{i}" for i in range(len(q_start)))

    def __repr__(self) -> str:
        return f"JointTrajectory(method={self.method!r}, duration={self.duration:.6g} s, joints={len(self.q_start)})"

    @property
    def phase_boundaries(self) -> np.ndarray:
        """Phase boundary times per joint, shape (n, 8), [s] (row i: 0, ends of phases 1..7)."""
        return np.stack([p.boundaries for p in self.profiles])

    def sample_with_jerk(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(q, v, a, j)``; for scalar ``t`` shapes (n,), for ``t`` of shape (m,) shapes (m, n)."""
        t_arr = np.asarray(t, dtype=float)
        if t_arr.ndim > 1:
            raise ValueError(f"t must be a scalar or have shape (m,), got shape {t_arr.shape}")
        cols = [p.sample(t_arr) for p in self.profiles]
        q, v, a, j = (np.stack([c[k] for c in cols], axis=-1) for k in range(4))
        return q + self.q_start, v, a, j

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(q, v, a)`` at ``t`` [s]: shapes (n,) for scalar ``t``, (m, n) for ``t`` of shape (m,)."""
        q, v, a, _ = self.sample_with_jerk(t)
        return q, v, a

    def jerk(self, t) -> np.ndarray:
        """Return the joint jerks at ``t`` [s], shape (n,) or (m, n)."""
        return self.sample_with_jerk(t)[3]

    def plot(self, n_samples: int = 600):
        """Return a matplotlib figure: rows position, velocity, acceleration, jerk; one column per joint.

        Phase boundaries are dotted vertical lines, the limits ``±v_max, ±a_max, ±j_max`` dashed.
        """
        import matplotlib.pyplot as plt

        t = np.linspace(0.0, self.duration, n_samples)
        data = self.sample_with_jerk(t)
        n = len(self.q_start)
        fig, axes = plt.subplots(4, n, figsize=(2.6 * n + 1, 8), sharex=True, squeeze=False)
        units = JOINT_UNITS if n == N_JOINTS else ("",) * n
        bounds = (None, self.limits.v_max, self.limits.a_max, self.limits.j_max)
        for i in range(n):
            for row, (label, power) in enumerate((("q", ""), ("v", "/s"), ("a", "/s²"), ("j", "/s³"))):
                ax = axes[row, i]
                ax.plot(t, data[row][:, i], lw=1.4)
                for tb in np.unique(self.profiles[i].boundaries):
                    ax.axvline(tb, color="0.6", ls=":", lw=0.8)
                if bounds[row] is not None:
                    for sign in (-1, 1):
                        ax.axhline(sign * bounds[row][i], color="tab:red", ls="--", lw=0.8, alpha=0.5)
                ax.grid(alpha=0.3)
                ax.set_ylabel(f"{label} [{units[i]}{power}]")
                if row == 0:
                    ax.set_title(self.joint_names[i])
                if row == 3:
                    ax.set_xlabel("t [s]")
        fig.suptitle(f"PTP ({self.method}), duration {self.duration:.4f} s; dotted: phase boundaries, dashed: limits")
        fig.tight_layout()
        return fig


def _plan_seven_phase(q_start, q_goal, limits: MotionLimits) -> JointTrajectory:
    # inputs are checked already: plan with the unchecked core, the slowest joint keeps its profile
    per_joint = list(zip((q_goal - q_start).tolist(), limits.v_max, limits.a_max, limits.j_max))
    mins = [_seven_phase_profile(d, v, a, j, None) for d, v, a, j in per_joint]
    T = max(p.duration for p in mins)
    profiles = [m if m.duration == T else _seven_phase_profile(*pj, T) for m, pj in zip(mins, per_joint)]
    return JointTrajectory(q_start, q_goal, profiles, limits, "seven_phase", [p.duration for p in mins])


def ruckig_trajectory(q_start, q_goal, limits: MotionLimits, minimum_duration: float | None = None):
    """Return Ruckig's time-synchronised rest-to-rest ``ruckig.Trajectory`` (raises ``RuntimeError`` on failure)."""
    import ruckig

    n = len(q_start)
    inp = ruckig.InputParameter(n)
    inp.current_position = [float(x) for x in q_start]
    inp.target_position = [float(x) for x in q_goal]
    inp.current_velocity = inp.current_acceleration = [0.0] * n
    inp.target_velocity = inp.target_acceleration = [0.0] * n
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = list(limits.v_max), list(limits.a_max), list(limits.j_max)
    inp.synchronization = ruckig.Synchronization.Time
    if minimum_duration is not None:
        inp.minimum_duration = float(minimum_duration)
    traj = ruckig.Trajectory(n)
    try:
        result = ruckig.Ruckig(n).calculate(inp, traj)
    except ruckig.RuckigError as exc:  # invalid input (e.g. zero limits) or a failed calculation step
        first_line = str(exc).strip().splitlines()[0].strip()
        if "limit" in first_line or "invalid" in first_line:
            raise ValueError(f"Ruckig rejected the input: {first_line}") from exc
        raise RuntimeError(
            f"Ruckig could not compute the trajectory: {first_line} (Ruckig's synchronisation can fail "
            "for very long stretches of a fast joint; method='seven_phase' has no such limit)"
        ) from exc
    except ValueError as exc:  # the binding's Result enum lacks some of the library's codes
        code = next((int(w) for w in str(exc).split() if w.lstrip("-").isdigit()), None)
        if code == -101:
            raise RuntimeError(
                "Ruckig cannot plan this move: its synchronised trajectories are limited to 7.6e3 s "
                "(ErrorTrajectoryDuration, -101); use method='seven_phase' or faster limits"
            ) from exc
        raise RuntimeError(f"Ruckig failed with result code {code} ({_RUCKIG_ERRORS.get(code, 'unknown')})") from exc
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise RuntimeError(f"Ruckig could not compute the trajectory: {result}")
    return traj


#: Ruckig's result codes (ruckig/result.hpp), some of which the Python binding cannot name.
_RUCKIG_ERRORS = {
    -1: "Error",
    -100: "ErrorInvalidInput",
    -101: "ErrorTrajectoryDuration",
    -102: "ErrorPositionalLimits",
    -104: "ErrorZeroLimits",
    -110: "ErrorExecutionTimeCalculation",
    -111: "ErrorSynchronizationCalculation",
}


def profile_from_phases(durations, jerks, v_max=None, a_max=None, j_max=None) -> Profile:
    """Return the rest-to-rest :class:`Profile` made of seven given phases (e.g. Ruckig's).

    Parameters
    ----------
    durations : array_like, shape (7,), [s]
        Phase durations, finite and >= 0.
    jerks : array_like, shape (7,), [unit/s³]
        Constant jerk of each phase, finite. Starting at rest at 0, the phases must end at rest.
    v_max, a_max, j_max : float or None
        Limits the profile was planned with (for :attr:`Profile.case`); ``None``: the profile's
        own peak values.

    Returns
    -------
    Profile
        ``distance`` is the integral of the phases.

    Examples
    --------
    >>> p = profile_from_phases([0.1, 0.3, 0.1, 1.0, 0.1, 0.3, 0.1], [50, 0, -50, 0, -50, 0, 50], 2.0, 5.0, 50.0)
    >>> round(p.distance, 12), p.case
    (3.0, 'both_limits_reached')
    """
    arrays = []
    for name, value in (("durations", durations), ("jerks", jerks)):
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} must be 7 numbers, got {value!r}") from exc
        if arr.shape != (7,) or not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be 7 finite numbers, got {value!r}")
        arrays.append(arr)
    if np.any(arrays[0] < 0):
        raise ValueError(f"durations must be >= 0, got {arrays[0].tolist()}")
    probe = Profile(arrays[0], arrays[1], 0.0, 1.0, 1.0, 1.0, CASE_ZERO_DISTANCE)
    _, state = probe._integrated
    peak_v, peak_a = probe.peak_velocity, probe.peak_acceleration
    peak_j = float(np.abs(arrays[1][arrays[0] > 0]).max(initial=0.0))
    scale = 1e-8 * (peak_v + peak_a * probe.duration) + 1e-300
    if abs(state[1, -1]) > scale or abs(state[2, -1]) > 1e-8 * (peak_a + peak_j * probe.duration) + 1e-300:
        raise ValueError(
            f"the phases must end at rest, but they end with velocity {state[1, -1]:.3g} and "
            f"acceleration {state[2, -1]:.3g} (check the signs of jerks)"
        )
    distance = float(state[0, -1])
    v_max = peak_v if v_max is None else _positive(v_max, "v_max")
    a_max = peak_a if a_max is None else _positive(a_max, "a_max")
    j_max = peak_j if j_max is None else _positive(j_max, "j_max")
    if distance == 0:
        case = CASE_ZERO_DISTANCE
    else:
        case = _case_from_limits_reached(peak_a >= a_max * (1 - 1e-9), peak_v >= v_max * (1 - 1e-9))
    return Profile(arrays[0], arrays[1], distance, v_max, a_max, j_max, case)


def _profile_from_ruckig(prof, limits: MotionLimits, i: int) -> Profile:
    """Ruckig's phases as a :class:`Profile` (what :func:`profile_from_phases` does, without its checks)."""
    distance = float(prof.p[-1] - prof.p[0])
    peak_v, peak_a = max(abs(x) for x in prof.v), max(abs(x) for x in prof.a)
    if distance == 0:
        case = CASE_ZERO_DISTANCE
    else:
        case = _case_from_limits_reached(peak_a >= limits.a_max[i] * (1 - 1e-9), peak_v >= limits.v_max[i] * (1 - 1e-9))
    return Profile(prof.t, prof.j, distance, limits.v_max[i], limits.a_max[i], limits.j_max[i], case)


def _plan_ruckig(q_start, q_goal, limits: MotionLimits) -> JointTrajectory:
    traj = ruckig_trajectory(q_start, q_goal, limits)
    profiles = [_profile_from_ruckig(prof, limits, i) for i, prof in enumerate(traj.profiles[0])]
    return JointTrajectory(q_start, q_goal, profiles, limits, "ruckig", traj.independent_min_durations, traj)


def plan_ptp(q_start, q_goal, limits=None, method: str = "seven_phase") -> JointTrajectory:
    """Return a time-synchronised jerk-limited rest-to-rest move from ``q_start`` to ``q_goal``.

    Every joint gets a seven-phase profile; the common duration is the largest of the joints'
    minimum durations and the faster joints are stretched to it (lower peak velocity, same
    ``a_max``, ``j_max``; see the module docstring). With ``method="ruckig"`` the library plans
    the same move (its profiles are stored per joint; ``ruckig_trajectory`` keeps its object).

    Parameters
    ----------
    q_start, q_goal : array_like, shape (n,), [rad, rad, rad, rad, m] for the course robot
    limits : MotionLimits, dict with keys ``v_max, a_max, j_max`` (scalars or shape (n,)), or None
        ``None``: the course limits of task 9 (``ScaraParameters``), n must be 5.
    method : {"seven_phase", "ruckig"}
        Our implementation or the Ruckig library (time synchronisation).

    Returns
    -------
    JointTrajectory

    Examples
    --------
    >>> traj = plan_ptp([0, 0, 0, 0, 0.7], [1.0, 0.5, -1.0, 0.2, 0.9])
    >>> round(traj.duration, 6), traj.profiles[0].case
    (1.0, 'both_limits_reached')
    >>> q, v, a = traj.sample([0.0, traj.duration])
    >>> q.shape, np.allclose(q[1], [1.0, 0.5, -1.0, 0.2, 0.9])
    ((2, 5), True)
    """
    if method not in ("seven_phase", "ruckig"):
        raise ValueError(f"method must be 'seven_phase' or 'ruckig', got {method!r}")
    qs = np.asarray(q_start, dtype=float) if np.ndim(q_start) == 1 else None
    n = N_JOINTS if qs is None else len(qs)
    q_start = as_joint_vector(q_start, "q_start", n=n)
    q_goal = as_joint_vector(q_goal, "q_goal", n=n)
    limits = _as_limits(limits, n)
    if method == "ruckig":
        return _plan_ruckig(q_start, q_goal, limits)
    return _plan_seven_phase(q_start, q_goal, limits)


def course_move(method: str = "seven_phase", robot=None) -> JointTrajectory:
    """Return the course move of task 9: home pose (h3 = 0.700 m) to the task-3 IK pose (first solution).

    Parameters
    ----------
    method : {"seven_phase", "ruckig"}
    robot : Robot or None
        Defaults to :func:`scara.load_robot`.
    """
    from scara.description import home_configuration, task3_pose

    if robot is None:
        from scara.robot import load_robot

        robot = load_robot()
    solutions = robot.ik(task3_pose())
    if len(solutions) == 0:
        raise RuntimeError("the task-3 pose has no IK solution within the joint limits")
    q_goal = np.asarray(solutions[0], dtype=float)
    return plan_ptp(home_configuration(0.700), q_goal, MotionLimits.from_params(robot.params), method=method)
