"""Experiments: the paper's tables as named rows, each trained (once per shared run) and
evaluated into ``experiments/results/<row>.json``; ``docs/results.md`` is rendered from those.

``python -m graspxl_jax.experiment NAME`` runs a row (``make experiment NAME=...``);
``list`` names them; ``table`` renders the results. Rows are declared in
``experiments/configs/`` (see `graspxl_jax.experiment.config`).
"""

from graspxl_jax.experiment.config import (
    Catalogue,
    ExperimentError,
    Group,
    Line,
    ObjectSet,
    Row,
    Table,
    Training,
    load_catalogue,
)
from graspxl_jax.experiment.run import describe, prepare_set, run_experiment
from graspxl_jax.experiment.table import render

__all__ = [
    "Catalogue",
    "ExperimentError",
    "Group",
    "Line",
    "ObjectSet",
    "Row",
    "Table",
    "Training",
    "describe",
    "load_catalogue",
    "prepare_set",
    "render",
    "run_experiment",
]
