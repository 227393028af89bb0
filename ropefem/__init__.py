"""ropefem: from a machine's duty cycle to wire-level stresses and fatigue life of steel wire ropes.

Stages (each usable alone): ``dynamics`` (rope-load history), ``geometry`` (strand meshes),
``ropefem.fem`` (contact elasticity), ``ropefem.fatigue`` (SIF, S-N, life).  Units are SI
throughout (m, N, Pa, s, rad).  Importing this package is cheap; heavy modules load on use.
"""

__version__ = "0.1.0"
