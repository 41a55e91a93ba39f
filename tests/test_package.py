"""Package-level defaults set by ``import graspxl_jax`` (each in a fresh interpreter)."""

import os
import subprocess
import sys

import pytest

from graspxl_jax import lapack_pool_can_deadlock

PROBE = (
    "import os; os.sched_setaffinity(0, {cores}); import graspxl_jax; "
    "print(os.environ.get('PJRT_NPROC'))"
)


def _probe(cores: set[int], **env) -> str:
    clean = {k: v for k, v in os.environ.items() if k not in ("PJRT_NPROC", "NPROC")}
    out = subprocess.run(
        [sys.executable, "-c", PROBE.format(cores=cores)],
        env={**clean, **env},
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    return out.stdout.strip().splitlines()[-1]


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="needs sched_setaffinity")
def test_one_cpu_thread_where_lapack_kernels_deadlock():
    """On <= 2 cores with a jaxlib whose batched LAPACK kernels deadlock (docs/training.md),
    the package asks for one XLA:CPU thread; a user's own setting is left alone."""
    assert _probe({0}) == ("1" if lapack_pool_can_deadlock() else "None")
    assert _probe({0}, PJRT_NPROC="2") == "2"
    if len(os.sched_getaffinity(0)) >= 3:
        assert _probe({0, 1, 2}) == "None"
