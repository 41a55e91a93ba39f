"""Content-addressed, versioned cache of prepared assets.

Key = sha256 of (asset and pipeline versions, the source digest, labels, selector, every
`ObjectConfig` field). Layout: ``<root>/v<ASSET_VERSION>.<PIPELINE_VERSION>/<id[:2]>/<id>.npz``
and ``.json``. The root is the ``cache_dir`` argument, else ``$GRASPXL_CACHE``, else
``~/.cache/graspxl_jax/objects``.
"""

from __future__ import annotations

import hashlib
import json
import os
import pathlib
import tempfile

import numpy as np

from graspxl_jax.objects.asset import ASSET_VERSION, ObjectAsset
from graspxl_jax.objects.config import ObjectConfig
from graspxl_jax.objects.load import LabelledMesh
from graspxl_jax.objects.physics import plausible_inertia

PIPELINE_VERSION = 2
"""Bump when a change to the pipeline changes its output for the same inputs (2: the shell mass
rule and the masses a source or the user gives, issue 45)."""


def default_cache_dir() -> pathlib.Path:
    """``$GRASPXL_CACHE`` if set, else ``~/.cache/graspxl_jax/objects``."""
    env = os.environ.get("GRASPXL_CACHE")
    return pathlib.Path(env) if env else pathlib.Path.home() / ".cache" / "graspxl_jax" / "objects"


def asset_id(mesh: LabelledMesh, config: ObjectConfig, selector) -> str:
    """Content id of the asset that `prepare` makes from these inputs (24 hex digits)."""
    h = hashlib.sha256()
    h.update(
        json.dumps(
            dict(
                asset=ASSET_VERSION,
                pipeline=PIPELINE_VERSION,
                source=mesh.digest,
                config=config.to_dict(),
                selector=selector,
            ),
            sort_keys=True,
        ).encode()
    )
    if mesh.face_label is not None:
        h.update(np.packbits(mesh.face_label).tobytes())
    return h.hexdigest()[:24]


class ObjectCache:
    """Assets on disk by id; writes are atomic, so parallel workers may share one cache."""

    def __init__(self, root: str | pathlib.Path | None = None):
        self.root = pathlib.Path(root) if root is not None else default_cache_dir()
        self.dir = self.root / f"v{ASSET_VERSION}.{PIPELINE_VERSION}"

    def path(self, asset_id: str) -> pathlib.Path:
        """Path without suffix of an asset's files."""
        return self.dir / asset_id[:2] / asset_id

    def get(self, asset_id: str) -> ObjectAsset | None:
        """The cached asset, or None when absent, unreadable or without a body's mass and
        inertia (one cached before the pipeline checked them is prepared again)."""
        path = self.path(asset_id)
        if not path.with_suffix(".json").is_file():
            return None
        try:
            asset = ObjectAsset.load(path)
        except (OSError, ValueError, KeyError):
            return None
        return asset if asset.mass > 0 and plausible_inertia(asset.inertia) else None

    def put(self, asset: ObjectAsset) -> None:
        """Store ``asset`` under its id."""
        save_atomic(asset, self.path(asset.id))


def save_atomic(asset: ObjectAsset, path: pathlib.Path) -> None:
    """`ObjectAsset.save` to ``path`` through a temporary name (``.npz`` first, ``.json`` last)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=path.parent) as tmp:
        tmp_path = pathlib.Path(tmp) / path.name
        asset.save(tmp_path)
        os.replace(tmp_path.with_suffix(".npz"), path.with_suffix(".npz"))
        os.replace(tmp_path.with_suffix(".json"), path.with_suffix(".json"))
