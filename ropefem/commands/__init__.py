"""CLI sub-commands; see :mod:`ropefem.cli`."""
