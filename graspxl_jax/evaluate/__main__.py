"""``python -m graspxl_jax.evaluate (--policy DIR|shipped | --baseline pd|guidance) --objects SRC...
[--per-object K] [--objectives FILE] [--seed S] [--json OUT] [--hand H] [--set key=value ...]``.

Evaluates a trained policy (a run or checkpoint directory, or ``shipped``: the hand's policy in
``graspxl_jax/policies/``) or a baseline (``pd``: the paper's PD
baseline, our heuristic; ``guidance``: the env's wrist and finger guidance alone, a policy that
acts 0) with the paper's
protocol (pre-sampled objectives, 100 grasp + 30 hold + 50 lift steps, phase ``free``) and
prints a paper-style table; ``--json`` writes per-object and overall metrics, the objectives
and every trial. See docs/evaluation.md.
"""

from __future__ import annotations

import json
import os
import sys

from graspxl_jax.atomic import write_json
from graspxl_jax.cli import (
    BackendOptions,
    PrepareOptions,
    ProgressOption,
    SetOption,
    exit_status,
    import_command_line_hand,
)
from graspxl_jax.errors import GraspXLError, HandError, ObjectiveError
from graspxl_jax.objects.config import MASS_RULES
from graspxl_jax.options import frozen, option

PAPER = (  # the paper's Table 2, MANO: success %, midpoint cm, heading rad, rotation rad
    ("paper PartNet", 95.0, 2.85, 0.270, 0.306),
    ("paper ShapeNet", 81.0, 3.22, 0.292, 0.338),
    ("paper PD, ShapeNet", 21.9, 4.60, 0.850, 0.964),
)


@frozen
class EvaluateOptions(SetOption, PrepareOptions, BackendOptions, ProgressOption):
    """The evaluate command's options (``--policy`` or ``--baseline``, one of them)."""

    PROG = "python -m graspxl_jax.evaluate"
    REQUIRED_GROUPS = ("who",)

    policy: str | None = option(
        None,
        group="who",
        metavar="DIR",
        help="run directory or checkpoint directory, or 'shipped' (the hand's shipped policy)",
    )
    baseline: str | None = option(
        None,
        group="who",
        choices=("pd", "guidance"),
        help="evaluate a baseline instead: pd (closing heuristic), guidance (zero actions)",
    )
    objects: tuple[str, ...] = option(help="list files, folders, names")
    per_object: int = option(5, metavar="K", help="objectives per object")
    objectives: str | None = option(
        None,
        metavar="FILE",
        help="JSON objectives (docs/evaluation.md); every object needs its own unless "
        "--sample-missing",
    )
    sample_missing: bool = option(
        False, help="with --objectives: sample --per-object objectives for objects it does not name"
    )
    no_filter: bool = option(
        False,
        help="keep objects outside the size rules (the 30 cm limit, ...): the paper's protocol "
        "for its own objects",
    )
    mass_rule: str = option(
        "shell",
        choices=MASS_RULES,
        help="the objects' masses (docs/objects.md): shell (default), paper, or urdf (a URDF's "
        "own <inertial>: the paper's protocol for its own objects)",
    )
    seed: int = option(0, help="objective sampling seed")
    json: str | None = option(None, metavar="OUT", help="write the results here")
    hand: str | None = option(None, help="hand (the baseline's; a policy's must match)")
    max_worlds: int = option(4096, help="most worlds per env batch")
    resume_dir: str | None = option(
        None, help="keep each finished batch here; the same command run again skips them"
    )
    attempts: int = option(
        1,
        metavar="A",
        help="tries per trial: a grasp-plan policy reruns each failed trial with another "
        "drawn plan, up to A episodes (default 1: the paper's protocol)",
    )


def controller_of(args):
    """The `graspxl_jax.control.ControllerChoice` of ``--policy`` or ``--baseline`` and ``--hand``.

    ``--policy shipped`` is the hand's shipped policy (``--hand``, default mano), never the PD
    fallback the rollout CLIs use when none is shipped: what is evaluated is what was asked.

    Raises:
      HandError: a baseline without ``--hand``, or a policy of another hand.
      CheckpointError: a policy directory that is not a policy, or no shipped policy.
      GraspXLError: ``--policy pd`` (the baseline is ``--baseline pd``).
    """
    from graspxl_jax import control

    if args.baseline:
        if not args.hand:
            raise HandError(f"--baseline {args.baseline} needs --hand")
        return control.build(args.baseline, args.hand)
    if args.policy == control.PD:
        raise GraspXLError("--policy pd: for the PD baseline use --baseline pd --hand H")
    if args.policy == control.SHIPPED:
        return control.shipped(args.hand)
    return control.build("policy", args.hand, args.policy)


def run(args) -> dict:
    """Evaluate as the CLI's arguments say; return the results (also written to ``--json``)."""
    import_command_line_hand(args.hand)
    from graspxl_jax import control
    from graspxl_jax.errors import MeshError
    from graspxl_jax.evaluate import data, metrics
    from graspxl_jax.evaluate.objectives import match_objects, read_objectives
    from graspxl_jax.evaluate.protocol import evaluate
    from graspxl_jax.objects import ObjectConfig
    from graspxl_jax.provenance import machine_record

    if args.per_object < 0 or args.max_worlds < 1 or args.attempts < 1:
        raise GraspXLError("--per-object must be >= 0, --max-worlds and --attempts >= 1")
    choice = controller_of(args)
    choice.check_attempts(args.attempts)
    if choice.warning:
        print(choice.warning, file=sys.stderr)
    cfg, scene = choice.configs(args.set, control.LIFT_STEPS)
    who = choice.describe()
    specs = read_objectives(args.objectives) if args.objectives else []
    sources = data.resolve_sources(args.objects, args.data_root)
    config = ObjectConfig(apply_filter=not args.no_filter, mass_rule=args.mass_rule)
    objects, dropped = data.prepare_objects(sources, args.object_cache, args.jobs, config)
    for d in dropped:
        print(f"skipped {d['source']}: {d['status']} ({d['reason']})", file=sys.stderr)
    if not objects:
        raise MeshError(f"no usable objects among {len(sources)} sources {list(args.objects)}")
    aliases = [data.aliases(s, a) for s, a in objects]
    skipped = {d["source"] for d in dropped} | {
        os.path.normpath(os.path.abspath(d["source"])) for d in dropped
    }
    matched = match_objects(specs, aliases, skipped)
    unnamed = sorted({s for s, _ in objects} - {objects[k][0] for k in matched if k is not None})
    if args.objectives and unnamed and not args.sample_missing:
        raise ObjectiveError(
            f"{args.objectives} has no objectives for {len(unnamed)} of the {len(objects)} "
            f"objects, e.g. {unnamed[:3]}; give them objectives, or --sample-missing to sample "
            f"{args.per_object} for each"
        )
    result = evaluate(
        choice.spec,
        objects,
        cfg,
        choice.make,
        per_object=args.per_object,
        specs=specs,
        matched=matched,
        seed=args.seed,
        max_worlds=args.max_worlds,
        cache_dir=args.object_cache,
        progress=not args.no_progress,
        scene_config=scene,
        resume_dir=args.resume_dir,
        resume_key=json.dumps(who, sort_keys=True, default=str),
        backend=args.backend,
        threads=args.threads,
        policy_digest=choice.policy.digest if choice.policy is not None else "",
        attempts=args.attempts,
        make_retry=choice.make,
        retry_key=f"plan drawn at {control.RETRY_STD_SCALE} x the policy's std",
    )
    protocol = dict(
        hand=choice.spec.name,
        **who,
        **({"policy_digest": choice.policy.digest} if choice.policy is not None else {}),
        seed=args.seed,
        per_object=args.per_object,
        objectives_file=args.objectives,
        sample_missing=args.sample_missing,
        size_filter=not args.no_filter,
        mass_rule=args.mass_rule,
        phase=cfg.phase,
        grasp_steps=cfg.episode.grasp_steps,
        hold_steps=cfg.episode.hold_steps,
        lift_steps=cfg.episode.lift_steps,
        overrides=list(args.set),
        backend=result["backend"],
        attempts=args.attempts,
        **({"retry_std_scale": control.RETRY_STD_SCALE} if args.attempts > 1 else {}),
    )
    dropped = dropped + result.pop("unbuildable")
    result = dict(protocol=protocol, machine=machine_record(), skipped_objects=dropped, **result)
    print(metrics.format_table(result, "all"))
    print(metrics.format_table(result, "successful"))
    print(metrics.format_outcomes(result))
    for name, suc, mid, head, rot in PAPER:
        print(f"{name} (MANO): {suc:.1f} %, {mid:.2f} cm, {head:.3f} rad, {rot:.3f} rad")
    if args.json:
        write_json(args.json, result)  # whole or not at all
    return result


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status (2 on a GraspXLError)."""
    args = EvaluateOptions.parse(argv)
    return exit_status(lambda: run(args))


if __name__ == "__main__":
    os.environ.setdefault("MUJOCO_GL", "egl")
    raise SystemExit(main())
