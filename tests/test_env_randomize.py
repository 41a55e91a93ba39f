"""Per-episode randomisation of the object's mass and friction (`graspxl_jax.env.randomize`):
off by default (nothing drawn, the reset's random stream untouched), draws inside the stated
ranges, and both backends step the drawn object without changing the shared models."""

import copy

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from helpers import box_asset

from graspxl_jax.env import build_worlds, default_config, randomize
from graspxl_jax.env.config import check_config
from graspxl_jax.env.worlds import world_scene
from graspxl_jax.hands import resolve_hand
from graspxl_jax.physics import Draw, MjxPhysics, NativePhysics, native_models
from graspxl_jax.physics.draw import MASS_FIELDS
from graspxl_jax.scene.build import SceneConfig

HAND = "test_train_learning:TINY_HAND"


def _config(mass=(1.0, 1.0), friction=(1.0, 1.0), phase="free"):
    cfg = default_config(phase)
    r = cfg.randomize
    r.mass_low, r.mass_high = mass
    r.friction_low, r.friction_high = friction
    return cfg


def test_off_by_default_draws_nothing_and_keeps_the_key():
    cfg = default_config("free")
    assert not randomize.enabled(cfg)
    key = jax.random.PRNGKey(3)
    rng, drawn = randomize.draw(key, cfg)
    assert drawn is None and (np.asarray(rng) == np.asarray(key)).all()
    assert randomize.info(None) == {}


def test_draws_lie_in_their_ranges_and_the_mass_is_log_uniform():
    cfg = _config(mass=(0.5, 2.0), friction=(0.6, 1.4))
    keys = jax.random.split(jax.random.PRNGKey(0), 4000)
    draws = jax.vmap(lambda k: randomize.draw(k, cfg)[1])(keys)
    mass, friction = np.asarray(draws.mass_scale), np.asarray(draws.friction_scale)
    assert 0.5 <= mass.min() and mass.max() <= 2.0
    assert 0.6 <= friction.min() and friction.max() <= 1.4
    assert abs(np.log(mass).mean()) < 0.03  # as likely halved as doubled
    assert abs(np.mean(mass < 1.0) - 0.5) < 0.03
    assert abs(friction.mean() - 1.0) < 0.02


@pytest.mark.parametrize(("key", "value"), [("mass_low", 0.0), ("friction_high", 0.5)])
def test_bad_ranges_are_refused_when_the_env_is_built(key, value):
    cfg = default_config("free")
    cfg.randomize[key] = value
    with pytest.raises(ValueError, match="randomize"):
        check_config(cfg)


@pytest.fixture(scope="module")
def scene():
    return world_scene(resolve_hand(HAND), SceneConfig(n_pieces=1))


def test_mjx_steps_a_varied_copy_of_the_model(scene):
    physics = MjxPhysics(scene, 10.0, 2)
    m = scene.mjx_model
    varied = physics._varied(m, Draw(jnp.asarray(2.0), jnp.asarray(0.5)))
    body, geoms = scene.index.object_body_id, list(scene.index.piece_geom_ids)
    np.testing.assert_allclose(varied.body_mass[body], 2 * m.body_mass[body], rtol=1e-6)
    np.testing.assert_allclose(varied.body_inertia[body], 2 * m.body_inertia[body], rtol=1e-6)
    np.testing.assert_allclose(varied.geom_friction[geoms, 0], 0.5 * m.geom_friction[geoms, 0])
    others = np.arange(m.nbody) != body
    np.testing.assert_array_equal(varied.body_mass[others], m.body_mass[others])
    assert physics._varied(m, None) is m


def test_native_worlds_get_their_own_varied_models_and_the_shared_ones_stay(scene):
    base = native_models(scene, [box_asset()], 10.0)
    physics = NativePhysics(scene, base, 2, threads=1)
    body, geoms = scene.index.object_body_id, list(scene.index.piece_geom_ids)
    mass0, friction0 = base[0].body_mass[body], base[0].geom_friction[geoms, 0].copy()
    world = np.zeros(2, np.int64)
    for _ in range(2):  # set from the shared model at every call: no compounding
        models = physics._models_of(world, np.array([[2.0, 0.5], [0.5, 1.5]]))
    assert models[0] is not base[0] and models[0] is not models[1]
    assert models[0].body_mass[body] == pytest.approx(2 * mass0)
    assert models[1].body_mass[body] == pytest.approx(0.5 * mass0)
    np.testing.assert_allclose(models[1].geom_friction[geoms, 0], 1.5 * friction0)
    assert base[0].body_mass[body] == mass0  # the shared model is untouched
    assert physics._models_of(world)[0] is base[0]  # no draw: the shared model itself


def _set_const(model, body, scale):
    """``model`` with the object's mass and inertia times ``scale`` and MuJoCo's derived
    constants recomputed by `mujoco.mj_setConst`: what a compile at that mass gives."""
    ref = copy.copy(model)
    ref.body_mass[body] *= scale
    ref.body_inertia[body] *= scale
    mujoco.mj_setConst(ref, mujoco.MjData(ref))
    return ref


@pytest.mark.parametrize("scale", [0.5, 2.0])
def test_both_backends_scale_the_mass_constants_as_mujoco_derives_them(scene, scale):
    """The object's subtree mass, diagonal inertia and inverse weights scale with its mass as
    `mj_setConst` recomputes them; left at the compiled mass, 5 of 16 training objects blew
    up when dropped at twice their mass (`MASS_FIELDS`)."""
    body = scene.index.object_body_id
    base = native_models(scene, [box_asset()], 10.0)
    ref = _set_const(base[0], body, scale)
    native = NativePhysics(scene, base, 2, threads=1)._models_of(
        np.zeros(1, np.int64), np.array([[scale, 1.0]])
    )[0]
    mjx_varied = MjxPhysics(scene, 10.0, 2)._varied(
        scene.mjx_model, Draw(jnp.asarray(scale), jnp.asarray(1.0))
    )
    mjx_ref = _set_const(scene.mj_model, body, scale)  # the scene's own (placeholder) object
    rows = dict(body=body, dofs=scene.index.object_dof_adr + np.arange(6))
    for name, at, _ in MASS_FIELDS:  # the object's rows (the world body's total is unused)
        got, want = getattr(native, name)[rows[at]], getattr(ref, name)[rows[at]]
        np.testing.assert_allclose(got, want, rtol=1e-9, err_msg=name)
        got = np.asarray(getattr(mjx_varied, name))[rows[at]]
        want = getattr(mjx_ref, name)[rows[at]]
        np.testing.assert_allclose(got, want, rtol=2e-5, err_msg=name)
    changed = [
        n for n, _, _ in MASS_FIELDS if not np.allclose(getattr(ref, n), getattr(base[0], n))
    ]
    assert set(changed) >= {"body_mass", "body_invweight0", "dof_invweight0"}


@pytest.mark.parametrize("backend", ["native", "mjx"])
def test_an_episode_keeps_its_draw_and_its_physics_steps_the_drawn_object(backend):
    """Fixed factors (low = high): every world's reset holds the draw and a step carries it;
    a 4x heavier box rests at another depth on the table's soft contact than the plain one
    (the contact's regularisation stays the compiled model's), so the solver saw the drawn
    mass, on either backend."""
    hand = resolve_hand(HAND)
    plain = build_worlds(hand, [box_asset()], 2, _config(), backend=backend, threads=1)
    heavy_cfg = _config(mass=(4.0, 4.0), friction=(0.5, 0.5))
    heavy = build_worlds(hand, [box_asset()], 2, heavy_cfg, backend=backend, threads=1)
    key, zeros = jax.random.PRNGKey(0), jnp.zeros((2, plain.action_size))

    def settle(env):
        def run(state):
            return jax.lax.fori_loop(0, 20, lambda _, s: env.step(s, zeros), state)

        state = jax.jit(env.reset)(key)
        return state, jax.jit(run)(state)

    (p0, p1), (h0, h1) = settle(plain), settle(heavy)
    assert randomize.DRAW not in p0.info
    for state in (h0, h1):
        drawn = state.info[randomize.DRAW]
        np.testing.assert_allclose(np.asarray(drawn.mass_scale), 4.0, rtol=1e-6)
        np.testing.assert_allclose(np.asarray(drawn.friction_scale), 0.5)
    assert np.isfinite(np.asarray(h1.obs)).all()
    o = plain.unwrapped.scene.index.object_qpos_adr + 2
    z_plain = np.asarray(p1.pipeline_state.qpos)[:, o]
    z_heavy = np.asarray(h1.pipeline_state.qpos)[:, o]
    assert (np.abs(z_heavy - z_plain) > 1e-4).all(), (z_plain, z_heavy)
