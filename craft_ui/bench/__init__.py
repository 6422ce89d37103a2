"""Benchmarks: the simulated Table II / III study and speed figures."""
