"""``python -m graspxl_jax.generate``: layout, resume after SIGKILL, fake devices, two hosts,
failures.

One tiny configuration throughout (`TINY_HAND`, one-piece box meshes through the objects
pipeline, 2 objectives per object, 8-step sequences, shards of 2 and batches of 4 worlds), so
every run compiles the same program: the reference run (in process) compiles it, the
subprocess runs load it from the persistent compilation cache. Only the 4-device run compiles
another one (the partitioned program).

Sources: box_a, corrupt, box_b, missing, box_c -> 10 sequences, 5 shards (1 and 3 empty),
3 batches (shards 0-1, 2-3, 4).
"""

from __future__ import annotations

import json
import os
import pathlib
import signal
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest
import trimesh

from graspxl_jax.generate import read_index, read_shard
from graspxl_jax.generate.__main__ import main
from graspxl_jax.generate.layout import ShardLayout
from graspxl_jax.generate.run import PAUSE_ENV
from graspxl_jax.generate.shards import FRAME_FIELDS, INDEX_FIELDS, finished_shards, shard_path

pytestmark = pytest.mark.xdist_group("generate")

ROOT = pathlib.Path(__file__).resolve().parents[1]
HAND = "test_train_learning:TINY_HAND"
SHORT = [
    "--set",
    "env.episode.grasp_steps=4",
    "env.episode.hold_steps=2",
    "env.episode.lift_steps=2",
]
N_SHARDS = 5


@pytest.fixture(scope="session")
def inputs(tmp_path_factory):
    """The object files and the arguments every run shares."""
    tmp = tmp_path_factory.mktemp("generate")
    for name, ext in [
        ("box_a", (0.06, 0.06, 0.1)),
        ("box_b", (0.05, 0.07, 0.09)),
        ("box_c", (0.07, 0.05, 0.08)),
    ]:
        trimesh.creation.box(extents=ext).export(tmp / f"{name}.obj")
    (tmp / "corrupt.obj").write_text("v 0 0 nonsense\nf 1 2 9\ngarbage\n")
    names = ["box_a", "corrupt", "box_b", "missing", "box_c"]
    args = [
        "--policy",
        "pd",
        "--hand",
        HAND,
        "--objects",
        *[str(tmp / f"{n}.obj") for n in names],
        "--per-object",
        "2",
        "--shard-size",
        "2",
        "--batch",
        "4",
        "--pieces",
        "1",
        "--object-cache",
        str(tmp / "cache"),
        "--no-progress",
        *SHORT,
    ]
    return tmp, args


@pytest.fixture(scope="session")
def reference(inputs):
    """An uninterrupted run (in process: its compile fills the persistent cache)."""
    tmp, args = inputs
    out = tmp / "reference"
    assert main([*args, "--out", str(out)]) == 0
    return out


def _env(**extra) -> dict:
    env = dict(
        os.environ,
        PYTHONPATH=os.pathsep.join([str(ROOT / "tests"), os.environ.get("PYTHONPATH", "")]),
        JAX_PLATFORMS="cpu",
        JAX_COMPILATION_CACHE_DIR=os.environ.get(
            "JAX_COMPILATION_CACHE_DIR", os.path.join(tempfile.gettempdir(), "graspxl_jax_cache")
        ),
    )
    env.update(extra)
    return env


def _cli(args, **extra) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "graspxl_jax.generate", *args]
    return subprocess.Popen(
        cmd,
        env=_env(**extra),
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def _finish(proc: subprocess.Popen, timeout: float = 300) -> str:
    out, _ = proc.communicate(timeout=timeout)
    assert proc.returncode == 0, out[-3000:]
    return out


def _dataset(out: pathlib.Path) -> dict[int, dict]:
    """Every sequence of a dataset by global number (asserting no number repeats)."""
    seqs = {}
    for j in sorted(finished_shards(out)):
        data = read_shard(shard_path(out, j))
        for i, g in enumerate(data["sequence"]):
            assert int(g) not in seqs, f"sequence {g} twice"
            seqs[int(g)] = {k: data[k][i] for k in (*INDEX_FIELDS, *FRAME_FIELDS)}
    return seqs


def _assert_same(a: dict, b: dict, atol: float = 0.0):
    assert sorted(a) == sorted(b)
    for g in a:
        for k in INDEX_FIELDS[:4]:  # identity fields: exact
            assert a[g][k] == b[g][k], (g, k)
        for k in (*INDEX_FIELDS[4:], *FRAME_FIELDS):
            x, y = np.asarray(a[g][k]), np.asarray(b[g][k])
            if atol == 0.0 or x.dtype == bool:
                np.testing.assert_array_equal(x, y, err_msg=f"{g} {k}")
            else:
                np.testing.assert_allclose(x, y, atol=atol, rtol=0, err_msg=f"{g} {k}")


def test_shard_layout():
    layout = ShardLayout(tuple("abcde"), per_object=3, shard_size=4, shards_per_batch=2)
    assert (layout.n_sequences, layout.n_shards, layout.n_batches, layout.batch_size) == (
        15,
        4,
        2,
        8,
    )
    assert [list(layout.shard_sequences(j)) for j in (0, 3)] == [[0, 1, 2, 3], [12, 13, 14]]
    assert list(layout.batch_shards(1)) == [2, 3] and layout.batch_sources(0) == [0, 1, 2]
    assert layout.batch_sources(1) == [2, 3, 4]  # object 2 straddles batches 0 and 1
    assert layout.locate(7) == (2, 1)
    for n_proc in (1, 2, 3):
        parts = [list(layout.process_batches(p, n_proc)) for p in range(n_proc)]
        assert sorted(b for part in parts for b in part) == list(range(layout.n_batches))
    with pytest.raises(ValueError):
        ShardLayout(("a", "a"), 1, 1)


def test_sequence_keys_match_evaluation():
    from graspxl_jax.evaluate.objectives import trial_keys
    from graspxl_jax.generate.batch import sequence_keys

    ids, trials = ["x1", "x1", "yy"], [0, 3, 1]
    np.testing.assert_array_equal(sequence_keys(5, ids, trials), trial_keys(5, ids, trials))


def test_bad_arguments(inputs, tmp_path, capsys, monkeypatch):
    from graspxl_jax.control import choice

    monkeypatch.setattr(choice, "POLICIES_DIR", tmp_path / "policies")  # none shipped
    _, args = inputs
    out = ["--out", str(tmp_path / "x")]
    for bad, message in [
        (["--batch", "3"], "multiple of --shard-size"),
        (["--per-object", "0"], ">= 1"),
        (["--process-id", "0"], "go together"),
    ]:
        assert main([*args, *out, *bad]) == 2
        assert message in capsys.readouterr().err
    no_hand = [a for a in args if a not in ("--hand", HAND)]
    assert main([*no_hand, *out]) == 2
    assert "needs --hand" in capsys.readouterr().err
    shipped = [a for a in no_hand if a not in ("--policy", "pd")]  # the default: shipped
    assert main([*shipped, "--hand", "leap", *out]) == 2  # none shipped: an error, not PD
    assert "no shipped policy for 'leap'" in capsys.readouterr().err
    assert main(["merge", str(tmp_path)]) == 2


def test_reference_and_failures(reference, inputs, capsys):
    tmp, args = inputs
    assert finished_shards(reference) == set(range(N_SHARDS))
    failures = json.loads((reference / "failures.json").read_text())
    assert [pathlib.Path(f["source"]).name for f in failures] == ["corrupt.obj", "missing.obj"]
    assert all(f["status"] == "failed" and f["reason"] for f in failures)
    rows = read_index(reference)
    assert [r["sequence"] for r in rows] == [0, 1, 4, 5, 8, 9]
    assert [(r["shard"], r["offset"]) for r in rows] == [
        (0, 0),
        (0, 1),
        (2, 0),
        (2, 1),
        (4, 0),
        (4, 1),
    ]
    assert rows[0]["object_id"] == rows[1]["object_id"] != rows[2]["object_id"]
    assert rows[0]["heading"] != rows[1]["heading"]  # two objectives of one object
    data = read_shard(shard_path(reference, 0))
    ident = json.loads((reference / "dataset.json").read_text())
    n_frames = ident["n_steps"] + 1
    assert data["qpos"].shape[:2] == (2, n_frames) and data["action"].shape[1] == n_frames
    assert data["contact_graspable"].dtype == np.uint8 and data["success"].dtype == bool
    assert read_shard(shard_path(reference, 1))["qpos"].shape[0] == 0
    assert read_shard(shard_path(reference, 1))["meta"]["failures"][0]["source_index"] == 1
    # A finished dataset: the rerun does nothing; other settings in the folder are refused.
    capsys.readouterr()
    assert main([*args, "--out", str(reference)]) == 0
    assert "0 sequences in 0 shards" in capsys.readouterr().out
    assert main([*args, "--out", str(reference), "--seed", "1"]) == 2
    assert "other settings (seed differ)" in capsys.readouterr().err


def test_sigkill_then_rerun_equals_uninterrupted(reference, inputs):
    tmp, args = inputs
    out = tmp / "killed"
    first = _cli([*args, "--out", str(out)], **{PAUSE_ENV: "4"})
    deadline = time.monotonic() + 240
    while not shard_path(out, 0).exists():
        assert first.poll() is None, first.communicate()[0][-3000:]
        assert time.monotonic() < deadline, "no shard written in time"
        time.sleep(0.1)
    first.send_signal(signal.SIGKILL)
    first.wait(timeout=30)
    assert first.returncode == -signal.SIGKILL
    assert finished_shards(out) == {0}  # killed in the pause after shard 0, inside batch 0
    assert not (out / "index.jsonl").exists()
    _finish(_cli([*args, "--out", str(out)]))
    assert finished_shards(out) == set(range(N_SHARDS))
    _assert_same(_dataset(out), _dataset(reference))
    assert read_index(out) == read_index(reference)
    assert not list((out / "shards").glob(".*tmp*"))


def test_four_fake_devices_equal_one(reference, inputs):
    tmp, args = inputs
    out = tmp / "four_devices"
    flags = (os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=4").strip()
    _finish(_cli([*args, "--out", str(out)], XLA_FLAGS=flags))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["devices"] == 4
    _assert_same(_dataset(out), _dataset(reference), atol=1e-4)


def test_two_processes_as_two_hosts(reference, inputs):
    tmp, args = inputs
    out = tmp / "two_hosts"
    with socket.socket() as s:
        s.bind(("localhost", 0))
        port = s.getsockname()[1]
    dist = ["--coordinator", f"localhost:{port}", "--num-processes", "2"]
    procs = [_cli([*args, "--out", str(out), *dist, "--process-id", str(p)]) for p in (0, 1)]
    logs = [_finish(p) for p in procs]
    assert "process 1/2" in logs[1] and "dataset:" in logs[0]  # process 0 merges
    summaries = json.loads((out / "summary.json").read_text())
    assert summaries["process"] == 0 and summaries["batches"] == 2  # batches 0 and 2
    _assert_same(_dataset(out), _dataset(reference), atol=1e-4)
    assert [r["sequence"] for r in read_index(out)] == [
        r["sequence"] for r in read_index(reference)
    ]


class _Drawing:
    """The PD baseline standing in for a grasp-plan policy: it "draws plans" (takes
    ``explore``, ignoring the keys), so a generation with attempts can run on the tiny hand."""

    def __init__(self, choice):
        self._choice = choice

    def __getattr__(self, name):
        return getattr(self._choice, name)

    def make(self, env, explore=None):
        return self._choice.make(env)


def test_attempts_rerun_only_failed_sequences_and_keep_their_first_success():
    """`retry_batch` with a stand-in program: which worlds succeed at which attempt is told by
    the explore keys it is given, so the test also checks that world k's keys are its own
    sequence's `retry_keys` (padding worlds: world 0's)."""
    import types

    from graspxl_jax.evaluate.metrics import STEP_KEYS
    from graspxl_jax.evaluate.objectives import retry_keys
    from graspxl_jax.generate.run import Job, retry_batch

    n, n_worlds, seed, steps = 4, 5, 7, 5
    ids, trials = np.array(["a", "a", "b", "b"]), np.array([0, 1, 0, 1], np.int32)
    wins = {0: {3}, 1: {0}, 2: {0, 2}}  # attempt -> the real worlds that succeed at it
    pad = [0, 1, 2, 3, 0]

    def frames_of(attempt):
        win = np.array([w in wins.get(attempt, set()) for w in pad], np.float32)
        frames = {k: np.zeros((steps + 1, n_worlds), np.float32) for k in STEP_KEYS}
        frames["success"][:] = win
        if attempt == 3:  # world 1 "succeeds" at the last step but was unstable: a failure
            frames["success"][:, 1] = 1.0
            frames["unstable"][2, 1] = 1.0
        frames["action"] = np.full((steps + 1, n_worlds, 2), float(attempt), np.float32)
        return frames

    ran = []

    def run(env, keys, objective, explore=None):
        attempt = next(
            a
            for a in range(1, 5)
            if np.array_equal(explore, retry_keys(seed, list(ids[pad]), list(trials[pad]), a))
        )
        ran.append(attempt)
        return frames_of(attempt)

    job = types.SimpleNamespace(attempts=4, seed=seed)
    inputs = types.SimpleNamespace(
        sequence=np.arange(n), keys=np.zeros((n_worlds, 2)), object_id=ids, trial=trials,
        env=None, objective=None,
    )  # fmt: skip
    frames, stats = frames_of(0), {}
    used = retry_batch(job, inputs, types.SimpleNamespace(run=run), frames, stats)
    # World 3 won at once, 0 at attempt 1, 2 at attempt 2 (0 again there: its attempt 1
    # kept); world 1 never (attempt 3's last step says success, but it was unstable): it
    # keeps attempt 0's frames.
    np.testing.assert_array_equal(used, [1, 0, 2, 0])
    assert ran == [1, 2, 3]
    np.testing.assert_array_equal(frames["success"][-1, :n], [1, 0, 1, 1])
    np.testing.assert_array_equal(frames["action"][0, :n, 0], [1, 0, 2, 0])
    assert stats["attempts"] == dict(max=4, episodes=4 + 3 + 2 + 1, succeeded_at=[1, 1, 1, 0])
    assert Job.__dataclass_fields__["attempts"].default == 1


def test_attempts_dataset_records_them(inputs, tmp_path):
    """A real generation with ``attempts`` (the tiny hand lifts nothing in its 8 steps, so
    every sequence takes all its attempts): the identity, the shards and the index say so."""
    from graspxl_jax import control
    from graspxl_jax.generate.run import Job, generate
    from graspxl_jax.generate.shards import ATTEMPT_FIELD

    tmp, _ = inputs
    choice = control.build("policy", HAND, "pd")
    cfg, scene = choice.configs(SHORT[1:])
    sources = (str(tmp / "box_a.obj"), str(tmp / "box_b.obj"))
    job = Job(
        ShardLayout(sources, 2, 2, 2), choice.spec, 1, cfg, _Drawing(choice), 0,
        tmp_path / "attempts", "native", 1, scene, attempts=3,
    )  # fmt: skip
    summary = generate(job, cache_dir=tmp / "cache", progress=False)
    assert summary["attempts"] == dict(max=3, episodes=4 * 3, succeeded_at=[0, 0, 0])
    ident = json.loads((job.out / "dataset.json").read_text())
    assert ident["attempts"] == 3 and ident["fields"]["index"][-1] == ATTEMPT_FIELD
    assert read_shard(shard_path(job.out, 0))[ATTEMPT_FIELD].tolist() == [0, 0]
    assert [r[ATTEMPT_FIELD] for r in read_index(job.out)] == [0, 0, 0, 0]
    assert not any(r["success"] for r in read_index(job.out))


def test_attempts_refused_for_a_controller_that_draws_no_plan(inputs, tmp_path, capsys):
    _, args = inputs
    out = ["--out", str(tmp_path / "x")]
    for attempts, message in [
        ("2", "the pd baseline acts the same every time"),
        ("9", "--attempts must be in [1, 8]"),
        ("0", "--attempts must be in [1, 8]"),
    ]:
        assert main([*args, *out, "--attempts", attempts]) == 2
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err
    assert not (tmp_path / "x").exists()
