"""The ``--backend`` and ``--threads`` flags every command that steps worlds shares."""

from __future__ import annotations

import argparse

BACKEND_CHOICES = ("auto", "native", "mjx")


def _threads(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"--threads must be >= 1, got {value}")
    return value


def add_backend_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``--backend`` (default auto: mjx when JAX sees a GPU, native MuJoCo otherwise) and
    ``--threads`` (native backend; default: the usable cores)."""
    p.add_argument(
        "--backend",
        choices=BACKEND_CHOICES,
        default="auto",
        help="physics: native MuJoCo on CPU threads, or MJX (auto: mjx on a GPU, else native)",
    )
    p.add_argument(
        "--threads",
        type=_threads,
        help="native backend: physics threads (default: the usable cores)",
    )
