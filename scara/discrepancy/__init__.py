"""Model-discrepancy workflow: residuals of the nominal model, candidate effects, evidence, report.

``diagnose(campaign, robot=None) -> Diagnosis`` (see :mod:`scara.discrepancy.diagnose`) and the
effects library :mod:`scara.discrepancy.effects` (one module per effect).
"""

from __future__ import annotations

import importlib

_LAZY = {
    "diagnose": "scara.discrepancy.diagnose",
    "Diagnosis": "scara.discrepancy.diagnose",
    "write_report": "scara.discrepancy.report",
}

__all__ = list(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'scara.discrepancy' has no attribute {name!r}")
