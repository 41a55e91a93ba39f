"""One object whose scene fails never ends an evaluation: `protocol.evaluate` compiles each
object alone in the scene's slot first (`scene.build.scene_errors`), leaves out the ones MuJoCo
or the slot check refuses, says so, and evaluates the rest; only when none builds is it an
error. The physics is real (`TINY_HAND`, native); the rollout is a stand-in (nothing here
needs a lift), so the test costs a few scene compiles.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers import box_asset

from graspxl_jax import control
from graspxl_jax.env.worlds import world_scene
from graspxl_jax.errors import MeshError
from graspxl_jax.evaluate import metrics, protocol
from graspxl_jax.evaluate.objectives import ObjectiveSpec
from graspxl_jax.scene.build import SceneConfig, scene_errors

pytestmark = pytest.mark.xdist_group("evaluate")

HAND = "test_train_learning:TINY_HAND"


def _rollout(env, controller, objective, n_steps, seed=0, bar=None):
    n = env.n_worlds
    return {k: np.zeros((n_steps, n), np.float32) for k in metrics.RECORD_KEYS}


def _objects():
    good = box_asset("good")
    massless = dataclasses.replace(box_asset("massless"), mass=0.0)  # the slot check refuses
    # MuJoCo refuses a body whose principal moments break the triangle inequality.
    lopsided = dataclasses.replace(box_asset("lopsided"), inertia=np.array([1e-5, 1e-5, 1e-3]))
    return [("massless.obj", massless), ("good.obj", good), ("lopsided.obj", lopsided)]


def _evaluate(monkeypatch, objects, **kw):
    choice = control.build("guidance", HAND)
    cfg = choice.env_config(2)
    cfg.episode.grasp_steps, cfg.episode.hold_steps = 4, 2
    monkeypatch.setattr(protocol, "rollout", _rollout)
    return protocol.evaluate(
        choice.spec,
        objects,
        cfg,
        lambda env: None,
        per_object=2,
        progress=False,
        backend="native",
        threads=1,
        **kw,
    )


def test_scene_errors_name_each_refused_object():
    hand = control.build("guidance", HAND).spec
    objects = _objects()
    scene = world_scene(hand, SceneConfig(n_pieces=1))
    errors = scene_errors(scene, [a for _, a in objects])
    assert sorted(errors) == [0, 2]
    assert "must be positive" in errors[0]
    assert "MuJoCo cannot compile the scene with object 'lopsided'" in errors[2]


def test_an_object_whose_scene_fails_is_left_out_and_the_rest_evaluated(monkeypatch, capsys):
    objects = _objects()
    # A file objective for the good object and one for a refused one: the latter is dropped.
    specs = [
        ObjectiveSpec("good.obj", (0.0, 0.0, -1.0)),
        ObjectiveSpec("lopsided.obj", (1.0, 0.0, 0.0)),
    ]
    out = _evaluate(monkeypatch, objects, specs=specs, matched=[1, 2])
    assert [d["source"] for d in out["unbuildable"]] == ["massless.obj", "lopsided.obj"]
    assert {d["status"] for d in out["unbuildable"]} == {"scene"}
    assert list(out["objects"]) == ["good.obj"]
    assert [t["object"] for t in out["trials"]] == ["good.obj"]  # its file objective alone
    assert out["overall"]["n"] == 1
    err = capsys.readouterr().err
    assert "skipped massless.obj: its scene fails" in err and "lopsided.obj" in err


def test_no_object_whose_scene_builds_is_an_error(monkeypatch):
    with pytest.raises(MeshError, match="no object's scene builds"):
        _evaluate(monkeypatch, [o for o in _objects() if o[0] != "good.obj"])
