"""MeshCat views of the robot: live on localhost, and exported as static HTML.

The live viewer is Pinocchio's ``MeshcatVisualizer`` on a MeshCat server bound to 127.0.0.1.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np


def start_viewer(robot, open_browser: bool = False):
    """Start a local MeshCat server, load the robot's visual geometry and return the visualiser.

    The server listens on localhost only; its URL is ``viz.viewer.url()``.
    """
    import meshcat
    from pinocchio.visualize import MeshcatVisualizer

    viewer = meshcat.Visualizer(zmq_url=None)  # starts its own server on 127.0.0.1
    viz = MeshcatVisualizer(robot.model, robot.collision_model, robot.visual_model)
    viz.initViewer(viewer=viewer, open=open_browser, loadModel=False)
    viz.loadViewerModel(rootNodeName="scara")
    return viz


def static_html(robot, q=None) -> str:
    """Return a self-contained HTML page showing the robot at ``q`` (default: home, h3 = 0.7 m)."""
    viz = start_viewer(robot)
    try:
        viz.display(np.asarray(q if q is not None else [0, 0, 0, 0, robot.lower[-1]], dtype=float))
        return viz.viewer.static_html()
    finally:
        _close(viz)


def _close(viz) -> None:
    try:
        viz.viewer.window.server_proc.kill()
        viz.viewer.window.server_proc.wait(timeout=5)
    except Exception:
        pass


def show_demo(robot, interactive: bool, out_dir: Path | None = None, seconds: float = 0.0):
    """Show the robot live in MeshCat; keep it up until Ctrl-C when ``interactive``."""
    viz = start_viewer(robot)
    url = viz.viewer.url()
    print(f"[viewer] MeshCat running at {url} (localhost only)")
    viz.display(np.array([0, 0, 0, 0, robot.lower[-1]]))
    try:
        if interactive:
            print("[viewer] press Ctrl-C to stop")
            while True:
                time.sleep(1.0)
        elif seconds > 0:
            time.sleep(seconds)
    except KeyboardInterrupt:
        pass
    finally:
        _close(viz)
