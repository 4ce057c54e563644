"""Matplotlib figures shared by notebooks and the report (the library draws, notebooks show).

Functions return the matplotlib ``Figure`` so callers can save or show it.
"""

from __future__ import annotations

import numpy as np


def plot_dh_frames(robot, q, ax=None, axis_length: float = 0.12, show_geometry: bool = True):
    """Draw the DH frames 0..7 (x red, y green, z blue) and the robot's links at ``q`` in 3-D.

    Parameters
    ----------
    robot : scara.Robot
    q : array_like, shape (5,), [rad, rad, rad, rad, m]
    ax : matplotlib 3-D axes or None (a new figure is made)
    axis_length : float, [m] length of the drawn frame axes

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    from scara.dh import dh_frames

    q = robot._q(q)
    if ax is None:
        fig = plt.figure(figsize=(7, 7))
        ax = fig.add_subplot(projection="3d")
    else:
        fig = ax.figure
    frames = np.concatenate([np.eye(4)[None], dh_frames(q, robot.params)])
    origins = frames[:, :3, 3]
    ax.plot(*origins.T, "-", color="0.3", lw=3, alpha=0.6, label="DH chain")
    for i, T in enumerate(frames):
        o = T[:3, 3]
        for k, colour in enumerate("rgb"):
            tip = o + axis_length * T[:3, k]
            ax.plot([o[0], tip[0]], [o[1], tip[1]], [o[2], tip[2]], color=colour, lw=2)
        ax.text(*(o + 0.03), f"{i}", fontsize=9)
    if show_geometry:
        _draw_socket(ax, robot)
    tcp = origins[-1]
    ax.scatter(*tcp, color="k", s=30, label=f"TCP ({tcp[0]:.3f}, {tcp[1]:.3f}, {tcp[2]:.3f}) m")
    _equal_3d(ax, np.vstack([origins, [[0, 0, 0]]]))
    ax.set_xlabel("x0 [m]")
    ax.set_ylabel("y0 [m]")
    ax.set_zlabel("z0 [m]")
    ax.set_title("DH frames (x red, y green, z blue) at q = " + np.array2string(np.round(q, 3), separator=", "))
    ax.legend(loc="upper left", fontsize=8)
    return fig


def _draw_socket(ax, robot, n: int = 40) -> None:
    p = robot.params
    if p is None:
        return
    t = np.linspace(0, 2 * np.pi, n)
    r = p.Ds / 2
    for z in (0.0, p.Hs):
        ax.plot(r * np.cos(t), r * np.sin(t), np.full(n, z), color="0.5", lw=1)
    ax.plot([-0.8, 0.8, 0.8, -0.8, -0.8], [-0.8, -0.8, 0.8, 0.8, -0.8], 0, color="0.8", lw=1)


def _equal_3d(ax, points: np.ndarray) -> None:
    centre = (points.max(0) + points.min(0)) / 2
    radius = max((points.max(0) - points.min(0)).max() / 2, 0.3)
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        setter(c - radius, c + radius)
    ax.set_box_aspect((1, 1, 1))
