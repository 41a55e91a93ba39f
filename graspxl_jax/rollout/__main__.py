"""``python -m graspxl_jax.rollout [--hand mano] [--policy DIR|pd] [--object SRC] ...``:
one object, K objectives, motion, metrics, video and exports. Its options and usage:
`graspxl_jax.rollout.cli.RolloutOptions`; see docs/rollout.md.
"""

from __future__ import annotations

import os
import pathlib

from graspxl_jax.cli import enable_compile_cache, exit_status, import_command_line_hand
from graspxl_jax.rollout.cli import RolloutOptions


def run(args: RolloutOptions) -> dict:
    """Roll out as the options say; returns the files written by role."""
    from graspxl_jax.rollout.run import generate

    import_command_line_hand(args.hand)
    inputs = args.inputs()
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
    ctrl = result.summary["controller"]
    who = ctrl["controller"]
    if who == "policy":  # which policy: its folder and training steps
        who = f"policy {ctrl['policy']}, {ctrl['steps_done']} steps"
    notes = f", {s['n_unstable']} blew up (physics)" if s["n_unstable"] else ""
    if inputs.attempts > 1:
        used = result.summary["attempt"]
        notes += f", in up to {inputs.attempts} attempts (each world's: {used})"
    print(
        f"{inputs.choice.hand} / {result.asset.name}: {s['n_success']} of {s['n']} "
        f"successful{notes}, highest lift {100 * lift:.1f} cm ({who})"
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
    args = RolloutOptions.parse(argv)
    enable_compile_cache()
    return exit_status(lambda: run(args))


if __name__ == "__main__":
    os.environ.setdefault("MUJOCO_GL", "egl")
    raise SystemExit(main())
