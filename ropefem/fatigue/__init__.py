"""Stage 4: load similitude, load-to-stress transfer, rainflow, S-N, SIF, Paris, rope life."""
