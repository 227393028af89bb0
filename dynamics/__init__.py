"""Stage 1: rigid multibody model of a dragline front end (Kane's method) -> rope-load history."""
