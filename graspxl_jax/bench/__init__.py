"""Benchmarks: ``python -m graspxl_jax.bench env ...`` (results go in docs/benchmarks.md)."""
