"""Retries of a batch rerun whole: keep each world's first successful attempt.

``rollout --attempts`` and ``generate --attempts`` rerun a batch of fixed shape (a compiled
program) with each attempt's plan draws (`graspxl_jax.evaluate.objectives.retry_keys`) and
keep, for each world that had not yet succeeded, the frames of the first attempt that does.
``evaluate --attempts`` reruns only its failed trials, in resumable batches of their own, so
it has its own loop.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def keep_first_successes(
    frames: dict[str, np.ndarray],
    won: np.ndarray,
    attempts: int,
    rerun: Callable[[int], dict[str, np.ndarray]],
    succeeded: Callable[[dict[str, np.ndarray]], np.ndarray],
    before: Callable[[int, np.ndarray], None] | None = None,
) -> np.ndarray:
    """Rerun the batch up to ``attempts`` episodes per world; returns ``(n,)`` int, each
    world's kept attempt (0: the first, also for a world that never succeeds).

    Args:
      frames: the first attempt's arrays, each time-major ``(T, N, ...)``; updated in place:
        a world that failed takes the frames of its first attempt that succeeds.
      won: ``(n,)`` bool, the first attempt's success of worlds ``0..n-1`` (``n <= N``; the
        others pad the batch and are never taken).
      attempts: episodes per world at most (1: nothing is rerun).
      rerun: attempt ``a >= 1`` -> the whole batch's frames with that attempt's draws.
      succeeded: frames -> ``(n,)`` bool, the rule ``won`` was computed with.
      before: called as ``before(a, lost)`` (``lost``: ``(n,)`` bool) before each rerun.
    """
    won = np.array(won, bool)
    used = np.zeros(len(won), np.int64)
    for attempt in range(1, attempts):
        if won.all():
            break
        if before is not None:
            before(attempt, ~won)
        again = rerun(attempt)
        take = np.flatnonzero(~won & succeeded(again))
        for k in frames:
            frames[k][:, take] = again[k][:, take]
        used[take] = attempt
        won[take] = True
    return used
