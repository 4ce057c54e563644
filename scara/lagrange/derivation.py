"""Lagrange dynamics of the course robot: symbolic derivation (sympy) and a compiled batch model.

The derivation follows the course (spec task 8), without Pinocchio:

1. body frames ``T_0_b(q)`` from the DH table of :meth:`ScaraParameters.dh_table` (the same frames
   as the URDF of :mod:`scara.urdf`: a moving body sits after the rotation of its DH row);
2. for every body the COM position ``r_b = p_b + R_b c_b`` (the COM offset ``c_b`` is given in the
   body frame and **rotates with it**), its translational sub-Jacobian ``J_T = ∂r_b/∂q`` and its
   rotational sub-Jacobian ``J_R`` (joint axes ``z_k`` in frame 0 of the joints that move it);
3. ``M(q) = Σ_b m_b J_Tᵀ J_T + J_Rᵀ (R_b I_b R_bᵀ) J_R``, ``T = ½ q̇ᵀ M q̇``,
   ``V(q) = Σ_b m_b g z_b``, ``g(q) = ∂V/∂q``;
4. Christoffel symbols ``c_ijk = ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i)``,
   ``C_ij = Σ_k c_ijk q̇_k`` (so ``Ṁ − 2C`` is skew-symmetric) and ``τ = M q̈ + C q̇ + g``.

Trigonometric functions are written ``s0 = sin(phi0)``, ``c0 = cos(phi0)``, …, ``s4 = sin(phi4)``
(the course's shorthand); every expression is kept as a polynomial in ``(s_k, c_k, h3)`` reduced
modulo ``s_k² + c_k² = 1`` (a canonical form: no ``s_k²`` left), which simplifies exactly and fast.

The numeric model :class:`LagrangeModel` is generated Python/NumPy code (common subexpressions
eliminated), vectorised over a batch of samples. The derivation is cached on disk under
``$SCARA_CACHE_DIR`` (default ``$XDG_CACHE_HOME/scara-workbench`` or ``~/.cache/scara-workbench``),
keyed by a hash of the parameters, of this file's source and of the sympy/numpy/Python versions, so a
stale cache is never used.

Examples
--------
>>> import numpy as np
>>> from scara import load_robot
>>> robot = load_robot()
>>> model = LagrangeModel.from_robot(robot)
>>> q = np.array([0.3, 0.5, -1.0, 0.7, 0.9])
>>> bool(np.allclose(model.gravity_torques(q), robot.gravity_torques(q), rtol=1e-12, atol=1e-9))
True
>>> model.mass_matrix(np.tile(q, (4, 1))).shape
(4, 5, 5)
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import pickle
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from scara.description import N_JOINTS, BodyInertia, ScaraParameters
from scara.validation import as_joint_batch

CACHE_FORMAT = 1
#: Joint variables that enter through ``sin``/``cos`` (revolute) and their trig symbol suffixes.
_REVOLUTE = (0, 1, 2, 3)
_PRISMATIC = 4


# ------------------------------------------------------------------------------ symbols
def trig_symbols():
    """Return ``(sines, cosines, h3)``: sympy symbols ``s0 s1 s2 s4``, ``c0 c1 c2 c4`` and ``h3``.

    ``s_k`` stands for ``sin`` of the joint ``phi_k`` (``s4`` for ``phi4``, joint index 3).
    """
    import sympy as sp

    digits = ("0", "1", "2", "4")
    sines = tuple(sp.Symbol(f"s{d}", real=True) for d in digits)
    cosines = tuple(sp.Symbol(f"c{d}", real=True) for d in digits)
    return sines, cosines, sp.Symbol("h3", real=True)


def _generators():
    sines, cosines, h3 = trig_symbols()
    return tuple(x for pair in zip(sines, cosines) for x in pair) + (h3,)


def _exact(x: float):
    """Return the float ``x`` as an exact sympy Rational of its shortest decimal repr."""
    import sympy as sp

    return sp.Rational(repr(float(x)))


def _exact_angle(a: float):
    """Return an angle [rad] as an exact multiple of π/2 when it is one, else a Float."""
    import sympy as sp

    k = a / (math.pi / 2)
    if abs(k - round(k)) < 1e-12:
        return sp.pi * sp.Integer(round(k)) / 2
    return sp.Float(a)


def reduce_trig(expr):
    """Return ``expr`` (polynomial in ``s_k, c_k, h3``) reduced modulo ``s_k² + c_k² − 1``.

    Every ``s_k²`` is replaced by ``1 − c_k²`` until none is left: the result is the unique
    representative with ``s_k`` of degree ≤ 1, so two equal expressions reduce to the same one.

    Examples
    --------
    >>> import sympy as sp
    >>> (s0, *_), (c0, *_), h3 = trig_symbols()
    >>> reduce_trig(s0**2 + c0**2)
    1
    >>> reduce_trig(h3 * s0**3)
    -c0**2*h3*s0 + h3*s0
    """
    import sympy as sp

    expr = sp.expand(expr)
    if expr == 0:
        return sp.Integer(0)
    gens = _generators()
    poly = sp.Poly(expr, *gens)
    out: dict[tuple, object] = {}
    stack = list(poly.terms())
    while stack:
        monom, coeff = stack.pop()
        for k in range(len(_REVOLUTE)):
            if monom[2 * k] >= 2:  # s^e -> s^(e-2) (1 - c^2)
                lower = list(monom)
                lower[2 * k] -= 2
                shifted = list(lower)
                shifted[2 * k + 1] += 2
                stack.append((tuple(lower), coeff))
                stack.append((tuple(shifted), -coeff))
                break
        else:
            out[monom] = out.get(monom, 0) + coeff
    out = {m: c for m, c in out.items() if c != 0}
    if not out:
        return sp.Integer(0)
    return sp.Poly.from_dict(out, *gens).as_expr()


def joint_derivative(expr, k: int):
    """Return ``∂expr/∂q_k`` for an expression in ``s_j, c_j, h3`` (chain rule, then reduced).

    ``∂s_k/∂phi_k = c_k`` and ``∂c_k/∂phi_k = −s_k``; joint 4 is the stroke ``h3``.
    """
    import sympy as sp

    sines, cosines, h3 = trig_symbols()
    if k == _PRISMATIC:
        return sp.expand(sp.diff(expr, h3))
    s, c = sines[k], cosines[k]
    return reduce_trig(sp.diff(expr, s) * c - sp.diff(expr, c) * s)


def _rz(s, c):
    import sympy as sp

    return sp.Matrix([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def _rz_angle(a):
    import sympy as sp

    return _rz(sp.sin(a), sp.cos(a))


def _tz(d):
    import sympy as sp

    T = sp.eye(4)
    T[2, 3] = d
    return T


def _tx_rx(length, alpha):
    import sympy as sp

    c, s = sp.cos(alpha), sp.sin(alpha)
    return sp.Matrix([[1, 0, 0, length], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


# ------------------------------------------------------------------------------ kinematics
@dataclass(frozen=True)
class JointAxis:
    """A joint's axis in frame 0: unit vector ``z`` (3×1) through the point ``origin`` (3×1)."""

    joint: int
    kind: str  # "revolute" | "prismatic"
    z: object
    origin: object


def _joint_axis(joint: int, kind: str, F, sign=1) -> JointAxis:
    """Return the axis of a joint that moves about/along z of the frame ``F`` (4×4)."""
    return JointAxis(joint, kind, (sign * F[:3, 2]).applyfunc(reduce_trig), F[:3, 3].applyfunc(reduce_trig))


def symbolic_body_frames(params: ScaraParameters | None = None) -> tuple[dict, list[JointAxis], dict]:
    """Return the body frames ``T_0_b`` of the moving bodies, the joint axes and who moves whom.

    Built from the DH table alone: for the DH row ``i`` of a joint, the body frame is
    ``T_0_{i-1} · Rz(phi_i)`` (revolute rows) and ``T_0_{i-1} · Rz(phi_i) · Tz(D_i)`` (the quill,
    row 7, whose ``phi`` carries ``phi4`` and ``D`` carries ``h3``), exactly where :mod:`scara.urdf`
    puts the links ``column``, ``shoulder``, ``elbow_arm`` and ``quill``.

    Returns
    -------
    frames : dict name -> sympy Matrix (4, 4)
        ``T_0_b`` in the symbols ``s_k, c_k, h3``, lengths as exact numbers [m].
    axes : list of JointAxis
        One per joint in joint order ``[phi0, phi1, phi2, phi4, h3]``.
    moved_by : dict name -> tuple of joint indices
        The joints whose motion moves the body.
    """
    import sympy as sp

    p = params or ScaraParameters()
    sines, cosines, h3 = trig_symbols()
    body_of_row = {1: "column", 2: "shoulder", 4: "elbow_arm", 6: "quill"}
    T = sp.eye(4)
    frames: dict = {}
    axes: dict[int, JointAxis] = {}
    moved_by: dict = {}
    for i, row in enumerate(p.dh_table()):
        A = _rz_angle(_exact_angle(row.phi_offset))
        if i == 6:  # row 7: phi = phi_offset + phi4, D = D_offset + sign * h3
            jr = p.row7_rotation_joint
            axes[jr] = _joint_axis(jr, "revolute", T * A)
            A = A * _rz(sines[_REVOLUTE.index(jr)], cosines[_REVOLUTE.index(jr)])
        if row.kind == "revolute":
            axes[row.joint] = _joint_axis(row.joint, "revolute", T * A)
            k = _REVOLUTE.index(row.joint)
            A = A * _rz(sines[k], cosines[k])
            rest = _tz(_exact(row.D_offset)) * _tx_rx(_exact(row.L), _exact_angle(row.alpha))
        elif row.kind == "prismatic":
            sign = sp.Integer(int(np.sign(row.sign)))
            axes[row.joint] = _joint_axis(row.joint, "prismatic", T * A, sign)
            A = A * _tz(_exact(row.D_offset) + sign * h3)
            rest = _tx_rx(_exact(row.L), _exact_angle(row.alpha))
        else:
            rest = _tz(_exact(row.D_offset)) * _tx_rx(_exact(row.L), _exact_angle(row.alpha))
        if i in body_of_row:
            name = body_of_row[i]
            frames[name] = (T * A).applyfunc(reduce_trig)
            moved_by[name] = tuple(sorted(axes))
        T = (T * A * rest).applyfunc(reduce_trig)
    frames["tcp"] = T
    return frames, [axes[j] for j in range(N_JOINTS)], moved_by


# ------------------------------------------------------------------------------ derivation
@dataclass
class BodyTerms:
    """The Lagrange terms of one body (sympy objects in ``s_k, c_k, h3`` and the joint rates).

    ``T_0_b`` (4×4) body frame; ``com_0`` (3×1) COM in frame 0 [m]; ``J_T`` (3×5) translational
    sub-Jacobian of the COM (frame 0); ``J_R`` (3×5) rotational sub-Jacobian (frame 0);
    ``inertia_0`` (3×3) inertia about the COM in frame 0; ``M`` (5×5) its share of the mass
    matrix; ``kinetic_energy`` and ``potential_energy`` [J].
    """

    name: str
    mass: object
    com_body: object
    inertia_body: object
    T_0_b: object
    com_0: object
    J_T: object
    J_R: object
    inertia_0: object
    M: object
    kinetic_energy: object
    potential_energy: object


@dataclass
class LagrangeDerivation:
    """Result of :func:`derive_lagrange`: every intermediate of the derivation, as sympy objects.

    Attributes: ``v``/``a`` (joint rate and
    acceleration symbols ``dphi0 …``/``ddphi0 …``), ``bodies`` (list of :class:`BodyTerms`),
    ``M`` (5×5), ``kinetic_energy``, ``potential_energy``, ``g`` (5×1), ``christoffel``
    (nested list ``[i][j][k]``), ``C`` (5×5, in ``v``), ``tau`` (5×1, in ``v``, ``a``),
    ``parameters`` (symbol -> value, empty for a numeric derivation), ``seconds`` (wall time).
    """

    v: tuple
    a: tuple
    bodies: list
    M: object
    kinetic_energy: object
    potential_energy: object
    g: object
    christoffel: list
    C: object
    tau: object
    parameters: dict = field(default_factory=dict)
    rotate_com: bool = True
    seconds: float = 0.0

    def body(self, name: str) -> BodyTerms:
        """Return the :class:`BodyTerms` of the body ``name``."""
        for b in self.bodies:
            if b.name == name:
                return b
        raise ValueError(f"body must be one of {[b.name for b in self.bodies]}, got {name!r}")

    def with_trig(self, expr):
        """Return ``expr`` with ``s_k, c_k`` written as ``sin(phi_k), cos(phi_k)``."""
        import sympy as sp

        from scara.dh import symbolic_joint_symbols

        q = symbolic_joint_symbols()
        sines, cosines, _ = trig_symbols()
        subs = {}
        for k, j in enumerate(_REVOLUTE):
            subs[sines[k]] = sp.sin(q[j])
            subs[cosines[k]] = sp.cos(q[j])
        return expr.xreplace(subs)

    def rounded(self, expr, digits: int = 4):
        """Return ``expr`` with its numbers rounded to ``digits`` significant digits (display)."""
        return expr.evalf(digits)

    def numeric(self, expr):
        """Return ``expr`` with the parameter symbols replaced by their values (symbolic derivation)."""
        return expr.xreplace(self.parameters) if self.parameters else expr

    def sizes(self) -> dict[str, int]:
        """Return the operation counts of ``M``, ``C``, ``g`` and ``tau`` (sympy ``count_ops``)."""
        import sympy as sp

        return {name: int(sp.count_ops(getattr(self, name))) for name in ("M", "C", "g", "tau")}


def _body_parameters(body: BodyInertia, symbolic: bool):
    """Return (mass, com 3×1, inertia 3×3, {symbol: value}) as exact numbers or as symbols."""
    import sympy as sp

    I = body.inertia_matrix()
    if not symbolic:
        com = sp.Matrix([_exact(x) for x in body.com])
        return _exact(body.mass), com, sp.Matrix(3, 3, lambda i, j: _exact(I[i, j])), {}
    tag = {"column": "0", "shoulder": "1", "elbow_arm": "2", "quill": "4"}.get(body.name, body.name)
    values: dict = {}

    def sym(name, value):
        if value == 0.0:
            return sp.Integer(0)
        s = sp.Symbol(name, real=True)
        values[s] = _exact(value)
        return s

    mass = sym(f"m{tag}", body.mass)
    com = sp.Matrix([sym(f"{axis}_c{tag}", x) for axis, x in zip("xyz", body.com)])
    names = {(0, 0): "xx", (1, 1): "yy", (2, 2): "zz", (0, 1): "xy", (0, 2): "xz", (1, 2): "yz"}
    entries = {ij: sym(f"I{tag}_{n}", I[ij]) for ij, n in names.items()}
    inertia = sp.Matrix(3, 3, lambda i, j: entries[(min(i, j), max(i, j))])
    return mass, com, inertia, values


def derive_lagrange(
    params: ScaraParameters | None = None,
    bodies: tuple[BodyInertia, ...] | None = None,
    symbolic: bool = False,
    rotate_com: bool = True,
) -> LagrangeDerivation:
    """Derive ``M(q)``, ``C(q, q̇)``, ``g(q)`` and ``τ`` of the course robot with sympy.

    Parameters
    ----------
    params : ScaraParameters or None
        Geometry and gravity (default: the spec).
    bodies : tuple of BodyInertia or None
        Inertial data per body in its body frame (default ``params.bodies()``).
    symbolic : bool
        Keep the inertial data (masses ``m0 m1 m2 m4``, COM ``x_c1 …``, inertias ``I1_xx …``) and
        ``g0`` as symbols; their values are in ``LagrangeDerivation.parameters``. Zeros stay 0.
    rotate_com : bool
        ``True`` (correct): the COM offset rotates with its body, ``r = p_b + R_b c_b``.
        ``False`` reproduces the homework's mistake ``r = p_b + c_b`` (offset added in frame 0).

    Returns
    -------
    LagrangeDerivation
    """
    import sympy as sp

    t0 = time.perf_counter()
    p = params or ScaraParameters()
    bodies = tuple(bodies) if bodies is not None else p.bodies()
    frames, axes, moved_by = symbolic_body_frames(p)
    v = sp.symbols("dphi0 dphi1 dphi2 dphi4 dh3", real=True)
    a = sp.symbols("ddphi0 ddphi1 ddphi2 ddphi4 ddh3", real=True)
    vvec, avec = sp.Matrix(v), sp.Matrix(a)
    parameters: dict = {}
    if symbolic:
        g0 = sp.Symbol("g0", positive=True)
        parameters[g0] = _exact(p.gravity)
    else:
        g0 = _exact(p.gravity)
    terms = []
    M = sp.zeros(N_JOINTS, N_JOINTS)
    V = sp.Integer(0)
    for body in bodies:
        if body.name not in frames:
            raise ValueError(f"body name must be one of {sorted(set(frames) - {'tcp'})}, got {body.name!r}")
        mass, com, inertia, values = _body_parameters(body, symbolic)
        parameters.update(values)
        T = frames[body.name]
        R, origin = T[:3, :3], T[:3, 3]
        offset = R * com if rotate_com else com
        com_0 = (origin + offset).applyfunc(reduce_trig)
        J_T = sp.Matrix.hstack(*[com_0.applyfunc(lambda e, k=k: joint_derivative(e, k)) for k in range(N_JOINTS)])
        J_R = sp.zeros(3, N_JOINTS)
        for k in moved_by[body.name]:
            if axes[k].kind == "revolute":
                J_R[:, k] = axes[k].z
        J_R_body = (R.T * J_R).applyfunc(reduce_trig)
        inertia_0 = (R * inertia * R.T).applyfunc(reduce_trig)
        M_b = (mass * J_T.T * J_T + J_R_body.T * inertia * J_R_body).applyfunc(reduce_trig)
        kinetic = sp.expand(sp.Rational(1, 2) * (vvec.T * M_b * vvec)[0, 0])
        potential = reduce_trig(mass * g0 * com_0[2])
        terms.append(BodyTerms(body.name, mass, com, inertia, T, com_0, J_T, J_R, inertia_0, M_b, kinetic, potential))
        M += M_b
        V += potential
    M = M.applyfunc(reduce_trig)
    V = reduce_trig(V)
    g = sp.Matrix([joint_derivative(V, k) for k in range(N_JOINTS)])
    dM = [[[joint_derivative(M[i, j], k) for k in range(N_JOINTS)] for j in range(N_JOINTS)] for i in range(N_JOINTS)]
    half = sp.Rational(1, 2)
    christoffel = [
        [
            [sp.expand(half * (dM[i][j][k] + dM[i][k][j] - dM[j][k][i])) for k in range(N_JOINTS)]
            for j in range(N_JOINTS)
        ]
        for i in range(N_JOINTS)
    ]
    C = sp.Matrix(N_JOINTS, N_JOINTS, lambda i, j: sp.expand(sum(christoffel[i][j][k] * v[k] for k in range(N_JOINTS))))
    tau = (M * avec + C * vvec + g).applyfunc(sp.expand)
    kinetic = sp.expand(half * (vvec.T * M * vvec)[0, 0])
    return LagrangeDerivation(
        v=v,
        a=a,
        bodies=terms,
        M=M,
        kinetic_energy=kinetic,
        potential_energy=V,
        g=g,
        christoffel=christoffel,
        C=C,
        tau=tau,
        parameters=parameters,
        rotate_com=rotate_com,
        seconds=time.perf_counter() - t0,
    )


# ------------------------------------------------------------------------------ code generation
def _floats(expr):
    """Return ``expr`` with its non-integer rationals turned into 17-digit floats (for NumPy code)."""
    import sympy as sp

    return expr.xreplace({r: sp.Float(r, 17) for r in expr.atoms(sp.Rational) if not r.is_Integer})


def _function_source(name: str, exprs: list, targets: list[str], shape: tuple, derivation: LagrangeDerivation) -> str:
    """Return the source of ``def name(q, v, a): ...`` evaluating ``exprs`` over a batch.

    ``q``, ``v``, ``a`` are arrays of shape (n, 5); output ``out`` has shape ``(n, *shape)`` and
    ``out[:, targets[i]] = exprs[i]``. Common subexpressions are eliminated across ``exprs``.
    """
    import sympy as sp
    from sympy.printing.pycode import pycode

    sines, cosines, h3 = trig_symbols()
    exprs = [_floats(sp.sympify(e)) for e in exprs]
    inputs = {h3: "q[:, 4]"}
    for k, j in enumerate(_REVOLUTE):
        inputs[sines[k]] = f"numpy.sin(q[:, {j}])"
        inputs[cosines[k]] = f"numpy.cos(q[:, {j}])"
    for k in range(N_JOINTS):
        inputs[derivation.v[k]] = f"v[:, {k}]"
        inputs[derivation.a[k]] = f"a[:, {k}]"
    used = set().union(*(e.free_symbols for e in exprs))
    unknown = used - set(inputs)
    if unknown:
        raise ValueError(
            f"expressions of {name} contain symbols that are not joint values: {sorted(map(str, unknown))}"
        )
    replacements, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("x"), order="none")
    lines = [f"def {name}(q, v, a):", "    n = q.shape[0]"]
    lines += [f"    {s} = {inputs[s]}" for s in sorted(used, key=str)]
    lines += [f"    {s} = {pycode(e)}" for s, e in replacements]
    lines.append(f"    out = numpy.zeros((n, {', '.join(map(str, shape))}))" if shape else "    out = numpy.zeros(n)")
    for target, e in zip(targets, reduced):
        if e != 0:
            lines.append(f"    out[:{', ' if target else ''}{target}] = {pycode(e)}")
    lines.append("    return out")
    return "\n".join(lines) + "\n"


def _matrix_targets(rows: int, cols: int) -> list[str]:
    return [f"{i}, {j}" for i in range(rows) for j in range(cols)]


def generate_model_source(derivation: LagrangeDerivation) -> str:
    """Return the Python source of the numeric model (functions of batches ``q, v, a``, shape (n, 5)).

    Functions: ``mass_matrix``, ``coriolis_matrix``, ``gravity_torques``, ``inverse_dynamics``,
    ``potential_energy`` and, per body ``b``, ``com_b``, ``com_jacobian_b``,
    ``rotational_jacobian_b``, ``mass_matrix_b``.
    """
    if derivation.parameters:
        raise ValueError("derivation must be numeric (symbolic=False) to generate a numeric model")
    import sympy as sp

    d = derivation
    n = N_JOINTS
    gamma, v, a = d.christoffel, d.v, d.a
    # Compact forms for evaluation (not expanded, so that cse finds the Christoffel symbols):
    # C_ij = Σ_k c_ijk v_k and τ_i = Σ_j M_ij a_j + Σ_j c_ijj v_j² + 2 Σ_{j<k} c_ijk v_j v_k + g_i.
    coriolis = [sp.Add(*[gamma[i][j][k] * v[k] for k in range(n)]) for i in range(n) for j in range(n)]
    tau = [
        sp.Add(
            *[d.M[i, j] * a[j] for j in range(n)],
            *[gamma[i][j][j] * v[j] ** 2 for j in range(n)],
            *[2 * gamma[i][j][k] * v[j] * v[k] for j in range(n) for k in range(j + 1, n)],
            d.g[i],
        )
        for i in range(n)
    ]
    parts = [
        "import numpy\n",
        _function_source("mass_matrix", list(d.M), _matrix_targets(n, n), (n, n), d),
        _function_source("coriolis_matrix", coriolis, _matrix_targets(n, n), (n, n), d),
        _function_source("gravity_torques", list(d.g), [str(i) for i in range(n)], (n,), d),
        _function_source("inverse_dynamics", tau, [str(i) for i in range(n)], (n,), d),
        _function_source("potential_energy", [d.potential_energy], [""], (), d),
    ]
    for b in d.bodies:
        parts += [
            _function_source(f"com_{b.name}", list(b.com_0), [str(i) for i in range(3)], (3,), d),
            _function_source(f"com_jacobian_{b.name}", list(b.J_T), _matrix_targets(3, n), (3, n), d),
            _function_source(f"rotational_jacobian_{b.name}", list(b.J_R), _matrix_targets(3, n), (3, n), d),
            _function_source(f"mass_matrix_{b.name}", list(b.M), _matrix_targets(n, n), (n, n), d),
        ]
    return "\n\n".join(parts)


# ------------------------------------------------------------------------------ disk cache
def default_cache_dir() -> Path:
    """Return ``$SCARA_CACHE_DIR``, else ``$XDG_CACHE_HOME/scara-workbench``, else ``~/.cache/scara-workbench``."""
    if os.environ.get("SCARA_CACHE_DIR"):
        return Path(os.environ["SCARA_CACHE_DIR"]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base).expanduser() / "scara-workbench"


def cache_key(
    params: ScaraParameters, bodies: tuple[BodyInertia, ...], symbolic: bool = False, rotate_com: bool = True
) -> str:
    """Return the hex SHA-256 that identifies a derivation.

    It covers everything the result depends on: the DH table, the gravity, the inertial data of
    every body, the options, the source code of this module and the sympy, NumPy and Python versions.
    """
    from importlib.metadata import version

    content = {
        "format": CACHE_FORMAT,
        "dh": [[r.alpha, r.L, r.D_offset, r.phi_offset, r.joint, r.kind, r.sign] for r in params.dh_table()],
        "row7_rotation_joint": params.row7_rotation_joint,
        "gravity": params.gravity,
        "bodies": [[b.name, b.mass, list(b.com), list(b.inertia)] for b in bodies],
        "symbolic": bool(symbolic),
        "rotate_com": bool(rotate_com),
        "source": hashlib.sha256(Path(__file__).read_bytes()).hexdigest(),
        "sympy": version("sympy"),  # without importing sympy (slow) on a cache hit
        "numpy": np.__version__,
        "python": list(sys.version_info[:3]),
    }
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()


def _read_cache(path: Path, key: str) -> dict | None:
    try:
        with open(path, "rb") as fh:
            entry = pickle.load(fh)
    except (FileNotFoundError, NotADirectoryError):
        return None
    except Exception as exc:  # a corrupt or foreign file: rebuild, but say so
        warnings.warn(f"ignoring unreadable Lagrange cache {path}: {exc!r}", stacklevel=3)
        return None
    if not isinstance(entry, dict) or entry.get("key") != key:
        return None
    return entry


def _write_cache(path: Path, entry: dict) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            pickle.dump(entry, fh, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)  # atomic: concurrent readers see the old or the new file, never half
    except OSError as exc:
        warnings.warn(f"could not write the Lagrange cache {path}: {exc!r} (continuing without it)", stacklevel=3)


def _cache_entry(params, bodies, symbolic, rotate_com, cache_dir, use_cache) -> tuple[dict, dict]:
    t0 = time.perf_counter()
    p = params or ScaraParameters()
    bodies = tuple(bodies) if bodies is not None else p.bodies()
    key = cache_key(p, bodies, symbolic, rotate_com)
    path = Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()
    path = path / f"lagrange-{key[:24]}.pkl"
    entry = _read_cache(path, key) if use_cache else None
    hit = entry is not None
    if entry is None:
        derivation = derive_lagrange(p, bodies, symbolic=symbolic, rotate_com=rotate_com)
        code = None if symbolic else generate_model_source(derivation)
        entry = {
            "key": key,
            # pickled separately: loading the sympy objects is the slow part, done only on demand
            "derivation": pickle.dumps(derivation, protocol=pickle.HIGHEST_PROTOCOL),
            "body_names": tuple(b.name for b in derivation.bodies),
            "code": code,
            "seconds": time.perf_counter() - t0,
        }
        if use_cache:
            _write_cache(path, entry)
    info = {
        "cache_hit": hit,
        "path": path,
        "key": key,
        "derivation_seconds": entry["seconds"],
        "load_seconds": time.perf_counter() - t0,
    }
    return entry, info


def cached_derivation(
    params: ScaraParameters | None = None,
    bodies: tuple[BodyInertia, ...] | None = None,
    symbolic: bool = False,
    rotate_com: bool = True,
    cache_dir: str | Path | None = None,
    use_cache: bool = True,
) -> tuple[LagrangeDerivation, dict]:
    """Return ``(derivation, info)`` of :func:`derive_lagrange`, from the disk cache when it is valid.

    ``info`` has ``cache_hit`` (bool), ``path`` (the cache file), ``key`` (see :func:`cache_key`),
    ``derivation_seconds`` (time of the original derivation and code generation) and
    ``load_seconds`` (time of this call). A missing, corrupt or stale file is rebuilt.
    """
    entry, info = _cache_entry(params, bodies, symbolic, rotate_com, cache_dir, use_cache)
    return pickle.loads(entry["derivation"]), info


# ------------------------------------------------------------------------------ payloads
def body_with_payload(body: BodyInertia, mass: float, com_body, inertia=None) -> BodyInertia:
    """Return ``body`` with a rigidly attached payload merged in (parallel-axis theorem, NumPy).

    ``mass`` [kg] (may be negative to remove mass; the sum must stay positive), ``com_body``
    shape (3,) [m] and ``inertia`` shape (3, 3) about the payload COM [kg·m²] (default: point
    mass), both in the body frame.

    Examples
    --------
    >>> b = BodyInertia("quill", 2.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    >>> merged = body_with_payload(b, 2.0, (0.0, 0.0, 1.0))
    >>> merged.mass, merged.com, merged.inertia[0]   # two point masses 1 m apart
    (4.0, (0.0, 0.0, 0.5), 1.0)
    """
    m1, m2 = float(body.mass), float(mass)
    total = m1 + m2
    if not np.isfinite(m2) or total <= 0:
        raise ValueError(f"mass must be finite and leave a positive body mass (body {m1} kg), got {mass!r}")
    c1 = np.asarray(body.com, dtype=float)
    c2 = np.asarray(com_body, dtype=float).reshape(3)
    I2 = np.zeros((3, 3)) if inertia is None else np.asarray(inertia, dtype=float).reshape(3, 3)
    com = (m1 * c1 + m2 * c2) / total

    def shifted(m, d):  # inertia of a point mass m at offset d from the new COM
        return m * (float(d @ d) * np.eye(3) - np.outer(d, d))

    I = body.inertia_matrix() + shifted(m1, c1 - com) + I2 + shifted(m2, c2 - com)
    values = (I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2])
    return BodyInertia(body.name, total, tuple(float(x) for x in com), tuple(float(x) for x in values))


def bodies_of_robot(robot) -> tuple[BodyInertia, ...]:
    """Return the inertial data of ``robot`` (its params' bodies with its payloads merged into the quill).

    Raises ``ValueError`` if the robot was not built from :class:`ScaraParameters` or if the masses
    of its Pinocchio model do not add up to these bodies (a model this derivation does not describe).
    """
    params = getattr(robot, "params", None)
    if params is None:
        raise ValueError("robot must be built from ScaraParameters (robot.params is None)")
    bodies = list(params.bodies())
    for mass, com, inertia in getattr(robot, "payloads", ()):
        bodies[-1] = body_with_payload(bodies[-1], mass, com, inertia)
    total = sum(b.mass for b in bodies)
    model_mass = sum(float(I.mass) for I in robot.model.inertias)
    if abs(model_mass - total) > 1e-9 * max(1.0, total):
        raise ValueError(
            f"robot's model holds {model_mass:.9g} kg but its parameters and payloads give {total:.9g} kg; "
            "build it with Robot.from_params / with_payload"
        )
    return tuple(bodies)


# ------------------------------------------------------------------------------ numeric model
class LagrangeModel:
    """Compiled Lagrange model ``τ = M(q) q̈ + C(q, q̇) q̇ + g(q)`` of the course robot.

    Every method takes one sample, shape (5,), or a batch, shape (n, 5), ``[rad, rad, rad, rad, m]``
    (rates and accelerations in the same units per second), and is vectorised over the batch.
    Build it with :meth:`from_robot` or :meth:`from_params`; the derivation comes from the disk
    cache when it is valid (see :func:`cached_derivation`).

    Attributes
    ----------
    source : str
        The generated NumPy code.
    cache_info : dict
        ``cache_hit``, ``path``, ``key``, ``derivation_seconds``, ``load_seconds``.
    body_names : tuple of str
    """

    def __init__(self, source: str, derivation: LagrangeDerivation | bytes, body_names, cache_info: dict | None = None):
        namespace: dict = {}
        exec(compile(source, "<scara.lagrange generated>", "exec"), namespace)
        self._functions = {k: v for k, v in namespace.items() if callable(v) and not k.startswith("_")}
        self.source = source
        self._derivation = derivation
        self.cache_info = cache_info or {}
        self.body_names = tuple(body_names)

    @property
    def derivation(self) -> LagrangeDerivation:
        """The symbolic :class:`LagrangeDerivation` behind the model (loaded on first use)."""
        if isinstance(self._derivation, bytes):
            self._derivation = pickle.loads(self._derivation)
        return self._derivation

    @classmethod
    def from_params(
        cls,
        params: ScaraParameters | None = None,
        bodies: tuple[BodyInertia, ...] | None = None,
        rotate_com: bool = True,
        cache_dir: str | Path | None = None,
        use_cache: bool = True,
    ) -> LagrangeModel:
        """Return the model of ``params`` (default: the spec) with ``bodies`` (default ``params.bodies()``).

        ``rotate_com=False`` builds the homework's wrong model (COM offsets not rotated).
        """
        entry, info = _cache_entry(params, bodies, False, rotate_com, cache_dir, use_cache)
        return cls(entry["code"], entry["derivation"], entry["body_names"], info)

    @classmethod
    def from_robot(cls, robot, cache_dir: str | Path | None = None, use_cache: bool = True) -> LagrangeModel:
        """Return the model of a :class:`scara.robot.Robot` (its parameters and payloads, not its Pinocchio model)."""
        return cls.from_params(robot.params, bodies_of_robot(robot), cache_dir=cache_dir, use_cache=use_cache)

    def __repr__(self) -> str:
        hit = self.cache_info.get("cache_hit")
        return f"LagrangeModel(bodies={list(self.body_names)}, from_cache={hit})"

    # ----------------------------------------------------------------- helpers
    @staticmethod
    def _batches(q, **others):
        qs, single = as_joint_batch(q, name="q")
        out = [qs]
        for name, value in others.items():
            arr, _ = as_joint_batch(value, name=name)
            if arr.shape != qs.shape:
                raise ValueError(f"{name} must have the shape of q {np.shape(q)}, got {np.shape(value)}")
            out.append(arr)
        return out, single

    def _call(self, name: str, q, v=None, a=None, single: bool = False):
        zeros = np.zeros_like(q)
        out = self._functions[name](q, zeros if v is None else v, zeros if a is None else a)
        return out[0] if single else out

    def _body(self, body: str) -> str:
        if body not in self.body_names:
            raise ValueError(f"body must be one of {list(self.body_names)}, got {body!r}")
        return body

    # ----------------------------------------------------------------- dynamics
    def mass_matrix(self, q) -> np.ndarray:
        """Return ``M(q)``, shape (5, 5) or (n, 5, 5) [kg, kg·m, kg·m²]."""
        (qs,), single = self._batches(q)
        return self._call("mass_matrix", qs, single=single)

    def coriolis_matrix(self, q, v) -> np.ndarray:
        """Return the Christoffel Coriolis matrix ``C(q, q̇)``, shape (5, 5) or (n, 5, 5)."""
        (qs, vs), single = self._batches(q, v=v)
        return self._call("coriolis_matrix", qs, vs, single=single)

    def gravity_torques(self, q) -> np.ndarray:
        """Return ``g(q) = ∂V/∂q``, shape (5,) or (n, 5) ``[N·m, N·m, N·m, N·m, N]``."""
        (qs,), single = self._batches(q)
        return self._call("gravity_torques", qs, single=single)

    def inverse_dynamics(self, q, v, a) -> np.ndarray:
        """Return ``τ = M(q) a + C(q, v) v + g(q)``, shape (5,) or (n, 5) ``[N·m, …, N]``."""
        (qs, vs, as_), single = self._batches(q, v=v, a=a)
        return self._call("inverse_dynamics", qs, vs, as_, single=single)

    def forward_dynamics(self, q, v, tau) -> np.ndarray:
        """Return ``a = M⁻¹ (τ − C v − g)``, shape (5,) or (n, 5)."""
        (qs, vs, taus), single = self._batches(q, v=v, tau=tau)
        bias = self._call("inverse_dynamics", qs, vs)
        out = np.linalg.solve(self._call("mass_matrix", qs), (taus - bias)[..., None])[..., 0]
        return out[0] if single else out

    def kinetic_energy(self, q, v) -> np.ndarray:
        """Return ``T = ½ q̇ᵀ M(q) q̇`` [J], float or shape (n,)."""
        (qs, vs), single = self._batches(q, v=v)
        out = 0.5 * np.einsum("ni,nij,nj->n", vs, self._call("mass_matrix", qs), vs)
        return float(out[0]) if single else out

    def potential_energy(self, q) -> np.ndarray:
        """Return ``V(q) = Σ m_b g z_b`` [J] (zero at the floor, frame 0), float or shape (n,)."""
        (qs,), single = self._batches(q)
        out = self._call("potential_energy", qs)
        return float(out[0]) if single else out

    # ----------------------------------------------------------------- per body
    def com_position(self, q, body: str) -> np.ndarray:
        """Return the COM of ``body`` in frame 0, shape (3,) or (n, 3) [m]."""
        (qs,), single = self._batches(q)
        return self._call(f"com_{self._body(body)}", qs, single=single)

    def com_jacobian(self, q, body: str) -> np.ndarray:
        """Return the translational sub-Jacobian ``J_T = ∂r_b/∂q`` (frame 0), shape (3, 5) or (n, 3, 5)."""
        (qs,), single = self._batches(q)
        return self._call(f"com_jacobian_{self._body(body)}", qs, single=single)

    def rotational_jacobian(self, q, body: str) -> np.ndarray:
        """Return the rotational sub-Jacobian ``J_R`` (``ω = J_R q̇`` in frame 0), shape (3, 5) or (n, 3, 5)."""
        (qs,), single = self._batches(q)
        return self._call(f"rotational_jacobian_{self._body(body)}", qs, single=single)

    def body_kinetic_energy(self, q, v, body: str) -> np.ndarray:
        """Return the kinetic energy of one body ``½ m |J_T q̇|² + ½ ωᵀ I_0 ω`` [J], float or shape (n,)."""
        (qs, vs), single = self._batches(q, v=v)
        Mb = self._call(f"mass_matrix_{self._body(body)}", qs)
        out = 0.5 * np.einsum("ni,nij,nj->n", vs, Mb, vs)
        return float(out[0]) if single else out


def compare_with_robot(model: LagrangeModel, robot, n_samples: int = 1000, seed: int = 0) -> dict[str, float]:
    """Return the largest relative differences of ``model`` and Pinocchio on random samples.

    Samples: ``q`` uniform in the joint limits, ``v`` uniform within the velocity limits, ``a``
    uniform in ±5 (SI). Keys ``inverse_dynamics`` (vs RNEA), ``mass_matrix`` (CRBA),
    ``coriolis_matrix``, ``gravity_torques``; each value is ``max |ours − ref| / max |ref|`` per sample.
    """
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.lower, robot.upper, size=(n_samples, N_JOINTS))
    v = rng.uniform(-1, 1, size=(n_samples, N_JOINTS)) * robot.velocity_limit
    a = rng.uniform(-5, 5, size=(n_samples, N_JOINTS))
    pairs = {
        "inverse_dynamics": (model.inverse_dynamics(q, v, a), [robot.inverse_dynamics(*s) for s in zip(q, v, a)]),
        "mass_matrix": (model.mass_matrix(q), [robot.mass_matrix(x) for x in q]),
        "coriolis_matrix": (model.coriolis_matrix(q, v), [robot.coriolis_matrix(x, y) for x, y in zip(q, v)]),
        "gravity_torques": (model.gravity_torques(q), [robot.gravity_torques(x) for x in q]),
    }
    out = {}
    for name, (ours, ref) in pairs.items():
        ref = np.asarray(ref)
        axes = tuple(range(1, ref.ndim))
        scale = np.abs(ref).max(axis=axes, keepdims=True) + 1e-300
        out[name] = float((np.abs(ours - ref) / scale).max())
    return out
