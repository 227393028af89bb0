"""Independent reference solutions (analytical / thin-rod theories) used to verify the FE stage.

Nothing here imports from :mod:`ropefem.fem`: the references must stay independent of the code
they check.
"""
