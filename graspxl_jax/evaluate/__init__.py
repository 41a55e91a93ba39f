"""Evaluation: the paper's protocol for a trained policy or the PD baseline. See
docs/evaluation.md.

``python -m graspxl_jax.evaluate --policy DIR --objects SRC...`` runs it; `evaluate` is the
same from Python, on ``(source, asset)`` pairs and any ``controller(state) -> action``.
"""

from graspxl_jax.env.poses import closed_pose, grasp_targets
from graspxl_jax.evaluate.baseline import (
    Controller,
    PDBaseline,
    pd_controller,
    pd_env_config,
)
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
from graspxl_jax.evaluate.policy import Policy, find_checkpoint, load_policy, policy_controller
from graspxl_jax.evaluate.protocol import Trial, evaluate, plan_trials, rollout

__all__ = [
    "ERROR_KEYS",
    "OUTCOMES",
    "RECORD_KEYS",
    "STEP_KEYS",
    "Controller",
    "ObjectiveSpec",
    "PDBaseline",
    "Policy",
    "Trial",
    "closed_pose",
    "evaluate",
    "final_metrics",
    "find_checkpoint",
    "format_outcomes",
    "format_table",
    "grasp_targets",
    "group_stats",
    "load_policy",
    "outcomes",
    "parse_entries",
    "pd_controller",
    "pd_env_config",
    "plan_trials",
    "policy_controller",
    "read_objectives",
    "rollout",
    "summarize",
]
