"""The benchmarks' options dataclasses (`graspxl_jax.options`): what ``env``, ``generate`` and
``profile`` share, and the refusal of the old ``--scene`` spelling."""

from __future__ import annotations

import argparse

from graspxl_jax.errors import GraspXLError
from graspxl_jax.options import Options, frozen, option


@frozen
class TimingLockOption(Options):
    """``--timing-lock FILE``: the timed part holds an exclusive lock on FILE."""

    timing_lock: str | None = option(
        None,
        metavar="FILE",
        help="time while holding a lock on FILE (parallel compiles, one timing at a time)",
    )


@frozen
class SyntheticBatchOptions(Options):
    """The hand and the synthetic objects a timed batch holds, and the old ``--scene``
    (hidden: `refuse_scene` refuses it with its new spelling)."""

    hand: str = option("mano", help="hand name or module:ATTR")
    objects: int = option(16, help="synthetic objects in a batch")
    pieces: int = option(8, help="piece slots (objects 1..P pieces)")
    scene: tuple[str, ...] = option((), help=argparse.SUPPRESS)


def refuse_scene(opts: SyntheticBatchOptions) -> None:
    """Refuse the old ``--scene KEY=VALUE`` with its new spelling.

    Raises:
      GraspXLError: ``--scene`` was given.
    """
    if opts.scene:
        new = " ".join(f"scene.{item}" for item in opts.scene)
        raise GraspXLError(f"--scene is gone: the scene's settings are --set {new}")
