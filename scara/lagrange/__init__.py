"""Lagrange dynamics of the course robot (spec task 8); see :mod:`scara.lagrange.derivation`.

Interim step of the split into modules: the whole former ``scara/lagrange.py`` is
``scara/lagrange/derivation.py`` and every public name is re-exported here.
"""

from scara.lagrange.derivation import *  # noqa: F403
