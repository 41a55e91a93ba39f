"""The paper's evaluation metrics, as pure NumPy functions of recorded per-step env metrics.

A rollout records, for each of the env's `STEP_KEYS`, an array ``(T, N)``: T control steps of
N trials. `final_metrics` reduces it to one value per trial (the last step; a trial that was
ever unstable fails and has no errors), `summarize` to means per object and overall, over all
trials and over the successful ones; `outcomes` says where each trial failed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

ERROR_KEYS = (
    "midpoint_error_cm",
    "heading_error_rad",
    "heading_chord",
    "rotation_error_rad",
    "contact_ratio",
)
"""Per-trial values averaged over all trials and over the successful ones."""

STEP_KEYS = ("success", "lift", "unstable", *ERROR_KEYS)
"""The env's ``state.metrics`` keys `final_metrics` reduces."""

RECORD_KEYS = (*STEP_KEYS, "n_contacts")
"""The env's ``state.metrics`` keys a rollout records at every step (`outcomes` needs the
hand-object contact count)."""

OUTCOMES = ("success", "unstable", "not_held", "dropped", "not_lifted", "off_target")
"""Where a trial ended (`outcomes`): a success; physics blew up; no hand contact at the end of
the hold (never grasped, or lost before the lift); held then, no contact at the end (lost in
the lift); still held at the end but lifted no more than the success height; held and lifted
with the midpoint too far from the target."""


def outcomes(steps: Mapping[str, np.ndarray], hold_end: int, success_lift: float) -> np.ndarray:
    """Each trial's `OUTCOMES` entry, the first that applies in that order.

    Args:
      steps: ``success``, ``unstable``, ``lift`` and ``n_contacts``, each ``(T, N)``.
      hold_end: the number of grasp + hold steps (the lift starts after step ``hold_end``).
      success_lift: the env's ``success.lift`` (m).

    Returns:
      ``(N,)`` strings.
    """
    final = _success_and_unstable(steps)
    contacts = np.asarray(steps["n_contacts"], np.float64)
    held_at_lift = contacts[min(hold_end, contacts.shape[0]) - 1] > 0
    held_at_end = contacts[-1] > 0
    lifted = np.asarray(steps["lift"], np.float64)[-1] > success_lift
    out = np.full(contacts.shape[1], "off_target", dtype=object)
    for name, where in reversed(
        (
            ("success", final["success"]),
            ("unstable", final["unstable"]),
            ("not_held", ~held_at_lift),
            ("dropped", ~held_at_end),
            ("not_lifted", ~lifted),
        )
    ):
        out[where] = name
    return out


def _success_and_unstable(steps: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``success`` and ``unstable`` per trial ``(N,)`` (see `final_metrics`)."""
    unstable = (np.asarray(steps["unstable"]) > 0).any(axis=0)
    return {"success": (np.asarray(steps["success"])[-1] > 0) & ~unstable, "unstable": unstable}


def final_metrics(steps: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """One value per trial: the last step's metrics.

    Success is the env's success at the last step (object lifted more than ``success.lift``,
    held, midpoint within ``success.midpoint`` of the target). A trial whose physics was
    unstable at any step counts as a failure and its errors are NaN (left out of the means).

    Args:
      steps: every key of `STEP_KEYS`, each ``(T, N)``.

    Returns:
      ``success``, ``unstable`` (bool), ``lift`` and every key of `ERROR_KEYS`, each ``(N,)``.
    """
    missing = [k for k in STEP_KEYS if k not in steps]
    if missing:
        raise KeyError(f"recorded metrics lack {missing}")
    out = _success_and_unstable(steps)
    unstable = out["unstable"]
    last = {k: np.asarray(steps[k], np.float64)[-1] for k in STEP_KEYS}
    out["lift"] = np.where(unstable, np.nan, last["lift"])
    out.update({k: np.where(unstable, np.nan, last[k]) for k in ERROR_KEYS})
    return out


def _mean(x: np.ndarray) -> float | None:
    """Mean of the finite entries, None when there are none."""
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else None


def group_stats(trials: Mapping[str, np.ndarray]) -> dict:
    """Statistics of one group of trials (one object, or all of them).

    Args:
      trials: `final_metrics` of the group's trials, each ``(n,)``.

    Returns:
      ``n``, ``n_success``, ``n_unstable``, ``success_rate`` (fraction), ``all`` and
      ``successful``: dicts of the means of `ERROR_KEYS` over all trials and over the
      successful ones (None where no trial qualifies); with an ``outcome`` entry
      (`outcomes`), ``outcomes``: the count of each of `OUTCOMES`.
    """
    success = np.asarray(trials["success"], bool)
    n = int(success.size)
    extra = {}
    if "outcome" in trials:
        found = np.asarray(trials["outcome"], object)
        extra["outcomes"] = {name: int((found == name).sum()) for name in OUTCOMES}
    return {
        "n": n,
        "n_success": int(success.sum()),
        "n_unstable": int(np.asarray(trials["unstable"], bool).sum()),
        "success_rate": float(success.mean()) if n else None,
        "all": {k: _mean(np.asarray(trials[k], np.float64)) for k in ERROR_KEYS},
        "successful": {k: _mean(np.asarray(trials[k], np.float64)[success]) for k in ERROR_KEYS},
        **extra,
    }


def summarize(
    trials: Mapping[str, np.ndarray], trial_object: np.ndarray, names: Sequence[str]
) -> dict:
    """Per-object and overall statistics.

    Overall means are over trials (with the same number of trials per object, the all-trial
    means equal the means of the per-object means).

    Args:
      trials: `final_metrics`, each ``(N,)``.
      trial_object: ``(N,)`` index into ``names`` of each trial's object.
      names: ``(K,)`` object names (keys of ``objects``).

    Returns:
      ``{"overall": group_stats, "objects": {name: group_stats}}``.
    """
    trial_object = np.asarray(trial_object)
    objects = {}
    for k, name in enumerate(names):
        rows = trial_object == k
        objects[name] = group_stats({key: np.asarray(v)[rows] for key, v in trials.items()})
    return {"overall": group_stats(trials), "objects": objects}


# Paper-style table: (header, key, unit scale, decimals) per column.
_COLUMNS = (
    ("suc. %", "success_rate", 100.0, 1),
    ("mid. cm", "midpoint_error_cm", 1.0, 2),
    ("head. rad", "heading_error_rad", 1.0, 3),
    ("rot. rad", "rotation_error_rad", 1.0, 3),
    ("contact %", "contact_ratio", 100.0, 1),
    ("chord", "heading_chord", 1.0, 3),
)


def _cells(stats: dict, which: str) -> list[str]:
    out = []
    for head, key, scale, decimals in _COLUMNS:
        value = stats["success_rate"] if key == "success_rate" else stats[which][key]
        w = len(head)
        out.append(f"{'-':>{w}}" if value is None else f"{value * scale:>{w}.{decimals}f}")
    return out


def format_table(summary: dict, which: str = "all", name_width: int = 32) -> str:
    """A paper-style text table of `summarize`'s output: one row per object, then overall.

    Args:
      summary: `summarize` output.
      which: ``"all"`` (errors averaged over all trials) or ``"successful"``.
      name_width: object-name column width (longer names are cut from the left).
    """
    head = ["object".ljust(name_width), "    n"] + [h for h, *_ in _COLUMNS]
    lines = [f"errors over {which} trials", "  ".join(head)]
    rows = list(summary["objects"].items()) + [("overall", summary["overall"])]
    for i, (name, stats) in enumerate(rows):
        if i == len(rows) - 1:
            lines.append("-" * len(lines[1]))
        label = name if len(name) <= name_width else "..." + name[-(name_width - 3) :]
        cells = [label.ljust(name_width), f"{stats['n']:5d}", *_cells(stats, which)]
        lines.append("  ".join(cells))
    return "\n".join(lines)


def format_outcomes(summary: dict) -> str:
    """One line: how many trials ended in each of `OUTCOMES` (empty without outcomes)."""
    counts = summary["overall"].get("outcomes")
    if not counts:
        return ""
    return "outcomes: " + ", ".join(f"{k} {v}" for k, v in counts.items())
