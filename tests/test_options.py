"""The commands' options dataclasses and the parsers derived from them (`graspxl_jax.options`):
a dataclass -> parser -> dataclass round trip, the defaults, refused and removed flags, and
``rollout --object`` taking a path or a procedural name as ``--objects`` does."""

from __future__ import annotations

import dataclasses
import importlib

import pytest

from graspxl_jax.cli import SET_HELP, BackendOptions
from graspxl_jax.errors import MeshError
from graspxl_jax.options import Options, frozen, option
from graspxl_jax.rollout.cli import RolloutOptions

# Every command's options class (module, class name).
COMMANDS = [
    ("graspxl_jax.rollout.cli", "RolloutOptions"),
    ("graspxl_jax.app.__main__", "AppOptions"),
    ("graspxl_jax.train.__main__", "TrainOptions"),
    ("graspxl_jax.evaluate.__main__", "EvaluateOptions"),
    ("graspxl_jax.generate.__main__", "GenerateOptions"),
    ("graspxl_jax.experiment.__main__", "ExperimentOptions"),
    ("graspxl_jax.hands.__main__", "HandsOptions"),
    ("graspxl_jax.objects.cli", "ObjectsPrepareOptions"),
    ("graspxl_jax.bench.env", "BenchEnvOptions"),
    ("graspxl_jax.bench.generate", "BenchGenerateOptions"),
    ("graspxl_jax.bench.profile", "BenchProfileOptions"),
    ("graspxl_jax.bench.clearance", "ClearanceOptions"),
    ("graspxl_jax.bench.objects", "BenchObjectsOptions"),
]

# The fewest arguments each command parses with (its required ones).
REQUIRED = {
    "EvaluateOptions": ["--baseline", "pd", "--objects", "procedural:mug-0000"],
    "GenerateOptions": ["--objects", "a.txt", "--per-object", "2", "--out", "d"],
    "ExperimentOptions": ["list"],
    "ObjectsPrepareOptions": ["procedural:mug-0000", "--out", "o"],
    "ClearanceOptions": ["eval.json"],
}


def _options(module: str, name: str) -> type[Options]:
    return getattr(importlib.import_module(module), name)


@frozen
class _Toy(BackendOptions):
    PROG = "toy"
    REQUIRED_GROUPS = ("who",)
    REMOVED = {"--old": "use --name"}

    name: str = option("world", metavar="NAME", help="who")
    count: int = option(2, help="how many")
    ratio: float | None = option(None, help="a number")
    tags: tuple[str, ...] = option((), help="tags")
    loud: bool = option(False, help="shout")
    a: str | None = option(None, group="who", help="one")
    b: str | None = option(None, group="who", help="the other")
    files: tuple[str, ...] = option(positional=True, nargs="*", help="files")


def test_a_toy_round_trips_through_its_parser():
    opts = _Toy.parse(["x.obj", "--count", "3", "--tags", "p", "q", "--loud", "--a", "-1"])
    assert opts == _Toy(files=("x.obj",), count=3, tags=("p", "q"), loud=True, a="-1")
    assert isinstance(opts.count, int) and opts.ratio is None  # converted by the field's type
    assert _Toy.parse(opts.argv()) == opts  # and back
    assert "--a=-1" in opts.argv()  # a value starting with '-' as --flag=value
    assert _Toy.parse(["--b", "y"]).backend == "auto"  # the shared fields, with their defaults


def test_a_toy_refuses_what_its_fields_refuse(capsys):
    for argv, message in [
        (["--count", "x", "--a", "1"], "invalid int value: 'x'"),
        (["--threads", "0", "--a", "1"], "--threads must be >= 1"),
        (["--a", "1", "--b", "2"], "not allowed with argument"),
        ([], "one of the arguments --a --b is required"),
        (["--old", "v"], "--old was removed: use --name"),
        (["--nope", "--a", "1"], "unrecognized arguments: --nope"),
    ]:
        with pytest.raises(SystemExit) as e:
            _Toy.parse(argv)
        assert e.value.code == 2 and message in capsys.readouterr().err, argv


@pytest.mark.parametrize(("module", "name"), COMMANDS)
def test_each_command_round_trips_and_its_defaults_are_the_dataclass(module, name):
    cls = _options(module, name)
    opts = cls.parse(REQUIRED.get(name, []))
    assert cls.parse(opts.argv()) == opts  # dataclass -> flags -> dataclass
    # every field's default is the parser's default (a field without one: required)
    parser = cls.parser()
    defaults = {a.dest: a.default for a in parser._actions}
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            want = list(f.default) if isinstance(f.default, tuple) else f.default
            assert defaults[f.name] == want, f.name
    # a value built without argparse equals the parsed one
    assert cls(**{f.name: getattr(opts, f.name) for f in dataclasses.fields(cls)}) == opts


def test_the_rollout_options_round_trip_with_every_flag():
    argv = [
        "--hand", "shadow", "--policy", "pd", "--object", "procedural:bottle-0003",
        "--heading", "0,-1,0", "--rotation=-0.5", "--midpoint", "0,0,0.5",
        "--graspable", '{"part":["body"]}', "--num", "3", "--seed", "4", "--out", "o",
        "--export-meshes", "glb", "--no-video", "--no-progress", "--backend", "native",
        "--threads", "2", "--object-cache", "c", "--set", "env.episode.grasp_steps=20",
    ]  # fmt: skip
    opts = RolloutOptions.parse(argv)
    assert opts.set == ("env.episode.grasp_steps=20",) and opts.rotation == "-0.5"
    assert sorted(opts.argv()) == sorted(argv) and RolloutOptions.parse(opts.argv()) == opts
    assert RolloutOptions.parse([]) == RolloutOptions()
    assert RolloutOptions().argv() == []
    help_of = {a.dest: a.help for a in RolloutOptions.parser()._actions}
    assert help_of["set"] == SET_HELP and help_of["object"].startswith("mesh or URDF file")


def test_object_name_is_removed_with_a_pointer_to_object(capsys):
    for cls in (RolloutOptions, _options("graspxl_jax.app.__main__", "AppOptions")):
        with pytest.raises(SystemExit):
            cls.parse(["--object-name", "mug-0000"])
        err = capsys.readouterr().err
        assert "--object-name was removed: use --object procedural:NAME" in err


def test_rollout_object_takes_a_path_or_a_procedural_name(tmp_path):
    """``--object`` resolves as one source of ``--objects`` (`expand_sources`)."""
    from graspxl_jax.rollout.run import resolve_source

    inputs = RolloutOptions.parse(["--object", "procedural:mug-0000", "--policy", "pd"]).inputs()
    assert inputs.source == "procedural:mug-0000"
    assert resolve_source(None) == "procedural:mug-0000"
    assert resolve_source("procedural:bottle-3") == "procedural:bottle-0003"
    mesh = tmp_path / "box.obj"
    mesh.write_text("v 0 0 0\n")
    assert resolve_source(str(mesh)) == str(mesh)
    (tmp_path / "one.txt").write_text("box.obj\n")  # a list naming one object: that object
    assert resolve_source(str(tmp_path / "one.txt")) == str(mesh)
    (tmp_path / "two.txt").write_text("procedural:mug-0000\nprocedural:mug-0001\n")
    with pytest.raises(MeshError, match="names 2 objects"):
        resolve_source(str(tmp_path / "two.txt"))
    with pytest.raises(MeshError, match="unknown object name"):
        resolve_source("procedural:cup-1")
    with pytest.raises(MeshError, match="procedural:<family>-<seed>"):
        resolve_source("mug-0000")  # a bare name is a (missing) path, as in --objects


def test_the_benchmarks_refuse_the_old_scene_flag(capsys):
    """``bench env --scene KEY=VALUE`` exits 2 naming ``--set scene.KEY=VALUE``."""
    from graspxl_jax.bench import env

    assert env.main(["--scene", "cone=elliptic"]) == 2
    assert "--set scene.cone=elliptic" in capsys.readouterr().err
