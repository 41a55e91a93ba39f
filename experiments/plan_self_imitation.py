"""Self-imitation of a grasp-plan policy's own successful draws (an experiment of issue 47).

With ``evaluate --attempts 4`` the shipped policies lift 85-92 % of validation where their
mode lifts 68-83 %: plans drawn from the policy's own distribution (at half its std) win
trials that its mode loses. This asks whether the mode can learn them: on training objects,
with objectives of their own seed, each trial is rolled out with the mode and ``D - 1`` drawn
plans; the policy's mean is then fitted (its pre-tanh ``loc``, in units of its std) to each
trial's first winning plan, with a pull toward its old mean on every trial, and saved as a
checkpoint of its own that ``evaluate --policy`` reads.

  python experiments/plan_self_imitation.py collect --policy graspxl_jax/policies/mano \\
      --objects experiments/configs/train_65.txt --per-object 16 --draws 6 --out DIR
  python experiments/plan_self_imitation.py fit --policy graspxl_jax/policies/mano \\
      --data DIR/draws.npz --out experiments/runs/mano-selfimit
  python -m graspxl_jax.evaluate --policy experiments/runs/mano-selfimit/checkpoints/<step> ...
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import shutil
import sys
import tempfile
import time

import jax
import jax.numpy as jnp
import numpy as np
import optax
import orbax.checkpoint as ocp

from graspxl_jax import control
from graspxl_jax.control.policy import RETRY_STD_SCALE, plan_noise
from graspxl_jax.env import build_worlds, episode_steps
from graspxl_jax.env.worlds import fitted_scene_config
from graspxl_jax.evaluate import metrics
from graspxl_jax.evaluate.objectives import retry_keys
from graspxl_jax.evaluate.protocol import build_objectives, plan_trials, rollout
from graspxl_jax.train import checkpoint as ckpt
from graspxl_jax.train import load_objects

STD_SCALE = RETRY_STD_SCALE


def collect(args) -> None:
    choice = control.build("policy", None, args.policy)
    policy = choice.policy
    cfg = choice.env_config()
    objects = load_objects(args.objects)
    assets = [a for _, a in objects]
    scene = fitted_scene_config(choice.scene_config(), assets)
    trials = plan_trials(len(objects), args.per_object)
    n_steps, hold_end = episode_steps(cfg, with_lift=True), episode_steps(cfg, with_lift=False)
    lift = float(cfg.success.lift)
    obs, won, noise, which = [], [], [], []
    start = time.perf_counter()
    for b in range(0, len(trials), args.max_worlds):
        batch = trials[b : b + args.max_worlds]
        # Only the batch's objects are built (each is a compiled model), as training does.
        used, local = np.unique([t.object for t in batch], return_inverse=True)
        sub = [objects[i] for i in used]
        local_batch = [
            dataclasses.replace(t, object=int(j)) for t, j in zip(batch, local, strict=True)
        ]
        env = build_worlds(
            choice.spec,
            [a for _, a in sub],
            len(batch),
            cfg,
            scene=scene,
            assignment=local,
            backend="native",
            threads=args.threads,
        )
        objective = build_objectives(env, local_batch, sub, args.seed)
        state = jax.jit(env.reset_to)(jax.random.PRNGKey(args.seed), objective)
        obs.append(np.asarray(state.info["plan_obs"]))
        ids, index = [sub[t.object][1].id for t in local_batch], [t.index for t in batch]
        wins, draws = [], []
        for d in range(args.draws):
            keys = None if d == 0 else retry_keys(args.seed, ids, index, d)
            recorded = rollout(env, choice.make(env, explore=keys), objective, n_steps, args.seed)
            wins.append(metrics.outcomes(recorded, hold_end, lift) == "success")
            draws.append(
                np.zeros((len(batch), policy.action_size), np.float32)
                if keys is None
                else np.asarray(plan_noise(keys, policy.action_size))
            )
            print(
                f"batch {b // args.max_worlds} draw {d}: {wins[-1].mean():.1%} "
                f"({time.perf_counter() - start:.0f} s)",
                file=sys.stderr,
            )
        won.append(np.stack(wins))
        noise.append(np.stack(draws))
        which.append(np.array([t.object for t in batch]))
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    won_all = np.concatenate(won, axis=1)
    np.savez(
        out / "draws.npz",
        plan_obs=np.concatenate(obs),
        won=won_all,
        noise=np.concatenate(noise, axis=1),
        object=np.concatenate(which),
    )
    summary = dict(
        policy=str(args.policy),
        objects=args.objects,
        per_object=args.per_object,
        draws=args.draws,
        seed=args.seed,
        trials=int(won_all.shape[1]),
        mode_success=float(won_all[0].mean()),
        any_success=float(won_all.any(axis=0).mean()),
        seconds=round(time.perf_counter() - start, 1),
    )
    (out / "collect.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary), file=sys.stderr)


def fit(args) -> None:
    stored = ckpt.read_checkpoint(args.policy)
    networks = ckpt._networks(stored)
    normalizer, policy_params, value = stored.params
    data = np.load(args.data)
    obs, won, noise = data["plan_obs"], data["won"], data["noise"]

    def dist_of(params, o):
        logits = networks.policy_network.apply(normalizer, params, o)
        return networks.parametric_action_distribution.create_dist(logits)

    old = dist_of(policy_params, obs)
    loc0, scale0 = np.asarray(old.loc), np.asarray(old.scale)
    first = np.argmax(won, axis=0)  # the first winning draw (0: the mode)
    has = won.any(axis=0)
    picked = noise[first, np.arange(obs.shape[0])]
    target = loc0 + STD_SCALE * scale0 * picked
    print(
        f"{obs.shape[0]} trials: mode wins {won[0].mean():.1%}, some draw {has.mean():.1%}; "
        f"{int((has & ~won[0]).sum())} trials to learn",
        file=sys.stderr,
    )

    def loss(params):
        loc = dist_of(params, obs).loc
        imitate = jnp.sum(has[:, None] * ((loc - target) / scale0) ** 2) / max(has.sum(), 1)
        stay = jnp.mean(jnp.sum(((loc - loc0) / scale0) ** 2, axis=1))
        return imitate + args.stay * stay, (imitate, stay)

    opt = optax.adam(args.lr)
    state = opt.init(policy_params)

    @jax.jit
    def step(params, state):
        (value_, parts), grads = jax.value_and_grad(loss, has_aux=True)(params)
        updates, state = opt.update(grads, state, params)
        return optax.apply_updates(params, updates), state, value_, parts

    params = policy_params
    for i in range(args.steps):
        params, state, value_, (imitate, stay) = step(params, state)
        if i % max(1, args.steps // 10) == 0 or i == args.steps - 1:
            print(f"step {i}: loss {value_:.3f} (imitate {imitate:.3f}, stay {stay:.3f})")
    new_loc = np.asarray(dist_of(params, obs).loc)
    hit = np.abs(np.tanh(new_loc) - np.tanh(target)).max(axis=1)
    print(f"max |plan - target| on the learned trials: median {np.median(hit[has]):.3f}")
    path = write(stored, (normalizer, params, value), pathlib.Path(args.out), args)
    print(f"wrote {path}: evaluate --policy {path}")


def write(stored: ckpt.Stored, params, run_dir: pathlib.Path, args) -> pathlib.Path:
    """A checkpoint of ``params`` beside the source one's files and manifest, committed as
    training commits its chunks (its files digested), under ``run_dir``."""
    step = int(stored.manifest["steps_done"])
    with tempfile.TemporaryDirectory(dir=run_dir.parent) as tmp:
        brax_dir = pathlib.Path(tmp) / "brax"
        chunk = brax_dir / f"{step:012d}"
        ocp.PyTreeCheckpointer().save(chunk.resolve(), params, force=True)
        shutil.copy(stored.path / "ppo_network_config.json", chunk)
        manifest = {
            k: v for k, v in stored.manifest.items() if k not in ("files", "metrics", "seconds")
        }
        manifest["self_imitation"] = dict(
            source=str(stored.path),
            data=str(args.data),
            steps=args.steps,
            lr=args.lr,
            stay=args.stay,
            std_scale=STD_SCALE,
        )
        return ckpt.commit_chunk(run_dir, brax_dir, step, manifest)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    c = sub.add_parser("collect")
    c.add_argument("--policy", required=True)
    c.add_argument("--objects", nargs="+", required=True)
    c.add_argument("--per-object", type=int, default=16)
    c.add_argument("--draws", type=int, default=6)
    c.add_argument("--seed", type=int, default=1000, help="apart from the evaluations' 0")
    c.add_argument("--max-worlds", type=int, default=512)
    c.add_argument("--threads", type=int, default=None)
    c.add_argument("--out", required=True)
    f = sub.add_parser("fit")
    f.add_argument("--policy", required=True)
    f.add_argument("--data", required=True)
    f.add_argument("--steps", type=int, default=1000)
    f.add_argument("--lr", type=float, default=3e-4)
    f.add_argument("--stay", type=float, default=0.1)
    f.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    {"collect": collect, "fit": fit}[args.command](args)


if __name__ == "__main__":
    main()
