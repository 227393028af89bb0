"""Verification problems: small meshes with analytical answers (Hertz cylinders, a round bar,
Cattaneo-Mindlin partial slip) and the small strand cases the studies of ``make verify`` and
the tests solve."""
