"""Benchmarks: ``python -m graspxl_jax.bench {env,generate,objects,clearance,profile} ...``
(results go in docs/benchmarks.md)."""
