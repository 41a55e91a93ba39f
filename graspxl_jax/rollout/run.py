"""`generate`: one object, K objectives, one batch: motion, metrics, video and exports.

The one function behind ``python -m graspxl_jax.rollout`` and the notebooks. Every input is
checked before the objects pipeline and before any compile (`check_inputs`), so a bad hand,
policy, mesh path, heading or selector fails at once with a `GraspXLError`.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import time
from collections.abc import Sequence

import jax
import numpy as np
from ml_collections import config_dict

from graspxl_jax import atomic, control
from graspxl_jax.config import env_record, read_env_config, read_scene, scene_record
from graspxl_jax.control import ControllerChoice
from graspxl_jax.env import WorldBatch, build_worlds, episode_steps
from graspxl_jax.env.objectives import Objective
from graspxl_jax.errors import GraspXLError, MeshError, ObjectiveError
from graspxl_jax.evaluate.attempts import keep_first_successes
from graspxl_jax.evaluate.metrics import RECORD_KEYS, outcomes
from graspxl_jax.evaluate.objectives import retry_keys
from graspxl_jax.hands import HandSpec
from graspxl_jax.objects import (
    ObjectAsset,
    ObjectConfig,
    expand_sources,
    parse_selector,
    prepare_contained,
)
from graspxl_jax.objects.procedural import FAMILIES, PROCEDURAL_PREFIX
from graspxl_jax.rollout import export, video
from graspxl_jax.rollout.motion import build_motion, metrics_summary, save_motion
from graspxl_jax.rollout.objectives import UserObjective, rollout_objectives
from graspxl_jax.rollout.simulate import Simulator, make_simulator
from graspxl_jax.scene.build import SceneConfig

DEFAULT_OBJECT = "procedural:mug-0000"
DEFAULT_OUT = "rollout_out"
MAX_MASS_KG = 100.0
"""The heaviest object mass a rollout takes (kg): far beyond what any hand lifts."""
MAX_ATTEMPTS = 8
"""The most episodes per world a rollout takes (``--attempts``): each later attempt compiles
and runs the batch again."""


@dataclasses.dataclass(frozen=True)
class Inputs:
    """Checked inputs of a rollout (nothing prepared, nothing compiled yet).

    Attributes:
      hand: the hand; choice: its controller; source: the object source;
      selector: the graspable-area selector or None; user: the user's objective parts;
      num: K worlds; seed: objective sampling seed; config: the env config.
      backend: the physics, ``"mjx"`` or ``"native"`` (resolved); threads: native threads.
      scene: the scene settings (``n_pieces`` comes from the object); None: the controller's.
      mass: the object's mass the user gave (kg), or None: the objects pipeline's (its mass
        rule, or a URDF's ``<inertial>``).
      attempts: episodes a world may take (`MAX_ATTEMPTS` at most): a failed world is rerun
        with a plan drawn from the policy (`retry`); 1 for any controller that draws none.
    """

    hand: HandSpec
    choice: ControllerChoice
    source: str
    selector: dict | list | None
    user: UserObjective
    num: int
    seed: int
    config: config_dict.ConfigDict
    backend: str = "native"
    threads: int | None = None
    scene: SceneConfig | None = None
    mass: float | None = None
    attempts: int = 1


def resolve_source(source: str | None = None) -> str:
    """The object source of ``--object SRC``, read as one source of train's ``--objects``
    (`graspxl_jax.objects.expand_sources`): a mesh or URDF file, ``procedural:<family>-<seed>``
    or ``pybullet_data:<path>``; None is `DEFAULT_OBJECT`.

    Raises:
      MeshError: a missing file, an unknown procedural name, or a source (a folder, a list)
        that names other than one object.
    """
    text = DEFAULT_OBJECT if source is None else str(source)
    found = expand_sources([text])
    if len(found) != 1:
        raise MeshError(
            f"--object {text} names {len(found)} objects; a rollout grasps one "
            "(train and evaluate take --objects)"
        )
    if found[0].startswith(PROCEDURAL_PREFIX):
        family, _, seed = found[0].removeprefix(PROCEDURAL_PREFIX).rpartition("-")
        if family not in FAMILIES or not seed.isdigit():
            raise MeshError(
                f"unknown object name {text!r}: expected procedural:<family>-<seed> (e.g. "
                f"procedural:mug-0000) with family in {sorted(FAMILIES)}"
            )
        return f"{PROCEDURAL_PREFIX}{family}-{int(seed):04d}"
    path = pathlib.Path(found[0])
    if not path.is_file():
        raise MeshError(
            f"mesh file {path} does not exist (a built-in object is "
            "procedural:<family>-<seed>, e.g. procedural:mug-0000)"
        )
    return str(path)


def check_inputs(
    hand: str | None = None,
    policy: str | None = None,
    source: str | None = None,
    heading=None,
    rotation=None,
    midpoint=None,
    graspable=None,
    num: int = 1,
    seed: int = 0,
    overrides: Sequence[str] = (),
    backend: str = "auto",
    threads: int | None = None,
    mass: float | None = None,
    attempts: int = 1,
) -> Inputs:
    """Check every input of `generate` (cheap: no mesh processing, no compile).

    Args:
      hand: hand name (None: the policy's, else ``"mano"``), or ``module:ATTR``.
      policy: a policy directory, ``"pd"``, or None (shipped policy, else PD with a warning).
      source: the object, as ``--object`` takes it (`resolve_source`; None: `DEFAULT_OBJECT`).
      heading, midpoint: ``"x,y,z"`` strings or 3-sequences; rotation: the roll (rad).
      graspable: a selector (dict, list, JSON text or a ``.json`` path), or None.
      num: K worlds (objectives); seed: sampling seed.
      overrides: run config overrides ``key=value`` of ``env.*``, ``scene.*`` and
        ``reward.free.*`` (e.g. ``env.episode.grasp_steps=20``; `ControllerChoice.configs`).
      backend: `graspxl_jax.physics.BACKENDS` name; threads: native threads (None: the
        usable cores).
      mass: the object's mass (kg, at most `MAX_MASS_KG`), or None: the pipeline's.
      attempts: episodes per world, 1 to `MAX_ATTEMPTS`; above 1 only for a policy that
        chooses a grasp plan (`ControllerChoice.draws_plans`).

    Raises:
      GraspXLError: (a subclass for) the first bad input.
    """
    from graspxl_jax.physics import resolve_backend

    backend = resolve_backend(backend)
    if threads is not None and threads < 1:
        raise GraspXLError(f"threads must be >= 1, got {threads}")
    choice = control.build("policy", hand, policy)  # "pd": the PD baseline
    spec = choice.spec
    if isinstance(heading, str) or isinstance(midpoint, str) or isinstance(rotation, str):
        user = UserObjective.from_strings(heading, rotation, midpoint)
    else:
        user = UserObjective(
            None if heading is None else tuple(float(x) for x in heading),
            None if rotation is None else float(rotation),
            None if midpoint is None else tuple(float(x) for x in midpoint),
        )
    selector = parse_selector(graspable)
    if selector is not None and not isinstance(selector, dict | list):
        raise ObjectiveError(f"a graspable selector is a JSON object or list, got {selector!r}")
    if isinstance(num, bool) or not isinstance(num, int) or num < 1:
        raise GraspXLError(f"--num must be an integer >= 1, got {num!r}")
    source = resolve_source(source)
    if mass is not None:
        if isinstance(mass, bool) or not isinstance(mass, int | float):
            raise MeshError(f"--mass must be a number of kg, got {mass!r}")
        if not 0 < mass <= MAX_MASS_KG:  # NaN fails too
            raise MeshError(f"--mass must be in (0, {MAX_MASS_KG:g}] kg, got {mass!r}")
        mass = float(mass)
    if isinstance(attempts, bool) or not isinstance(attempts, int):
        raise GraspXLError(f"--attempts must be an integer, got {attempts!r}")
    if not 1 <= attempts <= MAX_ATTEMPTS:
        raise GraspXLError(f"--attempts must be in [1, {MAX_ATTEMPTS}], got {attempts}")
    choice.check_attempts(attempts)
    cfg, scene = choice.configs(list(overrides))
    return Inputs(
        spec,
        choice,
        source,
        selector,
        user,
        num,
        int(seed),
        cfg,
        backend,
        threads,
        scene,
        mass,
        attempts,
    )


@dataclasses.dataclass(frozen=True)
class RolloutResult:
    """What `generate` made.

    Attributes:
      motion: the motion arrays (as in ``motion.npz``); summary: ``metrics.json``'s content.
      paths: written files by role (``motion``, ``metrics``, ``video``, ``gif``, ...).
      simulator: the compiled batch and controller (replay with `replay`).
      objective: the objectives, leaves ``(K, ...)``; asset: the object; inputs: the inputs.
      frames: the video frames ``(F, H, W, 3)`` uint8, or None when not rendered.
    """

    motion: dict
    summary: dict
    paths: dict
    simulator: Simulator = dataclasses.field(repr=False)
    objective: Objective = dataclasses.field(repr=False)
    asset: ObjectAsset = dataclasses.field(repr=False)
    inputs: Inputs = dataclasses.field(repr=False)
    frames: np.ndarray | None = dataclasses.field(default=None, repr=False)

    @property
    def env(self) -> WorldBatch:
        return self.simulator.env


def build(inputs: Inputs, cache_dir=None) -> tuple[ObjectAsset, Simulator]:
    """Prepare the object (in a contained worker), build the scene, batch and controller (no
    compile yet)."""
    try:
        asset = prepare_contained(
            inputs.source,
            None if inputs.mass is None else ObjectConfig(mass=inputs.mass),
            graspable=inputs.selector,
            cache_dir=cache_dir,
        )
    except GraspXLError as e:
        raise MeshError(f"object {inputs.source}: {e}") from None
    env = build_worlds(
        inputs.hand,
        [asset],
        inputs.num,
        inputs.config,
        scene=inputs.scene or inputs.choice.scene_config(),  # a policy's own physics, unless set
        backend=inputs.backend,
        threads=inputs.threads,
    )
    controller = inputs.choice.make(env)
    cfg = inputs.config
    n_steps = episode_steps(cfg, with_lift=True)
    return asset, make_simulator(env, controller, n_steps)


def replay(simulator: Simulator, motion: dict) -> dict[str, np.ndarray]:
    """Re-simulate a motion's saved actions from its start state.

    Args:
      simulator: a simulator of the same hand, object, config and K (e.g. ``result.simulator``,
        or `simulator_for` of the motion).
      motion: `build_motion` / `load_motion` arrays.

    Returns:
      The replayed frames, world-major like the motion (``qpos (K, F, nq)``, ...).
    """
    objective = Objective(
        heading=motion["objective_heading"],
        roll=motion["objective_roll"],
        midpoint=motion["objective_midpoint"],
        graspable=motion["objective_graspable"],
    )
    objective = jax.tree.map(jax.numpy.asarray, objective)
    actions = np.swapaxes(motion["actions"], 0, 1)
    frames = simulator.run(objective, int(motion["meta"]["seed"]), actions=actions)
    return {k: np.swapaxes(v, 0, 1) for k, v in frames.items()}


def simulator_for(motion: dict, cache_dir=None) -> Simulator:
    """A simulator rebuilt from a saved motion's metadata (hand, object, selector, env config
    and scene settings through `graspxl_jax.config`'s reader, K, and the controller it
    recorded, whose actions `replay` ignores; a motion saved before its scene was recorded:
    the controller's)."""
    meta = motion["meta"]
    choice = control.build(
        meta["controller"]["controller"], meta["hand"], meta["controller"].get("policy")
    )
    inputs = Inputs(
        hand=choice.spec,
        choice=choice,
        source=meta["object"]["source"],
        selector=meta["object"]["selector"],
        user=UserObjective(),
        num=int(motion["qpos"].shape[0]),
        seed=int(meta["seed"]),
        config=read_env_config(meta["env_config"]),
        backend=meta.get("backend", "mjx"),  # motions saved before the native backend: mjx
        scene=read_scene(meta["scene"]) if "scene" in meta else None,
    )
    return build(inputs, cache_dir)[1]


def retry(inputs: Inputs, sim: Simulator, asset, objective, frames: dict, progress, log) -> list:
    """Rerun the failed worlds of ``frames`` (`Simulator.run`'s) up to ``inputs.attempts``
    episodes each, with the plan drawn from the policy as `graspxl_jax.evaluate.evaluate`'s
    attempts do (world k's keys: trial k's and the attempt's), and put each world's first
    successful attempt into ``frames`` in place; return each world's attempt (0: the first).

    Each later attempt compiles the batch with that attempt's drawing controller and reruns
    all its worlds; only the failed ones take its frames."""
    n = sim.env.n_worlds
    cfg = inputs.config
    hold_end, lift = episode_steps(cfg, with_lift=False), float(cfg.success.lift)

    def succeeded(f):
        return outcomes({k: f[k][1:] for k in RECORD_KEYS}, hold_end, lift) == "success"

    def rerun(attempt):
        keys = retry_keys(inputs.seed, [asset.id] * n, list(range(n)), attempt)
        drawn = make_simulator(sim.env, inputs.choice.make(sim.env, explore=keys), sim.n_steps)
        return drawn.run(objective, inputs.seed, progress=progress)

    def announce(attempt, lost):
        log(f"attempt {attempt + 1} of {inputs.attempts}: rerunning {int(lost.sum())} of {n}")

    won = succeeded(frames)
    return keep_first_successes(
        frames, won, inputs.attempts, rerun, succeeded, before=announce
    ).tolist()


def generate(
    inputs: Inputs,
    out_dir: str | pathlib.Path | None = DEFAULT_OUT,
    *,
    render: bool = True,
    export_graspxl: bool = True,
    mesh_format: str | None = None,
    video_size: tuple[int, int] = (480, 360),
    cache_dir=None,
    progress: bool = True,
    log=print,
    on_step=None,
) -> RolloutResult:
    """Roll out K objectives on one object and write everything to ``out_dir``.

    Files: ``motion.npz``, ``metrics.json``, ``video.mp4`` and ``video.gif`` (``render``),
    ``graspxl/`` (the original's layout, ``export_graspxl``), ``meshes/`` (``mesh_format``
    ``"obj"`` or ``"glb"``). ``out_dir`` None writes nothing.

    Args:
      inputs: `check_inputs`.
      out_dir: output folder (created).
      render: render the video; video_size: ``(width, height)`` of one world's tile.
      export_graspxl: write the GraspXL layout; mesh_format: per-frame meshes, or None.
      cache_dir: the objects cache (default: the pipeline's).
      progress: show a progress bar; log: where notes go (None: nowhere).
      on_step: called with ``(steps done, T)`` as the batch advances (`Simulator.run`).
    """
    log = log or (lambda *a, **k: None)
    if inputs.choice.warning:
        log(inputs.choice.warning)
    times = {}
    t0 = time.perf_counter()
    asset, sim = build(inputs, cache_dir)
    times["build_s"] = time.perf_counter() - t0
    objective = rollout_objectives(sim.env, asset.id, inputs.user, inputs.seed)
    t0 = time.perf_counter()
    frames = sim.run(objective, inputs.seed, progress=progress, on_step=on_step)
    used = retry(inputs, sim, asset, objective, frames, progress, log)
    times["simulate_s"] = time.perf_counter() - t0
    cfg = inputs.config
    meta = dict(
        hand=inputs.choice.hand,
        object=dict(source=inputs.source, name=asset.name, id=asset.id, selector=inputs.selector),
        controller=inputs.choice.describe(),
        seed=inputs.seed,
        num=inputs.num,
        user_objective=dataclasses.asdict(inputs.user),
        n_steps=sim.n_steps,
        grasp_steps=int(cfg.episode.grasp_steps),
        hold_steps=int(cfg.episode.hold_steps),
        lift_steps=int(cfg.episode.lift_steps),
        env_config=env_record(cfg),
        scene=scene_record(sim.env.unwrapped.scene.config),
        backend=inputs.backend,
        **({"attempts": inputs.attempts, "attempt": used} if inputs.attempts > 1 else {}),
    )
    motion = build_motion(sim.env, frames, objective, meta)
    motion["meta"] = meta
    paths: dict = {}
    rendered = None
    model = sim.env.unwrapped.scene.mj_model
    if out_dir is not None:
        out = pathlib.Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        to_save = dict(motion, meta=np.array(json.dumps(meta)))
        paths["motion"] = save_motion(out / "motion.npz", to_save)
    if render:
        t0 = time.perf_counter()
        rendered = video.render_motion(model, motion, *video_size)
        times["render_s"] = time.perf_counter() - t0
        if out_dir is not None:
            paths["gif"] = video.write_gif(out / "video.gif", rendered)
            try:
                paths["video"] = video.write_mp4(out / "video.mp4", rendered)
            except RuntimeError as e:
                log(f"warning: {e}; wrote only {paths['gif']}")
            mid = rendered[min(len(rendered) - 1, int(0.85 * len(rendered)))]
            paths["frame"] = out / "frame.png"
            from PIL import Image

            Image.fromarray(mid).save(paths["frame"])
    if out_dir is not None:
        if export_graspxl:
            scene = sim.env.unwrapped.scene
            paths["graspxl"] = export.export_graspxl(out / "graspxl", motion, asset, model, scene)
        if mesh_format is not None:
            paths["meshes"] = export.export_meshes(
                out / "meshes", motion, asset, model, mesh_format
            )
    summary = metrics_summary(
        motion,
        dict(
            hand=meta["hand"],
            object=meta["object"],
            controller=meta["controller"],
            seed=inputs.seed,
            num=inputs.num,
            episode_steps=sim.n_steps,
            seconds={k: round(v, 2) for k, v in times.items()},
            **({"attempts": inputs.attempts, "attempt": used} if inputs.attempts > 1 else {}),
        ),
    )
    if out_dir is not None:
        paths["metrics"] = out / "metrics.json"
        atomic.write_json(paths["metrics"], summary)  # whole or not at all
    return RolloutResult(motion, summary, paths, sim, objective, asset, inputs, rendered)
