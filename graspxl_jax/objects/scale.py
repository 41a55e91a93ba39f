"""Scale policies (keep, factor, the paper's Objaverse rule) and the paper's size filter."""

from __future__ import annotations

import numpy as np

from graspxl_jax.objects.config import SCALE_CLASSES, ObjectConfig, parse_scale
from graspxl_jax.objects.errors import FilteredError, ObjectError


def scale_factor(extents: np.ndarray, config: ObjectConfig, digest: str) -> tuple[float, str]:
    """The factor that the scale policy applies to a mesh of bounding box ``extents``.

    Args:
      extents: ``(3,)`` bounding-box size in source units.
      config: uses ``scale`` and ``seed``.
      digest: the source digest; with ``seed`` it seeds the Objaverse draw, so the same object
        always gets the same size.

    Returns:
      ``(factor, size_class)``; ``size_class`` is ``""`` unless an Objaverse rule applied.
    """
    kind, value = parse_scale(config.scale)
    if kind == "keep":
        return 1.0, ""
    if kind == "factor":
        return float(value), ""
    rng = np.random.default_rng([config.seed, int(digest, 16)])
    names = sorted(SCALE_CLASSES)
    size_class = names[rng.integers(len(names))] if kind == "objaverse" else kind.split(":")[1]
    low, high = SCALE_CLASSES[size_class]
    target = rng.uniform(low, high)
    smallest = float(np.min(extents))
    if not smallest > 0:
        raise ObjectError("flat_mesh", "the bounding box has a zero dimension; cannot rescale")
    return target / smallest, size_class


def check_plausible(extents: np.ndarray, config: ObjectConfig) -> None:
    """Fail meshes whose scaled size points at wrong units, whatever the filter says.

    Raises:
      ObjectError: ``implausible_size`` when the largest dimension is above
        ``plausible_extent`` or below a thousandth of it.
    """
    widest = float(np.max(extents))
    if widest > config.plausible_extent or widest < config.plausible_extent * 1e-3:
        raise ObjectError(
            "implausible_size",
            f"the object is {widest:.4g} m wide after scaling (allowed "
            f"{config.plausible_extent * 1e-3:g}-{config.plausible_extent:g} m): wrong units? "
            "pass a scale factor (e.g. --scale 0.001 for millimetres) or --scale objaverse",
        )


def check_filter(extents: np.ndarray, volume: float, config: ObjectConfig) -> None:
    """The paper's filter: min width in [1, 10] cm, max extent <= 30 cm, volume >= 8 cm^3.

    Args:
      extents: ``(3,)`` bounding-box size (m), after scaling.
      volume: solid volume (m^3).
      config: thresholds; nothing is checked when ``apply_filter`` is False.

    Raises:
      FilteredError: code ``too_thin``, ``too_thick``, ``too_long`` or ``too_small``.
    """
    if not config.apply_filter:
        return
    lo, hi = config.min_width_range
    width, length = float(np.min(extents)), float(np.max(extents))
    cm = 100.0
    if width < lo:
        raise FilteredError("too_thin", f"min width {width * cm:.2f} cm < {lo * cm:g} cm")
    if width > hi:
        raise FilteredError("too_thick", f"min width {width * cm:.2f} cm > {hi * cm:g} cm")
    if length > config.max_extent:
        raise FilteredError(
            "too_long", f"max extent {length * cm:.2f} cm > {config.max_extent * cm:g} cm"
        )
    if volume < config.min_volume:
        raise FilteredError(
            "too_small",
            f"volume {volume * 1e6:.2f} cm^3 < {config.min_volume * 1e6:g} cm^3",
        )
