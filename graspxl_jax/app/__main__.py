"""``python -m graspxl_jax.app [--hand H] [--policy DIR ...] [--object SRC] [--port P]
[--host ADDR --expose] [--allow-dir DIR ...] [--out DIR] [--num K] [--seed S]
[--set KEY=VALUE ...]``.

Serves the page on http://127.0.0.1:8080/<token>/ until interrupted; the URL it prints carries
the access token every connection needs. The flags give the page's first choices and mean what
the rollout CLI's do; only they may name a module:ATTR hand, a policy directory (the page
offers each --policy), or folders beyond the working directory that the page may read files
from (--allow-dir). Listening beyond this machine (--host other than the loopback) needs
--expose. See docs/app.md.
"""

from __future__ import annotations

import os
import time

from graspxl_jax.cli import (
    BackendOptions,
    ObjectCacheOption,
    SetOption,
    enable_compile_cache,
    fail,
    import_command_line_hand,
)
from graspxl_jax.options import frozen, option
from graspxl_jax.rollout.cli import OBJECT_NAME_REMOVED


@frozen
class AppOptions(SetOption, ObjectCacheOption, BackendOptions):
    """The app's options: the page's first choices (as the rollout's options) and the server."""

    PROG = "python -m graspxl_jax.app"
    RAW_DESCRIPTION = True
    REMOVED = OBJECT_NAME_REMOVED

    hand: str = option("mano", help="hand name or module:ATTR (default mano)")
    policy: tuple[str, ...] = option(
        (),
        action="append",
        metavar="DIR",
        help="a policy (run or checkpoint) directory the page offers; repeat for more; the "
        "first is the first choice (default: the shipped policy)",
    )
    object: str = option(
        "procedural:mug-0000",
        metavar="SRC",
        help="mesh or URDF file, or procedural:<family>-<seed> (procedural:mug-0000)",
    )
    port: int = option(8080, help="port (default 8080)")
    host: str = option("127.0.0.1", help="address to listen on (127.0.0.1)")
    expose: bool = option(
        False,
        help="allow a --host other than the loopback: every machine that reaches it, with the "
        "printed URL's token, can drive the app (run rollouts, write files under --out)",
    )
    allow_dir: tuple[str, ...] = option(
        (),
        action="append",
        metavar="DIR",
        help="a folder the page may load meshes and selector files from (besides the working "
        "directory and the upload folder); repeat for more",
    )
    out: str = option("app_out", metavar="DIR", help="where runs and exports go")
    num: int = option(1, metavar="K", help="objectives per run")
    seed: int = option(0, help="objective sampling seed")

    def choices(self):
        """The page's first `graspxl_jax.app.Choices` (a procedural object by its name)."""
        from graspxl_jax.app import Choices

        builtin = self.object.startswith("procedural:")
        return Choices(
            hand=self.hand,
            policy=self.policy[0] if self.policy else None,
            object_path=None if builtin else self.object,
            object_name=self.object.removeprefix("procedural:") if builtin else None,
            num=self.num,
            seed=self.seed,
            overrides=self.set,
            backend=self.backend,
            threads=self.threads,
            object_cache=self.object_cache,
        )


def main(argv: list[str] | None = None) -> int:
    """Serve until interrupted; returns the exit status (2 when the first choices fail)."""
    from graspxl_jax.app import GraspApp
    from graspxl_jax.app.access import is_loopback
    from graspxl_jax.errors import GraspXLError

    args = AppOptions.parse(argv)
    if not is_loopback(args.host) and not args.expose:
        return fail(
            f"--host {args.host} would serve the app to other machines: add --expose if that is "
            "what you want (anyone who reaches it with the printed URL can drive the app)"
        )
    try:
        import_command_line_hand(args.hand)
    except GraspXLError as e:
        return fail(e)
    enable_compile_cache()
    try:
        app = GraspApp(
            args.choices(),
            host=args.host,
            port=args.port,
            out_dir=args.out,
            policies=tuple(args.policy),
            allow_dirs=tuple(args.allow_dir),
            expose=args.expose,
        )
    except GraspXLError as e:
        return fail(e)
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
