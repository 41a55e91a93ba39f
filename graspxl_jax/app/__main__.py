"""``python -m graspxl_jax.app [--hand H] [--object MESH | --object-name NAME] [--port P]
[--host ADDR] [--out DIR] [--num K] [--seed S] [--set KEY=VALUE ...]``.

Serves the page on http://127.0.0.1:8080 (``--host 0.0.0.0`` to reach it from elsewhere) until
interrupted. The flags give the page's first choices; they mean what the rollout CLI's do.
See docs/app.md.
"""

from __future__ import annotations

import argparse
import os
import time

from graspxl_jax.cli import (
    add_backend_arguments,
    add_object_cache_argument,
    add_set_argument,
    enable_compile_cache,
    fail,
)


def build_parser() -> argparse.ArgumentParser:
    """The app's argument parser."""
    p = argparse.ArgumentParser(
        prog="python -m graspxl_jax.app",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--hand", default="mano", help="hand name (default mano)")
    what = p.add_mutually_exclusive_group()
    what.add_argument("--object", metavar="MESH", help="mesh or URDF file")
    what.add_argument(
        "--object-name", metavar="NAME", default="mug-0000", help="built-in object (mug-0000)"
    )
    p.add_argument("--port", type=int, default=8080, help="port (default 8080)")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (127.0.0.1)")
    p.add_argument("--out", default="app_out", metavar="DIR", help="where runs and exports go")
    p.add_argument("--num", type=int, default=1, metavar="K", help="objectives per run")
    p.add_argument("--seed", type=int, default=0, help="objective sampling seed")
    add_set_argument(p, help=None)
    add_object_cache_argument(p)
    add_backend_arguments(p)
    return p


def main(argv: list[str] | None = None) -> int:
    """Serve until interrupted; returns the exit status (2 when the first choices fail)."""
    from graspxl_jax.app import Choices, GraspApp

    args = build_parser().parse_args(argv)
    enable_compile_cache()
    choices = Choices(
        hand=args.hand,
        object_path=args.object,
        object_name=None if args.object else args.object_name,
        num=args.num,
        seed=args.seed,
        overrides=tuple(args.set),
        backend=args.backend,
        threads=args.threads,
        object_cache=args.object_cache,
    )
    app = GraspApp(choices, host=args.host, port=args.port, out_dir=args.out)
    if app.error:
        status = fail(app.error)
        if app.prepared is None:
            app.close()
            return status
    print(f"graspxl_jax app: {app.url}  (Ctrl-C to stop)")
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:  # viser stops its server on Ctrl-C itself
        pass
    try:
        app.close()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    os.environ.setdefault("MUJOCO_GL", "egl")
    raise SystemExit(main())
