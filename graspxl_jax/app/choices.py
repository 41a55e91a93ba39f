"""The app's choices as the rollout CLI's flags: one `Choices` maps 1:1 onto a command line.

The page never builds rollout inputs itself: `Choices.argv` writes the flags of
``python -m graspxl_jax.rollout``, and `Choices.inputs` parses them with that CLI's own parser
(`graspxl_jax.rollout.cli.build_parser`, `inputs_from_args`). What runs in the page is
therefore exactly what the shown command line runs.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import json
import shlex

import numpy as np

from graspxl_jax.errors import GraspXLError, ObjectiveError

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
    """What the user picked in the page; every field is one rollout CLI flag.

    Attributes:
      hand: ``--hand``; policy: ``--policy`` (None: the shipped policy, else PD; ``"pd"``;
        or a directory).
      object_path / object_name: ``--object MESH`` / ``--object-name NAME`` (one of them).
      heading: ``--heading x,y,z`` or None (sampled); rotation: ``--rotation RAD`` or None;
        midpoint: ``--midpoint x,y,z`` or None.
      graspable: ``--graspable SELECTOR`` (parsed JSON) or None (the object's own labels).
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
    def source_flag(self) -> list[str]:
        """``["--object", MESH]`` or ``["--object-name", NAME]``."""
        if self.object_path is not None:
            return ["--object", str(self.object_path)]
        return ["--object-name", str(self.object_name)]

    def argv(self, out: str | None = None) -> list[str]:
        """The rollout CLI's arguments for these choices (``--out out`` when given).

        Values starting with ``-`` are written ``--flag=value`` (argparse would read them as
        flags).
        """
        args = ["--hand", self.hand]
        if self.policy is not None:
            args += ["--policy", str(self.policy)]
        args += self.source_flag

        def flag(name, value):
            return [f"{name}={value}"] if value.startswith("-") else [name, value]

        if self.heading is not None:
            args += flag("--heading", fmt_vector(self.heading))
        if self.rotation is not None:
            args += flag("--rotation", fmt_number(self.rotation))
        if self.midpoint is not None:
            args += flag("--midpoint", fmt_vector(self.midpoint))
        if self.graspable is not None:
            args += ["--graspable", json.dumps(self.graspable, separators=(",", ":"))]
        args += ["--num", str(self.num), "--seed", str(self.seed)]
        if self.backend != "auto":
            args += ["--backend", self.backend]
        if self.threads is not None:
            args += ["--threads", str(self.threads)]
        if self.object_cache is not None:
            args += ["--object-cache", str(self.object_cache)]
        if out is not None:
            args += ["--out", str(out)]
        if self.overrides:
            args += ["--set", *self.overrides]
        return args

    def command_line(self, out: str | None = None) -> str:
        """The equivalent shell command, ``python -m graspxl_jax.rollout ...``."""
        return shlex.join(["python", "-m", "graspxl_jax.rollout", *self.argv(out)])

    def parse(self, out: str | None = None) -> argparse.Namespace:
        """`argv` through the rollout CLI's own parser.

        Raises:
          GraspXLError: the parser rejected a value (its message, not an exit).
        """
        from graspxl_jax.rollout.cli import build_parser

        err = io.StringIO()
        try:
            with contextlib.redirect_stderr(err):
                return build_parser().parse_args(self.argv(out))
        except SystemExit:
            lines = [x for x in err.getvalue().strip().splitlines() if x]
            raise GraspXLError(lines[-1] if lines else "bad arguments") from None

    def inputs(self):
        """The checked rollout `Inputs` (no mesh processing, no compile).

        Raises:
          GraspXLError: (a subclass for) the first bad input.
        """
        from graspxl_jax.rollout.cli import inputs_from_args

        return inputs_from_args(self.parse())
