"""Stage 2: parametric helical strands (straight or over a grooved sheave), meshed with gmsh."""
