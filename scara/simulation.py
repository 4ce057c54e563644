"""Simulation of the dynamic model (course task 10): a joint trajectory drives the robot through a controller.

The plant is the rigid-body model of :class:`scara.robot.Robot`: joint accelerations come from
Pinocchio's articulated-body algorithm (ABA), ``a = M(q)⁻¹ (τ_joint − C(q, v) v − g(q))``, with

    τ_joint = sat(τ_motor) + Σ τ_extra(t, q, v)

where ``sat`` clips every motor torque to ``±torque_limit`` (default: the URDF effort limits,
``robot.effort_limit``) and the extra terms are hooks (friction, and later effects such as an
elastic joint or a disturbance), each a callable ``tau_extra(t, q, v) -> (5,)``.

Controllers (``controller=``), with ``e = q_ref − q`` and ``ė = v_ref − v``:

* ``"computed_torque"``: ``τ = M̂(q) (a_ref + K_d ė + K_p e) + ĥ(q, v)`` evaluated by RNEA on the
  controller's model (``controller_robot``, default the plant itself). With the exact model and no
  saturation the error obeys ``ë + K_d ė + K_p e = 0``; gains in [1/s²] and [1/s].
* ``"pd_gravity"``: ``τ = K_p e + K_d ė + ĝ(q)`` (PD with gravity compensation, no feedforward of
  the reference acceleration); gains in [N·m/rad, N/m] and [N·m·s/rad, N·s/m].

Integrators (``integrator=``), fixed step ``dt``:

* ``"rk4"`` (default): classical fourth-order Runge–Kutta on the state ``(q, v)``; the control law
  is evaluated at every stage with the reference at the stage time, i.e. a continuous-time
  controller. Global error O(dt⁴): with the exact model the computed-torque tracking error at
  1 kHz is ~1e-9 rad (tests assert < 1e-6).
* ``"rk4_zoh"``: a digital controller at ``1/dt`` with zero-order hold: the control law is
  evaluated once per step at ``t_k`` from the sampled state and the reference at ``t_k``, the torque
  is held over the step, and the plant (ABA, extra terms at every stage) is integrated over the step
  by RK4: 1 controller call + 4 ABA per step. The plant integration is fourth order (local error
  O(dt⁵), checked against ``scipy.integrate.solve_ivp`` on the same held torques); the tracking error
  is that of the sampled controller, first order in ``dt`` (1e-5 … 1e-4 rad at 1 kHz with the exact
  model and the default gains), not an integration error. About 1.4× faster than ``"rk4"``.
* ``"semi_implicit_euler"``: ``v ← v + dt·a(q, v, τ_k)``, ``q ← q + dt·v`` with the same held
  controller as ``"rk4_zoh"`` but one ABA per step (about four times cheaper than ``"rk4"``, the
  fastest: ~5 µs per step, ~200× real time on the 2-core course machine when unloaded) and first-order integration
  of the plant: the exact-model computed-torque error is ~1e-4 rad at the default gains.

``"rk4"`` stays the default: its continuous-time controller is the model of the course (``ë + K_d ė
+ K_p e = 0`` holds to 1e-9, the closed-form checks rely on it), whereas a held controller changes the
closed loop itself (a hold of ``dt`` acts like a delay of ``dt/2``). Use ``"rk4_zoh"`` to study the
1 kHz digital controller, ``"semi_implicit_euler"`` when speed matters more than accuracy.

The motor work ``W(t) = ∫ τ_motor · v dt`` and the work of the extra terms are integrated with the
same scheme, so that energy bookkeeping can be checked: ``ΔT + ΔV = W_motor + W_extra``.

Examples
--------
>>> import numpy as np
>>> import scara
>>> from scara.trajectory import plan_ptp
>>> robot = scara.load_robot()
>>> move = plan_ptp([0, 0, 0, 0, 0.7], [0.5, 0.3, -0.4, 0.2, 0.8])
>>> result = scara.simulate(robot, move)
>>> bool(np.abs(result.tracking_error).max() < 1e-6)
True
>>> result.q.shape == (len(result.t), 5)
True
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import pinocchio as pin

from scara.description import JOINT_NAMES
from scara.simulation_plots import plot_joint_torques, plot_tcp_path, plot_tracking_error  # noqa: F401 (re-exported)
from scara.validation import as_joint_vector, require_positive

CONTROLLERS = ("computed_torque", "pd_gravity")
INTEGRATORS = ("rk4", "rk4_zoh", "semi_implicit_euler")
#: Default closed-loop natural frequency [rad/s] and damping ratio of both controllers.
DEFAULT_NATURAL_FREQUENCY = 50.0
DEFAULT_DAMPING_RATIO = 1.0

TorqueTerm = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Gains:
    """Diagonal controller gains ``kp``, ``kd``: shape (5,) each (units depend on the controller)."""

    kp: np.ndarray
    kd: np.ndarray


def default_gains(robot, controller: str = "computed_torque", q=None) -> Gains:
    """Return critically damped gains with natural frequency ``DEFAULT_NATURAL_FREQUENCY``.

    ``computed_torque``: ``kp = ω²`` [1/s²], ``kd = 2ζω`` [1/s] for every joint.
    ``pd_gravity``: the same scaled by the effective inertia of each joint with the others free,
    ``m_i = 1 / (M(q)⁻¹)_ii`` (``simulate`` uses the start of the reference; default ``q``: home
    with h3 at its lower limit), i.e. ``kp_i = m_i ω²`` [N·m/rad or N/m], ``kd_i = 2ζω m_i``.
    (Scaling by ``M_ii`` instead puts closed-loop eigenvalues beyond 4000 1/s for this robot.)

    Examples
    --------
    >>> import scara
    >>> g = default_gains(scara.load_robot())
    >>> g.kp.tolist(), g.kd.tolist()
    ([2500.0, 2500.0, 2500.0, 2500.0, 2500.0], [100.0, 100.0, 100.0, 100.0, 100.0])
    """
    controller = _check_choice(controller, "controller", CONTROLLERS)
    w, zeta = DEFAULT_NATURAL_FREQUENCY, DEFAULT_DAMPING_RATIO
    scale = np.ones(robot.nq)
    if controller == "pd_gravity":
        q = np.array([0.0, 0.0, 0.0, 0.0, robot.lower[-1]]) if q is None else as_joint_vector(q, "q", robot.nq)
        scale = 1.0 / np.diag(np.linalg.inv(robot.mass_matrix(q)))
    return Gains(kp=scale * w**2, kd=scale * 2.0 * zeta * w)


def joint_friction(viscous=0.0, coulomb=0.0, smoothing_velocity: float = 1e-3) -> TorqueTerm:
    """Return a friction term ``τ_f(t, q, v) = −viscous·v − coulomb·tanh(v / smoothing_velocity)``.

    Parameters
    ----------
    viscous : float or array_like, shape (5,)
        Viscous coefficients [N·m·s/rad, …, N·s/m], >= 0.
    coulomb : float or array_like, shape (5,)
        Coulomb friction levels [N·m, …, N], >= 0 (smoothed by ``tanh`` so the ODE stays smooth).
    smoothing_velocity : float
        Velocity [rad/s or m/s] over which the Coulomb term changes sign, > 0.

    Examples
    --------
    >>> f = joint_friction(viscous=2.0, coulomb=0.0)
    >>> f(0.0, None, np.array([1.0, 0, 0, 0, -0.5])).tolist()
    [-2.0, -0.0, -0.0, -0.0, 1.0]
    """
    b = _nonnegative_vector(viscous, "viscous")
    c = _nonnegative_vector(coulomb, "coulomb")
    eps = require_positive(smoothing_velocity, "smoothing_velocity")

    def friction(t, q, v):
        return -b * v - c * np.tanh(v / eps)

    return friction


@dataclass(frozen=True)
class SimulationResult:
    """Sampled simulation output at ``t`` (every ``dt``). Joint arrays are ``(n_samples, 5)``, SI.

    Attributes
    ----------
    t : shape (n,) [s];  q, v, a : simulated joint positions, velocities, accelerations
    tau : motor torques after saturation [N·m, …, N];  tau_extra : sum of the extra terms
    saturated : bool, shape (n, 5): the controller asked for more than ``torque_limit``
    q_ref, v_ref, a_ref : the reference;  tcp, tcp_ref : TCP positions in frame 0, shape (n, 3) [m]
    motor_work, extra_work : shape (n,) [J], work done since ``t[0]`` (same integrator as the state)
    torque_limit : shape (5,);  controller, integrator, dt;  wall_time : seconds spent in ``simulate``
    robot : the plant (for the TCP path, computed from ``q`` on first access of ``tcp``)
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    tau_extra: np.ndarray
    saturated: np.ndarray
    q_ref: np.ndarray
    v_ref: np.ndarray
    a_ref: np.ndarray
    motor_work: np.ndarray
    extra_work: np.ndarray
    torque_limit: np.ndarray
    controller: str
    integrator: str
    dt: float
    wall_time: float
    robot: object = field(repr=False, compare=False, default=None)

    @cached_property
    def tcp(self) -> np.ndarray:
        """TCP positions ``p_0_tcp`` along the simulated motion, shape (n, 3) [m] (computed on first use)."""
        return tcp_positions(self.robot, self.q)

    @cached_property
    def tcp_ref(self) -> np.ndarray:
        """TCP positions along the reference, shape (n, 3) [m] (computed on first use)."""
        return tcp_positions(self.robot, self.q_ref)

    @property
    def tracking_error(self) -> np.ndarray:
        """Return ``q − q_ref``, shape (n, 5) [rad, …, m]."""
        return self.q - self.q_ref

    @property
    def tcp_error(self) -> np.ndarray:
        """Return the TCP position error ``|p − p_ref|``, shape (n,) [m]."""
        return np.linalg.norm(self.tcp - self.tcp_ref, axis=1)

    @property
    def real_time_factor(self) -> float:
        """Return simulated time / wall-clock time of the ``simulate`` call (the TCP path is computed later)."""
        return float((self.t[-1] - self.t[0]) / self.wall_time)

    def mechanical_energy(self, robot=None) -> np.ndarray:
        """Return ``T + V`` along the motion from Pinocchio's energy functions, shape (n,) [J] (default: the plant)."""
        robot = self.robot if robot is None else robot
        model, data = robot.model, robot.data
        return np.array(
            [
                pin.computeKineticEnergy(model, data, q, v) + pin.computePotentialEnergy(model, data, q)
                for q, v in zip(self.q, self.v, strict=True)
            ]
        )


def simulate(
    robot,
    trajectory,
    controller: str = "computed_torque",
    gains=None,
    dt: float = 1e-3,
    friction: TorqueTerm | None = None,
    tau_extra: TorqueTerm | Sequence[TorqueTerm] | None = None,
    torque_limit=None,
    integrator: str = "rk4",
    t_final: float | None = None,
    q0=None,
    v0=None,
    controller_robot=None,
) -> SimulationResult:
    """Simulate ``robot`` following ``trajectory`` under a controller; return a :class:`SimulationResult`.

    Parameters
    ----------
    robot : scara.robot.Robot
        The plant (its ``model``/``data`` are used directly).
    trajectory : object with ``.duration`` [s] and ``.sample(t) -> (q, v, a)``
        E.g. :class:`scara.trajectory.JointTrajectory`; ``sample`` takes ``t`` of shape (m,) and
        returns three arrays of shape (m, 5). Times beyond the duration are clamped to it (the
        reference holds its final state).
    controller : {"computed_torque", "pd_gravity"}
    gains : Gains, (kp, kd), dict with keys "kp" and "kd", or None
        Each a scalar or shape (5,), finite and >= 0; default :func:`default_gains`.
    dt : float
        Step and sampling period [s], > 0 (default 1 ms, a 1 kHz controller).
    friction, tau_extra : callable ``(t, q, v) -> (5,)`` or None (``tau_extra`` may be a list)
        Extra joint torques added after saturation (see :func:`joint_friction`).
    torque_limit : float, array_like (5,) or None
        Motor saturation ``|τ_i| <= limit_i``, > 0 (``np.inf`` disables); default ``robot.effort_limit``.
    integrator : {"rk4", "rk4_zoh", "semi_implicit_euler"}
        ``"rk4"``: continuous-time controller, RK4; ``"rk4_zoh"``: controller held over each step
        (1 kHz digital controller), plant by RK4; ``"semi_implicit_euler"``: held controller, first
        order. See the module docstring.
    t_final : float or None
        End time [s] (default ``trajectory.duration``), > 0; rounded up to a multiple of ``dt``.
    q0, v0 : array_like (5,) or None
        Initial state (default: the reference at t = 0).
    controller_robot : Robot or None
        The model used by the controller (default ``robot``: the exact model).

    Returns
    -------
    SimulationResult
    """
    wall_start = time.perf_counter()
    controller = _check_choice(controller, "controller", CONTROLLERS)
    integrator = _check_choice(integrator, "integrator", INTEGRATORS)
    dt = require_positive(dt, "dt")
    duration = _trajectory_duration(trajectory)
    t_final = duration if t_final is None else require_positive(t_final, "t_final")
    if t_final <= 0.0:
        raise ValueError("t_final must be > 0 (the trajectory has zero duration; pass t_final)")
    if t_final / dt > 5e7:
        raise ValueError(f"t_final/dt must be <= 5e7 steps, got {t_final / dt:.3g}")
    n = int(np.ceil(t_final / dt - 1e-9)) + 1
    limit = _torque_limit(torque_limit, robot)
    extras = _extra_terms(friction, tau_extra)
    ctrl = controller_robot if controller_robot is not None else robot
    if ctrl.nq != robot.nq:
        raise ValueError(f"controller_robot must have {robot.nq} joints, got {ctrl.nq}")

    # Reference on the half-step grid (RK4 needs t_k, t_k + dt/2, t_k + dt).
    # Reference at the stage times: t_k (held controllers) or t_k, t_k + dt/2 (RK4 evaluates at every stage).
    stride = 1 if _SCHEMES[integrator].held else 2
    t_ref = dt / stride * np.arange(stride * (n - 1) + 1)
    q_r, v_r, a_r = _sample_reference(trajectory, t_ref, duration, robot.nq)
    gains = _as_gains(gains, robot, controller, q_r[0])
    kp, kd = gains.kp, gains.kd
    # Feed-forward part of the control law, precomputed for every stage time.
    ff = a_r + kd * v_r + kp * q_r if controller == "computed_torque" else kp * q_r + kd * v_r
    q = q_r[0].copy() if q0 is None else as_joint_vector(q0, "q0", robot.nq)
    v = v_r[0].copy() if v0 is None else as_joint_vector(v0, "v0", robot.nq)

    rec = _integrate(integrator, robot, ctrl, controller, ff, kp, kd, limit, extras, q, v, dt, n)
    t = dt * np.arange(n)
    if not (np.all(np.isfinite(rec["q"])) and np.all(np.isfinite(rec["v"]))):
        raise RuntimeError(f"simulation diverged (non-finite state); reduce dt={dt:g} s or the gains kp={kp.tolist()}")
    return SimulationResult(
        t=t,
        q=rec["q"],
        v=rec["v"],
        a=rec["a"],
        tau=np.clip(rec["tau_cmd"], -limit, limit),
        tau_extra=rec["tau_extra"],
        saturated=np.abs(rec["tau_cmd"]) > limit,
        q_ref=q_r[::stride].copy(),
        v_ref=v_r[::stride].copy(),
        a_ref=a_r[::stride].copy(),
        motor_work=rec["motor_work"],
        extra_work=rec["extra_work"],
        torque_limit=limit,
        controller=controller,
        integrator=integrator,
        dt=dt,
        wall_time=time.perf_counter() - wall_start,
        robot=robot,
    )


def tcp_positions(robot, qs) -> np.ndarray:
    """Return the TCP positions ``p_0_tcp`` for configurations ``qs`` (m, 5), shape (m, 3) [m]."""
    model, data, fid = robot.model, robot.data, robot.tcp_frame_id
    out = np.empty((len(qs), 3))
    for i, q in enumerate(qs):
        pin.forwardKinematics(model, data, q)
        out[i] = pin.updateFramePlacement(model, data, fid).translation
    return out


# --------------------------------------------------------------------------- integrators
# One loop serves every integrator. The step's working vector is W = [q, v, c, a_1 … a_S] with
# c = −K_p q − K_d v (the feedback part of the control law) and a_s the stage accelerations; every
# stage state [q_s, v_s, c_s] and the next [q, v, c] are one fixed matrix product with W (built from
# the scheme's coefficients below), so a stage costs one `np.dot(…, out=)`, one controller call
# (unless held) and one ABA: the Python overhead per NumPy call (~0.3-0.6 µs) is what limits speed.
# The first pass runs without the saturation; if any motor torque exceeded its limit, the run is
# repeated with the saturation in the loop (identical results when nothing saturates).
@dataclass(frozen=True)
class _Scheme:
    """Explicit scheme on (q, v): ``v_s = v + h Σ A_sl a_l``, ``q_s = q + h c_s v + h² Σ (A²)_sl a_l``.

    Update ``v⁺ = v + h Σ b_l a_l``, ``q⁺ = q + h v + h² Σ bq_l a_l``; work of stage torques
    ``h Σ b_s τ_s · (v + h Σ aw_sl a_l)``; ``held``: the controller is evaluated at stage 0 only.
    """

    A: np.ndarray
    b: np.ndarray
    bq: np.ndarray
    aw: np.ndarray
    held: bool

    @property
    def c(self) -> np.ndarray:
        return self.A.sum(axis=1)


_RK4_A = np.array([[0.0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1.0, 0]])
_RK4_B = np.array([1.0, 2.0, 2.0, 1.0]) / 6.0
_SCHEMES = {
    "rk4": _Scheme(_RK4_A, _RK4_B, _RK4_B @ _RK4_A, _RK4_A, held=False),
    "rk4_zoh": _Scheme(_RK4_A, _RK4_B, _RK4_B @ _RK4_A, _RK4_A, held=True),
    # q⁺ = q + h v⁺ = q + h v + h² a; the held torque's work τ·(q⁺ − q) = h τ·v⁺
    "semi_implicit_euler": _Scheme(np.zeros((1, 1)), np.ones(1), np.ones(1), np.ones((1, 1)), held=True),
}


def _linear_maps(scheme: _Scheme, kp, kd, h: float) -> tuple[list, np.ndarray]:
    """Return the matrices mapping W to every stage's [q_s, v_s, c_s] and to the next [q, v, c]."""
    n, S = len(kp), len(scheme.b)
    eye = np.eye(n)

    def block(cq, cv, ca_q, ca_v):  # rows of [q; v; c] from coefficients of q, v and the a_l
        zeros = np.zeros((n, n))
        rows_q = np.hstack([cq * eye, cv * eye, zeros, *[c * eye for c in ca_q]])
        rows_v = np.hstack([zeros, eye, zeros, *[c * eye for c in ca_v]])
        return np.vstack([rows_q, rows_v, -kp[:, None] * rows_q - kd[:, None] * rows_v])

    A2 = scheme.A @ scheme.A
    stages = [block(1.0, h * scheme.c[s], h * h * A2[s], h * scheme.A[s]) for s in range(S)]
    return stages, block(1.0, h, h * h * scheme.bq, h * scheme.b)


def _integrate(integrator, plant, ctrl, controller, ff, kp, kd, limit, extras, q, v, dt, n) -> dict:
    args = (_SCHEMES[integrator], plant, ctrl, controller == "computed_torque", ff, kp, kd, extras, q, v, dt, n)
    with np.errstate(over="ignore", invalid="ignore"):  # a diverging run is reported by simulate()
        rec = _run(*args, None)
        if np.any(np.abs(rec["stage_tau"]) > limit):
            rec = _run(*args, limit)
    return rec


def _run(scheme, plant, ctrl, ct, ff, kp, kd, extras, q, v, dt, n, limit) -> dict:
    model, data, cm, cd = plant.model, plant.data, ctrl.model, ctrl.data
    rnea, aba, gravity, dot = pin.rnea, pin.aba, pin.computeGeneralizedGravity, np.dot
    nq, S, steps = plant.nq, len(scheme.b), max(n - 1, 1)
    stride = 1 if scheme.held else 2  # rows of ff per step
    stage_maps, update = _linear_maps(scheme, kp, kd, dt)
    W = np.zeros(3 * nq + S * nq)
    W[:nq], W[nq : 2 * nq] = q, v
    W[2 * nq : 3 * nq] = -kp * q - kd * v
    R = np.empty((n, len(W)))  # W at every sample (the a_s of step k in row k)
    TAU = np.empty((steps, 1 if scheme.held else S, nq))  # motor torques per controller call (saturated)
    EXT = np.zeros((steps, S, nq))  # extra torques per stage
    DEM = None if limit is None else np.empty((n, nq))  # unsaturated torque at the samples
    ff_rows = list(ff)  # list indexing is cheaper than 2-D array indexing in the loop
    plan = []  # per stage: map (None: stage 0 is W itself), buffer, its views q_s v_s c_s, a_s, evaluate?, ref offset
    for s in range(S):
        buf = W[: 3 * nq] if s == 0 else np.empty(3 * nq)
        acc = W[(3 + s) * nq : (4 + s) * nq]
        evaluate = s == 0 or not scheme.held
        offset = int(round(2 * scheme.c[s]))
        plan.append(
            (stage_maps[s] if s else None, buf, buf[:nq], buf[nq : 2 * nq], buf[2 * nq :], acc, evaluate, offset)
        )
    W_next = W[: 3 * nq]
    if limit is None and not extras:
        _fast_loop(plan, scheme.held, W, W_next, R, TAU, ff_rows, update, model, data, cm, cd, ct, n)
    else:
        c_dt = scheme.c * dt
        for k in range(n - 1):
            Tk = TAU[k]
            for s, (mat, buf, qs, vs, cs, acc, evaluate, offset) in enumerate(plan):
                if mat is not None:
                    dot(mat, W, out=buf)
                if evaluate:
                    u = ff_rows[stride * k + offset] + cs
                    tau = rnea(cm, cd, qs, vs, u) if ct else u + gravity(cm, cd, qs)
                    if limit is not None:
                        if s == 0:
                            DEM[k] = tau
                        np.minimum(tau, limit, out=tau)
                        np.maximum(tau, -limit, out=tau)
                    Tk[s] = tau
                if extras:
                    EXT[k, s] = ext = _call_extra(extras, k * dt + c_dt[s], qs, vs)
                    acc[:] = aba(model, data, qs, vs, tau + ext)
                else:
                    acc[:] = aba(model, data, qs, vs, tau)
            R[k] = W
            dot(update, R[k], out=W_next)
    R[n - 1] = W
    X = R[:, : 2 * nq]
    demand = DEM if limit is not None else np.vstack([TAU[: n - 1, 0], np.empty((1, nq))])
    rec = _finish(
        X, R[: n - 1, 3 * nq : 4 * nq], EXT[: n - 1, 0], demand, n, dt, plant, ctrl, ct, ff, kp, kd, extras, limit
    )
    # Work: h Σ_s b_s τ_s · v_s^w with the scheme's work velocities (= τ · Δq for a held torque).
    accelerations = R[: n - 1, 3 * nq :].reshape(n - 1, S, nq)
    velocities = X[: n - 1, None, nq:] + dt * np.matmul(scheme.aw, accelerations)
    weights = dt * scheme.b
    rec["motor_work"] = _cumulative(np.sum(TAU[: n - 1] * velocities, axis=2) @ weights)
    rec["extra_work"] = _cumulative(np.sum(EXT[: n - 1] * velocities, axis=2) @ weights)
    rec["stage_tau"] = TAU[: n - 1]
    return rec


def _fast_loop(plan, held, W, W_next, R, TAU, ff_rows, update, model, data, cm, cd, ct, n) -> None:
    """The loop of :func:`_run` without saturation and extra terms (the common case), fewer branches."""
    aba, dot, gravity = pin.aba, np.dot, pin.computeGeneralizedGravity
    law = pin.rnea if ct else (lambda cm, cd, qs, vs, u: u + gravity(cm, cd, qs))
    _, _, q, v, c, a, _, _ = plan[0]
    if held:  # one controller call per step, the torque held over the remaining stages
        rest, TAU0 = [(mat, buf, qs, vs, acc) for mat, buf, qs, vs, _, acc, _, _ in plan[1:]], TAU[:, 0]
        for k in range(n - 1):
            TAU0[k] = tau = law(cm, cd, q, v, ff_rows[k] + c)
            a[:] = aba(model, data, q, v, tau)
            for mat, buf, qs, vs, acc in rest:
                dot(mat, W, out=buf)
                acc[:] = aba(model, data, qs, vs, tau)
            R[k] = W
            dot(update, R[k], out=W_next)
        return
    for k in range(n - 1):
        Tk, k2 = TAU[k], 2 * k
        for s, (mat, buf, qs, vs, cs, acc, _, offset) in enumerate(plan):
            if mat is not None:
                dot(mat, W, out=buf)
            Tk[s] = tau = law(cm, cd, qs, vs, ff_rows[k2 + offset] + cs)
            acc[:] = aba(model, data, qs, vs, tau)
        R[k] = W
        dot(update, R[k], out=W_next)


def _finish(X, a_steps, ext_steps, demand, n, dt, plant, ctrl, ct, ff, kp, kd, extras, limit) -> dict:
    """Evaluate the controller and the dynamics once more at the last sample; return the records."""
    nq = plant.nq
    q, v = X[n - 1, :nq].copy(), X[n - 1, nq:].copy()
    u = ff[-1] - kp * q - kd * v
    tau = (
        pin.rnea(ctrl.model, ctrl.data, q, v, u) if ct else u + pin.computeGeneralizedGravity(ctrl.model, ctrl.data, q)
    )
    demand[n - 1] = tau
    tau = tau if limit is None else np.clip(tau, -limit, limit)
    ext = _call_extra(extras, (n - 1) * dt, q, v) if extras else np.zeros(nq)
    a = np.vstack([a_steps, pin.aba(plant.model, plant.data, q, v, tau + ext)[None, :]])
    return {
        "q": X[:, :nq].copy(),
        "v": X[:, nq:].copy(),
        "a": a,
        "tau_cmd": demand,
        "tau_extra": np.vstack([ext_steps, ext[None, :]]),
    }


def _cumulative(increments) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(increments)])


def _call_extra(extras, t, q, v) -> np.ndarray:
    total = np.zeros(len(q))
    for term in extras:
        value = np.asarray(term(t, q, v), dtype=float)
        if value.shape != total.shape or not np.all(np.isfinite(value)):
            raise ValueError(f"extra torque term {term!r} must return a finite array of shape {total.shape}")
        total += value
    return total


# --------------------------------------------------------------------------- argument checks
def _check_choice(value, name: str, allowed: tuple) -> str:
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(repr(a) for a in allowed)}; got {value!r}")
    return value


def _nonnegative_vector(value, name: str, n: int = len(JOINT_NAMES)) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {value!r}") from exc
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},) [{', '.join(JOINT_NAMES)}], got {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(f"{name} must be finite and >= 0, got {arr.tolist()}")
    return arr


def _as_gains(gains, robot, controller: str, q_start) -> Gains:
    if gains is None:
        return default_gains(robot, controller, q_start)
    if isinstance(gains, Gains):
        kp, kd = gains.kp, gains.kd
    elif isinstance(gains, dict):
        if set(gains) != {"kp", "kd"}:
            raise ValueError(f"gains dict must have exactly the keys 'kp' and 'kd', got {sorted(gains)}")
        kp, kd = gains["kp"], gains["kd"]
    elif isinstance(gains, tuple | list) and len(gains) == 2:
        kp, kd = gains
    else:
        raise ValueError("gains must be None, Gains(kp, kd), a pair (kp, kd) or a dict with keys 'kp' and 'kd'")
    return Gains(kp=_nonnegative_vector(kp, "gains kp", robot.nq), kd=_nonnegative_vector(kd, "gains kd", robot.nq))


def _torque_limit(torque_limit, robot) -> np.ndarray:
    if torque_limit is None:
        limit = np.asarray(robot.effort_limit, dtype=float).copy()
    else:
        limit = np.asarray(torque_limit, dtype=float)
        if limit.ndim == 0:
            limit = np.full(robot.nq, float(limit))
    if limit.shape != (robot.nq,) or np.any(np.isnan(limit)) or np.any(limit <= 0):
        raise ValueError(f"torque_limit must be > 0 (scalar or shape ({robot.nq},); inf disables), got {limit!r}")
    return limit


def _extra_terms(friction, tau_extra) -> list:
    terms = [] if friction is None else [friction]
    if tau_extra is not None:
        terms += [tau_extra] if callable(tau_extra) else list(tau_extra)
    for term in terms:
        if not callable(term):
            raise ValueError(f"friction and tau_extra must be callables (t, q, v) -> (5,), got {term!r}")
    return terms


def _trajectory_duration(trajectory) -> float:
    if not hasattr(trajectory, "duration") or not callable(getattr(trajectory, "sample", None)):
        raise ValueError("trajectory must have a .duration [s] and a .sample(t) -> (q, v, a) method")
    d = float(trajectory.duration)
    if not np.isfinite(d) or d < 0:
        raise ValueError(f"trajectory.duration must be finite and >= 0, got {trajectory.duration!r}")
    return d


def _sample_reference(trajectory, t, duration: float, nq: int):
    out = trajectory.sample(np.minimum(t, duration))
    arrays = [np.asarray(x, dtype=float) for x in out[:3]]
    for name, arr in zip(("q", "v", "a"), arrays, strict=True):
        if arr.shape != (len(t), nq) or not np.all(np.isfinite(arr)):
            raise ValueError(f"trajectory.sample(t) must return finite {name} of shape ({len(t)}, {nq})")
    return arrays
