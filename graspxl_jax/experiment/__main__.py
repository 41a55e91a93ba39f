"""``python -m graspxl_jax.experiment NAME [NAME...] [--dry-run] [--steps N] ...``: run rows of
the paper's tables (train or resume their policy if needed, then evaluate) into
``experiments/results/<name>.json``. Names may be shell patterns (``'t6-*'``).

``python -m graspxl_jax.experiment list`` lists the rows; ``python -m graspxl_jax.experiment
table [--out docs/results.md]`` renders the tables from the result files.
"""

from __future__ import annotations

import os
import pathlib
import sys

from graspxl_jax.atomic import write_text
from graspxl_jax.cli import (
    BackendOptions,
    PrepareOptions,
    ProgressOption,
    enable_compile_cache,
    fail,
)
from graspxl_jax.errors import GraspXLError
from graspxl_jax.experiment.config import DEFAULT_CONFIGS, DEFAULT_ROOT
from graspxl_jax.options import frozen, option


@frozen
class ExperimentOptions(PrepareOptions, BackendOptions, ProgressOption):
    """The experiment command's options."""

    PROG = "python -m graspxl_jax.experiment"

    names: tuple[str, ...] = option(
        positional=True, nargs="+", metavar="NAME", help="rows (or patterns), list, table"
    )
    dry_run: bool = option(False, help="say what would run; run nothing")
    steps: int | None = option(None, help="total training steps (a run directory of its own)")
    max_minutes: float | None = option(None, help="stop training between chunks before this")
    per_object: int | None = option(None, metavar="K", help="objectives per object instead")
    policy: str | None = option(
        None, group="who", metavar="DIR", help="evaluate this run/checkpoint, no training"
    )
    shipped: bool = option(False, group="who", help="evaluate graspxl_jax/policies/<hand>")
    partial: bool = option(False, help="evaluate an incomplete run anyway")
    train_only: bool = option(False, help="train or resume the rows' runs; evaluate nothing")
    root: str = option(str(DEFAULT_ROOT), help="holds runs/ and results/")
    configs: str = option(str(DEFAULT_CONFIGS), help="the row configs folder")
    out: str | None = option(None, help="table: write here instead of stdout")
    max_worlds: int = option(4096, help="most worlds per eval batch")


def _list(catalogue) -> str:
    lines = []
    for row in catalogue.rows.values():
        who = (
            row.training.name
            if row.training
            else "shipped policy"
            if row.shipped
            else f"baseline {row.baseline}"
        )
        lines.append(f"{row.name:40s} {row.hand:8s} {who:28s} {row.objects.name}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status (2 on a GraspXLError)."""
    args = ExperimentOptions.parse(argv)
    from graspxl_jax.experiment.config import load_catalogue

    try:
        catalogue = load_catalogue(args.configs)
        if args.names == ("list",):
            print(_list(catalogue))
            return 0
        if args.names == ("table",):
            from graspxl_jax.experiment.table import render

            text = render(catalogue, pathlib.Path(args.root) / "results")
            if args.out:
                write_text(args.out, text)
            else:
                sys.stdout.write(text)
            return 0
        rows = catalogue.select(args.names)
        if args.dry_run:
            from graspxl_jax.experiment.run import describe

            for row in rows:
                print(describe(row, args.root, args.steps))
                if row.training:
                    print(f"  shares its run with: {', '.join(catalogue.sharing(row.training))}")
            return 0
        enable_compile_cache()  # chunks, resumes and rows reuse compiles
        from graspxl_jax.experiment.run import run_experiment

        for row in rows:
            run_experiment(
                row,
                root=args.root,
                steps=args.steps,
                max_minutes=args.max_minutes,
                per_object=args.per_object,
                policy=args.policy,
                shipped=args.shipped,
                partial=args.partial,
                train_only=args.train_only,
                cache_dir=args.object_cache,
                jobs=args.jobs,
                data_root=args.data_root,
                max_worlds=args.max_worlds,
                progress=not args.no_progress,
                backend=args.backend,
                threads=args.threads,
            )
    except GraspXLError as e:
        return fail(e)
    return 0


if __name__ == "__main__":
    os.environ.setdefault("MUJOCO_GL", "egl")
    raise SystemExit(main())
