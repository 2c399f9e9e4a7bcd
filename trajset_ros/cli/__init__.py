"""The ``trajset`` command line: one module per sub-command group."""
