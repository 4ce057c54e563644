"""Report sections of ``scara demo``, one module per course topic (``sNN_<topic>.py``)."""
