"""Benchmarks: each measures this package against a baseline run in the same process."""
