"""The object splits: ``objects/{train,validation,test}.txt`` by a stated rule (issue 45).

``python -m graspxl_jax.objects.splits write`` regenerates the three lists and the opt-in
``objects/train_noncommercial.txt`` from the corpus: the YCB and GSO scans and the paper's
training objects under ``../shared/objects``, the 1000 random URDFs of the pip package
``pybullet`` and the procedural families. ``... splits check`` regenerates them in memory and
compares them with the files. The rule (docs/objects.md, "Splits"):

1. Pins. The objects the shipped policies were trained on stay in train (`TRAINED_ON`); the
   objects every setting and checkpoint was chosen on stay in validation (`CHOSEN_ON`); the
   experiments' mesh test set (`MESH_TEST`, ``experiments/configs/mesh_test.txt``) never goes
   to train (a pybullet object of it that the rule sends to train is held out: in no list).
2. ``graspxl_mixed_train`` (CC BY-NC) goes only to ``train_noncommercial.txt``;
   ``graspxl_partnet_test`` (the paper's test set) is in no list.
3. Procedural objects: by family and seed (`procedural_seeds`).
4. Every other file: ``bucket = int(sha256[:16], 16) % 100`` of its content digest (the bytes
   `load_mesh` hashes); ``bucket < test`` goes to test, ``< validation`` to validation, the rest
   to train, with the thresholds of its source in `SHARES`.

Only objects that pass the pipeline's default size checks are listed (a filtered object would
be skipped by training and evaluation). Each list line ends in a comment the list readers
ignore: ``# sha256:<first 16 hex digits> <source> [categories]``. The categories (`categories`)
come from the extents after the pipeline's scaling, measured without coacd (`measure`).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import pathlib
import sys
import textwrap
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence

from graspxl_jax.objects.config import ObjectConfig
from graspxl_jax.objects.errors import FilteredError, ObjectError
from graspxl_jax.objects.load import clean_mesh, urdf_mesh_file
from graspxl_jax.objects.prepare import as_labelled_mesh, scaled
from graspxl_jax.objects.procedural import FAMILIES, PROCEDURAL_PREFIX, make_procedural
from graspxl_jax.objects.scale import check_filter
from graspxl_jax.objects.sources import PYBULLET_DATA_PREFIX, pybullet_data_path

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
LIST_DIR = REPO_ROOT / "objects"
DEFAULT_SHARED = REPO_ROOT.parent / "shared"
SHARED_LINE_PREFIX = "../../shared/"
"""How a list in ``objects/`` names a file under `DEFAULT_SHARED` (relative to the list)."""

SPLITS = ("train", "validation", "test")
NONCOMMERCIAL = "train_noncommercial"
LIST_FILES = {s: f"{s}.txt" for s in (*SPLITS, NONCOMMERCIAL)}
SOURCES = ("ycb", "gso", "pybullet", "procedural", "graspxl_mixed_train")
REAL_SOURCES = ("ycb", "gso")
"""Scans of real objects. The pybullet random URDFs are synthetic blobs; the procedural and
PartNet-derived objects are modelled."""

SHARES = {"ycb": (60, 70), "gso": (60, 70), "pybullet": (1, 6)}
"""Per source: ``bucket < a`` test, ``a <= bucket < b`` validation, the rest train."""
PROCEDURAL_SEEDS = {"train": range(0, 100), "validation": range(100, 104), "test": range(130, 133)}
"""Seeds of every family in each list, but for the test seeds of `TEST_SEEDS`' families. 0-99
and 100-103 are `procedural.SPLIT_SEEDS`' train seeds and the first validation seeds; 104-129
(the rest of its validation split and the procedural test split of the paper tables) are in
none of these lists; 130 on were never generated before these lists (three seeds: enough
knives, scissors and hammers for the test split's tall and thin quotas)."""
TEST_SEEDS = {
    **{f: range(130, 132) for f in ("box", "can", "bowl", "flat_tool", "large")},
    "shoe": range(130, 139),
}
"""The test seeds of the families added after the paper's six (`procedural.PAPER_FAMILIES`):
two each, and nine shoes for the shoe-like quota. Fewer than three because the real-mesh quota
(40 %) caps the test split at 82 objects with its 33 scans: 62 objects before them, 10 of the
four families, 9 shoes (11 % of 81)."""


def procedural_seeds(family: str, split: str) -> range:
    """The seeds of one procedural family in one list (`PROCEDURAL_SEEDS`, `TEST_SEEDS`)."""
    if split == "test" and family in TEST_SEEDS:
        return TEST_SEEDS[family]
    return PROCEDURAL_SEEDS[split]


TRAINED_ON = frozenset(
    [f"pybullet/{i:03d}" for i in range(10)]
    + [
        "gso/ACE_Coffee_Mug_Kristen_16_oz_cup",
        "gso/Folic_Acid",
        "gso/NESCAFE_NESCAFE_TC_STKS_DECAF_6_CT",
        "gso/Crunch_Girl_Scouts_Candy_Bars_Peanut_Butter_Creme_78_oz_box",
        "gso/Sony_Acid_Music_Studio",
        "gso/Vans_Cereal_Honey_Nut_Crunch_11_oz_box",
        "gso/Chelsea_BlkHeelPMP_DwxLtZNxLZZ",
    ]
)
"""The files of ``objects/train.txt`` before issue 45 (the shipped policies trained on them;
its procedural seeds 0-7 are train seeds anyway)."""
CHOSEN_ON = frozenset(
    [f"pybullet/{i:03d}" for i in range(100, 104)]
    + ["gso/Threshold_Porcelain_Coffee_Mug_All_Over_Bead_White", "gso/Hyaluronic_Acid"]
)
"""The files of ``objects/validation.txt`` before issue 45 (its seeds 100-103 are validation
seeds anyway)."""
MESH_TEST = frozenset(f"pybullet/{i:03d}" for i in range(110, 203))
"""``experiments/configs/mesh_test.txt``: the pybullet numbers 110-202 (it lists those that pass
the filter)."""

CATEGORIES = ("box", "tall", "wide", "thin", "shoe")
BOX_FILL = 0.85
"""A box fills its oriented bounding box: convex hull volume / box volume >= 0.85 (a cylinder
fills pi/4 = 0.785, a sphere 0.52)."""
TALL, WIDE, THIN = 0.20, 0.07, 0.02  # m: largest extent >, smallest extent >, smallest extent <
OBJECTIVES_PER_OBJECT = 4
QUOTAS = {"objects": 50, "trials": 200, "real": 0.40, **{c: 0.10 for c in CATEGORIES}}
"""Issue 45's minimum composition of the test split (shares of its objects)."""


@dataclasses.dataclass(frozen=True)
class Item:
    """One object of the corpus.

    Attributes:
      source: one of `SOURCES`.
      name: ``<source>/<name>``, unique (e.g. ``ycb/008_pudding_box``, ``pybullet/042``,
        ``procedural/mug-0003``).
      line: the source as a list in ``objects/`` writes it.
      path: what `load_mesh` / `make_procedural` reads on this machine.
    """

    source: str
    name: str
    line: str
    path: str


@dataclasses.dataclass(frozen=True)
class Measure:
    """What the splits need of an object: the pipeline's checks without coacd.

    Attributes:
      digest: content digest (sha256 hex, `LabelledMesh.digest`).
      status: ``ok``, ``filtered`` or ``failed`` (as ``objects prepare`` would say, bar coacd).
      code: the filter or failure code, or None.
      extents: ``(3,)`` bounding-box size after scaling (m), or None.
      hull_fill: convex hull volume / oriented bounding-box volume, or None.
    """

    digest: str
    status: str
    code: str | None = None
    extents: tuple[float, float, float] | None = None
    hull_fill: float | None = None


@dataclasses.dataclass(frozen=True)
class Entry:
    """A listed object: its item, measure, categories and list."""

    item: Item
    measure: Measure
    categories: tuple[str, ...]
    split: str


# --- The corpus -------------------------------------------------------------------------------


def corpus(shared: pathlib.Path = DEFAULT_SHARED) -> list[Item]:
    """Every object the rule assigns, in list order.

    Args:
      shared: the shared data folder (``objects/ycb``, ``objects/gso``, ...).

    Raises:
      ObjectError: ``missing_file`` when a source folder or the pybullet package is missing.
    """
    root = pathlib.Path(shared) / "objects"
    rel = pathlib.Path(SHARED_LINE_PREFIX) / "objects"
    for sub in ("ycb", "gso", "pybullet_random_urdfs", "graspxl_mixed_train"):
        if not (root / sub).is_dir():
            raise ObjectError("missing_file", f"no {root / sub}: the corpus needs it")
    items = []
    for p in sorted((root / "ycb").glob("*.ply")):
        items.append(Item("ycb", f"ycb/{p.stem}", str(rel / "ycb" / p.name), str(p)))
    for p in sorted((root / "gso").glob("*/model.obj")):
        line = str(rel / "gso" / p.parent.name / p.name)
        items.append(Item("gso", f"gso/{p.parent.name}", line, str(p)))
    for i in range(1000):
        shared_copy = root / "pybullet_random_urdfs" / f"{i:03d}" / f"{i:03d}.urdf"
        if shared_copy.is_file():  # the same bytes as the wheel's
            line = str(rel / "pybullet_random_urdfs" / f"{i:03d}" / f"{i:03d}.urdf")
            path = str(shared_copy)
        else:
            line = f"{PYBULLET_DATA_PREFIX}random_urdfs/{i:03d}/{i:03d}.urdf"
            path = pybullet_data_path(line)
            if path == line:
                raise ObjectError(
                    "missing_file", "pybullet_data is not installed: pip install pybullet"
                )
        items.append(Item("pybullet", f"pybullet/{i:03d}", line, path))
    for split in SPLITS:
        for family in FAMILIES:
            for seed in procedural_seeds(family, split):
                name = f"{family}-{seed:04d}"
                line = f"{PROCEDURAL_PREFIX}{name}"
                items.append(Item("procedural", f"procedural/{name}", line, line))
    for p in sorted((root / "graspxl_mixed_train").glob("*/*.urdf")):
        line = str(rel / "graspxl_mixed_train" / p.parent.name / p.name)
        name = f"graspxl_mixed_train/{p.parent.name}"
        items.append(Item("graspxl_mixed_train", name, line, str(p)))
    return items


def item_name(line: str, source: str) -> str:
    """`Item.name` of a list line (``<source>/<name>``), from the line alone."""
    if line.startswith(PROCEDURAL_PREFIX):
        return f"procedural/{line.removeprefix(PROCEDURAL_PREFIX)}"
    path = pathlib.PurePosixPath(line.removeprefix(PYBULLET_DATA_PREFIX))
    if source == "ycb":
        return f"ycb/{path.stem}"
    if source == "pybullet":
        return f"pybullet/{path.stem}"
    return f"{source}/{path.parent.name}"


def line_path(line: str, list_dir: pathlib.Path = LIST_DIR) -> str:
    """What a list line names on this machine (the readers' resolution, `expand_sources`)."""
    if line.startswith(PROCEDURAL_PREFIX):
        return line
    if line.startswith(PYBULLET_DATA_PREFIX):
        return pybullet_data_path(line)
    return str(pathlib.Path(list_dir) / line)


def content_digest(path: str) -> str:
    """The content digest `load_mesh` / `make_procedural` give, without reading any geometry
    (procedural objects are generated): the sha256 of a mesh file's bytes, or of a URDF's bytes
    followed by those of each mesh it uses, in `load_mesh`'s order."""
    if path.startswith(PROCEDURAL_PREFIX):
        return make_procedural(path).digest
    files = [pathlib.Path(path)]
    if files[0].suffix.lower() == ".urdf":
        root = ET.parse(files[0]).getroot()
        for link in {link.get("name"): link for link in root.iter("link")}.values():
            for geom in link.findall("collision") or link.findall("visual"):
                mesh = geom.find("geometry/mesh")
                found = None if mesh is None else urdf_mesh_file(files[0], mesh.get("filename", ""))
                if found is not None:
                    files.append(found)
    h = hashlib.sha256()
    for f in files:
        h.update(f.read_bytes())
    return h.hexdigest()


def measure(path: str, config: ObjectConfig | None = None) -> Measure:
    """The pipeline's load, scale and checks (plausible size, the paper's filter) of one
    object, as `graspxl_jax.objects.prepare` runs them, without labels or coacd.

    Args:
      path: a mesh / URDF path or a procedural name.
      config: the pipeline settings (default: the default ones, as train and evaluate use).
    """
    config = config or ObjectConfig()
    try:
        mesh = clean_mesh(as_labelled_mesh(path))
    except ObjectError as e:
        return Measure(content_digest(path), "failed", e.code)
    try:
        _, _, extents, surface, _, reference, _ = scaled(mesh, config)
        fill = float(surface.convex_hull.volume / surface.bounding_box_oriented.volume)
        ext = tuple(round(float(x), 6) for x in extents)
        check_filter(extents, float(reference.volume), config)
    except FilteredError as e:
        return Measure(mesh.digest, "filtered", e.code, ext, round(fill, 4))
    except ObjectError as e:
        return Measure(mesh.digest, "failed", e.code)
    return Measure(mesh.digest, "ok", None, ext, round(fill, 4))


def categories(m: Measure) -> tuple[str, ...]:
    """The categories of issue 45 that an object falls in, from its scaled extents.

    ``box``: hull fill >= `BOX_FILL`; ``tall``: largest extent > 20 cm; ``wide``: smallest
    extent > 7 cm; ``thin``: smallest extent < 2 cm; ``shoe`` (shoe-like): longer than 20 cm
    along the table (its z extent, the up axis it is dropped along, is not the largest), the
    longest side at least 1.3 x the middle one, and no side below 7 cm.
    """
    if m.extents is None:
        return ()
    small, middle, large = sorted(m.extents)
    out = []
    if m.hull_fill is not None and m.hull_fill >= BOX_FILL:
        out.append("box")
    if large > TALL:
        out.append("tall")
    if small > WIDE:
        out.append("wide")
    if small < THIN:
        out.append("thin")
    if small >= WIDE and large > TALL and large >= 1.3 * middle and m.extents[2] < large:
        out.append("shoe")
    return tuple(out)


# --- The rule ---------------------------------------------------------------------------------


def bucket(digest: str) -> int:
    """``int(digest[:16], 16) % 100``: the rule's bucket of a content digest (hex)."""
    return int(digest[:16], 16) % 100


def assign(name: str, digest: str) -> str | None:
    """The list an object goes to by the rule: a `SPLITS` name, `NONCOMMERCIAL`, or None
    (held out: in no list).

    Args:
      name: `Item.name` (``<source>/<name>``).
      digest: its content digest (hex; the first 16 digits suffice).
    """
    source, _, rest = name.partition("/")
    if source == "graspxl_mixed_train":
        return NONCOMMERCIAL
    if source == "procedural":
        family, _, seed = rest.rpartition("-")
        return next((s for s in SPLITS if int(seed) in procedural_seeds(family, s)), None)
    if source not in SHARES:
        return None  # graspxl_partnet_test and anything unknown
    if name in TRAINED_ON:
        return "train"
    if name in CHOSEN_ON:
        return "validation"
    test_below, validation_below = SHARES[source]
    b = bucket(digest)
    split = "test" if b < test_below else "validation" if b < validation_below else "train"
    if split == "train" and name in MESH_TEST:
        return None
    return split


def build(
    items: Iterable[Item], measures: dict[str, Measure], config: ObjectConfig | None = None
) -> tuple[list[Entry], list[tuple[Item, Measure, str | None]]]:
    """Assign and measure every item.

    Args:
      items: `corpus()`.
      measures: a cache ``{item.path or digest: Measure}`` read and filled (may be empty).
      config: the pipeline settings of `measure`.

    Returns:
      The listed entries, and ``(item, measure, list)`` of every object left out (held out,
      filtered or failed).
    """
    listed, left_out = [], []
    for item in items:
        digest = content_digest(item.path)
        m = measures.get(digest)
        if m is None:
            m = measures[digest] = measure(item.path, config)
        split = assign(item.name, m.digest)
        if split is None or m.status != "ok":
            left_out.append((item, m, split))
        else:
            listed.append(Entry(item, m, categories(m), split))
    return listed, left_out


# --- The list files ---------------------------------------------------------------------------

TITLES = {
    "train": "training split: what the default policies train on",
    "validation": "validation split: for choosing runs, checkpoints and settings only",
    "test": (
        "test split: the figures we claim. Never trained on, never used to choose a run, a "
        "checkpoint or a setting; only objects never trained on and never used to choose "
        "anything may join it"
    ),
    NONCOMMERCIAL: (
        "the paper's training objects (graspxl_mixed_train, CC BY-NC 4.0 and PartNet's terms: "
        "research use only). Opt-in, in addition to train.txt; a policy trained with them says so"
    ),
}
BLOCKS = {
    "ycb": "YCB scans",
    "gso": "Google Scanned Objects",
    "pybullet": "pybullet random URDFs",
    "procedural": "procedural part-labelled objects",
    "graspxl_mixed_train": "GraspXL mixed_train (PartNet-derived)",
}


def tag(entry: Entry) -> str:
    """The trailing comment of a list line: digest prefix, source, categories."""
    cats = ",".join(entry.categories)
    return f"sha256:{entry.measure.digest[:16]} {entry.item.source}" + (f" {cats}" if cats else "")


def composition(rows: Sequence[tuple[str, Sequence[str]]]) -> dict:
    """Counts of a list from ``(source, categories)`` per object.

    Returns:
      ``{"objects": n, "real": n_real, "sources": {source: {"objects": n, <category>: n}},
      "all": {<category>: n}}`` (sources in `SOURCES` order, only those present).
    """
    sources: dict[str, dict[str, int]] = {}
    for source, cats in rows:
        counts = sources.setdefault(source, {"objects": 0, **dict.fromkeys(CATEGORIES, 0)})
        counts["objects"] += 1
        for c in cats:
            counts[c] += 1
    ordered = {s: sources[s] for s in SOURCES if s in sources}
    return {
        "objects": len(rows),
        "real": sum(c["objects"] for s, c in ordered.items() if s in REAL_SOURCES),
        "sources": ordered,
        "all": {c: sum(v[c] for v in ordered.values()) for c in CATEGORIES},
    }


def quotas(comp: dict) -> dict[str, tuple[float, bool]]:
    """Issue 45's test quotas against a composition: ``{quota: (value, met)}``; shares as
    fractions of the objects, trials at `OBJECTIVES_PER_OBJECT` objectives per object."""
    n = max(comp["objects"], 1)
    values = {
        "objects": comp["objects"],
        "trials": comp["objects"] * OBJECTIVES_PER_OBJECT,
        "real": comp["real"] / n,
        **{c: comp["all"][c] / n for c in CATEGORIES},
    }
    return {k: (v, v >= QUOTAS[k]) for k, v in values.items()}


def _pct(x: float) -> str:
    return f"{100 * x:.0f} %"


def _comment(text: str) -> list[str]:
    return textwrap.wrap(text, 98, initial_indent="# ", subsequent_indent="# ")


def header(split: str, comp: dict) -> list[str]:
    """The comment lines at the top of a list: what it is, the rule, the composition."""
    n = comp["objects"]
    trials = f" ({n * OBJECTIVES_PER_OBJECT} trials at {OBJECTIVES_PER_OBJECT} objectives each)"
    lines = _comment(f"GraspXL-JAX {TITLES[split]}.")
    lines += _comment(
        "Generated by `python -m graspxl_jax.objects.splits write` from the rule in "
        'docs/objects.md ("Splits"); `... splits check` verifies it. One source per line for '
        "--objects; paths are relative to this file (../../shared/... is the shared data folder "
        "beside the repository), pybullet_data:... is in `pip install pybullet`. The trailing "
        "comment: sha256:<the content digest's first 16 hex digits>, the source, the categories."
    )
    lines += ["#"]
    lines += _comment(
        f"Composition: {n} objects that pass the default size filter"
        + (trials if split == "test" else "")
        + '; categories: docs/objects.md, "Splits".'
    )
    lines.append("# | source | objects | " + " | ".join(CATEGORIES) + " |")
    for source, counts in comp["sources"].items():
        cells = [str(counts["objects"])] + [str(counts[c]) for c in CATEGORIES]
        lines.append(f"# | {source} | " + " | ".join(cells) + " |")
    lines.append(f"# | all | {n} | " + " | ".join(str(comp["all"][c]) for c in CATEGORIES) + " |")
    real = f"{comp['real']} of {n} ({_pct(comp['real'] / max(n, 1))})"
    lines += _comment(f"Real meshes ({', '.join(REAL_SOURCES)}): {real}.")
    if split == "test":
        parts = []
        for k, (value, met) in quotas(comp).items():
            counted = k in ("objects", "trials")
            shown, need = (value, QUOTAS[k]) if counted else (_pct(value), _pct(QUOTAS[k]))
            parts.append(f"{k} {shown} (>= {need}: {'met' if met else 'NOT MET'})")
        lines += _comment("Quotas of issue 45: " + "; ".join(parts) + ".")
        if not quotas(comp)["shoe"][1]:
            lines += _comment(
                "Too few shoe-like objects: the GSO shoes fail the default size filter (10.3-11 "
                "cm at their narrowest, the filter's limit 10 cm), so the procedural shoes' test "
                "seeds (splits.TEST_SEEDS) set the share."
            )
    return lines


def render(split: str, entries: Sequence[Entry]) -> str:
    """The text of one list file."""
    mine = [e for e in entries if e.split == split]
    comp = composition([(e.item.source, e.categories) for e in mine])
    out = header(split, comp)
    for source in SOURCES:
        block = [e for e in mine if e.item.source == source]
        if not block:
            continue
        out += ["", f"# {BLOCKS[source]} ({len(block)})"]
        width = max(len(e.item.line) for e in block)
        out += [f"{e.item.line:<{width}}  # {tag(e)}" for e in block]
    return "\n".join(out) + "\n"


def parse_list(text: str) -> list[tuple[str, str, str, tuple[str, ...]]]:
    """The lines of a list file as ``(source line, digest prefix, source, categories)``.

    Raises:
      ValueError: a line without the ``# sha256:<hex> <source> [categories]`` comment.
    """
    out = []
    for raw in text.splitlines():
        line, _, comment = raw.partition("#")
        if not line.strip():
            continue
        fields = comment.split()
        if len(fields) < 2 or not fields[0].startswith("sha256:"):
            raise ValueError(f"no '# sha256:<hex> <source>' comment on {raw!r}")
        cats = tuple(fields[2].split(",")) if len(fields) > 2 else ()
        out.append((line.strip(), fields[0].removeprefix("sha256:"), fields[1], cats))
    return out


def parse_header(text: str) -> dict:
    """The composition table of a list's header, as `composition` returns it (less ``real``)."""
    sources, total = {}, None
    for raw in text.splitlines():
        if not raw.startswith("# | ") or raw.startswith("# | source |"):
            continue
        cells = [c.strip() for c in raw[2:].strip().strip("|").split("|")]
        counts = {
            "objects": int(cells[1]),
            **{c: int(v) for c, v in zip(CATEGORIES, cells[2:], strict=True)},
        }
        if cells[0] == "all":
            total = counts
        else:
            sources[cells[0]] = counts
    if total is None:
        raise ValueError("no '# | all | ...' row in the header")
    return {
        "objects": total["objects"],
        "sources": sources,
        "all": {c: total[c] for c in CATEGORIES},
    }


# --- Command line -----------------------------------------------------------------------------


def _load_measures(path: pathlib.Path | None) -> dict[str, Measure]:
    if path is None or not path.is_file():
        return {}
    raw = json.loads(path.read_text())
    return {
        k: Measure(**{**v, "extents": v["extents"] and tuple(v["extents"])}) for k, v in raw.items()
    }


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m graspxl_jax.objects.splits write|check [--shared DIR] [--measures FILE]``."""
    parser = argparse.ArgumentParser(prog="python -m graspxl_jax.objects.splits")
    parser.add_argument("command", choices=("write", "check"))
    parser.add_argument(
        "--shared", type=pathlib.Path, default=DEFAULT_SHARED, help="shared data folder"
    )
    parser.add_argument("--out", type=pathlib.Path, default=LIST_DIR, help="folder of the lists")
    parser.add_argument(
        "--measures", type=pathlib.Path, default=None, help="JSON cache of the measures (by digest)"
    )
    args = parser.parse_args(argv)
    measures = _load_measures(args.measures)
    try:
        entries, left_out = build(corpus(args.shared), measures)
    except ObjectError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.measures is not None:
        args.measures.write_text(
            json.dumps({k: dataclasses.asdict(v) for k, v in measures.items()})
        )
    counts: dict[tuple[str, str, str], int] = {}
    for item, m, split in left_out:
        key = (item.source, str(split), m.status if split is not None else "held out")
        counts[key] = counts.get(key, 0) + 1
    for (source, split, why), n in sorted(counts.items()):
        print(f"left out: {n:4d} {source} (rule: {split}): {why}", file=sys.stderr)
    stale = []
    for split, name in LIST_FILES.items():
        text, path = render(split, entries), args.out / name
        if args.command == "write":
            path.write_text(text)
            print(f"wrote {path} ({sum(e.split == split for e in entries)} objects)")
        elif not path.is_file() or path.read_text() != text:
            stale.append(str(path))
    if stale:
        print(f"error: not what the rule gives: {', '.join(stale)} (run `write`)", file=sys.stderr)
        return 1
    if args.command == "check":
        print("the lists are what the rule gives")
    return 0


if __name__ == "__main__":
    sys.exit(main())
