"""``python -m graspxl_jax.rollout [--hand mano] [--policy DIR|pd] [--object MESH |
--object-name NAME] [--heading x,y,z] [--rotation RAD] [--midpoint x,y,z] [--graspable
SELECTOR] [--num K] [--seed S] [--out DIR] [--export-meshes [obj|glb]]``.

Grasps one object with K objectives in one batch and writes ``motion.npz``, ``metrics.json``,
``video.mp4``, ``video.gif`` and the original GraspXL layout (``graspxl/``) to ``--out``
(default ``./rollout_out``). With no arguments: the shipped MANO policy (the PD baseline
while none is shipped), ``procedural:mug-0000`` and one sampled objective. See
docs/rollout.md.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys

from graspxl_jax.errors import GraspXLError
from graspxl_jax.physics.cli import add_backend_arguments


def build_parser() -> argparse.ArgumentParser:
    """The CLI's argument parser."""
    p = argparse.ArgumentParser(
        prog="python -m graspxl_jax.rollout",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--hand", help="hand name (default: the policy's, else mano)")
    p.add_argument(
        "--policy", metavar="DIR", help="run or checkpoint directory, or 'pd' for the baseline"
    )
    what = p.add_mutually_exclusive_group()
    what.add_argument("--object", metavar="MESH", help="mesh or URDF file")
    what.add_argument(
        "--object-name", metavar="NAME", help="built-in object, e.g. mug-0000 (the default)"
    )
    p.add_argument("--heading", metavar="x,y,z", help="approach direction (world frame)")
    p.add_argument("--rotation", metavar="RAD", help="wrist roll about the heading (rad)")
    p.add_argument("--midpoint", metavar="x,y,z", help="target hand midpoint (world frame, m)")
    p.add_argument(
        "--graspable", metavar="SELECTOR", help="graspable-area selector: JSON text or .json file"
    )
    p.add_argument("--num", type=int, default=1, metavar="K", help="objectives (worlds), 1 batch")
    p.add_argument("--seed", type=int, default=0, help="objective sampling seed")
    p.add_argument("--out", default="rollout_out", metavar="DIR", help="output directory")
    p.add_argument(
        "--export-meshes",
        nargs="?",
        const="obj",
        choices=("obj", "glb"),
        metavar="obj|glb",
        help="also write per-frame hand and object meshes (default format obj)",
    )
    p.add_argument(
        "--set",
        nargs="+",
        action="extend",
        default=[],
        metavar="KEY=VALUE",
        help="env config overrides, e.g. episode.grasp_steps=50",
    )
    p.add_argument("--no-video", action="store_true", help="skip rendering")
    p.add_argument("--object-cache", help="objects cache directory (default: the pipeline's)")
    add_backend_arguments(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def enable_compile_cache() -> None:
    """Keep compiled programs across runs (``~/.cache/graspxl_jax/jax``) unless a cache is set."""
    import jax

    if not jax.config.jax_compilation_cache_dir:
        cache = pathlib.Path.home() / ".cache" / "graspxl_jax" / "jax"
        jax.config.update("jax_compilation_cache_dir", str(cache))


def inputs_from_args(args):
    """The checked `Inputs` of the CLI's parsed arguments (what `run` rolls out; the app too).

    Raises:
      GraspXLError: (a subclass for) the first bad input.
    """
    from graspxl_jax.rollout.generate import check_inputs

    return check_inputs(
        hand=args.hand,
        policy=args.policy,
        object_path=args.object,
        object_name=args.object_name,
        heading=args.heading,
        rotation=args.rotation,
        midpoint=args.midpoint,
        graspable=args.graspable,
        num=args.num,
        seed=args.seed,
        overrides=args.set,
        backend=args.backend,
        threads=args.threads,
    )


def run(args) -> dict:
    """Roll out as the CLI's arguments say; returns the files written by role."""
    from graspxl_jax.rollout.generate import generate

    inputs = inputs_from_args(args)
    result = generate(
        inputs,
        args.out,
        render=not args.no_video,
        mesh_format=args.export_meshes,
        cache_dir=args.object_cache,
        progress=not args.no_progress,
    )
    s = result.summary["summary"]
    stable = [w for w in result.summary["worlds"] if not w["unstable"]]
    lift = max((w["max_lift_m"] for w in stable), default=0.0)
    who = result.summary["controller"]["controller"]
    blew = f", {s['n_unstable']} blew up (physics)" if s["n_unstable"] else ""
    print(
        f"{inputs.choice.hand} / {result.asset.name}: {s['n_success']} of {s['n']} "
        f"successful{blew}, highest lift {100 * lift:.1f} cm ({who})"
    )
    for role in ("motion", "metrics", "video", "gif", "frame"):
        if role in result.paths:
            print(f"{role:>8}: {result.paths[role]}")
    if "graspxl" in result.paths:
        print(f" graspxl: {pathlib.Path(args.out) / 'graspxl'}")
    if "meshes" in result.paths:
        n = len(result.paths["meshes"])
        print(f"  meshes: {n} files in {pathlib.Path(args.out) / 'meshes'}")
    return result.paths


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status (2 on a GraspXLError)."""
    args = build_parser().parse_args(argv)
    try:
        enable_compile_cache()
        run(args)
    except GraspXLError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    os.environ.setdefault("MUJOCO_GL", "egl")
    raise SystemExit(main())
