"""The package's imports, read with `ast` (nothing is imported): no module reaches into another
subpackage's private names or ``__main__``, and nothing imports a layer above its own.

The layers, lowest first (`LAYERS`): shared helpers, objects, hands, scene, physics, env, the
run config, the CLI helper, training, controllers, evaluation, rollouts, dataset generation and
experiments, the app and the benchmarks (which time all of them). A module may import its own
layer and those below it, lazily (inside a function) or not. The one exception: a package's
``__main__`` may use the CLI helper (`graspxl_jax.cli`) whatever its layer.

Stored configs have one reader, `graspxl_jax.config.stored`: no module outside the config
package migrates one or builds a config from stored data itself
(`test_stored_configs_have_one_reader`).

Worlds have one builder, `graspxl_jax.env.worlds`: no other module (tests included) builds a
`GraspEnv` or a `WorldBatch` or compiles a scene to run worlds in, and nothing writes a world onto
an env (`test_worlds_have_one_builder`).
"""

from __future__ import annotations

import ast
import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "graspxl_jax"

LAYERS = (
    ("errors", "rotations", "provenance", "render", "atomic", "options"),
    ("objects",),
    ("hands",),
    ("scene",),
    ("physics",),
    ("env",),
    ("config",),
    ("cli",),
    ("train",),
    ("control",),
    ("evaluate",),
    ("rollout",),
    ("generate", "experiment"),
    ("app", "bench"),
)
LAYER = {name: i for i, names in enumerate(LAYERS) for name in names}


def _modules() -> list[pathlib.Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def _top(path: pathlib.Path) -> str:
    """The top-level subpackage (or module) of a file: ``env`` for ``env/batch.py``."""
    parts = path.relative_to(PACKAGE).parts
    return parts[0].removesuffix(".py")


def _imports(path: pathlib.Path) -> list[tuple[int, str, str | None]]:
    """``(line, module, name)`` of every absolute ``graspxl_jax`` import (name None for
    ``import graspxl_jax.x``; for ``from graspxl_jax import x``, module ``graspxl_jax.x``)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name, None) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            for a in node.names:
                if node.module == "graspxl_jax":
                    out.append((node.lineno, f"graspxl_jax.{a.name}", None))
                else:
                    out.append((node.lineno, node.module, a.name))
    return [x for x in out if x[1] == "graspxl_jax" or x[1].startswith("graspxl_jax.")]


def _violations(path: pathlib.Path) -> list[str]:
    here = _top(path)
    rel = path.relative_to(PACKAGE.parent)
    out = []
    for line, module, name in _imports(path):
        parts = module.split(".")
        if len(parts) < 2 or parts[1] == here or parts[1] == "__init__":
            continue
        there = parts[1]
        where = f"{rel}:{line}: {module}" + (f" import {name}" if name else "")
        if "__main__" in parts[2:] or name == "__main__":
            out.append(f"{where}: another package's __main__")
        private = [p for p in parts[2:] if p.startswith("_") and not p.startswith("__")]
        if private or (name and name.startswith("_")):
            out.append(f"{where}: a private name of another package")
        if here == "__init__":  # the package's front door (graspxl_jax/__init__.py)
            continue
        if there not in LAYER or here not in LAYER:
            out.append(f"{where}: {there!r} or {here!r} has no layer in LAYERS")
            continue
        if there == "cli" and path.name == "__main__.py":
            continue
        if LAYER[there] > LAYER[here]:
            out.append(f"{where}: {here} (layer {LAYER[here]}) imports {there} ({LAYER[there]})")
    return out


def test_every_subpackage_has_a_layer():
    tops = {_top(p) for p in _modules()} - {"__init__"}
    assert tops <= set(LAYER), sorted(tops - set(LAYER))


def test_imports_respect_privacy_entry_points_and_layers():
    bad = [v for path in _modules() for v in _violations(path)]
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize(
    "source, expected",
    [
        ("from graspxl_jax.rollout.export import _geom_mesh", "private name"),
        ("from graspxl_jax.rollout._x import f", "private name"),
        ("from graspxl_jax.rollout.__main__ import main", "__main__"),
        ("import graspxl_jax.evaluate.__main__", "__main__"),
        ("from graspxl_jax import train", "imports train"),
        ("def f():\n    from graspxl_jax.app import GraspApp", "imports app"),
    ],
)
def test_the_walker_sees_each_kind_of_violation(tmp_path, monkeypatch, source, expected):
    """Each rule fires on a module of layer ``env`` that breaks it."""
    fake = tmp_path / "graspxl_jax"
    (fake / "env").mkdir(parents=True)
    (fake / "env" / "bad.py").write_text(source + "\n")
    monkeypatch.setattr(__import__(__name__), "PACKAGE", fake)
    found = _violations(fake / "env" / "bad.py")
    assert any(expected in v for v in found), found
    (fake / "env" / "ok.py").write_text("from graspxl_jax.scene.build import SceneConfig\n")
    assert _violations(fake / "env" / "ok.py") == []


# The config package's reader and writers of stored configs, and the modules that read a
# stored config through them (a run's resume and a checkpoint load, a motion's replay, a dataset's
# resume check).
READERS = {"read_config", "read_env_config", "read_scene"}
READER_MODULES = {
    "train/__main__.py",
    "train/run.py",
    "train/checkpoint.py",
    "rollout/run.py",
    "generate/run.py",
}
# Names of the readers this package had before the config package: none may come back.
GONE = {
    "config_from_dict",
    "_stored_config",
    "migrate",
    "_with_legacy_values",
    "renamed_key",
    "set_phase",
    "FLAT_KEYS",
}


def _stored_config_violations(path: pathlib.Path) -> list[str]:
    """What breaks the one-reader rule in ``path`` (a module outside ``graspxl_jax/config``)."""
    rel = path.relative_to(PACKAGE).as_posix()
    if rel.startswith("config/"):
        return []
    tree = ast.parse(path.read_text(), str(path))
    out = []
    for node in ast.walk(tree):
        name = None
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            name = node.name
        elif isinstance(node, ast.Assign | ast.AnnAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            name = next((t.id for t in targets if isinstance(t, ast.Name) and t.id in GONE), None)
        if name in GONE:
            out.append(f"{rel}:{node.lineno}: defines {name}, a reader outside graspxl_jax/config")
        if isinstance(node, ast.Attribute) and node.attr in (
            "unlocked",
            "update_from_flattened_dict",
        ):
            out.append(
                f"{rel}:{node.lineno}: .{node.attr} writes a config outside graspxl_jax/config"
            )
        if isinstance(node, ast.Call):
            func = node.func
            called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
            if called == "ConfigDict" and rel != "env/config.py":
                out.append(f"{rel}:{node.lineno}: builds a ConfigDict outside graspxl_jax/config")
    for line, module, name in _imports(path):
        if module.startswith("graspxl_jax.config."):
            out.append(f"{rel}:{line}: imports the config package's internals ({module})")
        if name in GONE:
            out.append(f"{rel}:{line}: imports {name}")
        if name in READERS and rel not in READER_MODULES:
            out.append(f"{rel}:{line}: reads a stored config ({name}) outside {READER_MODULES}")
    return out


def test_stored_configs_have_one_reader():
    """No module outside graspxl_jax/config defines a reader or a migration of stored configs
    (`GONE`), builds or unlocks a ConfigDict (the env's `default_config` aside), or imports the
    config package's internals; only `READER_MODULES` read a stored config, through
    `graspxl_jax.config.read_config` / `read_env_config` / `read_scene`."""
    bad = [v for path in _modules() for v in _stored_config_violations(path)]
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ("def config_from_dict(d):\n    return d", "defines config_from_dict"),
        ("def migrate(env):\n    return env", "defines migrate"),
        ("from graspxl_jax.config.stored import MIGRATIONS", "internals"),
        ("from graspxl_jax.config import read_config", "reads a stored config"),
        ("def f(cfg, d):\n    with cfg.unlocked():\n        cfg.update(d)", ".unlocked"),
        ("from ml_collections import config_dict\nx = config_dict.ConfigDict({})", "ConfigDict"),
    ],
)
def test_the_reader_rule_sees_each_kind_of_violation(tmp_path, monkeypatch, source, expected):
    fake = tmp_path / "graspxl_jax"
    (fake / "evaluate").mkdir(parents=True)
    (fake / "evaluate" / "bad.py").write_text(source + "\n")
    monkeypatch.setattr(__import__(__name__), "PACKAGE", fake)
    found = _stored_config_violations(fake / "evaluate" / "bad.py")
    assert any(expected in v for v in found), found


# -- one world builder ----------------------------------------------------------------------
TESTS = PACKAGE.parent / "tests"
BUILDER = "env/worlds.py"
# Modules that compile a scene for what it is, not to run worlds in it (the scene's own tests).
SCENE_USERS = {"tests/test_scene.py", "tests/test_hand_mano.py", "tests/test_hands.py"}
BUILT_ONLY_THERE = ("GraspEnv", "WorldBatch", "make_batched_env")


def _world_violations(path: pathlib.Path, rel: str) -> list[str]:
    """What breaks the one-builder rule in ``path`` (``rel``: its name in the report)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Call):
            func = node.func
            called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
            if called in BUILT_ONLY_THERE:
                out.append(f"{rel}:{node.lineno}: calls {called}; build worlds with build_worlds")
            if called == "build_scene" and rel not in SCENE_USERS and rel != "scene/build.py":
                out.append(f"{rel}:{node.lineno}: compiles a scene; use env.worlds.world_scene")
        targets = node.targets if isinstance(node, ast.Assign) else []
        for t in targets:
            for leaf in t.elts if isinstance(t, ast.Tuple) else [t]:
                if isinstance(leaf, ast.Attribute) and leaf.attr in ("_world", "_object"):
                    out.append(f"{rel}:{node.lineno}: writes .{leaf.attr} onto an env")
    return out


def _builder_violations() -> list[str]:
    bad = []
    for path in _modules():
        rel = path.relative_to(PACKAGE).as_posix()
        if rel not in (BUILDER, "env/batch.py", "scene/batch.py"):
            bad += _world_violations(path, rel)
    for path in sorted(TESTS.glob("*.py")):
        rel = f"tests/{path.name}"
        if rel != "tests/test_imports.py":
            bad += _world_violations(path, rel)
    return bad


def test_worlds_have_one_builder():
    """`graspxl_jax.env.worlds.build_worlds` builds every command's and test's worlds, and
    its `world_scene` their scenes (the scene's own tests aside); no module patches a world onto
    an env."""
    bad = _builder_violations()
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ("env = WorldBatch(genv, batch, objects)", "calls WorldBatch"),
        ("env = GraspEnv(scene, obj)", "calls GraspEnv"),
        ("s = build_scene(hand, hand.build())", "compiles a scene"),
        ("env._world, env._object = model, obj", "writes ._world"),
    ],
)
def test_the_builder_rule_sees_each_kind_of_violation(tmp_path, source, expected):
    bad = tmp_path / "bad.py"
    bad.write_text(source + "\n")
    found = _world_violations(bad, "evaluate/bad.py")
    assert any(expected in v for v in found), found
