"""Checkpoints: Brax's orbax layout plus our manifest, one directory per chunk.

A run directory holds::

    manifest.json                 the run: config, hand, objects, chunk list (rewritten per chunk)
    checkpoints/<step:012d>/      one per finished chunk, ``step`` = control steps done so far
        (orbax files)             Brax's params: (normalizer, policy, value)
        ppo_network_config.json   Brax's network config
        graspxl_manifest.json     ours: env config, hand, objects with ids, phase, steps, versions
    tmp/                          where Brax writes a chunk before it is moved (deleted on resume)

A chunk's directory appears in ``checkpoints/`` by one ``os.replace`` once complete, so a
killed run never leaves a partial checkpoint there. Its manifest lists every file's size and
sha256 (``files``), checked before the params are read; a checkpoint written before that list
existed loads with a warning that its files are unverified.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import os
import pathlib
import shutil
import sys
import warnings
from typing import Any

import flax.serialization
import jax
import jax.numpy as jnp
import numpy as np
from brax.training import networks as brax_networks
from brax.training.acme import running_statistics, specs
from brax.training.agents.ppo import networks as ppo_networks
from brax.training.types import identity_observation_preprocessor as no_preprocess
from orbax import checkpoint as ocp

from graspxl_jax import atomic
from graspxl_jax.config import read_config
from graspxl_jax.errors import CheckpointError, GraspXLError, HandError
from graspxl_jax.provenance import package_versions

RUN_MANIFEST = "manifest.json"
CHUNK_MANIFEST = "graspxl_manifest.json"
BRAX_CONFIG = "ppo_network_config.json"
CHECKPOINTS = "checkpoints"
TMP = "tmp"
FORMAT = 1
_PACKAGES = ("graspxl_jax", "jax", "jaxlib", "brax", "mujoco", "mujoco-mjx", "orbax-checkpoint")


def versions() -> dict[str, str]:
    """Installed versions of the packages a checkpoint depends on."""
    return package_versions(_PACKAGES, missing="missing")


def write_json_atomic(path: pathlib.Path, data: Any) -> None:
    """Write ``data`` as JSON (keys sorted) to ``path`` with `graspxl_jax.atomic.write_json`."""
    atomic.write_json(path, data, sort_keys=True)


def read_json(path: pathlib.Path) -> dict:
    """Read a JSON file, or raise `CheckpointError` naming it."""
    try:
        return json.loads(pathlib.Path(path).read_text())
    except FileNotFoundError:
        raise CheckpointError(f"missing file {path}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise CheckpointError(f"corrupt file {path}: {e}") from None


def network_factory(network_cfg):
    """Brax's `make_ppo_networks` with our sizes and activation (checkpoint-friendly), the
    normalised observations clipped to ``+-network_cfg.obs_clip`` (none when 0), and the
    policy's output layer initialised ``network_cfg.policy_output_scale`` times Brax's, and
    its action std (pre-tanh) starting at ``network_cfg.policy_init_std`` (None: softplus(0)
    ~ 0.69, Brax's with a scaled-down output layer)."""
    sizes = dict(
        policy_hidden_layer_sizes=tuple(network_cfg.policy_hidden_layer_sizes),
        value_hidden_layer_sizes=tuple(network_cfg.value_hidden_layer_sizes),
        activation=brax_networks.ACTIVATION[network_cfg.activation],
    )
    clip = float(network_cfg.obs_clip)
    scale = float(network_cfg.policy_output_scale)
    init_std = network_cfg.get("policy_init_std")

    def make(observation_size, action_size, preprocess_observations_fn=no_preprocess, **kw):
        pre = preprocess_observations_fn
        if clip > 0:
            pre = functools.partial(_clipped, pre=preprocess_observations_fn, clip=clip)
        nets = ppo_networks.make_ppo_networks(
            observation_size, action_size, preprocess_observations_fn=pre, **sizes, **kw
        )
        if scale == 1.0 and init_std is None:
            return nets
        policy = nets.policy_network
        init = functools.partial(
            _scaled_output_init, init=policy.init, scale=scale, init_std=init_std
        )
        return nets.replace(policy_network=dataclasses.replace(policy, init=init))

    return make


def _scaled_output_init(key, *, init, scale: float, init_std: float | None = None):
    """Brax's policy init with the last layer's kernel and bias times ``scale``: near 0 the
    initial policy's mean actions are ~0 (the env's guidance alone) and its std softplus(0).
    ``init_std``: the scale half of the last bias set so that the std starts there instead
    (Brax's tanh-normal std is ``softplus(x) + 0.001``)."""
    params = init(key)
    inner = params["params"]
    last = sorted(inner, key=lambda name: int(name.rsplit("_", 1)[-1]))[-1]
    scaled = jax.tree.map(lambda x: x * scale, inner[last])
    if init_std is not None:
        if not 0.001 < init_std:
            raise GraspXLError(f"network.policy_init_std must be > 0.001, got {init_std}")
        bias = scaled["bias"]
        half = bias.shape[-1] // 2
        x = float(init_std) - 0.001
        raw = x + math.log(-math.expm1(-x))  # softplus^-1
        scaled = {**scaled, "bias": bias.at[half:].set(raw)}
    return {**params, "params": {**inner, last: scaled}}


def _clipped(obs, params, *, pre, clip: float):
    return jnp.clip(pre(obs, params), -clip, clip)


def params_template(network_cfg, observation_size: int, action_size: int):
    """Freshly initialised ``(normalizer, policy, value)`` params: the restore template."""
    normalize = running_statistics.normalize
    net = network_factory(network_cfg)(
        observation_size, action_size, preprocess_observations_fn=normalize
    )
    key_p, key_v = jax.random.split(jax.random.PRNGKey(0))
    obs = specs.Array((observation_size,), np.dtype("float32"))
    return (
        running_statistics.init_state(obs),
        net.policy_network.init(key_p),
        net.value_network.init(key_v),
    )


def _to_state_dict(tree):
    """Orbax's restored containers (lists for tuples) as flax state dicts (string keys)."""
    if isinstance(tree, (list, tuple)):
        return {str(i): _to_state_dict(v) for i, v in enumerate(tree)}
    if isinstance(tree, dict):
        return {k: _to_state_dict(v) for k, v in tree.items()}
    return tree


def load_params(path: pathlib.Path, template):
    """Restore a checkpoint's params onto ``template`` by name (never by leaf order).

    The files are first checked against the list in the checkpoint's manifest. Without a list
    (a checkpoint written before checkpoints recorded one) the params still load, once orbax
    has read them and every array has its network's shape, and `unverified_warning` goes to
    stderr (once per directory and process): such a checkpoint is never trusted silently.

    Raises:
      CheckpointError: files that are not the ones written, unreadable orbax files, or params
        that do not fit the template.
    """
    path = pathlib.Path(path)
    manifest = read_json(path / CHUNK_MANIFEST) if (path / CHUNK_MANIFEST).is_file() else {}
    listed = _check_files(path, manifest)
    try:
        with warnings.catch_warnings():
            # Orbax warns on every restore without a sharding (ours: host arrays), on the
            # user's stderr, ahead of a CLI's own messages.
            warnings.filterwarnings("ignore", message="Sharding info not provided")
            raw = ocp.PyTreeCheckpointer().restore(path.resolve())
    except Exception as e:  # orbax raises many types for missing or damaged files
        raise CheckpointError(f"cannot read the params of checkpoint {path}: {e}") from None
    try:
        params = flax.serialization.from_state_dict(template, _to_state_dict(raw))
    except (KeyError, ValueError, TypeError) as e:
        raise CheckpointError(f"checkpoint {path} does not fit this network: {e}") from None
    for got, want in zip(jax.tree.leaves(params), jax.tree.leaves(template), strict=True):
        if np.shape(got) != np.shape(want):
            raise CheckpointError(
                f"checkpoint {path} has a parameter of shape {np.shape(got)} where this network "
                f"has {np.shape(want)} (other hand, observation or network size?)"
            )
    if not listed:
        key = path.resolve()
        if key not in _UNVERIFIED_WARNED:
            _UNVERIFIED_WARNED.add(key)
            print(unverified_warning(path), file=sys.stderr)
    return jax.tree.map(lambda g, w: np.asarray(g, dtype=np.asarray(w).dtype), params, template)


def params_digest(params) -> str:
    """The sha256 (hex) of a params pytree's values: every leaf's tree path, dtype, shape and
    bytes, in tree order.

    It names what a policy computes with, not how it was stored: a copied or re-saved
    checkpoint has the same digest, a checkpoint without a file list has one too, and two
    chunks of one run (or a run retrained in place) differ. Evaluation and generation record
    it to tell whose results a folder holds.

    Args:
      params: e.g. ``(normalizer, policy, value)`` as `load_params` returns them.
    """
    h = hashlib.sha256()
    for key, leaf in jax.tree_util.tree_flatten_with_path(params)[0]:
        a = np.ascontiguousarray(np.asarray(leaf))
        h.update(f"{jax.tree_util.keystr(key)}|{a.dtype.str}|{a.shape}\n".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def chunk_dir(run_dir: pathlib.Path, step: int) -> pathlib.Path:
    """The checkpoint directory of the chunk that ends at control step ``step``."""
    return pathlib.Path(run_dir) / CHECKPOINTS / f"{step:012d}"


PLAN_DIR = "plan"
"""A closed-loop checkpoint's copy of the grasp-plan policy it was trained on."""


def commit_chunk(
    run_dir: pathlib.Path,
    brax_dir: pathlib.Path,
    step: int,
    manifest: dict,
    plan: pathlib.Path | None = None,
):
    """Move Brax's one step directory under ``brax_dir`` to ``checkpoints/<step>``, with
    ``manifest`` written inside first, in one ``os.replace``. A directory already at the target
    is a leftover the run manifest does not list (a kill between this move and the manifest's
    update, or an old run's empty folders): it is replaced. ``plan``: a grasp-plan checkpoint
    copied in as `PLAN_DIR` (a closed-loop run's; its files are digested with the rest).

    Returns:
      The committed directory.
    """
    found = sorted(p for p in pathlib.Path(brax_dir).iterdir() if p.is_dir())
    if len(found) != 1:
        raise CheckpointError(f"expected one Brax checkpoint in {brax_dir}, found {found}")
    if plan is not None:
        shutil.copytree(plan, found[0] / PLAN_DIR)
    manifest = {**manifest, "files": _file_digests(found[0])}
    write_json_atomic(found[0] / CHUNK_MANIFEST, manifest)
    target = chunk_dir(run_dir, step)
    target.parent.mkdir(parents=True, exist_ok=True)
    if target.exists():
        shutil.rmtree(target)
    os.replace(found[0], target)
    return target


def _file_digests(path: pathlib.Path) -> dict[str, list]:
    """``{relative path: [size, sha256]}`` of every file under a chunk directory but our
    manifest (which holds this list)."""
    return {
        str(p.relative_to(path)): [p.stat().st_size, hashlib.sha256(p.read_bytes()).hexdigest()]
        for p in sorted(pathlib.Path(path).rglob("*"))
        if p.is_file() and p.name != CHUNK_MANIFEST
    }


_UNVERIFIED_WARNED: set[pathlib.Path] = set()


def unverified_warning(path: pathlib.Path) -> str:
    """The line said of a checkpoint whose manifest lists no files."""
    return (
        f"warning: checkpoint {path} lists no file digests (written before checkpoints "
        "recorded them): its files are unverified; only their parameter shapes are checked"
    )


def _check_files(path: pathlib.Path, manifest: dict) -> bool:
    """Compare a chunk's files with the sizes and digests its manifest recorded when it was
    committed; return whether there was a list to compare with (a chunk written before the
    list existed carries none: `load_params` then says it loaded unverified).

    Orbax meets a damaged file only mid-restore, from its reader threads, which then print
    tracebacks after the error; checking first turns a short copy into one clear error.
    """
    if "files" not in manifest:
        return False
    for name, (size, digest) in manifest.get("files", {}).items():
        f = path / name
        if not f.is_file():
            raise CheckpointError(f"cannot read the params of checkpoint {path}: {name} is missing")
        got = f.stat().st_size
        if got != size:
            raise CheckpointError(
                f"cannot read the params of checkpoint {path}: {name} has {got} bytes, "
                f"{size} when written (a copy stopped short?)"
            )
        if hashlib.sha256(f.read_bytes()).hexdigest() != digest:
            raise CheckpointError(
                f"cannot read the params of checkpoint {path}: {name} differs from the file "
                "written (damaged copy?)"
            )
    return True


def check_chunk(path: pathlib.Path) -> dict:
    """Check that a committed chunk directory is complete and its files are the ones written
    (a chunk without a file list passes: `load_params` warns when it reads it); return its
    manifest.

    Raises:
      CheckpointError: a missing directory, manifest, Brax config or orbax data, or a file
        whose size or digest is not the one recorded at commit.
    """
    path = pathlib.Path(path)
    if not path.is_dir():
        raise CheckpointError(f"checkpoint {path} is missing")
    manifest = read_json(path / CHUNK_MANIFEST)
    read_json(path / BRAX_CONFIG)
    if not any(p.name not in (CHUNK_MANIFEST, BRAX_CONFIG) for p in path.iterdir()):
        raise CheckpointError(f"checkpoint {path} has no orbax params")
    _check_files(path, manifest)
    return manifest


def clear_tmp(run_dir: pathlib.Path) -> pathlib.Path:
    """Delete what a killed chunk left in ``tmp/``; return the (empty) ``tmp/``."""
    tmp = pathlib.Path(run_dir) / TMP
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    return tmp


def find_checkpoint(path: str | pathlib.Path) -> pathlib.Path:
    """The checkpoint directory of ``path``: itself, or a run's latest checkpoint.

    Raises:
      CheckpointError: a missing directory, or one that is neither a checkpoint nor a run.
    """
    path = pathlib.Path(path)
    if not path.is_dir():
        raise CheckpointError(f"policy directory {path} does not exist")
    if (path / CHUNK_MANIFEST).is_file():
        return path
    if (path / RUN_MANIFEST).is_file():
        listed = read_json(path / RUN_MANIFEST).get("checkpoints", [])
        if not listed:
            raise CheckpointError(f"run {path} has no finished checkpoint yet")
        return path / CHECKPOINTS / listed[-1]
    raise CheckpointError(
        f"{path} is neither a checkpoint directory (with {CHUNK_MANIFEST}) nor a run "
        f"directory (with {RUN_MANIFEST})"
    )


@dataclasses.dataclass(frozen=True)
class Stored:
    """A checkpoint as stored: its directory, manifest, run config (read through the
    migrations), network sizes and params ``(normalizer, policy, value)``."""

    path: pathlib.Path
    manifest: dict
    config: Any
    observation_size: int
    action_size: int
    params: tuple


def read_checkpoint(path: str | pathlib.Path, hand: str | None = None) -> Stored:
    """Check and read the checkpoint of ``path`` (a run: its latest); with ``hand``, one
    trained for that hand (checked before its params are read).

    Raises:
      CheckpointError: missing, corrupt or incomplete checkpoint files.
      HandError: the checkpoint was trained for another hand than ``hand``.
    """
    chunk = find_checkpoint(path)
    manifest = check_chunk(chunk)
    cfg = read_config(manifest.get("identity", {}).get("config", {}))
    if hand is not None and hand != cfg.hand:
        raise HandError(f"policy {chunk} was trained for hand {cfg.hand!r}, not {hand!r}")
    try:
        obs_size, act_size = int(manifest["observation_size"]), int(manifest["action_size"])
    except (KeyError, TypeError, ValueError):
        raise CheckpointError(f"{chunk}: the manifest lacks observation/action sizes") from None
    params = load_params(chunk, params_template(cfg.network, obs_size, act_size))
    return Stored(chunk, manifest, cfg, obs_size, act_size, params)


def _networks(stored: Stored):
    """The stored policy's PPO networks, observations normalised."""
    return network_factory(stored.config.network)(
        stored.observation_size,
        stored.action_size,
        preprocess_observations_fn=running_statistics.normalize,
    )


def deterministic_actor(stored: Stored):
    """``act(obs) -> action`` (leading axis N): the mode of the stored policy's distribution."""
    networks = _networks(stored)
    act = ppo_networks.make_inference_fn(networks)(stored.params, deterministic=True)
    key = jax.random.PRNGKey(0)  # unused by a deterministic policy
    return lambda obs: act(obs, key)[0]


def sampling_actor(stored: Stored, std_scale: float):
    """``act(obs, noise) -> action`` (leading axis N): a draw from the stored policy's
    tanh-normal distribution with its std times ``std_scale``, ``tanh(loc + std_scale * std *
    noise)`` for standard-normal ``noise`` ``(N, U)``; noise 0 gives the deterministic actor's
    mode, ``tanh(loc)``."""
    networks = _networks(stored)
    normalizer, policy = stored.params[0], stored.params[1]

    def act(obs, noise):
        logits = networks.policy_network.apply(normalizer, policy, obs)
        dist = networks.parametric_action_distribution.create_dist(logits)
        return jnp.tanh(dist.loc + std_scale * dist.scale * noise)

    return act
