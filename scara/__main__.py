"""``python -m scara …`` is the same as ``scara …``."""

from scara.cli import main

raise SystemExit(main())
