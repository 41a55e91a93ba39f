"""Objects: any mesh (or URDF, or procedural name) to an MJX-ready `ObjectAsset`.

CPU only (trimesh, coacd); never imported by jitted code. Start with `prepare` (in this
process), `prepare_contained` / `run_prepare` (in worker processes a coacd crash cannot take
down), or the CLI ``python -m graspxl_jax.objects prepare SRC... --out DIR``. See
``docs/objects.md``.
"""

from graspxl_jax.objects.areas import evaluate_selector, parse_selector
from graspxl_jax.objects.asset import ASSET_VERSION, ObjectAsset
from graspxl_jax.objects.cache import ObjectCache, asset_id, default_cache_dir
from graspxl_jax.objects.config import ObjectConfig
from graspxl_jax.objects.decompose import coacd_params, decompose
from graspxl_jax.objects.errors import FilteredError, ObjectError
from graspxl_jax.objects.load import LabelledMesh, clean_mesh, load_mesh
from graspxl_jax.objects.parallel import prepare_contained, run_prepare
from graspxl_jax.objects.physics import mass_properties
from graspxl_jax.objects.prepare import PrepareResult, prepare, prepare_entry
from graspxl_jax.objects.procedural import FAMILIES, make_procedural, split_names
from graspxl_jax.objects.sources import expand_sources, source_terms
from graspxl_jax.objects.worker import WorkerLimits

__all__ = [
    "ASSET_VERSION",
    "FAMILIES",
    "FilteredError",
    "LabelledMesh",
    "ObjectAsset",
    "ObjectCache",
    "ObjectConfig",
    "ObjectError",
    "PrepareResult",
    "WorkerLimits",
    "asset_id",
    "clean_mesh",
    "coacd_params",
    "decompose",
    "default_cache_dir",
    "evaluate_selector",
    "expand_sources",
    "source_terms",
    "load_mesh",
    "make_procedural",
    "mass_properties",
    "parse_selector",
    "prepare",
    "prepare_contained",
    "prepare_entry",
    "run_prepare",
    "split_names",
]
