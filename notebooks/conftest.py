"""nbmake runs of the notebooks: small sizes on the CPU, the tests' compilation cache.

The kernels inherit this process's environment. Notebook items join the ``rollout`` xdist
group, so they run after ``tests/test_rollout.py`` on the same worker and reuse its compiled
programs (the quickstart's small rollout is that test's program) through the cache.
"""

import os
import tempfile

import pytest

os.environ.setdefault("GRASPXL_NOTEBOOK_SMALL", "1")
os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault(
    "JAX_COMPILATION_CACHE_DIR", os.path.join(tempfile.gettempdir(), "graspxl_jax_cache")
)


def pytest_collection_modifyitems(config, items):
    for item in items:
        if str(item.fspath).endswith(".ipynb"):
            item.add_marker(pytest.mark.xdist_group("rollout"))
