"""``python -m graspxl_jax.train --hand H [--plan] [--objects SRC...] [--steps N] [--set k=v ...]
[--resume DIR] [--out DIR] [--backend auto|native|mjx] [--threads N]``: run the curriculum
(phase `fixed`, then `free`) with Brax PPO; with ``--plan``, a grasp-plan policy (one
decision per episode, phase `free`).

Checkpoints go to ``--out`` (default ``runs/<hand>-<time>``) every chunk; ``--resume DIR``
continues a run from its latest complete checkpoint with its own settings (any ``--hand``,
``--objects``, ``--steps`` or ``--set`` given must agree with them).
"""

from __future__ import annotations

import os
import pathlib
import time

from graspxl_jax.cli import (
    BackendOptions,
    ObjectCacheOption,
    ProgressOption,
    SetOption,
    enable_compile_cache,
    fail,
    import_command_line_hand,
    set_option,
)
from graspxl_jax.errors import GraspXLError
from graspxl_jax.options import frozen, option


@frozen
class TrainOptions(SetOption, ObjectCacheOption, BackendOptions, ProgressOption):
    """The train command's options."""

    PROG = "python -m graspxl_jax.train"

    hand: str | None = option(None, help="registered hand name, or module:ATTR naming a HandSpec")
    objects: tuple[str, ...] | None = option(
        None, help="list files, procedural names or mesh paths"
    )
    steps: int | None = option(None, help="total control steps (both phases; episodes with --plan)")
    plan: bool = option(
        False, help="train a grasp-plan policy (one decision per episode; a new run's preset)"
    )
    recipe: str | None = option(
        None,
        choices=("shipped",),
        help="a new run's preset: 'shipped', the recipe of the shipped policies, sized for "
        "this machine's backend (graspxl_jax.train.recipes; --set still overrides it)",
    )
    closed_loop: str | None = option(
        None,
        metavar="PLAN_POLICY",
        help="train a per-step residual policy on top of this grasp-plan policy (a new run's "
        "preset; its env and physics come from the plan policy's run)",
    )
    set: tuple[str, ...] = set_option(
        "run config overrides, e.g. ppo.learning_rate=3e-4 env.episode.grasp_steps=80"
    )
    resume: str | None = option(None, metavar="DIR", help="continue the run in DIR")
    out: str | None = option(None, metavar="DIR", help="run directory of a new run")
    max_minutes: float | None = option(
        None, help="wall-time budget: stop between chunks (resumable) rather than run past it"
    )


def _config(args):
    """The run's config (and object sources) from the CLI, or from the run when resuming."""
    from graspxl_jax.config import apply_overrides, read_config, train_config
    from graspxl_jax.hands import resolve_hand
    from graspxl_jax.train.checkpoint import RUN_MANIFEST, read_json
    from graspxl_jax.train.run import DEFAULT_OBJECTS, source_of_objects

    import_command_line_hand(args.hand)
    if args.resume:
        identity = read_json(pathlib.Path(args.resume) / RUN_MANIFEST).get("identity", {})
        cfg = read_config(identity.get("config", {}))
        sources = source_of_objects(
            [o["source"] for o in identity.get("objects", [])], cfg.objects.scale_variants
        )
        if args.hand and args.hand != cfg.hand:
            raise GraspXLError(f"--hand {args.hand} but the run in {args.resume} is {cfg.hand}")
        resolve_hand(cfg.hand)  # a module:ATTR hand from the run's manifest: only with --hand
        if args.objects:
            sources = list(args.objects)
        if args.plan and not cfg.env.plan.enabled:
            raise GraspXLError(f"--plan but the run in {args.resume} is not a grasp-plan run")
    else:
        if not args.hand:
            raise GraspXLError("--hand is required for a new run")
        default_objects = DEFAULT_OBJECTS
        if args.closed_loop:
            if args.plan:
                raise GraspXLError("--plan and --closed-loop: a closed loop trains on a plan")
            from graspxl_jax.config import closed_loop_config
            from graspxl_jax.train.checkpoint import read_checkpoint

            base = read_checkpoint(args.closed_loop).config
            if base.hand != args.hand:
                raise GraspXLError(f"--closed-loop {args.closed_loop} is {base.hand}'s policy")
            if not base.env.plan.enabled or base.closed_loop.plan_policy:
                raise GraspXLError(f"--closed-loop {args.closed_loop} is not a grasp-plan policy")
            cfg = closed_loop_config(base, args.closed_loop)
        elif args.recipe:
            from graspxl_jax.physics import resolve_backend
            from graspxl_jax.train.recipes import recipe

            preset = recipe(args.recipe, args.hand, resolve_backend(args.backend))
            cfg = train_config(args.hand, plan=preset.plan)
            apply_overrides(cfg, preset.overrides)
            default_objects = preset.objects
        else:
            cfg = train_config(args.hand, plan=args.plan)
        sources = list(args.objects or default_objects)
    if args.steps is not None:
        cfg.total_steps = args.steps
    apply_overrides(cfg, args.set)
    return cfg, sources


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status."""
    args = TrainOptions.parse(argv)
    enable_compile_cache()  # chunks and resumed runs reuse compiles
    from graspxl_jax.train.run import load_objects, train

    try:
        cfg, sources = _config(args)
        objects = load_objects(sources, args.object_cache, cfg.objects.scale_variants)
        if args.resume:
            run_dir = pathlib.Path(args.resume)
        else:
            run_dir = pathlib.Path(
                args.out or f"runs/{cfg.hand.rsplit(':', 1)[-1]}-{time.strftime('%Y%m%d-%H%M%S')}"
            )
        manifest = train(
            cfg,
            objects,
            run_dir,
            resume=bool(args.resume),
            progress=not args.no_progress,
            max_seconds=None if args.max_minutes is None else 60 * args.max_minutes,
            backend=args.backend,
            threads=args.threads,
        )
    except GraspXLError as e:
        return fail(e)
    print(
        f"{run_dir}: {manifest['steps_done']} / {manifest['total_steps']} steps, "
        f"{len(manifest['checkpoints'])} checkpoints"
    )
    return 0


if __name__ == "__main__":
    os.environ.setdefault("MUJOCO_GL", "egl")
    raise SystemExit(main())
