"""Sub-command groups of the ``trajset`` CLI (see :mod:`trajset_ros.cli`)."""
