"""The app's choices as the rollout command's options: one `Choices` maps 1:1 onto one
`graspxl_jax.rollout.cli.RolloutOptions`.

The page never builds rollout inputs itself: `Choices.options` is the rollout command's own
options dataclass (built directly, no command line parsed), `Choices.inputs` its checked inputs
(`RolloutOptions.inputs`, what the command runs), and the command line the page shows is that
dataclass's flags (`RolloutOptions.argv`). What runs in the page is therefore exactly what the
shown command line runs.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from graspxl_jax.errors import ObjectiveError

DIGITS = 4
"""Decimals of vectors and angles on the command line (0.1 mm, 1e-4 rad)."""


def fmt_number(x: float) -> str:
    """A float as the command line writes it: `DIGITS` decimals, no trailing zeros."""
    text = f"{float(x):.{DIGITS}f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def fmt_vector(v) -> str:
    """``(3,)`` as ``x,y,z`` (`fmt_number` each)."""
    return ",".join(fmt_number(x) for x in np.asarray(v, np.float64).reshape(-1))


def unit_heading(v) -> tuple[float, float, float]:
    """``v`` normalised and rounded as the command line writes it.

    Raises:
      ObjectiveError: a zero or non-finite vector (the page shows it).
    """
    h = np.asarray(v, np.float64).reshape(-1)
    if h.shape != (3,) or not np.isfinite(h).all() or np.linalg.norm(h) < 1e-6:
        raise ObjectiveError(
            f"heading must be a finite non-zero 3-vector, got {[float(x) for x in h]}"
        )
    h = h / np.linalg.norm(h)
    return tuple(float(fmt_number(x)) for x in h)


@dataclasses.dataclass(frozen=True)
class Choices:
    """What the user picked in the page; every field is one rollout option (`options`).

    Attributes:
      hand: ``--hand``; policy: ``--policy`` (None: the shipped policy, else PD; ``"pd"``;
        or a directory).
      object_path / object_name: a mesh file / a built-in ``<family>-<seed>`` (one of them;
        ``--object MESH`` / ``--object procedural:NAME``, `source`).
      heading: ``--heading x,y,z`` or None (sampled); rotation: ``--rotation RAD`` or None;
        midpoint: ``--midpoint x,y,z`` or None.
      graspable: ``--graspable SELECTOR`` (parsed JSON) or None (the object's own labels).
      mass: ``--mass KG`` or None (the objects pipeline's).
      num: ``--num K``; seed: ``--seed S``; overrides: ``--set key=value ...``.
      backend: ``--backend``; threads: ``--threads`` (None: not given).
      object_cache: ``--object-cache DIR`` (None: the pipeline's default).
    """

    hand: str = "mano"
    policy: str | None = None
    object_path: str | None = None
    object_name: str | None = "mug-0000"
    heading: tuple[float, float, float] | None = None
    rotation: float | None = None
    midpoint: tuple[float, float, float] | None = None
    graspable: dict | list | None = None
    mass: float | None = None
    num: int = 1
    seed: int = 0
    overrides: tuple[str, ...] = ()
    backend: str = "auto"
    threads: int | None = None
    object_cache: str | None = None

    def replace(self, **changes) -> Choices:
        """A copy with ``changes`` (`dataclasses.replace`)."""
        return dataclasses.replace(self, **changes)

    @property
    def source(self) -> str:
        """The ``--object`` value: the mesh path, or ``procedural:<name>`` of a built-in
        (``object_name`` with or without the prefix)."""
        if self.object_path is not None:
            return str(self.object_path)
        return "procedural:" + str(self.object_name).removeprefix("procedural:")

    def options(self, out: str | None = None):
        """The rollout command's `RolloutOptions` for these choices (``--out out`` when given;
        vectors and angles as the command line writes them, `fmt_vector`, `fmt_number`)."""
        from graspxl_jax.rollout.cli import RolloutOptions

        graspable = self.graspable
        return RolloutOptions(
            hand=self.hand,
            policy=None if self.policy is None else str(self.policy),
            object=self.source,
            heading=None if self.heading is None else fmt_vector(self.heading),
            rotation=None if self.rotation is None else fmt_number(self.rotation),
            midpoint=None if self.midpoint is None else fmt_vector(self.midpoint),
            graspable=None if graspable is None else json.dumps(graspable, separators=(",", ":")),
            mass=self.mass,
            num=self.num,
            seed=self.seed,
            set=tuple(self.overrides),
            backend=self.backend,
            threads=self.threads,
            object_cache=None if self.object_cache is None else str(self.object_cache),
            **({} if out is None else {"out": str(out)}),
        )

    def argv(self, out: str | None = None) -> list[str]:
        """The rollout command's arguments for these choices (`RolloutOptions.argv`)."""
        return self.options(out).argv()

    def command_line(self, out: str | None = None) -> str:
        """The equivalent shell command, ``python -m graspxl_jax.rollout ...``."""
        return self.options(out).command_line()

    def inputs(self):
        """The checked rollout `Inputs` (no mesh processing, no compile).

        Raises:
          GraspXLError: (a subclass for) the first bad input.
        """
        return self.options().inputs()
