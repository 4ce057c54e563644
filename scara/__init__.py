"""SCARA workbench: the course robot's kinematics and dynamics, the way the field does it.

Heavy submodules (Pinocchio, sympy, matplotlib) load on first use, so ``import scara`` is fast.

Examples
--------
>>> import scara
>>> robot = scara.load_robot()
>>> robot.joint_names
('phi0', 'phi1', 'phi2', 'phi4', 'h3')
"""

from __future__ import annotations

import importlib

from scara.description import JOINT_NAMES, ScaraParameters

__version__ = "0.1.0"

_LAZY = {
    "Robot": "scara.robot",
    "load_robot": "scara.robot",
    "dh_fk": "scara.dh",
    "dh_frames": "scara.dh",
    "dh_transforms": "scara.dh",
    "UnreachableError": "scara.ik",
    "simulate": "scara.simulation",
    "LagrangeModel": "scara.lagrange",
}

__all__ = ["JOINT_NAMES", "ScaraParameters", "__version__", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'scara' has no attribute {name!r}")
