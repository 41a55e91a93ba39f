"""Test-wide settings: CPU JAX, a persistent compilation cache, offline Menagerie when present."""

import os
import pathlib
import tempfile

os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("MUJOCO_GL", "egl")
_shared = pathlib.Path(__file__).resolve().parents[1].parent / "shared" / "menagerie"
if _shared.is_dir():
    os.environ.setdefault("MENAGERIE_ROOT", str(_shared))

import jax  # noqa: E402

jax.config.update(
    "jax_compilation_cache_dir",
    os.environ.get(
        "JAX_COMPILATION_CACHE_DIR", os.path.join(tempfile.gettempdir(), "graspxl_jax_cache")
    ),
)
jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)
