"""Fixtures shared by the tests and the benchmarks (generated data, reference helpers)."""
