"""End-to-end CPU smoke of ``python -m graspxl_jax.evaluate --baseline pd`` (in process).

`TINY_HAND` and a one-piece box mesh (through the objects pipeline, into a temporary cache),
2 trials, 8-step episodes (``--set``): one env compile. The second run feeds the first run's
objectives back through ``--objectives`` (one with a graspable selector); its programs are the
same, so it reuses the first run's compiles through the persistent cache.
"""

from __future__ import annotations

import dataclasses
import json

import jax
import ml_collections
import numpy as np
import pytest
import trimesh

from graspxl_jax.evaluate.__main__ import main
from graspxl_jax.evaluate.protocol import batch_fingerprint

pytestmark = pytest.mark.xdist_group("evaluate")

SHORT = [
    "--set",
    "env.episode.grasp_steps=4",
    "env.episode.hold_steps=2",
    "env.episode.lift_steps=2",
]
KEYS = ("midpoint_error_cm", "heading_error_rad", "rotation_error_rad", "contact_ratio")


def pd_args(tmp_path) -> list[str]:
    """The tiny hand's PD baseline, short episodes, objects cached under ``tmp_path``."""
    return [
        "--baseline",
        "pd",
        "--hand",
        "test_train_learning:TINY_HAND",
        "--object-cache",
        str(tmp_path / "cache"),
        "--no-progress",
        *SHORT,
    ]


def test_pd_baseline_cli_smoke(tmp_path, capsys):
    box = tmp_path / "box.obj"
    trimesh.creation.box(extents=(0.06, 0.06, 0.1)).export(box)
    common = pd_args(tmp_path)
    missing = tmp_path / "missing.obj"
    out = tmp_path / "a.json"
    argv = ["--objects", str(box), str(missing), "--per-object", "2", "--json", str(out)]
    assert main(common + argv) == 0
    a = json.loads(out.read_text())
    printed = capsys.readouterr().out
    assert "overall" in printed and "suc. %" in printed

    assert a["protocol"]["hand"] == "tiny" and a["protocol"]["lift_steps"] == 2
    machine = a["machine"]
    assert machine["platform"] == "cpu" and machine["cores"] >= 1 and machine["cpu"]
    assert machine["versions"]["jax"] == jax.__version__ and machine["versions"]["mujoco"]
    assert a["episode_steps"] == 8 and a["n_batches"] == 1
    assert [d["source"] for d in a["skipped_objects"]] == [str(missing)]
    assert a["overall"]["n"] == 2 and list(a["objects"]) == [str(box)]
    assert len(a["trials"]) == len(a["objectives"]) == 2
    assert a["trials"][0]["unstable"] is False
    for key in KEYS:
        values = [t[key] for t in a["trials"]]
        assert a["overall"]["all"][key] == pytest.approx(np.mean(values))
    # 8 steps cannot reach a 30 cm distant object: the hand is still on its way.
    assert a["overall"]["success_rate"] == 0.0
    assert a["overall"]["successful"]["midpoint_error_cm"] is None
    assert 5.0 < a["overall"]["all"]["midpoint_error_cm"] < 30.0

    # The same objectives from the file give the same trials; a selector changes only the mask.
    objectives = a["objectives"]
    objectives[1]["graspable"] = {"halfspace": {"normal": [0, 0, 1], "offset": 0.0}}
    (tmp_path / "objectives.json").write_text(json.dumps({"objectives": objectives}))
    out_b = tmp_path / "b.json"
    argv = ["--objects", str(box), "--objectives", str(tmp_path / "objectives.json")]
    assert main(common + argv + ["--json", str(out_b)]) == 0
    b = json.loads(out_b.read_text())
    assert b["objectives"][1]["graspable"] == objectives[1]["graspable"]
    for ta, tb in zip(a["trials"], b["trials"], strict=True):
        assert tb["midpoint_error_cm"] == pytest.approx(ta["midpoint_error_cm"], abs=1e-3)

    # An objective in the box's own (source) frame, from above onto the middle of its top face,
    # lands there in the world (the box rests upright on the 0.5 m table: top at 0.6 m); a
    # second object that the file does not name is an error unless --sample-missing.
    top = {"object": str(box), "heading": [0, 0, -1], "midpoint": [0, 0, 0.05], "frame": "source"}
    (tmp_path / "source.json").write_text(json.dumps([top]))
    other = tmp_path / "other.obj"
    trimesh.creation.box(extents=(0.05, 0.07, 0.08)).export(other)
    argv = ["--objects", str(box), str(other), "--objectives", str(tmp_path / "source.json")]
    assert main(common + argv) == 2
    assert "has no objectives for 1 of the 2 objects" in capsys.readouterr().err
    out_c = tmp_path / "c.json"
    argv += ["--sample-missing", "--per-object", "1", "--json", str(out_c)]
    assert main(common + argv) == 0
    c = json.loads(out_c.read_text())
    assert [t["object"] for t in c["trials"]] == [str(box), str(other)]
    assert c["protocol"]["sample_missing"] is True
    np.testing.assert_allclose(c["objectives"][0]["heading"], [0, 0, -1], atol=0.02)
    np.testing.assert_allclose(c["objectives"][0]["midpoint"], [0, 0, 0.6], atol=0.01)

    # Clear errors, exit status 2.
    assert main(common + ["--objects", str(missing)]) == 2
    assert "no usable objects" in capsys.readouterr().err
    assert main(["--policy", str(tmp_path / "none"), "--objects", str(box)]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_resume_dir_skips_finished_batches(tmp_path):
    """An evaluation split in batches keeps each finished one; a rerun reuses what matches."""
    box = tmp_path / "box.obj"
    trimesh.creation.box(extents=(0.06, 0.06, 0.1)).export(box)
    kept = tmp_path / "batches"
    common = [
        *pd_args(tmp_path),
        "--objects",
        str(box),
        "--per-object",
        "2",
        "--max-worlds",
        "1",
        "--resume-dir",
        str(kept),
    ]

    def run(name, *extra):
        assert main(common + ["--json", str(tmp_path / name), *extra]) == 0
        return json.loads((tmp_path / name).read_text())

    full = run("full.json")
    assert full["n_batches"] == 2 and full["resumed_batches"] == 0
    assert sorted(p.name for p in kept.iterdir()) == ["batch-0000.npz", "batch-0001.npz"]

    # Interrupted after the first batch (the second never written), or torn mid-write.
    first = (kept / "batch-0000.npz").stat().st_mtime_ns
    (kept / "batch-0001.npz").unlink()
    resumed = run("resumed.json")
    (kept / "batch-0001.npz").write_bytes(b"torn")
    torn = run("torn.json")
    assert resumed["resumed_batches"] == torn["resumed_batches"] == 1
    assert (kept / "batch-0000.npz").stat().st_mtime_ns == first
    for other in (resumed, torn):
        assert other["trials"] == full["trials"] and other["objectives"] == full["objectives"]

    # Another evaluation (other objectives) in the same folder reuses nothing.
    other_seed = run("seed1.json", "--seed", "1")
    assert other_seed["resumed_batches"] == 0
    assert other_seed["objectives"] != full["objectives"]


def test_batch_fingerprint_covers_the_hand():
    """Kept batches belong to one hand: an edited grasp pose or MJCF is another evaluation."""
    from test_train_learning import TINY_HAND, build_tiny_hand

    def fingerprint(hand):
        return batch_fingerprint("pd", hand, [], ml_collections.ConfigDict(), [], 0)

    def longer_palm():
        spec = build_tiny_hand()
        spec.geom("palm_col").size = [0.01, 0.035, 0.031]
        return spec

    same = fingerprint(TINY_HAND)
    assert fingerprint(dataclasses.replace(TINY_HAND)) == same
    assert fingerprint(dataclasses.replace(TINY_HAND, grasp_pose=(("finger_flex", 1.0),))) != same
    assert fingerprint(dataclasses.replace(TINY_HAND, build=longer_palm)) != same
