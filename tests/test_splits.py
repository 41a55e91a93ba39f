"""The object splits (objects/{train,validation,test}.txt and train_noncommercial.txt).

Without the data: no object (by content digest) in two lists, every line where the rule puts
it, the headers' composition against the lines, the test split's quotas. Where the files are
present (../shared, pip's pybullet_data): the stored digests against the files. Seconds.
"""

import collections
import pathlib
import re

import numpy as np
import pytest
import trimesh

from graspxl_jax.objects import expand_sources, load_mesh, make_procedural, splits
from graspxl_jax.objects import sources as sources_module

ROOT = pathlib.Path(__file__).resolve().parents[1]
OBJECTS = ROOT / "objects"
SHARED = splits.DEFAULT_SHARED / "objects"
TEXTS = {name: (OBJECTS / f).read_text() for name, f in splits.LIST_FILES.items()}
ROWS = {name: splits.parse_list(text) for name, text in TEXTS.items()}
needs_shared = pytest.mark.skipif(not SHARED.is_dir(), reason=f"no object data at {SHARED}")


def test_no_object_in_two_lists():
    where = collections.defaultdict(list)
    for name, rows in ROWS.items():
        for line, digest, _, _ in rows:
            assert re.fullmatch(r"[0-9a-f]{16}", digest), line
            where[digest].append(f"{name}: {line}")
    twice = {d: places for d, places in where.items() if len(places) > 1}
    assert not twice, twice
    lines = [line for rows in ROWS.values() for line, *_ in rows]
    assert len(set(lines)) == len(lines)


def test_every_line_is_where_the_rule_puts_it():
    for name, rows in ROWS.items():
        for line, digest, source, _ in rows:
            assert source in splits.SOURCES, line
            assert splits.assign(splits.item_name(line, source), digest) == name, line


def test_pins_and_exclusions():
    names = {
        list_name: {splits.item_name(line, source) for line, _, source, _ in rows}
        for list_name, rows in ROWS.items()
    }
    assert not any("graspxl_partnet_test" in text for text in TEXTS.values())
    assert {s for _, _, s, _ in ROWS[splits.NONCOMMERCIAL]} == {"graspxl_mixed_train"}
    assert not any(s == "graspxl_mixed_train" for n in splits.SPLITS for *_, s, _ in ROWS[n])
    # What the shipped policies trained on stays in train, what chose them in validation
    # (those that pass the size filter: all of them).
    assert splits.TRAINED_ON <= names["train"]
    assert splits.CHOSEN_ON <= names["validation"]
    # The experiments' mesh test set is never trained on.
    mesh_test = (ROOT / "experiments" / "configs" / "mesh_test.txt").read_text()
    numbers = set(re.findall(r"random_urdfs/(\d{3})/\d{3}\.urdf", mesh_test))
    assert len(numbers) == 90
    assert {f"pybullet/{n}" for n in numbers} <= splits.MESH_TEST
    assert not splits.MESH_TEST & names["train"]


def test_headers_state_the_composition_of_the_lines():
    for name, text in TEXTS.items():
        comp = splits.composition([(source, cats) for _, _, source, cats in ROWS[name]])
        stated = splits.parse_header(text)
        assert stated == {k: comp[k] for k in ("objects", "sources", "all")}, name
        assert f"{comp['real']} of {comp['objects']}" in text, name
        assert splits.header(name, comp) == text.split("\n\n")[0].splitlines(), name


def test_the_test_split_meets_the_quotas():
    comp = splits.composition([(source, cats) for _, _, source, cats in ROWS["test"]])
    q = splits.quotas(comp)
    assert comp["objects"] >= 50 and comp["objects"] * 4 >= 200
    unmet = {k for k, (_, met) in q.items() if not met}
    assert not unmet, unmet
    header = " ".join(ln[2:] for ln in TEXTS["test"].split("\n\n")[0].splitlines())
    assert "NOT MET" not in header
    # The shoe-like objects are the procedural shoes (the GSO shoes fail the size filter).
    shoes = [line for line, _, _, cats in ROWS["test"] if "shoe" in cats]
    assert shoes and all(line.startswith("procedural:shoe-") for line in shoes), shoes


def test_procedural_seeds_per_family():
    for family in splits.FAMILIES:
        seeds = [set(splits.procedural_seeds(family, s)) for s in splits.SPLITS]
        assert not (seeds[0] & seeds[1] or seeds[0] & seeds[2] or seeds[1] & seeds[2]), family
        assert not set(range(104, 130)) & set.union(*seeds), family  # the paper tables' seeds
    assert splits.procedural_seeds("mug", "test") == range(130, 133)
    assert splits.procedural_seeds("shoe", "test") == range(130, 139)
    assert splits.assign("procedural/shoe-0138", "0" * 16) == "test"
    assert splits.assign("procedural/box-0132", "0" * 16) is None
    assert splits.assign("procedural/box-0103", "0" * 16) == "validation"


def test_categories():
    def m(ext, fill=0.5):
        return splits.Measure("0" * 64, "ok", None, ext, fill)

    assert splits.categories(m((0.05, 0.08, 0.15), 0.95)) == ("box",)
    assert splits.categories(m((0.08, 0.08, 0.25), 0.78)) == ("tall", "wide")  # a standing can
    assert splits.categories(m((0.015, 0.03, 0.22))) == ("tall", "thin")  # a knife
    assert splits.categories(m((0.24, 0.09, 0.12))) == ("tall", "wide", "shoe")
    assert splits.categories(m((0.09, 0.12, 0.24))) == ("tall", "wide")  # standing: no shoe
    assert splits.categories(splits.Measure("0" * 64, "failed", "flat_mesh")) == ()


def test_measure_scales_and_filters_as_the_pipeline(tmp_path):
    box = tmp_path / "box.obj"
    trimesh.creation.box((0.05, 0.08, 0.15)).export(box)
    got = splits.measure(str(box))
    assert got.status == "ok" and got.digest == load_mesh(box).digest
    np.testing.assert_allclose(sorted(got.extents), [0.05, 0.08, 0.15], atol=1e-6)
    assert splits.categories(got) == ("box",)
    big = tmp_path / "big.obj"
    trimesh.creation.box((0.12, 0.12, 0.2)).export(big)
    filtered = splits.measure(str(big))
    assert (filtered.status, filtered.code) == ("filtered", "too_thick")
    knife = splits.measure("procedural:knife-0130")
    assert knife.digest == make_procedural("knife-0130").digest
    assert "thin" in splits.categories(knife)


def test_pybullet_data_sources(tmp_path, monkeypatch):
    listed = tmp_path / "l.txt"
    listed.write_text("pybullet_data:random_urdfs/042/042.urdf  # sha256:0 pybullet\n")
    (out,) = expand_sources([str(listed)])
    if out.startswith("pybullet_data:"):
        pytest.skip("pybullet is not installed")
    assert out.endswith("pybullet_data/random_urdfs/042/042.urdf") and pathlib.Path(out).is_file()
    monkeypatch.setattr(sources_module.importlib.util, "find_spec", lambda name: None)
    assert expand_sources([str(listed)]) == ["pybullet_data:random_urdfs/042/042.urdf"]


@needs_shared
def test_stored_digests_match_the_files():
    """Every line whose file is here has the digest of its content (procedural: generated)."""
    checked = missing = 0
    for rows in ROWS.values():
        for line, digest, _, _ in rows:
            path = splits.line_path(line)
            if not (path.startswith("procedural:") or pathlib.Path(path).is_file()):
                missing += 1  # pybullet_data without pybullet
                continue
            assert splits.content_digest(path)[:16] == digest, line
            checked += 1
    assert checked > missing


@needs_shared
def test_content_digest_is_the_pipelines():
    paths = [
        SHARED / "pybullet_random_urdfs" / "000" / "000.urdf",
        SHARED / "ycb" / "008_pudding_box.ply",
        next(SHARED.glob("graspxl_mixed_train/*/*.urdf")),  # two links
    ]
    for path in paths:
        assert splits.content_digest(str(path)) == load_mesh(path).digest, path
    gso = SHARED / "gso" / "Folic_Acid" / "model.obj"
    assert splits.content_digest(str(gso)) == splits.hashlib.sha256(gso.read_bytes()).hexdigest()


@needs_shared
def test_the_papers_test_set_is_in_no_list():
    listed = {digest for rows in ROWS.values() for _, digest, _, _ in rows}
    urdfs = sorted(SHARED.glob("graspxl_partnet_test/*/*.urdf"))
    assert urdfs
    for urdf in urdfs:
        assert splits.content_digest(str(urdf))[:16] not in listed, urdf
