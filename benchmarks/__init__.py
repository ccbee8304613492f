"""Benchmarks and measurements kept outside the test suite (timings are machine-dependent)."""
