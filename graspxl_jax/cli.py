"""What the ``python -m graspxl_jax.<package>`` commands share: the error exit, the compile
cache, and the options several of them take, as fields of `graspxl_jax.options` dataclasses
(one help text each) that a command's options class inherits."""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
from collections.abc import Callable

from graspxl_jax.errors import GraspXLError
from graspxl_jax.options import Options, frozen, option

ERROR_STATUS = 2
"""Exit status of a command that stopped on a `GraspXLError` (argparse's for bad usage too)."""


def fail(message: object) -> int:
    """Print ``error: <message>`` to stderr; returns `ERROR_STATUS`."""
    print(f"error: {message}", file=sys.stderr)
    return ERROR_STATUS


def exit_status(
    command: Callable[[], object], errors: type[Exception] | tuple = GraspXLError
) -> int:
    """Run ``command``: 0 (or the int it returns), or `fail`'s status on one of ``errors``.

    >>> exit_status(lambda: run(args))    # doctest: +SKIP
    """
    try:
        status = command()
    except errors as e:
        return fail(e)
    return status if isinstance(status, int) else 0


def import_command_line_hand(name: str | None) -> None:
    """Import the ``--hand package.module:ATTR`` a command line names (a new hand's code runs).

    The one way such a hand enters a process: a name read from data (a policy manifest, a
    motion's metadata, the app's page) resolves only to a registered hand or one imported here
    (`graspxl_jax.hands.resolve_hand`).

    Raises:
      HandError: the module does not import, or its attribute is not a `HandSpec`.
    """
    if name and ":" in name:
        from graspxl_jax.hands import import_hand

        import_hand(name)


def enable_compile_cache() -> None:
    """Keep compiled programs across runs (``~/.cache/graspxl_jax/jax``) unless a cache is set."""
    import jax

    if not jax.config.jax_compilation_cache_dir:
        cache = pathlib.Path.home() / ".cache" / "graspxl_jax" / "jax"
        jax.config.update("jax_compilation_cache_dir", str(cache))


def _threads(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"--threads must be >= 1, got {value}")
    return value


def _backends() -> tuple[str, ...]:
    from graspxl_jax.physics import BACKENDS  # imports JAX: only when a parser is built

    return BACKENDS


# -- options several commands share (fields of their options dataclasses) ----------------------


@frozen
class BackendOptions(Options):
    """``--backend`` (default auto: mjx when JAX sees a GPU, native MuJoCo otherwise) and
    ``--threads`` (native backend; default: the usable cores)."""

    backend: str = option(
        "auto",
        choices=_backends,
        help="physics: native MuJoCo on CPU threads, or MJX (auto: mjx on a GPU, else native)",
    )
    threads: int | None = option(
        None, type=_threads, help="native backend: physics threads (default: the usable cores)"
    )


@frozen
class ObjectCacheOption(Options):
    """``--object-cache DIR`` (default: the objects pipeline's cache)."""

    object_cache: str | None = option(
        None, help="objects cache directory (default: the pipeline's)"
    )


@frozen
class DataRootOption(Options):
    """``--data-root DIR`` (default ``$GRASPXL_DATA``, read when the parser is built)."""

    data_root: str | None = option(
        default_factory=lambda: os.environ.get("GRASPXL_DATA"),
        help="where the lists' shared data lives (default $GRASPXL_DATA, else ../shared)",
    )


@frozen
class PrepareOptions(DataRootOption, ObjectCacheOption):
    """How a command that takes ``--objects`` prepares them: ``--data-root``,
    ``--object-cache`` and ``--jobs``."""

    jobs: int = option(1, help="processes preparing uncached objects")


@frozen
class ProgressOption(Options):
    """``--no-progress``."""

    no_progress: bool = option(False, help="no progress bars")


SET_HELP = "run config overrides (env.*, scene.*, reward.free.*), e.g. env.episode.grasp_steps=50"
_SET = dict(nargs="+", action="extend", metavar="KEY=VALUE")


def set_option(help: str | None = SET_HELP):
    """The ``--set KEY=VALUE ...`` field (`SetOption`'s), with a command's own ``help``."""
    return option((), help=help, **_SET)


@frozen
class SetOption(Options):
    """``--set KEY=VALUE ...`` (repeatable; run config overrides,
    `graspxl_jax.config.apply_overrides`)."""

    set: tuple[str, ...] = set_option()
