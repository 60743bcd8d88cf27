"""Sub-commands of the ``linkage`` command line, one module each."""
