"""Why a policy drops more on MJX than on native MuJoCo: the two engines from the same state.

Issue 47: the shipped Allegro and LEAP policies lose 7-11 points on MJX against native MuJoCo
(the other hands 0.6-3.4), with more trials dropped. This takes test trials whose native
outcome is a success and whose MJX outcome (the same policy, the same trial) is not, plus a
sample of trials both engines lift, re-runs them on native physics keeping every control step's
full state, and then, from the native state at a chosen step, steps the rest of the episode
**open loop** (the native run's own actuator targets) in plain MuJoCo and in MJX. Where native
holds and MJX drops from the very same state and targets, the engines' contact models differ;
where both hold, the MJX failure came from an earlier divergence of the grasp. ``--variants``
re-runs the MJX side with a changed option (solver iterations, ...).

    python experiments/mjx_parity.py run allegro --n 8 --starts hold_end \
        --native-variants no_multiccd no_nativeccd          # -> experiments/mjx_parity/allegro.json
    python experiments/mjx_parity.py run allegro --n 8 --starts reset
    python experiments/mjx_parity.py run allegro --n 8 --starts reset --groups lost --trajectories
    python experiments/mjx_parity.py summary experiments/mjx_parity/allegro-hold_end.json
    python experiments/mjx_parity.py divergence \
        experiments/mjx_parity/allegro-reset-trajectories.jsonl

Each run re-runs its trials natively (~40 s) and compiles MJX once per trial and variant (about
a minute a trial on one CPU thread; LEAP about two). Allegro's committed results were renamed
after their start (``-hold_end``, ``-reset``), and its trajectories file holds the first four
lost trials' rows, as printed; ``leap.json`` is ``run leap --n 6 --starts hold_end reset``;
``allegro-grid3-reset[-x64].json`` are ``run allegro --n 8 --starts reset --groups lost
[--x64]`` on the policy shipped since (`allegro-grid3`).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments"))
BASELINES = ROOT / "experiments" / "baselines" / "47-2026-12-24"
SEED = 0

VARIANTS = {
    "as_is": {},
    "iters4x": {"opt.iterations": 4, "opt.ls_iterations": 4},  # multipliers
    "tol0": {"opt.tolerance": 0.0},
}


# mujoco flag field and bit, set for the variant: no multi-contact convex collisions (MuJoCo
# 3.17's default generates several contacts per convex pair), libccd instead of native ccd.
NATIVE_VARIANTS = {
    "no_multiccd": ("disableflags", 1 << 19),
    "no_nativeccd": ("disableflags", 1 << 17),
}


def pick_trials(hand: str, n: int) -> list[dict]:
    """Native success / MJX not, then as many both-success trials (seeded sample)."""
    a = json.loads((BASELINES / f"test-{hand}-shipped.json").read_text())["trials"]
    b = json.loads((BASELINES / f"test-{hand}-shipped-mjx.json").read_text())["trials"]
    rng = np.random.default_rng(0)
    lost = [
        i for i, (x, y) in enumerate(zip(a, b, strict=True)) if x["success"] and not y["success"]
    ]
    both = [i for i, (x, y) in enumerate(zip(a, b, strict=True)) if x["success"] and y["success"]]
    chosen = sorted(rng.choice(lost, min(n, len(lost)), replace=False).tolist())
    chosen += sorted(rng.choice(both, min(n, len(both)), replace=False).tolist())
    return [
        dict(a[i], mjx_outcome=b[i]["outcome"], group="lost" if i in lost else "both")
        for i in chosen
    ]


def run_native(hand: str, picked: list[dict]):
    """The picked trials on native physics, every step's full state kept."""
    from slip_diagnosis import native_worlds, object_key, rollout_kept

    from graspxl_jax import control
    from graspxl_jax.evaluate import data
    from graspxl_jax.evaluate.protocol import Trial, build_objectives

    sources = sorted({p["object"] for p in picked})
    objects, skipped = data.prepare_objects(data.resolve_sources(sources))
    assert not skipped, skipped
    where = {object_key(s): k for k, (s, _) in enumerate(objects)}
    trials = [Trial(where[object_key(p["object"])], p["trial"]) for p in picked]
    choice = control.shipped(hand)
    env, cfg = native_worlds(choice, objects, trials)
    assets = [a for _, a in objects]
    objective = build_objectives(env, trials, objects, SEED)
    _, kept, outcome, hold_end = rollout_kept(env, choice.make(env), objective, cfg)
    return env, kept, outcome, hold_end, float(cfg.success.lift), assets


def _maps(env):
    from graspxl_jax.physics.readout import static_maps

    scene = env.unwrapped.scene
    maps = static_maps(scene.mj_model, scene.index)
    index = scene.index
    return np.asarray(maps.geom_link), np.asarray(maps.geom_object), index.object_body_id


def step_native(m, state, warm, ctrls, n_sub, geom_link, geom_object, body):
    """Open-loop steps from a kept state: ``(T, 3)`` object position, ``(T,)`` hand-object
    contacts."""
    import mujoco

    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, state.view(np.float64), mujoco.mjtState.mjSTATE_FULLPHYSICS)
    d.qacc_warmstart[:] = warm.view(np.float64)
    pos, n = [], []
    for c in ctrls:
        d.ctrl[:] = c
        for _ in range(n_sub):
            mujoco.mj_step(m, d)
        g = d.contact.geom[: d.ncon]
        dist = d.contact.dist[: d.ncon]
        hand_obj = ((geom_link[g[:, 0]] >= 0) & geom_object[g[:, 1]]) | (
            (geom_link[g[:, 1]] >= 0) & geom_object[g[:, 0]]
        )
        pos.append(d.xpos[body].copy())
        n.append(int((hand_obj & (dist < 0)).sum()))
    return np.array(pos), np.array(n)


def mjx_model(env, asset):
    """The trial's model without the native readout's sensors (MJX lacks contact sensors)."""
    import mujoco

    from graspxl_jax.scene.build import compile_object_model

    scene = env.unwrapped.scene
    m = compile_object_model(scene.spec.copy(), scene.config, asset)
    native = env.unwrapped.physics.models[0]
    m.opt.impratio = native.opt.impratio
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    return m


def step_mjx(m, state, warm, ctrls, n_sub, geom_link, geom_object, body, variant: dict):
    """The same in MJX (jax impl; float32, or float64 under x64) from the same state, with
    ``variant``'s option changes (`VARIANTS`) made to ``m`` first."""
    import jax
    import jax.numpy as jnp
    import mujoco
    from mujoco import mjx

    for key, value in variant.items():
        field = key.split(".")[1]
        if field in ("iterations", "ls_iterations"):
            setattr(m.opt, field, int(getattr(m.opt, field) * value))
        else:
            setattr(m.opt, field, value)
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, state.view(np.float64), mujoco.mjtState.mjSTATE_FULLPHYSICS)
    d.qacc_warmstart[:] = warm.view(np.float64)
    mujoco.mj_forward(m, d)
    mm = mjx.put_model(m)
    dd = mjx.put_data(m, d)
    if jax.config.jax_enable_x64:  # put_data keeps some indices int32; the step makes int64
        dd = jax.tree.map(lambda x: x.astype(jnp.int64) if x.dtype == jnp.int32 else x, dd)
    gl, go = jnp.asarray(geom_link), jnp.asarray(geom_object)

    @jax.jit
    def control_step(dd, c):
        dd = dd.replace(ctrl=c)
        dd = jax.lax.fori_loop(0, n_sub, lambda _, x: mjx.step(mm, x), dd)
        con = dd._impl.contact
        g1, g2 = con.geom[:, 0], con.geom[:, 1]
        hand_obj = ((gl[g1] >= 0) & go[g2]) | ((gl[g2] >= 0) & go[g1])
        return dd, dd.xpos[body], (hand_obj & (con.dist < 0)).sum()

    pos, n = [], []
    for c in ctrls:
        dd, p, k = control_step(dd, jnp.asarray(c, dd.ctrl.dtype))
        pos.append(np.asarray(p, np.float64))
        n.append(int(k))
    return np.array(pos), np.array(n)


def run(
    hand,
    out,
    n,
    starts,
    variants,
    x64=False,
    native_variants=(),
    trajectories=False,
    groups=("lost", "both"),
):
    """Re-run, step both engines from the kept states, write ``out/<hand>[-x64].json``."""
    import jax

    out.mkdir(parents=True, exist_ok=True)
    suffix = "-x64" if x64 else ""
    picked = [p for p in pick_trials(hand, n) if p["group"] in groups]
    t0 = time.perf_counter()
    env, kept, outcome, hold_end, lift, assets = run_native(hand, picked)
    print(f"native re-run of {len(picked)} trials: {time.perf_counter() - t0:.0f} s", flush=True)
    if x64:  # the env ran in float32 as always; only the MJX steps below change
        jax.config.update("jax_enable_x64", True)
    geom_link, geom_object, body = _maps(env)
    models = env.unwrapped.physics.models
    n_sub = env.unwrapped.physics._n_substeps
    rows = []
    for w, p in enumerate(picked):
        m = models[int(env.object_index[w])]
        adr = env.unwrapped.scene.index.object_qpos_adr  # FULLPHYSICS: time, then qpos
        z0 = float(kept["state"][0, w].view(np.float64)[1 + adr + 2])
        row = dict(
            object=p["object"].split("/")[-1],
            trial=p["trial"],
            group=p["group"],
            native_baseline=p["outcome"],
            mjx_baseline=p["mjx_outcome"],
            native_rerun=str(outcome[w]),
        )
        asset = assets[int(env.object_index[w])]
        for start in starts:
            t = {"reset": 0, "hold_end": hold_end}[start]
            args = (kept["state"][t, w], kept["warm"][t, w], kept["ctrl"][t + 1 :, w], n_sub)
            args += (geom_link, geom_object, body)
            row[f"{start}/native"] = _result(*step_native(m, *args), z0, trajectories)
            for v in native_variants:
                field, flag = NATIVE_VARIANTS[v]
                setattr(m.opt, field, getattr(m.opt, field) | flag)
                try:
                    pos, contacts = step_native(m, *args)
                finally:
                    setattr(m.opt, field, getattr(m.opt, field) & ~flag)
                row[f"{start}/native-{v}"] = _result(pos, contacts, z0, trajectories)
            for v in variants:
                pos, contacts = step_mjx(mjx_model(env, asset), *args, VARIANTS[v])
                row[f"{start}/mjx-{v}"] = _result(pos, contacts, z0, trajectories)
        rows.append(row)
        print(json.dumps(row), flush=True)
    (out / f"{hand}{suffix}.json").write_text(json.dumps(dict(lift=lift, trials=rows), indent=1))
    summary(out / f"{hand}{suffix}.json")


def _result(pos, contacts, z0: float, trajectories: bool) -> dict:
    """The end of an open-loop run; with ``trajectories``, every step's object position (mm,
    from the run's first step) and contact count."""
    out = dict(lift=float(pos[-1][2] - z0), contacts=int(contacts[-1]))
    if trajectories:
        out["pos_mm"] = np.round(1000 * (pos - pos[0]), 1).tolist()
        out["contacts_per_step"] = np.asarray(contacts).tolist()
    return out


def summary(path: pathlib.Path) -> None:
    data = json.loads(path.read_text())
    lift, rows = data["lift"], data["trials"]
    keys = [k for k in rows[0] if "/" in k]
    for group in ("lost", "both"):
        sel = [r for r in rows if r["group"] == group]
        if not sel:
            continue
        print(
            f"{group} ({len(sel)} trials; native re-run success "
            f"{sum(r['native_rerun'] == 'success' for r in sel)}):"
        )
        for k in keys:
            held = sum(r[k]["lift"] >= lift and r[k]["contacts"] > 0 for r in sel)
            print(f"  {k:24s} lifted and held at the end: {held} / {len(sel)}")


def divergence(path: pathlib.Path) -> None:
    """Per trial of a ``--trajectories`` log (one JSON row per line): where the engines part."""
    for line in path.read_text().splitlines():
        r = json.loads(line)
        a, b = (np.array(r[f"reset/{k}"]["pos_mm"]) for k in ("native", "mjx-as_is"))
        ca, cb = (np.array(r[f"reset/{k}"]["contacts_per_step"]) for k in ("native", "mjx-as_is"))
        gap = np.linalg.norm(a - b, axis=1)
        part = [int(np.argmax(gap > t)) if (gap > t).any() else None for t in (2, 5, 10)]
        print(
            f"{r['object']} #{r['trial']}: apart by > 2 / 5 / 10 mm at steps {part}; first "
            f"contact at {int(np.argmax(ca > 0))} (native) / {int(np.argmax(cb > 0))} (MJX); "
            f"contacts, steps 50-80, {ca[50:80].mean():.1f} / {cb[50:80].mean():.1f}; pushed "
            f"before the lift up to {np.linalg.norm(a[:130], axis=1).max():.0f} / "
            f"{np.linalg.norm(b[:130], axis=1).max():.0f} mm; lift "
            f"{r['reset/native']['lift']:.3f} / {r['reset/mjx-as_is']['lift']:.3f} m"
        )


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("hand")
    r.add_argument("--out", type=pathlib.Path, default=ROOT / "experiments" / "mjx_parity")
    r.add_argument("--n", type=int, default=12)
    r.add_argument("--starts", nargs="+", default=["hold_end", "reset"])
    r.add_argument("--variants", nargs="+", default=["as_is"], choices=sorted(VARIANTS))
    r.add_argument("--native-variants", nargs="*", default=[], choices=sorted(NATIVE_VARIANTS))
    r.add_argument("--trajectories", action="store_true", help="keep every step's numbers")
    r.add_argument("--groups", nargs="+", default=["lost", "both"], choices=["lost", "both"])
    r.add_argument("--x64", action="store_true", help="MJX in float64 (jax_enable_x64)")
    s = sub.add_parser("summary")
    s.add_argument("path", type=pathlib.Path)
    t = sub.add_parser("divergence")
    t.add_argument("path", type=pathlib.Path)
    a = p.parse_args(argv)
    if a.cmd == "run":
        run(
            a.hand,
            a.out,
            a.n,
            a.starts,
            a.variants,
            a.x64,
            a.native_variants,
            a.trajectories,
            a.groups,
        )
    elif a.cmd == "summary":
        summary(a.path)
    else:
        divergence(a.path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
