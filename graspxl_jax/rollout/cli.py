"""``python -m graspxl_jax.rollout [--hand mano] [--policy DIR|pd] [--object MESH |
--object-name NAME] [--heading x,y,z] [--rotation RAD] [--midpoint x,y,z] [--graspable
SELECTOR] [--num K] [--seed S] [--out DIR] [--export-meshes [obj|glb]]``.

Grasps one object with K objectives in one batch and writes ``motion.npz``, ``metrics.json``,
``video.mp4``, ``video.gif`` and the original GraspXL layout (``graspxl/``) to ``--out``
(default ``./rollout_out``). With no arguments: the shipped MANO policy (the PD baseline
while none is shipped), ``procedural:mug-0000`` and one sampled objective. See
docs/rollout.md.
"""

# The rollout CLI's arguments (this docstring is its --help): `build_parser` and
# `inputs_from_args`, shared by the command (``rollout/__main__.py``) and the app, whose
# choices are that command line.

from __future__ import annotations

import argparse

from graspxl_jax.cli import (
    add_backend_arguments,
    add_object_cache_argument,
    add_progress_argument,
    add_set_argument,
)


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
    add_set_argument(p)
    p.add_argument("--no-video", action="store_true", help="skip rendering")
    add_object_cache_argument(p)
    add_backend_arguments(p)
    add_progress_argument(p)
    return p


def inputs_from_args(args):
    """The checked `Inputs` of the CLI's parsed arguments (what `run` rolls out; the app too).

    Raises:
      GraspXLError: (a subclass for) the first bad input.
    """
    from graspxl_jax.rollout.run import check_inputs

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
