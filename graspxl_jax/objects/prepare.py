"""`prepare`: one source (file, procedural name, mesh) to one cached `ObjectAsset`."""

from __future__ import annotations

import dataclasses
import math
import pathlib
import time
from collections.abc import Callable

import numpy as np
import trimesh

from graspxl_jax.objects import areas, physics
from graspxl_jax.objects.asset import ObjectAsset
from graspxl_jax.objects.cache import ObjectCache, asset_id
from graspxl_jax.objects.config import ObjectConfig
from graspxl_jax.objects.decompose import coacd_params, decompose
from graspxl_jax.objects.errors import FilteredError, ObjectError
from graspxl_jax.objects.load import LabelledMesh, clean_mesh, from_parts, load_mesh
from graspxl_jax.objects.procedural import PROCEDURAL_PREFIX, make_procedural
from graspxl_jax.objects.scale import check_filter, check_plausible, scale_factor

Source = str | pathlib.Path | LabelledMesh | trimesh.Trimesh


@dataclasses.dataclass(frozen=True)
class PrepareResult:
    """Outcome of `prepare_entry` for one source; never an exception.

    Attributes:
      line: the manifest record (see `manifest_line`).
      asset: the asset when ``line["status"] == "ok"``, else None.
      cached: True when the asset came from the cache (coacd was skipped).
      seconds: wall time spent.
      worker: for a result from a contained worker (`graspxl_jax.objects.worker`): its
        ``pid``, ``jax_imported`` (always False), ``memory_limited``, ``peak_rss_mib`` and
        (Linux) ``peak_address_space_mib``, peaks of the worker so far; None when prepared in
        the calling process or the worker died.
    """

    line: dict
    asset: ObjectAsset | None
    cached: bool
    seconds: float
    worker: dict | None = None


def prepare(
    source: Source,
    config: ObjectConfig | None = None,
    *,
    graspable: areas.Selector = None,
    labels: np.ndarray | None = None,
    cache_dir: str | pathlib.Path | None = None,
    use_cache: bool = True,
) -> ObjectAsset:
    """Make (or fetch from the cache) the asset of one object.

    Steps: load, clean, scale (``config.scale``), check size plausibility and the paper's
    filter, sample the surface and label it graspable, decompose with coacd into at most P
    pieces of at most V hull vertices, compute mass properties, move to the centre of mass.

    Args:
      source: a mesh or URDF path, ``procedural:<family>-<seed>``, a `LabelledMesh` or a
        `trimesh.Trimesh`.
      config: pipeline parameters; default `ObjectConfig()`.
      graspable: selector (dict, JSON text or ``.json`` path; see `areas`), or None.
      labels: graspable labels per face ``(m,)`` or per vertex ``(n,)`` of
        ``load_mesh(source, clean=False)``, or None.
      cache_dir: cache root (default: ``$GRASPXL_CACHE`` or ``~/.cache/graspxl_jax/objects``).
      use_cache: read and write the cache.

    Returns:
      The `ObjectAsset`.

    Raises:
      FilteredError: the paper's filter rejected the object (``too_thin``, ``too_thick``,
        ``too_long``, ``too_small``).
      ObjectError: the input cannot become an asset (its ``code`` says why).
    """
    return _prepare(source, config, graspable, labels, cache_dir, use_cache)[0]


def prepare_entry(
    source: Source,
    config: ObjectConfig | None = None,
    *,
    graspable: areas.Selector = None,
    cache_dir: str | pathlib.Path | None = None,
    use_cache: bool = True,
    stage: Callable[[str], None] | None = None,
    retry: dict | None = None,
) -> PrepareResult:
    """`prepare` that reports instead of raising: what a contained worker runs per input.

    Args:
      source, config, graspable, cache_dir, use_cache: as for `prepare`.
      stage: called with ``"load"``, ``"coacd"`` and ``"physics"`` as the work gets there
        (coacd is skipped on a cache hit), or None.
      retry: ``{"after": reason, "settings": {field: value}}``: decompose with these
        `ObjectConfig` fields changed (the cache key stays the one of ``config``) and record
        both in the asset's ``meta["retry"]``; None for a first attempt.
    """
    start = time.perf_counter()
    asset, cached = None, False
    try:
        asset, cached = _prepare(
            source, config, graspable, None, cache_dir, use_cache, stage or _no_stage, retry
        )
        status, code, reason = "ok", None, None
    except FilteredError as e:
        status, code, reason = "filtered", e.code, str(e)
    except ObjectError as e:
        status, code, reason = "failed", e.code, str(e)
    except MemoryError:  # the worker's address-space limit, in numpy or coacd's bad_alloc
        status, code, reason = "failed", "out_of_memory", "out_of_memory: out of memory"
    except Exception as e:  # one broken input must not stop a 500k-object run
        status, code, reason = "failed", "error", f"error: {type(e).__name__}: {e}"
    line = manifest_line(str(source), status, code, reason, asset)
    return PrepareResult(line, asset, cached, time.perf_counter() - start)


def manifest_line(source: str, status: str, code, reason, asset: ObjectAsset | None) -> dict:
    """One ``manifest.jsonl`` record (deterministic: no timings)."""
    line = dict(
        source=source,
        status=status,
        code=code,
        reason=reason,
        id=None,
        name=None,
        n_pieces=None,
        max_hull_vertices=None,
        mass_kg=None,
        extents_m=None,
        fidelity=None,
        asset=None,
    )
    if asset is not None:
        line.update(
            id=asset.id,
            name=asset.name,
            n_pieces=asset.n_pieces,
            max_hull_vertices=asset.max_hull_vertices,
            mass_kg=float(asset.mass),
            extents_m=[float(x) for x in asset.extents],
            fidelity=asset.meta.get("fidelity"),
            asset=f"assets/{asset.id}",
        )
    return line


def as_labelled_mesh(source: Source) -> LabelledMesh:
    """The uncleaned `LabelledMesh` of any accepted source."""
    if isinstance(source, LabelledMesh):
        return source
    if isinstance(source, trimesh.Trimesh):
        return from_parts({"mesh": source}, "mesh")
    if str(source).startswith(PROCEDURAL_PREFIX):
        return make_procedural(str(source))
    return load_mesh(source, clean=False)


def is_asset_file(source) -> bool:
    """True for the ``.npz`` of a prepared asset (with its ``.json`` beside it)."""
    if not isinstance(source, str | pathlib.Path) or str(source).startswith(PROCEDURAL_PREFIX):
        return False
    path = pathlib.Path(source)
    return path.suffix == ".npz" and path.with_suffix(".json").is_file()


def scaled(mesh: LabelledMesh, config: ObjectConfig) -> tuple:
    """The pipeline's first steps on a cleaned mesh: its scale, the plausible-size check, the
    outward surface, its holes closed and the solid its mass comes from (the paper's filter,
    `check_filter`, is the caller's next step).

    Returns:
      ``(factor, size_class, extents (3,), surface, closed, reference, reference_method)``:
      ``closed`` is `physics.close_holes`'s result (empty when nothing closed).

    Raises:
      ObjectError: an implausible size.
    """
    factor, size_class = scale_factor(mesh.extents, config, mesh.digest)
    vertices = mesh.vertices * factor
    extents = np.ptp(vertices, axis=0)
    check_plausible(extents, config)
    surface = areas.outward_mesh(vertices, mesh.faces)
    closed = physics.close_holes(surface, mesh.face_part)
    reference, reference_method = physics.reference_solid(closed[0] if closed else surface)
    return factor, size_class, extents, surface, closed, reference, reference_method


def mass_properties(
    config: ObjectConfig,
    mesh: LabelledMesh,
    surface: trimesh.Trimesh,
    closed: tuple | None,
    reference: trimesh.Trimesh,
    reference_method: str,
    factor: float = 1.0,
) -> tuple[physics.MassProperties, str]:
    """The object's mass properties by ``config.mass_rule``, and where its mass came from.

    With the ``urdf`` rule and a URDF whose every link has an ``<inertial>`` (`LabelledMesh.
    inertial`), that: its mass (times ``factor**3``), centre of mass and inertia, scaled to
    ``config.mass`` when given; a source without one, or one no body can have, takes the
    ``shell`` rule. Otherwise, what the user gives wins over what the source states:
    ``config.mass`` (the rule's
    distribution scaled to it), else the rule at ``config.density``, else the source's mass
    (``mesh.mass``, a URDF's ``<inertial>``, when ``config.source_mass``; times ``factor**3``
    when the pipeline scaled the source, so that its density stays), else the rule at its own
    density.

    Args:
      config: the pipeline's parameters.
      mesh: the cleaned source mesh (for its stated ``mass``).
      surface, closed, reference, reference_method: as `scaled` returns them.
      factor: the scale the pipeline applied to the source (`scale_factor`).

    Returns:
      ``(props, mass_from)``, mass_from ``"mass"`` (``config.mass``), ``"density"``
      (``config.density``), ``"source"`` or ``"rule"``.
    """
    density = config.material_density()
    if config.mass_rule == "urdf" and mesh.inertial is not None:
        mass, com, tensor = mesh.inertial
        moments, quat = physics.principal(tensor * factor**5)
        props = physics.MassProperties(
            mass=mass * factor**3,
            com=com * factor,
            inertia=moments,
            inertia_quat=quat,
            volume=float(reference.volume),
            method="urdf",
            model="urdf",
        )
        if physics.plausible_inertia(moments):
            return (
                (props, "source") if config.mass is None else (props.scaled_to(config.mass), "mass")
            )
    if config.mass_rule == "paper":
        props = physics.mass_properties(reference, density, reference_method)
    else:
        area = min(surface.area, reference.area)
        props = physics.shell_mass_properties(
            closed[0] if closed else surface,
            reference,
            reference_method,
            density,
            config.wall_thickness,
            area if reference_method != "convex_hull" else surface.area,
        )
    if not physics.plausible_inertia(props.inertia):
        # A surface whose signed volume nearly cancels (two Mug parts of the paper's PartNet
        # test set: 6 cm^3 of a 10 cm mug) gives a tensor with negative moments: the same mass
        # spread over the surface instead, which always has a body's inertia.
        props = physics.sheet(
            closed[0] if closed else surface, props.mass, props.volume, props.method
        )
    if config.mass is not None:
        return props.scaled_to(config.mass), "mass"
    if config.density is not None:
        return props, "density"
    if config.source_mass and mesh.mass is not None:
        return props.scaled_to(mesh.mass * factor**3), "source"
    return props, "rule"


def _no_stage(name: str) -> None:
    pass


def _prepare(source, config, graspable, labels, cache_dir, use_cache, stage=_no_stage, retry=None):
    stage("load")
    if is_asset_file(source):  # already prepared (e.g. by `prepare --out DIR`): used as is
        try:
            return ObjectAsset.load(source), True
        except (OSError, ValueError, KeyError) as e:
            raise ObjectError("unreadable", f"{source}: not a readable asset: {e}") from None
    config = config or ObjectConfig()
    mesh = as_labelled_mesh(source)
    if labels is not None:
        mesh = mesh.with_labels(labels)
    selector = areas.parse_selector(graspable)
    key = asset_id(mesh, config, selector)
    cache = ObjectCache(cache_dir) if use_cache else None
    if cache is not None and (hit := cache.get(key)) is not None:
        return hit, True

    # Scale, then reject implausible sizes (failed) and the paper's filter (filtered).
    mesh = clean_mesh(mesh)
    factor, size_class, extents, surface, closed, reference, reference_method = scaled(mesh, config)
    check_filter(extents, float(reference.volume), config)

    # Graspable labels on surface samples, before the costly decomposition.
    def labelled_samples(n: int, seed: int):
        points, normals, face_index = areas.sample_surface(surface, n, seed)
        point_labels = areas.label_points(
            face_index, points / factor, mesh.face_part, mesh.part_names, mesh.face_label, selector
        )
        return points, normals, point_labels

    points, normals, point_graspable = labelled_samples(config.n_points, config.seed)
    if not point_graspable.any():
        raise ObjectError(
            "empty_graspable",
            f"the graspable labels/selector select none of the {config.n_points} surface "
            f"samples of {mesh.name}",
        )

    # A mesh that cannot be closed has no inside but its hull: one convex piece. A retry
    # after a coacd crash decomposes with other coacd settings.
    stage("coacd")
    coacd_config = config if retry is None else config.replace(**retry["settings"])
    if reference_method == "convex_hull":
        pieces, piece_part = decompose(reference.vertices, reference.faces, coacd_config)
    else:
        pieces, piece_part = decompose(closed[0].vertices, closed[0].faces, coacd_config, closed[1])
    stage("physics")
    props, mass_from = mass_properties(
        config, mesh, surface, closed, reference, reference_method, factor
    )
    fid = physics.fidelity(physics.union_of_pieces(pieces), reference)
    dense_points, _, dense_labels = labelled_samples(
        max(2000, 10 * config.n_points), config.seed + 1
    )
    piece_graspable = areas.piece_labels(pieces, dense_points, dense_labels)

    com = props.com
    asset = ObjectAsset(
        id=key,
        name=mesh.name,
        pieces=tuple((p - com).astype(np.float32) for p in pieces),
        mass=float(props.mass),
        inertia=props.inertia.astype(np.float32),
        inertia_quat=props.inertia_quat.astype(np.float32),
        friction=float(config.friction),
        points=(points - com).astype(np.float32),
        normals=normals.astype(np.float32),
        point_graspable=point_graspable,
        piece_graspable=piece_graspable,
        extents=extents.astype(np.float32),
        meta=dict(
            source=str(source) if isinstance(source, str | pathlib.Path) else mesh.name,
            source_digest=mesh.digest,
            scale=factor,
            size_class=size_class,
            com_in_source=(com / factor).tolist(),
            part_names=list(mesh.part_names),
            volume_m3=props.volume,
            mass_rule=config.mass_rule,
            mass_method=props.method,
            mass_model=props.model,
            mass_from=mass_from,
            holes_closed=bool(closed) and len(closed[0].faces) > len(surface.faces),
            fidelity=None if math.isnan(fid) else round(float(fid), 6),
            piece_part=[mesh.part_names[i] for i in piece_part],
            selector=selector,
            coacd=coacd_params(coacd_config),
            config=config.to_dict(),
            **({} if retry is None else dict(retry=retry)),
        ),
    )
    if cache is not None:
        cache.put(asset)
    return asset, False
