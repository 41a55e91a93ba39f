"""Experiment rows: what to train, what to evaluate, and the paper's numbers beside them.

A `Row` is one line of one of the paper's tables on one test set: a policy (a `Training`, or
the PD baseline), the objects it is evaluated on (an `ObjectSet`), the objectives per object
and which of their components are given, and the paper's numbers for that line. Rows that
differ only in evaluation name the same `Training` and share its run directory. A `Table`
lays rows out as the paper does (lines x test sets), for ``docs/results.md``.

Rows and tables are declared in ``experiments/configs/*.py``: each module may define ``ROWS``
(a list of `Row`) and ``TABLES`` (a list of `Table`); modules whose name starts with ``_``
hold shared definitions and are imported by the others (``from ._common import ...``).
Nothing here imports JAX.
"""

from __future__ import annotations

import dataclasses
import fnmatch
import hashlib
import importlib
import pathlib
import sys
import types
from collections.abc import Mapping, Sequence

from graspxl_jax.errors import GraspXLError

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
DEFAULT_CONFIGS = REPO_ROOT / "experiments" / "configs"
DEFAULT_ROOT = REPO_ROOT / "experiments"
"""``runs/`` (training runs) and ``results/`` (one JSON per row) live here."""

COMPONENTS = ("heading", "roll", "midpoint")
"""Objective components (`graspxl_jax.evaluate.protocol.COMPONENTS`); the heading is always
given."""

METRICS = ("success", "midpoint_cm", "heading_rad", "rotation_rad", "contact")
"""Table columns: success %, midpoint error cm, heading error rad, rotation error rad,
contact ratio %."""

COMMANDS = ("list", "table")
"""CLI words that cannot be row names."""

BASELINES = ("pd",)


class ExperimentError(GraspXLError):
    """An unknown row, a malformed config, or a run that cannot serve a row."""


@dataclasses.dataclass(frozen=True)
class ObjectSet:
    """Objects to train or evaluate on.

    Attributes:
      name: short name (for messages and results).
      sources: repository-relative list files, folders or mesh paths, or procedural names.
      note: what the set stands in for, in a sentence.
      graspable: procedural family -> graspable-area selector (`graspxl_jax.objects.areas`);
        objects of other families and meshes are graspable everywhere.
      scale: the objects pipeline's ``scale`` (``"keep"``, ``"objaverse:small"``, ...).
      filter: the pipeline's size filter (``apply_filter``; off for the paper's own objects,
        which it evaluated all of).
      mass_rule: the pipeline's ``mass_rule`` (``"urdf"``: the URDFs' own ``<inertial>``).
      paper_objectives: a repository-relative folder of the paper's objects whose label files
        give the objectives (`graspxl_jax.evaluate.paper_objectives`: each object's
        ``<name>_label.pkl``, the first ``per_object`` of its 25), or None for sampled ones.
    """

    name: str
    sources: tuple[str, ...]
    note: str
    graspable: Mapping[str, object] = dataclasses.field(default_factory=dict)
    scale: str = "keep"
    filter: bool = True
    mass_rule: str = "shell"
    paper_objectives: str | None = None

    def selector(self, source: str):
        """The graspable selector of one expanded source, or None for the whole object."""
        if not source.startswith("procedural:"):
            return None
        family = source.removeprefix("procedural:").rsplit("-", 1)[0]
        return self.graspable.get(family)


@dataclasses.dataclass(frozen=True)
class Training:
    """One training run, shared by every row that names it.

    Attributes:
      name: the run directory's name, ``<root>/runs/<name>``.
      hand: a registered hand, or ``module:ATTR`` naming a `HandSpec`.
      objects: the training objects.
      overrides: dotted ``key=value`` overrides of the run config
        (`graspxl_jax.config.train_config`).
      note: what differs from the paper's training, in a sentence.
    """

    name: str
    hand: str
    objects: ObjectSet
    overrides: tuple[str, ...] = ()
    note: str = ""

    def config(self, steps: int | None = None):
        """The run's config with the overrides (and ``total_steps=steps`` if given).

        Raises:
          GraspXLError: an override with an unknown key or a value of the wrong type.
        """
        from graspxl_jax.config import apply_overrides, train_config

        cfg = apply_overrides(train_config(self.hand), self.overrides)
        if steps is not None:
            cfg.total_steps = int(steps)
        return cfg

    def run_name(self, steps: int | None = None) -> str:
        """Run directory name: a shortened run (``--steps``) gets its own directory."""
        return self.name if steps is None else f"{self.name}-steps{steps}"


@dataclasses.dataclass(frozen=True)
class Row:
    """One experiment: a policy (or baseline) evaluated on one object set.

    Attributes:
      name: the experiment's name (``make experiment NAME=<name>``).
      objects: the evaluation objects.
      per_object: objectives sampled per object.
      paper: the paper's numbers for this row (keys of `METRICS`), or None (not in the paper).
      source: where the paper's numbers are printed (table, line, test set).
      differs: what differs from the paper's experiment, in a sentence or two.
      training: the policy's training run; None for a baseline or the shipped policy.
      baseline: ``"pd"`` for the PD baseline, else None.
      shipped: the row evaluates the shipped policy of ``hand`` (``graspxl_jax/policies``).
      hand: the baseline's or shipped policy's hand (a training row takes its training's).
      given: objective components given to the policy (the others take their defaults).
      friction_spread: each object's friction is drawn uniformly within this of the scene's
        default friction (seeded per object); 0 keeps the default.
      eval_overrides: run config overrides of the evaluation, as ``evaluate --set`` takes them
        (``env.episode.grasp_steps=50``).
      seed: objective sampling (and friction) seed.
    """

    name: str
    objects: ObjectSet
    per_object: int
    paper: Mapping[str, float] | None
    source: str
    differs: str
    training: Training | None = None
    baseline: str | None = None
    shipped: bool = False
    hand: str | None = None
    given: tuple[str, ...] = COMPONENTS
    friction_spread: float = 0.0
    eval_overrides: tuple[str, ...] = ()
    seed: int = 0

    def __post_init__(self):
        at = f"row {self.name!r}"
        if not self.name or self.name in COMMANDS or any(c in self.name for c in " /*?["):
            raise ExperimentError(f"{at}: a name is a word without / * ? [ and not {COMMANDS}")
        if (self.training is not None) + (self.baseline is not None) + self.shipped != 1:
            raise ExperimentError(f"{at}: give exactly one of training, baseline and shipped")
        if self.baseline is not None and self.baseline not in BASELINES:
            raise ExperimentError(f"{at}: baseline must be one of {BASELINES}")
        if (self.baseline is not None or self.shipped) and not self.hand:
            raise ExperimentError(f"{at}: a baseline or shipped row needs a hand")
        if self.training is not None and self.hand not in (None, self.training.hand):
            raise ExperimentError(f"{at}: hand {self.hand!r} but training {self.training.hand!r}")
        if self.training is not None:
            object.__setattr__(self, "hand", self.training.hand)
        if "heading" not in self.given or set(self.given) - set(COMPONENTS):
            raise ExperimentError(f"{at}: given must hold 'heading' and only {COMPONENTS}")
        if self.per_object < 1 or self.friction_spread < 0:
            raise ExperimentError(f"{at}: per_object must be >= 1 and friction_spread >= 0")
        unknown = sorted(set(self.paper or {}) - set(METRICS))
        if unknown:
            raise ExperimentError(f"{at}: paper numbers {unknown} are not among {METRICS}")

    def to_dict(self) -> dict:
        """The row as JSON-able data (nested sets and training included)."""
        return _jsonable(dataclasses.asdict(self))


@dataclasses.dataclass(frozen=True)
class Group:
    """One test set's block of a table.

    Attributes:
      title: as the paper names it (``"PartNet test set"``).
      metrics: columns shown (keys of `METRICS`).
    """

    title: str
    metrics: tuple[str, ...] = METRICS


@dataclasses.dataclass(frozen=True)
class Line:
    """One line of a table: one cell per group.

    Attributes:
      label: as the paper prints it (``"w/o Guidance"``).
      cells: per group, a row name, a tuple of row names (their trials pooled, e.g. an
        average over object sizes) or None (no such experiment).
      paper: per group, the paper's numbers when they are not the row's own (a pooled cell,
        or a row printed with other numbers in another table); None takes the rows'.
    """

    label: str
    cells: tuple[str | tuple[str, ...] | None, ...]
    paper: tuple[Mapping[str, float] | None, ...] | None = None


@dataclasses.dataclass(frozen=True)
class Table:
    """One of the paper's tables.

    Attributes:
      key: a short key (``"2"``, ``"friction"``).
      title: heading in ``docs/results.md``.
      groups: the test sets (column blocks).
      lines: the lines.
      note: a paragraph under the heading.
      reference: the label of the line every other is compared with, metric by metric,
        against the paper's same difference (an ablation table's "Ours"); "": none.
    """

    key: str
    title: str
    groups: tuple[Group, ...]
    lines: tuple[Line, ...]
    note: str = ""
    reference: str = ""


@dataclasses.dataclass(frozen=True)
class Catalogue:
    """Every row and table of a configs folder.

    Attributes:
      rows: by name, in declaration order.
      tables: in file order.
      configs: the folder they came from.
    """

    rows: dict[str, Row]
    tables: tuple[Table, ...]
    configs: pathlib.Path

    def row(self, name: str) -> Row:
        """The row ``name``.

        Raises:
          ExperimentError: no such row (the message lists the known ones).
        """
        if name not in self.rows:
            raise ExperimentError(f"unknown experiment {name!r}; known: {', '.join(self.rows)}")
        return self.rows[name]

    def select(self, patterns: Sequence[str]) -> list[Row]:
        """Rows named by ``patterns`` (names or shell patterns such as ``t6-*``), in order.

        Raises:
          ExperimentError: a pattern that matches no row.
        """
        out: dict[str, Row] = {}
        for pattern in patterns:
            hits = fnmatch.filter(self.rows, pattern) if any(c in pattern for c in "*?[") else []
            if not hits:
                hits = [self.row(pattern).name]
            out.update((h, self.rows[h]) for h in hits)
        return list(out.values())

    def trainings(self) -> dict[str, Training]:
        """Every training that a row names, by run name."""
        return {r.training.name: r.training for r in self.rows.values() if r.training}

    def sharing(self, training: Training) -> list[str]:
        """Names of the rows that use ``training``'s run."""
        return [r.name for r in self.rows.values() if r.training and r.training == training]


def _jsonable(x):
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    return x


def _package(configs: pathlib.Path) -> str:
    """Register ``configs`` as a package (so its modules import each other relatively)."""
    name = "_graspxl_xp_" + hashlib.sha1(str(configs).encode()).hexdigest()[:10]
    if name not in sys.modules:
        pkg = types.ModuleType(name)
        pkg.__path__ = [str(configs)]
        sys.modules[name] = pkg
    return name


def load_catalogue(configs: str | pathlib.Path = DEFAULT_CONFIGS) -> Catalogue:
    """Read every ``ROWS`` and ``TABLES`` of the config modules in ``configs``.

    Raises:
      ExperimentError: a missing folder, a module that fails to import, duplicate row names,
        two different trainings with one run name, or a table naming an unknown row.
    """
    configs = pathlib.Path(configs).resolve()
    if not configs.is_dir():
        raise ExperimentError(f"configs folder {configs} does not exist")
    package = _package(configs)
    rows: dict[str, Row] = {}
    tables: list[Table] = []
    for path in sorted(configs.glob("*.py")):
        if path.name.startswith("_"):
            continue
        try:
            module = importlib.import_module(f"{package}.{path.stem}")
        except GraspXLError as e:
            raise ExperimentError(f"{path}: {e}") from None
        except Exception as e:  # a broken config file: say which, whatever it raised
            raise ExperimentError(f"{path} does not load: {type(e).__name__}: {e}") from e
        for row in getattr(module, "ROWS", []):
            if row.name in rows:
                raise ExperimentError(f"{path}: row {row.name!r} is declared twice")
            rows[row.name] = row
        tables += list(getattr(module, "TABLES", []))
    seen: dict[str, Training] = {}
    for row in rows.values():
        t = row.training
        if t is not None and seen.setdefault(t.name, t) != t:
            raise ExperimentError(f"two different trainings are named {t.name!r}")
    for table in tables:
        for line in table.lines:
            if len(line.cells) != len(table.groups):
                raise ExperimentError(f"table {table.key} line {line.label!r}: one cell per group")
            for cell in line.cells:
                for name in (cell,) if isinstance(cell, str) else cell or ():
                    if name not in rows:
                        raise ExperimentError(
                            f"table {table.key} line {line.label!r} names unknown row {name!r}"
                        )
    return Catalogue(rows, tuple(tables), configs)
