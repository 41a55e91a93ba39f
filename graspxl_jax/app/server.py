"""`GraspApp`: the page (a viser server) and its Python API.

Every control of the page calls one public method of `GraspApp` (``load_object``,
``set_heading``, ``toggle_part``, ``run``, ``export``, ...), and tests call the same methods.
A method that is given a bad input shows the error in the page (``app.error``, the red line at
the top of the panel, and a notification) and returns False; the previous choices stay, so the
app keeps working.

What a choice means is the rollout CLI's: the app holds a `Choices` (the CLI's flags), checks
it with the CLI's parser and `graspxl_jax.rollout.check_inputs`, prepares the object with
`graspxl_jax.rollout.build` and previews the objectives with
`graspxl_jax.rollout.rollout_objectives` (the sampled arrows, the default midpoint), and runs
`graspxl_jax.rollout.generate`, which writes the CLI's files into the output folder.

Every value the page sends is hostile (`graspxl_jax.app.limits`): the committed choices are
checked against the command line's own and the page's limits (`check_choices`), uploads are
capped and confined (`graspxl_jax.app.uploads`), user text is escaped before it reaches the
page's markdown, and a connection needs the token in `GraspApp.url` and the page's own Origin
(`graspxl_jax.app.access`).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import pathlib
import threading
import time
import traceback

import numpy as np

from graspxl_jax.app import geometry, panel, view
from graspxl_jax.app.access import ConnectionGuard, guarded_server, is_loopback
from graspxl_jax.app.choices import Choices, unit_heading
from graspxl_jax.app.limits import (
    PageLimits,
    check_choices,
    code_block,
    page_float,
    page_overrides,
    page_text,
    read_selector,
)
from graspxl_jax.app.uploads import UploadCap, save_upload
from graspxl_jax.errors import GraspXLError
from graspxl_jax.objects.procedural import PROCEDURAL_PREFIX

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class Prepared:
    """The object and batch of the current choices, and their objectives (nothing compiled).

    Attributes:
      key: what the batch depends on (a change rebuilds it).
      asset: the prepared object; geo: how the page draws it.
      env: the batch; objective: its K objectives (NumPy leaves ``(K, ...)``).
      rest: ``(7,)`` the object's rest pose, pos + w,x,y,z.
      warning: the controller's note (e.g. no shipped policy yet), or None.
    """

    key: tuple
    asset: object
    geo: view.ObjectGeometry
    env: object
    objective: object
    rest: np.ndarray
    warning: str | None


@dataclasses.dataclass(frozen=True)
class Playback:
    """A run's frames as the page shows them.

    Attributes:
      bodies: ``(K, F, B, 7)`` world poses of the hand's bodies; objects: ``(K, F, 7)``.
      dt: seconds per frame.
    """

    bodies: np.ndarray
    objects: np.ndarray
    dt: float


def batch_key(choices: Choices, inputs) -> tuple:
    """What `graspxl_jax.rollout.build` depends on."""
    selector = json.dumps(choices.graspable, sort_keys=True)
    return (
        choices.hand,
        choices.policy,
        inputs.source,
        selector,
        choices.mass,
        choices.num,
        choices.overrides,
        inputs.backend,
        choices.threads,
        choices.object_cache,
    )


class GraspApp:
    """The page and its state. ``GraspApp(Choices(...), port=P)`` starts serving at once.

    ``choices`` and the keyword arguments are the command line's (trusted); everything the page
    sends later is checked against them and `limits`.

    Args:
      choices: the first choices; host, port: where to listen (a host other than the loopback
        only with ``expose=True``); out_dir: where runs, exports and uploads go.
      policies: policy directories the page may choose (besides the shipped one and PD).
      allow_dirs: folders a page-given mesh or selector file may be in, besides the working
        directory and the upload folder.
      expose: serve on a non-loopback ``host`` (anyone who can reach it and has the URL's token
        can drive the app, which runs rollouts and writes files on this machine).

    Attributes:
      server: the `viser.ViserServer`; url: its address, with the access token.
      limits: what the page may choose (`PageLimits`).
      choices: the committed choices (the rollout CLI's flags, `Choices.command_line`).
      error: the message shown in the page, or None.
      status: the status line; result: the last `graspxl_jax.rollout.RolloutResult` or None.
      out_dir: where a run writes the CLI's files and the export its MP4.
    """

    def __init__(
        self,
        choices: Choices | None = None,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        out_dir: str | pathlib.Path = "app_out",
        policies: tuple[str, ...] = (),
        allow_dirs: tuple[str | pathlib.Path, ...] = (),
        expose: bool = False,
    ):
        from graspxl_jax.hands import hand_names, imported_hand_names

        if not is_loopback(host) and not expose:
            raise GraspXLError(
                f"--host {host} would serve the app to other machines; pass --expose as well "
                "if that is what you want (docs/app.md, 'Security')"
            )
        self.out_dir = pathlib.Path(out_dir)
        self.choices = choices or Choices()
        self.uploads_dir = self.out_dir / "uploads"
        self.uploads_dir.mkdir(parents=True, exist_ok=True)
        roots = (pathlib.Path.cwd(), self.uploads_dir, *(pathlib.Path(d) for d in allow_dirs))
        self.limits = PageLimits(
            hands=tuple(dict.fromkeys((*hand_names(), *imported_hand_names(), self.choices.hand))),
            policies=tuple(str(p) for p in policies),
            roots=tuple(dict.fromkeys(r.resolve() for r in roots)),
        )
        self._trusted = self.choices
        self.guard = ConnectionGuard(loopback=is_loopback(host))
        self.server = guarded_server(host, port, self.guard, label="graspxl_jax", verbose=False)
        self.error: str | None = None
        self.status = ""
        self.result = None
        self.result_choices: Choices | None = None
        self.playback: Playback | None = None
        self.prepared: Prepared | None = None
        self.parts: list[str] | None = None  # picked graspable parts (None: not restricted)
        self.spots: list[tuple[tuple, float]] = []  # painted spots (source frame)
        self._lock = threading.RLock()
        self._run_lock = threading.Lock()
        self._syncing = False
        self._hand_handles: dict = {}
        self._body_meshes: tuple = (None, {})  # (hand, body meshes) of the start pose
        self._frame = (0, 0)
        self._playing = threading.Event()
        self._closed = threading.Event()
        self._gui = panel.build_panel(self)
        view.draw_table(self.server.scene)
        self._heading = view.draw_heading_gizmo(
            self.server.scene, lambda g: self.guarded(self._heading_dragged, g)
        )
        self._midpoint = view.draw_midpoint_gizmo(
            self.server.scene, lambda g: self.guarded(self._midpoint_dragged, g)
        )
        self._object_frame = None
        UploadCap(self.server, self.limits.max_upload_bytes, self._fail)
        self.apply(self.choices)
        threading.Thread(target=self._play_loop, daemon=True).start()

    # -- public API: every page control calls one of these --------------------------------

    @property
    def url(self) -> str:
        """The page's address, with the access token (``http://HOST:PORT/<token>/``)."""
        return f"http://{self.server.get_host()}:{self.server.get_port()}/{self.guard.token}/"

    def apply(self, choices: Choices) -> bool:
        """Check, prepare and preview ``choices``; on success they become the app's.

        Returns:
          True when applied; False when the page now shows why not (nothing else changed).
        """
        return self._attempt(lambda: choices)

    def update(self, **changes) -> bool:
        """`apply` the current choices with ``changes`` (any `Choices` field)."""
        return self._attempt(lambda: self.choices.replace(**changes))

    def load_object(self, path: str | None = None, name: str | None = None) -> bool:
        """Load a mesh file or a built-in object (``mug-0000``, ``procedural:bottle-0003``);
        the graspable choice and midpoint are reset (they belong to the old object)."""
        if path is not None and str(path).startswith(PROCEDURAL_PREFIX):
            path, name = None, str(path)
        ok = self._attempt(
            lambda: self.choices.replace(
                object_path=None if path is None else str(path),
                object_name=None if path is not None else name,
                graspable=None,
                midpoint=None,
            ),
            parts=None,
            spots=[],
        )
        if ok:
            self.frame_camera()
        return ok

    def upload(self, filename: str, content: bytes) -> bool:
        """Save an upload (`graspxl_jax.app.uploads.save_upload`: a mesh, a primitives-only
        URDF or a zip of a URDF and its meshes) in a folder of its own under
        ``<out_dir>/uploads/`` and load it."""
        try:
            path = save_upload(
                self.uploads_dir, filename, bytes(content), self.limits.max_upload_bytes
            )
        except GraspXLError as e:
            return self._fail(str(e))
        except Exception as e:  # never a traceback in the page
            log.error("upload failed:\n%s", traceback.format_exc())
            return self._fail(f"internal error ({type(e).__name__}): {e}")
        return self.load_object(path=str(path))

    def set_hand(self, hand: str) -> bool:
        """The hand: one of ``limits.hands``."""
        return self.update(hand=str(hand))

    def set_num(self, num) -> bool:
        """K, the objectives (worlds) of a run: 1 to ``limits.max_num`` (`check_choices`)."""
        return self.update(num=num)

    def set_mass(self, kg) -> bool:
        """The object's mass in kg; 0 or None: the objects pipeline's estimate
        (`check_choices` bounds it)."""
        return self.update(mass=None if kg is None or kg == 0 else kg)

    def set_seed(self, seed) -> bool:
        """The objective sampling seed, a non-negative integer (`check_choices`)."""
        return self.update(seed=seed)

    def set_controller(self, label: str) -> bool:
        """The controller dropdown's ``label`` (`graspxl_jax.app.panel.controllers`)."""
        options = panel.controllers(self.limits.policies)
        if label not in options:
            return self._fail(f"unknown controller {str(label)[:60]!r}")
        return self.update(policy=options[label])

    def set_overrides(self, text: str) -> bool:
        """The ``--set`` box: ``key=value`` pairs (`graspxl_jax.app.limits.PAGE_OVERRIDES`)."""
        return self._attempt(
            lambda: self.choices.replace(
                overrides=page_overrides(text, tuple(self._trusted.overrides))
            )
        )

    def set_heading(self, heading=None) -> bool:
        """The approach direction ``(3,)`` (world frame; normalised), or None to sample."""
        return self._attempt(
            lambda: self.choices.replace(heading=None if heading is None else unit_heading(heading))
        )

    def heading_towards(self, point, normal) -> bool:
        """Heading of a click on the surface: approach ``point (3,)`` against its face's
        outward ``normal (3,)`` (both world frame)."""
        return self.set_heading(-np.asarray(normal, np.float64))

    def set_rotation(self, roll: float | None = None) -> bool:
        """The wrist roll about the heading (rad), or None (sampled / the narrowest width)."""
        return self._attempt(
            lambda: self.choices.replace(rotation=None if roll is None else float(roll))
        )

    def set_midpoint(self, midpoint=None) -> bool:
        """The target hand midpoint ``(3,)`` (world, m; within 5 cm of the object), or None."""
        return self._attempt(
            lambda: self.choices.replace(
                midpoint=None if midpoint is None else tuple(float(x) for x in midpoint)
            )
        )

    def set_graspable(self, selector: dict | list | str | None) -> bool:
        """A graspable-area selector (`graspxl_jax.objects.areas`; JSON text, dict or list),
        or None for the object's own labels. Picked parts and painted spots are forgotten."""
        return self._attempt(
            lambda: self.choices.replace(graspable=read_selector(selector, self.limits.roots)),
            parts=None,
            spots=[],
        )

    def toggle_part(self, part: str) -> bool:
        """Make ``part`` graspable if it is not, else not graspable (all parts are at first)."""
        names = list(self.prepared.geo.part_names) if self.prepared else [part]
        parts = list(names if self.parts is None else self.parts)
        parts = [p for p in parts if p != part] if part in parts else [*parts, part]
        parts = [p for p in names if p in parts]
        return self._pick(None if parts == names and not self.spots else parts, self.spots)

    def paint(self, point, radius: float = 0.015) -> bool:
        """Add a graspable spot: the surface within ``radius`` (m) of ``point (3,)`` (world).

        The first spot restricts the graspable area to the spots (and the picked parts)."""
        p = self.prepared
        if p is None:
            return self._fail("load an object first")
        try:
            point = np.asarray([page_float(x, "point", -10, 10) for x in point], np.float64)
            radius = page_float(radius, "paint radius", 0.001, 0.1)
        except GraspXLError as e:
            return self._fail(str(e))
        local = geometry.to_object(np.asarray(point, np.float64)[None], p.rest[:3], p.rest[3:])
        centre = geometry.to_source(local, p.asset)[0]
        scale = float(p.asset.meta.get("scale", 1.0))
        parts = [] if self.parts is None else self.parts
        return self._pick(parts, [*self.spots, (tuple(centre), radius / scale)])

    def clear_graspable(self) -> bool:
        """Back to the object's own graspable labels."""
        return self._pick(None, [])

    def run(self) -> object | None:
        """Roll out the current choices (blocking): `graspxl_jax.rollout.generate` into
        ``out_dir`` (``motion.npz``, ``metrics.json``, ``graspxl/``; no video). The page's
        progress bar follows the K worlds' steps, then the motion plays.

        Returns:
          The `RolloutResult`, or None when the page shows an error.
        """
        from graspxl_jax.rollout import generate

        if not self._run_lock.acquire(blocking=False):
            self._fail("a run is already in progress")
            return None
        try:
            choices = self.choices
            self._set_run_enabled(False)
            self._clear_error()
            self._progress(0.0, f"preparing {choices.num} world(s) ...")
            start = time.perf_counter()
            inputs = choices.inputs()
            notes = []
            result = generate(
                inputs,
                self.out_dir,
                render=False,
                cache_dir=choices.object_cache,
                progress=False,
                log=notes.append,
                on_step=lambda done, total: self._progress(
                    done / total, f"simulating {choices.num} world(s): step {done} of {total}"
                ),
            )
            self._show_result(result, choices, time.perf_counter() - start, notes)
            return result
        except GraspXLError as e:
            self._fail(str(e))
            return None
        except Exception as e:  # never a traceback in the page
            log.error("run failed:\n%s", traceback.format_exc())
            self._fail(f"internal error ({type(e).__name__}): {e}")
            return None
        finally:
            self._progress(None)
            self._set_run_enabled(True)
            self._run_lock.release()

    def run_in_background(self) -> threading.Thread:
        """`run` in a thread (what the Run button does)."""
        thread = threading.Thread(target=self.run, daemon=True)
        thread.start()
        return thread

    def export(self, video: bool = True, size: tuple[int, int] = (640, 480)) -> dict:
        """The last run's files in ``out_dir``, with ``video.mp4`` rendered now (`video`).

        Returns:
          Paths by role (``motion``, ``metrics``, ``graspxl``, ``video``); empty when the page
          shows an error (no run yet, no ffmpeg).
        """
        from graspxl_jax.app.video import render_following
        from graspxl_jax.rollout.video import write_mp4

        if self.result is None:
            self._fail("nothing to export yet: press Run first")
            return {}
        paths = {k: v for k, v in self.result.paths.items() if k in ("motion", "metrics")}
        paths["graspxl"] = self.out_dir / "graspxl"
        if video:
            self._progress(0.0, "rendering the video ...")
            try:
                model = self.result.simulator.env.unwrapped.scene.mj_model
                frames = render_following(model, self.result.motion, *size)
                paths["video"] = write_mp4(self.out_dir / "video.mp4", frames)
            except RuntimeError as e:
                self._fail(str(e))
                return {}
            finally:
                self._progress(None)
        self._set_status(f"exported to {self.out_dir}/: " + ", ".join(sorted(paths)))
        return paths

    def show(self, world: int = 0, frame: int = 0) -> None:
        """Show frame ``frame`` of world ``world`` of the last run (hand and object)."""
        p = self.playback
        if p is None:
            return
        world = int(np.clip(world, 0, len(p.bodies) - 1))
        frame = int(np.clip(frame, 0, p.bodies.shape[1] - 1))
        self._frame = (world, frame)
        self.server.scene.remove_by_name("/start")
        view.show_frame(
            self.server,
            self._hand_handles,
            p.bodies[world, frame],
            self._object_frame,
            p.objects[world, frame],
        )
        self._sync(self._gui["frame"], frame)
        self._sync(self._gui["world"], str(world))

    def close(self) -> None:
        """Stop serving (once)."""
        if self._closed.is_set():
            return
        self._closed.set()
        self.server.stop()

    # -- state changes ----------------------------------------------------------------------

    def _attempt(self, make, parts=..., spots=...) -> bool:
        """Apply the choices ``make()`` returns; show any error instead (nothing changes)."""
        with self._lock:
            try:
                choices = check_choices(make(), self._trusted, self.limits)
                prepared = self._prepare(choices)
            except GraspXLError as e:
                message = str(e)
            except Exception as e:  # never a traceback in the page
                log.error("update failed:\n%s", traceback.format_exc())
                message = f"internal error ({type(e).__name__}): {e}"
            else:
                message = None
            if message is not None:
                self._restore_status()
                if self.prepared is not None:
                    self._sync_gui()  # the page's controls show the committed choices again
                return self._fail(message)
            old = self.prepared
            self.choices, self.prepared = choices, prepared
            if parts is not ...:
                self.parts = parts
            if spots is not ...:
                self.spots = spots
            if old is None or old.asset.id != prepared.asset.id or old.geo is not prepared.geo:
                self._draw_object()
            self._draw_objective()
            self._clear_error()
            self._sync_gui()
            self._restore_status()
            return True

    def _restore_status(self) -> None:
        """The idle status line: the controller's warning, or "ready"."""
        p = self.prepared
        self._set_status((p.warning if p is not None else None) or "ready")

    def _pick(self, parts: list[str] | None, spots: list) -> bool:
        """Apply the graspable selector of picked ``parts`` and painted ``spots``."""
        selector = geometry.selector_of(parts, spots)
        return self._attempt(
            lambda: self.choices.replace(graspable=selector), parts=parts, spots=spots
        )

    def _prepare(self, choices: Choices) -> Prepared:
        """Check ``choices`` and build (or reuse) their batch; preview the objectives."""
        from graspxl_jax.rollout import build, rollout_objectives

        inputs = choices.inputs()
        key = batch_key(choices, inputs)
        old = self.prepared
        if old is not None and old.key == key:
            asset, env, geo = old.asset, old.env, old.geo
        else:
            self._set_status(f"preparing {inputs.source} for {choices.hand} ...")
            asset, sim = build(inputs, cache_dir=choices.object_cache)
            env = sim.env
            same = old is not None and old.asset.id == asset.id
            geo = old.geo if same else view.object_geometry(asset)
        objective = rollout_objectives(env, asset.id, inputs.user, inputs.seed)
        objective = type(objective)(*(np.asarray(x) for x in objective))
        rest = np.concatenate([np.asarray(env.objects.rest_pos[0]), env.objects.rest_quat[0]])
        return Prepared(key, asset, geo, env, objective, rest, inputs.choice.warning)

    def _show_result(self, result, choices: Choices, seconds: float, notes: list) -> None:
        """Keep a run's result, draw its hand and play it."""
        from graspxl_jax.rollout.export import hand_geoms
        from graspxl_jax.rollout.motion import held_frames

        model = result.simulator.env.unwrapped.scene.mj_model
        meshes = geometry.body_meshes(model, hand_geoms(model))
        motion = held_frames(result.motion)
        bodies = np.stack([geometry.body_poses(model, q, list(meshes)) for q in motion["qpos"]])
        objects = np.concatenate([motion["object_pos"], motion["object_quat"]], axis=-1)
        with self._lock:
            self.result, self.result_choices = result, choices
            if self.prepared is None or self.prepared.asset.id != result.asset.id:
                self._set_status(  # the user loaded another object meanwhile
                    f"the run of {result.asset.name} finished ({seconds:.1f} s); it is no "
                    "longer the loaded object: Export still writes it"
                )
                return
            self.server.scene.remove_by_name("/hand")
            self._hand_handles = view.draw_hand(self.server.scene, meshes)
            self.playback = Playback(bodies, np.nan_to_num(objects), float(motion["dt"]))
            k, f = bodies.shape[:2]
            g = self._gui
            g["world"].options = tuple(str(w) for w in range(k))
            g["frame"].max = f - 1
            g["results"].content = panel.results_table(result.summary)
            g["playback"].visible = True
            s = result.summary["summary"]
            self._set_status(
                f"{s['n_success']} of {s['n']} successful in {seconds:.1f} s "
                f"({result.summary['controller']['controller']})"
                + "".join(f"\n{n}" for n in notes if n)
            )
            self.show(0, f - 1)
            self.frame_camera(look=0.5 * (objects[0, -1, :3] + objects[0, 0, :3]))
            if self._gui["play"].value:
                self._playing.set()

    # -- drawing ----------------------------------------------------------------------------

    def _draw_object(self) -> None:
        p = self.prepared
        scene = self.server.scene
        scene.remove_by_name("/object")
        scene.remove_by_name("/hand")
        self._hand_handles = {}
        self.playback = None
        self._gui["playback"].visible = False
        points = None
        if self._gui["points"].value:
            points = (p.asset.points, p.asset.point_graspable)
        self._object_frame, self._pieces = view.draw_object(
            scene,
            p.geo,
            lambda event, part: self.guarded(self._object_clicked, event, part),
            self._gui["pieces"].value,
            points,
        )
        self._object_frame.position, self._object_frame.wxyz = p.rest[:3], p.rest[3:]
        a = p.asset
        self._gui["object_info"].content = (
            f"**{page_text(a.name)}**: {a.n_pieces} convex pieces, {a.mass * 1000:.0f} g, "
            f"{' x '.join(f'{100 * e:.1f}' for e in a.extents)} cm; parts: "
            + page_text(", ".join(p.geo.part_names))
            + f"; graspable samples {100 * np.mean(a.point_graspable):.0f} %"
        )

    def _draw_objective(self) -> None:
        """The heading gizmo at the target point, the midpoint marker, the sampled arrows."""
        p, c = self.prepared, self.choices
        o = p.objective
        midpoint = np.asarray(o.midpoint[0], np.float64)
        with self.server.atomic():
            if c.heading is not None:
                h = np.asarray(o.heading[0], np.float64)
                self._heading.visible = True
                self._heading.position = midpoint
                self._heading.wxyz = geometry.quat_from_heading(h)
                view.draw_heading_arrow(self.server.scene, self._surface_gap(midpoint, h))
                view.draw_sampled(self.server.scene, None, None)
            else:
                self._heading.visible = False
                view.draw_sampled(self.server.scene, o.heading, o.midpoint)
            self._midpoint.position = midpoint
            self._draw_start()
        self._gui["command"].content = code_block(c.command_line(str(self.out_dir)))

    def _draw_start(self) -> None:
        """World 0's start pose (translucent blue hand): where the hand comes from, turned by
        the heading and the roll. Hidden while a run's frame is shown."""
        from graspxl_jax.rollout.export import hand_geoms

        self.server.scene.remove_by_name("/start")
        if self.playback is not None and self.choices == self.result_choices:
            return  # the run of these choices is showing
        env = self.prepared.env.unwrapped
        model = env.scene.mj_model
        if self._body_meshes[0] != self.choices.hand:
            self._body_meshes = (self.choices.hand, geometry.body_meshes(model, hand_geoms(model)))
        meshes = self._body_meshes[1]
        q = geometry.start_qpos(
            env.scene, self.prepared.objective, 0, env.config.episode.start_distance
        )
        poses = geometry.body_poses(model, q[None], list(meshes))[0]
        view.draw_hand(self.server.scene, meshes, "/start", poses)
        if self.playback is not None and self._hand_handles:
            with self.server.atomic():  # the new choices are not the shown run's
                for handle in self._hand_handles.values():
                    handle.visible = False
                self._object_frame.position = self.prepared.rest[:3]
                self._object_frame.wxyz = self.prepared.rest[3:]

    def _surface_gap(self, target: np.ndarray, heading: np.ndarray) -> float:
        """How far before ``target`` a ray along ``heading`` enters the object (m; 0: none)."""
        p = self.prepared
        start = target - 0.5 * heading
        origin = geometry.to_object(start[None], p.rest[:3], p.rest[3:])[0]
        direction = geometry.rotation(p.rest[3:]).T @ heading
        hit = geometry.ray_hit(p.geo.mesh, origin, direction)
        if hit is None:
            return 0.0
        return max(0.0, 0.5 - float(np.linalg.norm(hit[0] - origin)))

    def frame_camera(self, look=None) -> None:
        """Point every camera (and new clients') at ``look (3,)`` (default: between the
        object and the hand's start), from the side of the heading (turned 50 degrees about z,
        so that its arrow shows)."""
        if self.prepared is None:
            return
        h = np.asarray(self.choices.heading or (1.0, 1.0, 0.0), np.float64)
        h = h / np.linalg.norm(h)
        if look is None:  # between the object and where the hand starts
            look = self.prepared.rest[:3] - 0.1 * h
        look = np.asarray(look, np.float64)
        back = -h[:2] / max(np.linalg.norm(h[:2]), 1e-6)
        if np.linalg.norm(h[:2]) < 1e-6:
            back = np.array([0.7, -0.7])
        c, s = np.cos(np.radians(50)), np.sin(np.radians(50))
        side = np.array([c * back[0] - s * back[1], s * back[0] + c * back[1]])
        eye = look + np.array([0.5 * side[0], 0.5 * side[1], 0.3])
        self.server.initial_camera.position = tuple(eye)
        self.server.initial_camera.look_at = tuple(look)
        for client in self.server.get_clients().values():
            client.camera.position, client.camera.look_at = eye, look

    # -- page messages ----------------------------------------------------------------------

    def _fail(self, message: str) -> bool:
        """Show ``message`` as the page's error; returns False."""
        self.error = message
        self._gui["error"].content = f"**Error:** {page_text(message)}"
        self._gui["error"].visible = True
        for client in self.server.get_clients().values():
            client.add_notification("Error", message, color="red", auto_close_seconds=8.0)
        return False

    def _clear_error(self) -> None:
        self.error = None
        self._gui["error"].visible = False

    def _set_status(self, text: str) -> None:
        """The status line (``text``'s lines are line breaks; no markup)."""
        self.status = text
        self._gui["status"].content = page_text(text)

    def _progress(self, fraction: float | None, text: str | None = None) -> None:
        bar = self._gui["progress"]
        bar.visible = fraction is not None
        if fraction is not None:
            bar.value = 100.0 * float(fraction)
        if text is not None:
            self._set_status(text)

    def _set_run_enabled(self, enabled: bool) -> None:
        self._gui["run"].disabled = not enabled

    # -- the panel --------------------------------------------------------------------------

    def _sync(self, handle, value) -> None:
        """Set a control's value without running its callback."""
        self._syncing = True
        try:
            handle.value = value
        finally:
            self._syncing = False

    def _on(self, handle, fn) -> None:
        """Run ``fn(handle.value)`` when the user changes ``handle`` (not on `_sync`)."""

        @handle.on_update
        def _(_event):
            if not self._syncing:
                self.guarded(fn, handle.value)

    def guarded(self, fn, *args) -> None:
        """``fn(*args)`` for a page event: any error is shown in the page, never raised."""
        try:
            fn(*args)
        except GraspXLError as e:
            self._fail(str(e))
        except Exception as e:
            log.error("page event failed:\n%s", traceback.format_exc())
            self._fail(f"internal error ({type(e).__name__}): {e}")

    def _sync_gui(self) -> None:
        """The controls' values from the committed choices."""
        c, g = self.choices, self._gui
        self._sync(g["use_heading"], c.heading is not None)
        if c.heading is not None:
            self._sync(g["heading"], tuple(c.heading))
        self._sync(g["use_rotation"], c.rotation is not None)
        if c.rotation is not None:
            self._sync(g["rotation"], float(np.clip(c.rotation, -np.pi, np.pi)))
        self._sync(g["use_midpoint"], c.midpoint is not None)
        shown = c.midpoint if c.midpoint is not None else self.prepared.objective.midpoint[0]
        self._sync(g["midpoint"], tuple(float(x) for x in shown))
        self._sync(g["selector"], "" if c.graspable is None else json.dumps(c.graspable))
        self._sync(g["hand"], c.hand)
        labels = [k for k, v in panel.controllers(self.limits.policies).items() if v == c.policy]
        if labels:
            self._sync(g["controller"], labels[0])
        self._sync(g["mass"], 0.0 if c.mass is None else c.mass)
        self._sync(g["num"], c.num)
        self._sync(g["seed"], c.seed)
        self._sync(g["overrides"], " ".join(c.overrides))

    def _heading_dragged(self, gizmo) -> None:
        self.set_heading(geometry.heading_from_quat(gizmo.wxyz))

    def _midpoint_dragged(self, gizmo) -> None:
        self.set_midpoint(np.asarray(gizmo.position, np.float64))

    def _object_clicked(self, event, part: int) -> None:
        """A click on the object, as the click mode says."""
        p = self.prepared
        if p is None:
            return
        origin = geometry.to_object(np.asarray(event.ray_origin)[None], p.rest[:3], p.rest[3:])[0]
        direction = geometry.rotation(p.rest[3:]).T @ np.asarray(event.ray_direction)
        hit = geometry.ray_hit(p.geo.mesh, origin, direction)
        mode = self._gui["click"].value
        if mode == "graspable part":
            self.toggle_part(p.geo.part_names[part])
            return
        if hit is None:
            return
        point = geometry.to_world(hit[0][None], p.rest[:3], p.rest[3:])[0]
        normal = geometry.rotation(p.rest[3:]) @ p.geo.mesh.face_normals[hit[1]]
        if mode == "heading":
            self.heading_towards(point, normal)
        elif mode == "midpoint":
            self.set_midpoint(point)
        else:
            self.paint(point, self._gui["brush"].value / 100.0)

    def _play_loop(self) -> None:
        """Advance the shown frame while "play" is on (half speed, like the videos)."""
        while not self._closed.is_set():
            if not self._playing.wait(0.5) or self.playback is None:
                continue
            world, frame = self._frame
            frame = (frame + 1) % self.playback.bodies.shape[1]
            try:
                self.show(world, frame)
            except Exception:  # a client gone mid-update: keep playing for the others
                log.debug("playback update failed", exc_info=True)
            time.sleep(2 * self.playback.dt)


__all__ = ["GraspApp", "Playback", "Prepared"]
