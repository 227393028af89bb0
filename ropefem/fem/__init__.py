"""Stage 3: 3-D elasticity with penalty contact between wires and sheave (scikit-fem)."""
