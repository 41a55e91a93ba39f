"""Why grasps slip (issue 46, item 1): the dropped trials of the validation evaluation, step by
step, in contacts, forces, friction cone margins and actuator effort. docs/slip.md is the report.

    python experiments/slip_diagnosis.py run experiments/slip [--hands mano shadow]
    python experiments/slip_diagnosis.py report experiments/slip

``run`` evaluates each (hand, controller) on ``objects/validation.txt`` exactly as
``experiments/split_baselines.py`` did (4 objectives per object, seed 0, one batch, the native
backend on one thread), keeping every world's full MuJoCo state at every control step. Its
outcomes are compared with the baseline's JSON (``--baseline-dir``). Then each dropped trial and
a sample of successful ones is replayed in plain MuJoCo: from the kept state of step t (and the
native backend's warm start) with that step's targets, ``n_substeps`` `mujoco.mj_step`s, whose
end state must equal the kept state of step t + 1 bit for bit; the last substep's contacts give
every hand-object contact's link, normal and friction force (`mujoco.mj_contactForce`) and cone
margin. Per trial and step the replay keeps a few dozen numbers (`replay`), written to
``<out>/<hand>-<controller>.npz`` with a JSON of the trial table. ``report`` prints the tables
of docs/slip.md and draws ``docs/img/slip_*.png``.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import re
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
VALIDATION = ROOT / "objects" / "validation.txt"
BASELINES = pathlib.Path("/work/main/experiments/baselines/29e6744")
PER_OBJECT, SEED, SUCCESS_SAMPLE = 4, 0, 48
EDGE = 0.05  # a contact within 5 % of its cone's edge counts as sliding (margin < EDGE)
TIP_RADIUS = 0.012  # m: a contact this close to a fingertip site is on the tip
GRAVITY = 9.81
FINGERS = ("palm", "thumb", "index", "middle", "ring", "little")
_FINGER_PATTERNS = (  # link-name fragment -> finger: Shadow's first (its rh_ffmiddle is index)
    ("rh_th", "thumb"),
    ("rh_ff", "index"),
    ("rh_mf", "middle"),
    ("rh_rf", "ring"),
    ("rh_lf", "little"),
    ("thumb", "thumb"),
    ("index", "index"),
    ("middle", "middle"),
    ("ring", "ring"),
    ("little", "little"),
    ("pinky", "little"),
)


# --- Pure functions -------------------------------------------------------------------------


def cone_margin(normal, tangent, mu, pyramidal: bool = True):
    """How far inside its friction cone a contact force is: 1 at pure pressure, 0 at the edge
    (sliding), below 0 outside (a soft contact's creep).

    MuJoCo's pyramidal cone of a condim-3 contact is the L1 ball ``|f_t1| + |f_t2| <= mu f_n``
    (the force is a non-negative mix of the edges ``n +- mu t_i``); the elliptic one the L2
    ball ``||f_t|| <= mu f_n``.

    Args:
      normal: ``(...)`` normal forces (N, > 0 pushing); tangent: ``(..., 2)`` friction forces
        in the contact frame; mu: ``(...)`` or scalar sliding friction.
      pyramidal: the cone.

    Returns:
      ``(...)`` margins; NaN where the normal force is not positive.
    """
    normal = np.asarray(normal, np.float64)
    tangent = np.asarray(tangent, np.float64)
    ord_ = 1 if pyramidal else 2
    t = np.linalg.norm(tangent, ord=ord_, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = 1.0 - t / (np.asarray(mu, np.float64) * normal)
    return np.where(normal > 0, out, np.nan)


def finger_of(link: str) -> str:
    """The finger (`FINGERS`) of a hand link's body name."""
    name = link.lower()
    for fragment, finger in _FINGER_PATTERNS:
        if fragment in name:
            return finger
    return "palm"


def loss_step(n_contacts: np.ndarray) -> int:
    """The first step after which a ``(T,)`` contact count stays 0 (T when held at the end)."""
    held = np.flatnonzero(np.asarray(n_contacts) > 0)
    return int(held[-1]) + 1 if held.size else 0


def list_categories(path: pathlib.Path = VALIDATION) -> dict[str, tuple[str, ...]]:
    """Each list line's file name -> its categories (the trailing comment of the split file)."""
    out = {}
    for line in path.read_text().splitlines():
        if not line.strip() or line.lstrip().startswith("#") or "#" not in line:
            continue
        src, comment = line.split("#", 1)
        words = comment.split()
        cats = tuple(words[2].split(",")) if len(words) > 2 else ()
        out[object_key(src.strip())] = cats
    return out


def object_key(source: str) -> str:
    """A source's name, the same for ``/work/main/objects/../x.ply`` and ``../x.ply``."""
    return re.sub(r"^.*?/objects/", "", source.replace("\\", "/")).split("/objects/")[-1]


# --- run: evaluate, keeping the states ----------------------------------------------------


def _native(state):
    """The `NativeData` inside an env state (through any wrapper's pipeline state)."""
    d = state.pipeline_state
    while not hasattr(d, "warmstart"):
        d = d.pipeline_state
    return d


def evaluate_kept(hand: str, controller: str):
    """Evaluate like ``split_baselines.py`` and keep every step's native state.

    Returns:
      ``(env, objects, trials, recorded, kept, outcome, n_substeps)``: kept holds ``state``
      ``(T + 1, N, 2 * nstate)`` uint32 (the reset first), ``warm`` ``(T + 1, N, 2 * nv)``,
      ``ctrl`` ``(T + 1, N, nu)`` (row t + 1: the targets of step t).
    """
    from graspxl_jax import control
    from graspxl_jax.evaluate import data
    from graspxl_jax.evaluate.protocol import build_objectives, plan_trials

    choice = control.shipped(hand) if controller == "shipped" else control.build(controller, hand)
    objects, skipped = data.prepare_objects(data.resolve_sources([str(VALIDATION)]))
    if skipped:
        print(f"skipped {len(skipped)} objects", file=sys.stderr)
    trials = plan_trials(len(objects), PER_OBJECT)
    env, cfg = native_worlds(choice, objects, trials)
    objective = build_objectives(env, trials, objects, SEED)
    recorded, kept, outcome, hold_end = rollout_kept(env, choice.make(env), objective, cfg)
    n_sub = env.unwrapped.physics._n_substeps
    return env, objects, trials, recorded, kept, outcome, n_sub, hold_end


def native_worlds(choice, objects, trials):
    """One native world (1 thread) per trial, as the evaluation builds them: ``(env, cfg)``."""
    from graspxl_jax import control
    from graspxl_jax.env import build_worlds
    from graspxl_jax.env.worlds import fitted_scene_config

    cfg, scene = choice.configs((), control.LIFT_STEPS)
    assets = [a for _, a in objects]
    env = build_worlds(
        choice.spec,
        assets,
        len(trials),
        cfg,
        scene=fitted_scene_config(scene, assets),
        assignment=np.array([t.object for t in trials]),
        backend="native",
        threads=1,
    )
    return env, cfg


def rollout_kept(env, act, objective, cfg):
    """Roll out the protocol's episodes of a native ``env`` under ``act``, keeping every step.

    Returns:
      ``(recorded, kept, outcome, hold_end)``: the `metrics.RECORD_KEYS` rows ``(T, N)``,
      kept ``state`` ``(T + 1, N, 2 * nstate)`` uint32 (the reset first), ``warm``
      ``(T + 1, N, 2 * nv)``, ``ctrl`` ``(T + 1, N, nu)`` (row t + 1: the targets of step t),
      each world's outcome, and the grasp + hold steps.
    """
    import jax

    from graspxl_jax.env import episode_steps
    from graspxl_jax.evaluate import metrics
    from graspxl_jax.evaluate.protocol import _chunk_length

    n_steps = episode_steps(cfg, with_lift=True)
    chunk = _chunk_length(n_steps)

    def keep(s):
        d = _native(s)
        return dict(state=d.state, warm=d.warmstart, ctrl=d.ctrl)

    def advance(state):
        def body(s, _):
            s = env.step(s, act(s))
            return s, ({k: s.metrics[k] for k in metrics.RECORD_KEYS}, keep(s))

        return jax.lax.scan(body, state, None, length=chunk)

    advance = jax.jit(advance)
    state = jax.jit(env.reset_to)(jax.random.PRNGKey(SEED), objective)
    rec, kept = [], [jax.tree.map(lambda x: np.asarray(x)[None], keep(state))]
    for _ in range(n_steps // chunk):
        state, (m, k) = advance(state)
        rec.append(jax.tree.map(np.asarray, m))
        kept.append(jax.tree.map(np.asarray, k))
    recorded = {key: np.concatenate([r[key] for r in rec]) for key in metrics.RECORD_KEYS}
    kept = {key: np.concatenate([k[key] for k in kept]) for key in kept[0]}
    hold_end = episode_steps(cfg, with_lift=False)
    outcome = metrics.outcomes(recorded, hold_end, float(cfg.success.lift))
    return recorded, kept, outcome, hold_end


# --- the replay -----------------------------------------------------------------------------


STEP_FIELDS = (
    "lift",  # object COM height over its start (m)
    "wrist_rise",  # wrist height over its start (m)
    "n",  # hand-object contacts
    "n_edge",  # of them within EDGE of the cone edge
    "fn",  # sum of normal forces (N)
    "ft",  # sum of friction force magnitudes (N)
    "margin_min",  # smallest cone margin
    "margin_wmean",  # normal-force-weighted mean margin
    "hand_fz",  # hand's net force on the object, world z (N)
    "table_fz",  # table's force on the object, z (N)
    "n_tip",  # contacts within TIP_RADIUS of a fingertip site
    "centroid_z",  # force-weighted contact centroid height over the object's COM (m)
    "centroid_rel",  # the same over the object's vertical half extent
    "sat_force",  # fraction of force-limited finger actuators at their limit (>= 98 %)
    "sat_ctrl",  # fraction of ctrl-limited finger actuators with targets at a bound
    "track_err",  # mean |target - length| of the finger actuators (rad)
    "wrist_fz",  # the wrist z actuator's force (N)
    "slip_x",  # object COM in the wrist frame minus its value at the hold's end (m), x
    "slip_y",
    "slip_z",
    "slip",  # its norm
    "vz_rel",  # object COM z velocity minus the wrist's (m/s)
    "obj_vz",  # object COM z velocity (m/s)
    "hand_fz_last",  # hand_fz of the last substep alone (what the env's readout sees)
    "finger_force",  # mean |force| of the finger actuators (N m or N)
    "finger_force_max",  # largest |force| of a finger actuator
)
FINGER_FIELDS = ("count", "fn")  # per finger of FINGERS


def _model_maps(env):
    """Per-geom link and finger, the fingertip sites, the object and wrist bodies."""
    import mujoco

    from graspxl_jax.physics.readout import static_maps
    from graspxl_jax.scene.index import OBJECT_BODY, TABLE_GEOM

    scene = env.unwrapped.scene
    m = scene.mj_model
    maps = static_maps(m, scene.index)
    names = scene.hand.links
    finger = np.array([FINGERS.index(finger_of(n)) for n in names])
    geom_finger = np.where(maps.geom_link >= 0, finger[np.maximum(maps.geom_link, 0)], -1)
    return dict(
        geom_finger=geom_finger,
        geom_object=maps.geom_object,
        tip_sites=np.asarray(scene.index.fingertip_site_ids),
        object_body=mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY),
        table_geom=mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, TABLE_GEOM),
        wrist_body=maps.wrist_body,
        pyramidal=maps.pyramidal,
    )


def replay(model, kept_state, kept_warm, kept_ctrl, n_sub, maps, points, hold_end):
    """Replay one trial in plain MuJoCo and read its contacts at every control step.

    Args:
      model: the trial's native `MjModel`; kept_*: its ``(T + 1, ...)`` kept rows (see
        `evaluate_kept`); n_sub: substeps per control step; maps: `_model_maps`; points:
        ``(P, 3)`` object surface samples in the object body frame; hold_end: grasp + hold
        steps.

    Returns:
      ``(steps, fingers, exact)``: `STEP_FIELDS` -> ``(T,)``; ``(T, len(FINGERS), 2)`` contact
      count and normal force per finger; ``(T,)`` bool, the replayed step's end state equal
      to the kept one bit for bit. Contact counts and forces are means over the substeps;
      kinematics and actuator forces are the last substep's.
    """
    import mujoco

    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    d = mujoco.MjData(model)
    n_steps = len(kept_state) - 1
    steps = {k: np.full(n_steps, np.nan) for k in STEP_FIELDS}
    fingers = np.zeros((n_steps, len(FINGERS), 2))
    exact = np.zeros(n_steps, bool)
    obj, wrist = maps["object_body"], maps["wrist_body"]
    fingers_u = np.arange(6, model.nu)  # the wrist's six first (HandSpec's mount)
    limited = fingers_u[model.actuator_forcelimited[fingers_u].astype(bool)]
    climited = fingers_u[model.actuator_ctrllimited[fingers_u].astype(bool)]
    lo, hi = model.actuator_ctrlrange[climited].T
    tol = 1e-3 * (hi - lo)
    force6 = np.zeros(6)
    start_z = wrist_z0 = None
    rel_hold = None
    rel_all = np.zeros((n_steps, 3))
    for t in range(n_steps):
        mujoco.mj_setState(model, d, kept_state[t].view(np.float64), full)
        d.qacc_warmstart[:] = kept_warm[t].view(np.float64)
        d.ctrl[:] = kept_ctrl[t + 1]
        acc = dict(n=0, n_edge=0, n_tip=0, fn=0.0, ft=0.0, hand_fz=0.0, table_fz=0.0)
        margins, weights, cz = [], [], []
        for _ in range(n_sub):
            mujoco.mj_step(model, d)
            steps["hand_fz_last"][t] = 0.0
            # The substep's forward pass: its kinematics and contacts (the readout's are the
            # last substep's; forces alternate between substeps, so all are averaged).
            com = d.xipos[obj].copy()
            tips = d.site_xpos[maps["tip_sites"]]
            for i in range(d.ncon):
                c = d.contact[i]
                g1, g2 = int(c.geom1), int(c.geom2)
                o1, o2 = maps["geom_object"][g1], maps["geom_object"][g2]
                if not (o1 or o2):
                    continue
                mujoco.mj_contactForce(model, d, i, force6)
                world_f = c.frame.reshape(3, 3).T @ force6[:3]  # on geom2 (normal: 1 -> 2)
                on_object = world_f if o2 else -world_f
                other = g1 if o2 else g2
                if other == maps["table_geom"]:
                    acc["table_fz"] += on_object[2] / n_sub
                    continue
                f = maps["geom_finger"][other]
                if f < 0 or force6[0] <= 0:
                    continue
                mg = cone_margin(force6[0], force6[1:3], c.friction[0], maps["pyramidal"])
                acc["n"] += 1 / n_sub
                acc["n_edge"] += bool(mg < EDGE) / n_sub
                acc["fn"] += force6[0] / n_sub
                acc["ft"] += float(np.linalg.norm(force6[1:3])) / n_sub
                acc["hand_fz"] += on_object[2] / n_sub
                steps["hand_fz_last"][t] += on_object[2]
                margins.append(mg)
                weights.append(force6[0])
                cz.append(c.pos[2] - com[2])
                near = np.min(np.linalg.norm(tips - c.pos, axis=1)) < TIP_RADIUS
                acc["n_tip"] += near / n_sub
                fingers[t, f] += (1 / n_sub, force6[0] / n_sub)
        after = np.empty(mujoco.mj_stateSize(model, full))
        mujoco.mj_getState(model, d, after, full)
        exact[t] = np.array_equal(after.view(np.uint32), kept_state[t + 1])
        if start_z is None:
            start_z, wrist_z0 = com[2], d.xpos[wrist][2]
        steps["lift"][t] = com[2] - start_z
        steps["wrist_rise"][t] = d.xpos[wrist][2] - wrist_z0
        world_pts = points @ d.xmat[obj].reshape(3, 3).T + d.xpos[obj]
        half_z = 0.5 * (world_pts[:, 2].max() - world_pts[:, 2].min())
        for key, value in acc.items():
            steps[key][t] = value
        if margins:
            w = np.asarray(weights)
            steps["margin_min"][t] = np.min(margins)
            steps["margin_wmean"][t] = float(np.dot(w, margins) / w.sum())
            steps["centroid_z"][t] = float(np.dot(w, cz) / w.sum())
            steps["centroid_rel"][t] = steps["centroid_z"][t] / max(half_z, 1e-6)
        af = d.actuator_force
        if limited.size:
            frac = np.abs(af[limited]) >= 0.98 * model.actuator_forcerange[limited, 1]
            steps["sat_force"][t] = frac.mean()
        c = d.ctrl[climited]
        steps["sat_ctrl"][t] = ((c <= lo + tol) | (c >= hi - tol)).mean()
        steps["track_err"][t] = np.abs(d.ctrl[fingers_u] - d.actuator_length[fingers_u]).mean()
        steps["wrist_fz"][t] = af[2]
        rw = d.xmat[wrist].reshape(3, 3)
        rel_all[t] = rw.T @ (com - d.xpos[wrist])
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(model, d, mujoco.mjtObj.mjOBJ_BODY, obj, vel, 0)
        vw = np.zeros(6)
        mujoco.mj_objectVelocity(model, d, mujoco.mjtObj.mjOBJ_BODY, wrist, vw, 0)
        steps["vz_rel"][t] = vel[5] - vw[5]
        steps["obj_vz"][t] = vel[5]
        steps["finger_force"][t] = np.abs(af[fingers_u]).mean()
        steps["finger_force_max"][t] = np.abs(af[fingers_u]).max()
    rel_hold = rel_all[hold_end - 1]
    slip = rel_all - rel_hold
    steps["slip_x"], steps["slip_y"], steps["slip_z"] = slip.T
    steps["slip"] = np.linalg.norm(slip, axis=1)
    return steps, fingers, exact


def object_physics(model, obj_body: int) -> dict:
    """The object's mass (kg), principal inertia (kg m^2) and radius of gyration (m)."""
    mass = float(model.body_mass[obj_body])
    inertia = np.asarray(model.body_inertia[obj_body], np.float64)
    return dict(
        mass=mass,
        inertia=inertia.tolist(),
        gyration=float(np.sqrt(inertia.max() / max(mass, 1e-9))),
    )


def run_one(out: pathlib.Path, hand: str, controller: str, baseline_dir: pathlib.Path) -> None:
    """Evaluate, check against the baseline, replay the dropped and sampled successful trials."""
    start = time.perf_counter()
    env, objects, trials, recorded, kept, outcome, n_sub, hold_end = evaluate_kept(hand, controller)
    print(f"{hand}-{controller}: evaluated in {time.perf_counter() - start:.0f} s", flush=True)
    base = json.loads((baseline_dir / f"validation-{hand}-{controller}.json").read_text())
    base_out = [t["outcome"] for t in base["trials"]]
    base_keys = [(object_key(t["object"]), t["trial"]) for t in base["trials"]]
    keys = [(object_key(objects[t.object][0]), t.index) for t in trials]
    if keys != base_keys:
        raise SystemExit(f"{hand}-{controller}: trials differ from the baseline's")
    matched = np.array([a == b for a, b in zip(outcome, base_out, strict=True)])
    print(f"  outcomes equal to the baseline's: {matched.sum()} / {matched.size}", flush=True)
    rng = np.random.default_rng(0)
    dropped = np.flatnonzero(outcome == "dropped")
    success = np.flatnonzero(outcome == "success")
    sample = np.sort(rng.choice(success, min(SUCCESS_SAMPLE, success.size), replace=False))
    chosen = np.concatenate([dropped, sample])
    maps = _model_maps(env)
    models = env.unwrapped.physics.models
    assign = env.object_index
    arrays = {k: [] for k in STEP_FIELDS}
    fingers, exact, table = [], [], []
    cats = list_categories()
    for w in chosen:
        k = int(assign[w])
        m = models[k]
        steps, per_finger, same = replay(
            m,
            kept["state"][:, w],
            kept["warm"][:, w],
            kept["ctrl"][:, w],
            n_sub,
            maps,
            objects[k][1].points,
            hold_end,
        )
        for key in STEP_FIELDS:
            arrays[key].append(steps[key])
        fingers.append(per_finger)
        exact.append(same)
        name = object_key(objects[k][0])
        table.append(
            dict(
                world=int(w),
                object=name,
                trial=trials[w].index,
                outcome=str(outcome[w]),
                baseline_outcome=base_out[w],
                replay_exact=bool(same.all()),
                loss_step=loss_step(recorded["n_contacts"][:, w]),
                categories=list(cats.get(name, ())),
                extents=[float(x) for x in np.ptp(objects[k][1].points, axis=0)],
                **object_physics(m, maps["object_body"]),
            )
        )
    exact = np.array(exact)
    print(
        f"  replayed {len(chosen)} trials in {time.perf_counter() - start:.0f} s; "
        f"bit-exact: {exact.all(axis=1).sum()} / {len(chosen)} trials",
        flush=True,
    )
    every = [
        dict(
            object=object_key(objects[t.object][0]),
            trial=t.index,
            outcome=str(outcome[i]),
            categories=list(cats.get(object_key(objects[t.object][0]), ())),
            **object_physics(models[t.object], maps["object_body"]),
        )
        for i, t in enumerate(trials)
    ]
    out.mkdir(parents=True, exist_ok=True)
    stem = out / f"{hand}-{controller}"
    np.savez_compressed(
        f"{stem}.npz",
        **{k: np.asarray(v, np.float32) for k, v in arrays.items()},
        fingers=np.asarray(fingers, np.float32),
        exact=exact,
        env_lift=recorded["lift"][:, chosen].T.astype(np.float32),
        env_contacts=recorded["n_contacts"][:, chosen].T.astype(np.float32),
    )
    summary = dict(
        hand=hand,
        controller=controller,
        hold_end=hold_end,
        n_steps=int(recorded["lift"].shape[0]),
        outcome_matches=int(matched.sum()),
        n_trials=int(matched.size),
        replayed=table,
        trials=every,
        pyramidal=bool(maps["pyramidal"]),
        impratio=float(models[0].opt.impratio),
    )
    stem.with_suffix(".json").write_text(json.dumps(summary, indent=1))


# --- report ---------------------------------------------------------------------------------


def _load(out: pathlib.Path):
    for path in sorted(out.glob("*.json")):
        s = json.loads(path.read_text())
        z = np.load(path.with_suffix(".npz"))
        yield s, {k: z[k] for k in z.files}


def _window(a: np.ndarray, lo: np.ndarray, hi: np.ndarray, fn=np.nanmean) -> np.ndarray:
    """Per row of ``a`` ``(n, T)``, ``fn`` over its steps ``[lo, hi)``."""
    out = np.full(len(a), np.nan)
    for i, (x, y) in enumerate(zip(lo, hi, strict=True)):
        if y > x:
            with np.errstate(all="ignore"):
                out[i] = fn(a[i, x:y])
    return out


def _fmt(x, d=2):
    return "-" if x is None or not np.isfinite(x) else f"{x:.{d}f}"


def report(out: pathlib.Path, img: pathlib.Path) -> None:
    """Print the tables of docs/slip.md and draw its plots."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    img.mkdir(parents=True, exist_ok=True)
    rows, cats_rows, agg = [], [], {}
    for s, z in _load(out):
        name = f"{s['hand']}-{s['controller']}"
        table = s["replayed"]
        drop = np.array([r["outcome"] == "dropped" for r in table])
        succ = np.array([r["outcome"] == "success" for r in table])
        loss = np.array([r["loss_step"] for r in table])
        h = s["hold_end"]
        n_t = s["n_steps"]
        weight = np.array([r["mass"] for r in table]) * GRAVITY
        # The window "before the loss": its 5 control steps; successes: the lift's last 5.
        hi = np.where(drop, loss, n_t)
        lo = np.maximum(hi - 5, 0)
        hold_lo, hold_hi = np.full(len(table), h - 10), np.full(len(table), h)
        rows_ = np.arange(len(table))
        at = np.maximum(loss - 1, 0)
        W = dict(
            loss_lift=z["lift"][rows_, at],
            loss_rise=z["wrist_rise"][rows_, at] - z["wrist_rise"][:, h - 1],
            max_lift=np.nanmax(z["lift"][:, h:], axis=1),
            table_at_loss=z["table_fz"][rows_, at] > 0,
        )
        # The force the object needs: m (g + a_z), a_z from its velocity (10 ms steps).
        acc = np.gradient(z["obj_vz"], 0.01, axis=1)
        need = np.array([r["mass"] for r in table])[:, None] * (GRAVITY + acc)
        if "hand_fz_last" in z:
            last = z["hand_fz_last"] / np.where(np.abs(need) > 1e-6, need, np.nan)
            W["pre_fz_last_need"] = _window(last, lo, hi)
            W["hold_fz_last_w"] = _window(z["hand_fz_last"], hold_lo, hold_hi) / weight
        W["pre_fz_need"] = _window(z["hand_fz"] / np.where(np.abs(need) > 1e-6, need, np.nan),
                                   lo, hi)  # fmt: skip
        for key in ("n", "n_edge", "fn", "ft", "n_tip", "sat_force", "sat_ctrl", "track_err",
                    "finger_force", "finger_force_max"):  # fmt: skip
            W[f"hold_{key}"] = _window(z[key], hold_lo, hold_hi)
            W[f"pre_{key}"] = _window(z[key], lo, hi)
        W["hold_edge_frac"] = W["hold_n_edge"] / np.maximum(W["hold_n"], 1e-9)
        W["pre_edge_frac"] = W["pre_n_edge"] / np.maximum(W["pre_n"], 1e-9)
        W["hold_fn_w"] = W["hold_fn"] / weight
        W["pre_fn_w"] = W["pre_fn"] / weight
        W["hold_fz_w"] = _window(z["hand_fz"], hold_lo, hold_hi) / weight
        W["pre_fz_w"] = _window(z["hand_fz"], lo, hi) / weight
        W["hold_centroid"] = _window(z["centroid_rel"], hold_lo, hold_hi)
        W["hold_tip_frac"] = W["hold_n_tip"] / np.maximum(W["hold_n"], 1e-9)
        fingers_hold = np.stack(
            [_window(z["fingers"][:, :, f, 0], hold_lo, hold_hi) for f in range(len(FINGERS))],
            1,
        )
        W["hold_n_fingers"] = (fingers_hold[:, 1:] > 0.5).sum(1)
        W["hold_thumb"] = fingers_hold[:, 1] > 0.5
        W["hold_palm"] = fingers_hold[:, 0] > 0.5
        # Slip onset: first lift step where the object moved 1 cm in the hand frame.
        onset = np.array([np.argmax(z["slip"][i, h:] > 0.01) if (z["slip"][i, h:] > 0.01).any()
                          else -1 for i in range(len(table))])  # fmt: skip
        W["onset"] = onset
        W["slip_end"] = _window(z["slip"], hi - 1, hi)
        W["mass"] = np.array([r["mass"] for r in table])
        W["gyration"] = np.array([r["gyration"] for r in table])
        W["max_extent"] = np.array([max(r["extents"]) for r in table])
        W["min_extent"] = np.array([min(r["extents"]) for r in table])
        agg[name] = (s, z, drop, succ, loss, W, fingers_hold)
        exact = np.array([r["replay_exact"] for r in table])
        rows.append(
            (name, s["outcome_matches"], s["n_trials"], int(exact.sum()), len(table),
             int(drop.sum()), int(succ.sum()))
        )  # fmt: skip
        every = s["trials"]
        for c in ("all", "box", "tall", "wide", "thin", "shoe"):
            sel = [t for t in every if c == "all" or c in t["categories"]]
            if sel:
                nd = sum(t["outcome"] == "dropped" for t in sel)
                ns = sum(t["outcome"] == "success" for t in sel)
                cats_rows.append((name, c, len(sel), nd / len(sel), ns / len(sel)))
    print("## Reproduction\n")
    print("| hand-controller | outcomes = baseline | replay bit-exact | dropped | successes |")
    print("|---|---|---|---|---|")
    for name, om, nt, ex, nr, nd, ns in rows:
        print(f"| {name} | {om} / {nt} | {ex} / {nr} | {nd} | {ns} (sample) |")
    print("\n## Drop rate per category (all trials)\n")
    print("| hand-controller | category | trials | dropped | success |")
    print("|---|---|---|---|---|")
    for name, c, n, d, sr in cats_rows:
        print(f"| {name} | {c} | {n} | {100 * d:.0f} % | {100 * sr:.0f} % |")
    print("\n## Dropped vs successful (medians; hold = last 10 hold steps, pre = 5 steps before")
    print("the loss, successes: the last 5 steps)\n")
    keys = (
        ("loss step", "loss_step"),
        ("lift at loss cm", "loss_lift"),
        ("highest lift cm", "max_lift"),
        ("on the table at loss", "table_at_loss"),
        ("wrist rise since hold at loss cm", "loss_rise"),
        ("slip onset (lift step)", "onset"),
        ("contacts hold", "hold_n"),
        ("contacts pre", "pre_n"),
        ("fingers in contact hold", "hold_n_fingers"),
        ("thumb in contact hold", "hold_thumb"),
        ("palm in contact hold", "hold_palm"),
        ("at cone edge hold", "hold_edge_frac"),
        ("at cone edge pre", "pre_edge_frac"),
        ("sum f_n / weight hold", "hold_fn_w"),
        ("sum f_n / weight pre", "pre_fn_w"),
        ("hand f_z / weight hold", "hold_fz_w"),
        ("hand f_z / weight pre", "pre_fz_w"),
        ("hand f_z / m(g + a) pre", "pre_fz_need"),
        ("its last substep alone", "pre_fz_last_need"),
        ("hand f_z / weight hold, last substep", "hold_fz_last_w"),
        ("tip contacts hold", "hold_tip_frac"),
        ("centroid z / half height hold", "hold_centroid"),
        ("force-limited at limit hold", "hold_sat_force"),
        ("targets at ctrl bound hold", "hold_sat_ctrl"),
        ("tracking error rad hold", "hold_track_err"),
        ("finger actuator mean force hold", "hold_finger_force"),
        ("finger actuator max force hold", "hold_finger_force_max"),
        ("finger actuator max force pre", "pre_finger_force_max"),
        ("mass kg", "mass"),
        ("radius of gyration cm", "gyration"),
        ("largest extent cm", "max_extent"),
        ("smallest extent cm", "min_extent"),
    )
    names = list(agg)
    print("| quantity | " + " | ".join(f"{n} drop | {n} succ" for n in names) + " |")
    print("|---|" + "---|" * (2 * len(names)))
    for label, key in keys:
        cells = []
        for n in names:
            s, z, drop, succ, loss, W, _ = agg[n]
            if key not in W and key != "loss_step":
                W[key] = np.full(len(loss), np.nan)
            v = loss.astype(float) if key == "loss_step" else np.asarray(W[key], float)
            if key in ("loss_lift", "loss_rise", "max_lift", "gyration", "max_extent",
                       "min_extent"):  # fmt: skip
                v = 100 * v
            if key == "onset":
                v = np.where(v < 0, np.nan, v)
            for sel in (drop, succ):
                x = v[sel]
                x = x[np.isfinite(x)]
                cells.append(_fmt(np.median(x) if x.size else np.nan))
        print(f"| {label} | " + " | ".join(cells) + " |")
    # Who loses contact first: of the fingers in contact at the hold's end, the mean count.
    print("\n## Contacts per finger, last 10 hold steps (mean contacts; drop / succ)\n")
    print("| hand-controller | " + " | ".join(FINGERS) + " |")
    print("|---|" + "---|" * len(FINGERS))
    for n in names:
        _, _, drop, succ, _, _, fh = agg[n]
        cells = [f"{np.nanmean(fh[drop, f]):.2f} / {np.nanmean(fh[succ, f]):.2f}"
                 for f in range(len(FINGERS))]  # fmt: skip
        print(f"| {n} | " + " | ".join(cells) + " |")
    _plots(agg, img, plt)


def _plots(agg, img, plt) -> None:
    """The time series of representative dropped trials and the aggregates."""
    for name, (s, z, drop, succ, loss, _w, _) in agg.items():
        if not drop.any():
            continue
        table = s["replayed"]
        h = s["hold_end"]
        # Representative: the dropped trials at the median loss step, and one success.
        di = np.flatnonzero(drop)
        order = di[np.argsort(np.abs(loss[di] - np.median(loss[di])))][:2]
        picks = [*order.tolist(), int(np.flatnonzero(succ)[0])] if succ.any() else order.tolist()
        fig, axes = plt.subplots(5, len(picks), figsize=(3.3 * len(picks), 9), sharex=True,
                                 squeeze=False)  # fmt: skip
        for j, i in enumerate(picks):
            r = table[i]
            weight = r["mass"] * GRAVITY
            t = np.arange(z["lift"].shape[1])
            ax = axes[:, j]
            ax[0].plot(t, 100 * z["lift"][i], label="object")
            ax[0].plot(t, 100 * z["wrist_rise"][i], label="wrist")
            ax[0].set_title(f"{r['object'][-22:]} #{r['trial']}\n{r['outcome']}, "
                            f"{r['mass'] * 1000:.0f} g", fontsize=8)  # fmt: skip
            ax[1].stackplot(t, z["fingers"][i, :, :, 0].T, labels=FINGERS)
            ax[2].plot(t, z["fn"][i] / weight, label="sum f_n / mg")
            ax[2].plot(t, z["hand_fz"][i] / weight, label="hand f_z / mg")
            ax[2].set_ylim(-1, 8)
            ax[3].plot(t, z["margin_wmean"][i], label="weighted mean")
            ax[3].plot(t, z["margin_min"][i], label="min")
            ax[3].plot(t, z["n_edge"][i] / np.maximum(z["n"][i], 1), label="edge share")
            ax[3].set_ylim(-0.2, 1.05)
            ax[4].plot(t, 100 * z["slip"][i], label="slip in hand (cm)")
            ax[4].plot(t, z["sat_ctrl"][i] * 10, label="10 x targets at bound")
            for a in ax:
                a.axvline(h, color="k", lw=0.5)
                a.tick_params(labelsize=7)
        labels = ("height (cm)", "contacts", "force / weight", "cone margin", "slip, saturation")
        for a, lab in zip(axes[:, 0], labels, strict=True):
            a.set_ylabel(lab, fontsize=8)
        for a in axes[:, -1]:
            a.legend(fontsize=6, loc="upper left")
        axes[-1, 0].set_xlabel("control step (10 ms); line: lift starts", fontsize=8)
        fig.tight_layout()
        fig.savefig(img / f"slip_{name}_trials.png", dpi=70)
        plt.close(fig)
    # Aggregates: time aligned to the loss step, median over dropped trials.
    fig, axes = plt.subplots(1, 4, figsize=(13, 3.2))
    for name, (s, z, drop, _succ, loss, _w, _) in agg.items():
        di = np.flatnonzero(drop)
        if not di.size:
            continue
        span = np.arange(-40, 1)
        for a, key, scale in ((axes[0], "n", 1), (axes[1], "fn", None), (axes[2], "edge", 1),
                              (axes[3], "slip", 100)):  # fmt: skip
            rows = []
            for i in di:
                idx = loss[i] - 1 + span
                ok = idx >= 0
                if key == "edge":
                    v = z["n_edge"][i] / np.maximum(z["n"][i], 1)
                    v = np.where(z["n"][i] > 0, v, np.nan)
                elif key == "fn":
                    v = z["fn"][i] / (s["replayed"][i]["mass"] * GRAVITY)
                else:
                    v = z[key][i] * scale
                row = np.full(span.size, np.nan)
                row[ok] = v[idx[ok]]
                rows.append(row)
            with np.errstate(all="ignore"):
                a.plot(span, np.nanmedian(rows, 0), label=name)
    for a, title in zip(axes, ("contacts", "sum f_n / weight", "share at cone edge",
                               "slip in hand (cm)"), strict=True):  # fmt: skip
        a.set_title(title, fontsize=9)
        a.set_xlabel("steps before the last contact", fontsize=8)
        a.tick_params(labelsize=7)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(img / "slip_aligned.png", dpi=70)
    plt.close(fig)
    # Mass of dropped vs successful (all trials).
    fig, ax = plt.subplots(1, 1, figsize=(6, 3.2))
    bins = np.logspace(-2.5, 0.5, 25)
    for name, (s, *_rest) in agg.items():
        every = s["trials"]
        m = np.array([t["mass"] for t in every])
        o = np.array([t["outcome"] for t in every])
        rate = [((o == "dropped") & (m >= a) & (m < b)).sum() / max(((m >= a) & (m < b)).sum(), 1)
                for a, b in zip(bins[:-1], bins[1:], strict=True)]  # fmt: skip
        ax.step(bins[:-1], rate, where="post", label=name)
    ax.set_xscale("log")
    ax.set_xlabel("object mass (kg)", fontsize=8)
    ax.set_ylabel("share dropped", fontsize=8)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(img / "slip_mass.png", dpi=70)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("out", type=pathlib.Path)
    r.add_argument("--hands", nargs="+", default=["mano", "shadow"])
    r.add_argument("--controllers", nargs="+", default=["shipped", "pd"])
    r.add_argument("--baseline-dir", type=pathlib.Path, default=BASELINES)
    g = sub.add_parser("report")
    g.add_argument("out", type=pathlib.Path)
    g.add_argument("--img", type=pathlib.Path, default=ROOT / "docs" / "img")
    args = p.parse_args(argv)
    if args.cmd == "run":
        for hand in args.hands:
            for controller in args.controllers:
                if (args.out / f"{hand}-{controller}.json").exists():
                    continue
                run_one(args.out, hand, controller, args.baseline_dir)
    else:
        report(args.out, args.img)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
