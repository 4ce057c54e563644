"""Jerk-limited point-to-point motion (course task 9); see :mod:`scara.trajectory.profile`.

Interim step of the split into modules: the whole former ``scara/trajectory.py`` is
``scara/trajectory/profile.py`` and every public name is re-exported here.
"""

from scara.trajectory.profile import *  # noqa: F403
