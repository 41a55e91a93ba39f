"""Evaluation: the paper's protocol for a trained policy or a baseline. See docs/evaluation.md.

``python -m graspxl_jax.evaluate --policy DIR --objects SRC...`` runs it; `evaluate` is the
same from Python, on ``(source, asset)`` pairs and any ``controller(state) -> action`` (the
controllers live in `graspxl_jax.control`).
"""

from graspxl_jax.evaluate.metrics import (
    ERROR_KEYS,
    OUTCOMES,
    RECORD_KEYS,
    STEP_KEYS,
    final_metrics,
    format_outcomes,
    format_table,
    group_stats,
    outcomes,
    summarize,
)
from graspxl_jax.evaluate.objectives import ObjectiveSpec, parse_entries, read_objectives
from graspxl_jax.evaluate.protocol import Trial, evaluate, plan_trials, rollout

__all__ = [
    "ERROR_KEYS",
    "OUTCOMES",
    "RECORD_KEYS",
    "STEP_KEYS",
    "ObjectiveSpec",
    "Trial",
    "evaluate",
    "final_metrics",
    "format_outcomes",
    "format_table",
    "group_stats",
    "outcomes",
    "parse_entries",
    "plan_trials",
    "read_objectives",
    "rollout",
    "summarize",
]
