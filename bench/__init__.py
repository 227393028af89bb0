"""Benchmarks (``make bench``) and verification studies (``make verify``); never part of ``make test``."""
