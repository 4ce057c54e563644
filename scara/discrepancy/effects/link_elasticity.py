"""One flexible mode seen at one joint: a lumped spring–damper between motor and link.

With the motor following its command, the link deflection ``δ = q_link − q_motor`` obeys
``δ̈ + 2ζω δ̇ + ω² δ = −q̈_motor`` (two-mass model, the link inertia cancels): a quasi-static lag
``−q̈/ω²`` plus ringing at ``f = ω/2π`` after every change of acceleration. The TCP contribution is
``J_p,j(q) δ``. Parameters ``frequency`` [Hz] and ``damping`` ζ [-]; fitted by output error
(bounded nonlinear least squares started from a frequency grid). The assumed-modes beam models of
``scara.elastic`` are not used here yet: the lumped mode is the spec's first option.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

from scara.discrepancy.effects._kinematic import joints_moving_tcp, tcp_jacobian_columns
from scara.discrepancy.effects.base import Effect


def mode_deflection(t: np.ndarray, acceleration: np.ndarray, frequency: float, damping: float) -> np.ndarray:
    """Return ``δ(t)`` of ``δ̈ + 2ζω δ̇ + ω² δ = −a(t)`` from rest, shape (n,).

    Discretised on the median step by the bilinear transform pre-warped at ``ω`` (exact static gain
    and exact frequency of the mode).

    Examples
    --------
    >>> t = np.arange(0, 5, 1e-3)
    >>> d = mode_deflection(t, np.ones_like(t), 2.0, 0.5)
    >>> round(float(d[-1] * (2 * np.pi * 2.0) ** 2), 4)  # static deflection -a/ω²
    -1.0
    """
    w = 2 * np.pi * float(frequency)
    dt = float(np.median(np.diff(t)))
    K = w / np.tan(0.5 * w * dt)
    z = float(damping)
    den = np.array([K**2 + 2 * z * w * K + w**2, 2 * w**2 - 2 * K**2, K**2 - 2 * z * w * K + w**2])
    num = -np.array([1.0, 2.0, 1.0])
    return lfilter(num / den[0], den / den[0], np.asarray(acceleration, dtype=float))


class LinkElasticity(Effect):
    name = "link_elasticity"
    channels = ("tcp",)
    parameter_names = ("frequency", "damping")
    units = {"frequency": "Hz", "damping": "-"}
    primary = ("frequency",)
    linear = False
    description = "oscillation in the TCP residual at a structural frequency after moves"

    def available(self, ctx):
        return ctx.has_tcp

    def joints(self, ctx):
        moving = joints_moving_tcp(ctx)
        return [j for j, k in zip(ctx.joint_names, ctx.joint_kinds) if k == "revolute" and j in moving]

    def bounds(self, ctx, joint):
        f_max = float(ctx.cache.get("cutoff_hz", 25.0)) * 0.8
        return {"frequency": (1.0, f_max), "damping": (0.002, 0.5)}

    def predict(self, ctx, data, joint, parameters):
        j = ctx.joint_index(joint)
        Jp = tcp_jacobian_columns(ctx, data)
        d = mode_deflection(data.t, data.a[:, j], parameters["frequency"], parameters["damping"])
        return {"tcp": Jp[:, :, j] * d[:, None]}

    def score(self, ctx, runs, joint):
        """Narrow-band peak of the TCP residual's spectrum in the allowed band: the largest share of the
        residual's energy in a band of ±0.5 Hz (0: flat spectrum; up to 1: a single line)."""
        f_lo, f_hi = self.bounds(ctx, joint)["frequency"]
        best = 0.0
        for r in runs:
            if "tcp" not in r.residual:
                return float("nan")
            e = r.residual["tcp"] - r.residual["tcp"].mean(0)
            dt = float(np.median(np.diff(r.t)))
            P = np.sum(np.abs(np.fft.rfft(e, axis=0)) ** 2, axis=1)
            f = np.fft.rfftfreq(len(e), dt)
            band = (f >= f_lo) & (f <= f_hi)
            if not np.any(band) or P.sum() == 0:
                continue
            csum = np.concatenate([[0.0], np.cumsum(P)])
            width = max(1, int(round(0.5 / (f[1] - f[0]))))
            idx = np.flatnonzero(band)
            shares = [(csum[min(k + width + 1, len(P))] - csum[max(k - width, 0)]) / csum[-1] for k in idx]
            best = max(best, float(max(shares)))
        return best

    def initial_guesses(self, ctx, runs, joint):
        f_max = self.bounds(ctx, joint)["frequency"][1]
        return [{"frequency": f, "damping": 0.05} for f in np.geomspace(1.5, f_max * 0.9, 16)]

    def true_kinematics(self, motion, joint, parameters, joint_index):
        j = joint_index
        d = mode_deflection(motion.t, motion.a[:, j], parameters["frequency"], parameters["damping"])
        motion.q_link[:, j] += d

    def default_parameters(self, robot, joint, rng):
        return {"frequency": float(rng.uniform(4.0, 10.0)), "damping": float(rng.uniform(0.02, 0.08))}


EFFECT = LinkElasticity()
