"""The page's panel (viser GUI): the controls of the object, the objective, the run, the
playback and the export, each wired to one public method of `GraspApp`.

`build_panel` returns the controls by name (``app._gui``); the app keeps them in step with its
choices (``GraspApp._sync_gui``) without running their callbacks. A control's value reaches
the app as the page sent it (viser checks neither options nor bounds): the app's methods check
it (`graspxl_jax.app.limits`), and every callback runs under ``GraspApp.guarded``.
"""

from __future__ import annotations

import numpy as np

from graspxl_jax.objects.procedural import FAMILIES

CLICK_MODES = ("heading", "midpoint", "graspable part", "paint graspable")
"""What a click on the object sets: the heading (approach that point, against its face's
normal), the midpoint (that point), toggles the clicked part's graspability, or paints a
graspable spot (a sphere of the brush radius)."""

SHIPPED_LABEL = "shipped policy (else PD baseline)"
PD_LABEL = "PD baseline"


def controllers(policies: tuple[str, ...]) -> dict[str, str | None]:
    """The controller dropdown: label -> the ``--policy`` value (None: the shipped policy),
    with one entry per policy directory the app's command line named."""
    return {SHIPPED_LABEL: None, PD_LABEL: "pd", **{f"policy {p}": p for p in policies}}


def build_panel(app) -> dict:
    """Add the panel's controls to ``app.server.gui`` and wire them to ``app``'s methods.

    Returns:
      The controls by name (``"error"``, ``"status"``, ``"progress"``, ``"heading"``, ...).
    """
    from graspxl_jax.app.limits import page_int

    gui = app.server.gui
    g: dict = {}
    gui.add_markdown("**GraspXL**: load an object, pick the objectives, press **Run**.")
    g["error"] = gui.add_markdown("", visible=False)
    g["status"] = gui.add_markdown("")
    g["progress"] = gui.add_progress_bar(0.0, visible=False, animated=True)

    with gui.add_folder("Object"):
        g["family"] = gui.add_dropdown("built-in", tuple(sorted(FAMILIES)), initial_value="mug")
        g["family_seed"] = gui.add_number("seed", 0, min=0, step=1)
        load_builtin = gui.add_button("Load built-in")
        g["path"] = gui.add_text("mesh file", "")
        load_path = gui.add_button("Load file")
        g["upload"] = upload = gui.add_upload_button("Upload a mesh", icon=None)
        g["pieces"] = gui.add_checkbox("show convex pieces", False)
        g["points"] = gui.add_checkbox("show surface samples", False)
        g["mass"] = gui.add_number("object mass (kg; 0: estimated)", 0.0, min=0.0, step=0.01)
        g["object_info"] = gui.add_markdown("")

    with gui.add_folder("Objective"):
        g["use_heading"] = gui.add_checkbox("my heading (else sampled)", False)
        g["heading"] = gui.add_vector3("heading", (0.0, -1.0, -0.3), step=0.05)
        g["use_rotation"] = gui.add_checkbox("my wrist rotation", False)
        g["rotation"] = gui.add_slider("rotation (rad)", -np.pi, np.pi, 0.01, 0.0)
        g["use_midpoint"] = gui.add_checkbox("my midpoint (else default)", False)
        g["midpoint"] = gui.add_vector3("midpoint (m)", (0.0, 0.0, 0.55), step=0.005)
        g["click"] = gui.add_dropdown(
            "a click on the object sets", CLICK_MODES, initial_value="heading"
        )
        g["brush"] = gui.add_slider("paint radius (cm)", 0.5, 5.0, 0.5, 1.5)
        g["selector"] = gui.add_text("graspable selector (JSON)", "")
        apply_selector = gui.add_button("Apply selector")
        clear = gui.add_button("Reset graspable areas")

    with gui.add_folder("Run"):
        g["hand"] = gui.add_dropdown("hand", app.limits.hands, initial_value=app.choices.hand)
        options = controllers(app.limits.policies)
        first = next((k for k, v in options.items() if v == app.choices.policy), SHIPPED_LABEL)
        g["controller"] = gui.add_dropdown("controller", tuple(options), initial_value=first)
        g["num"] = gui.add_number(
            "objectives K", app.choices.num, min=1, max=app.limits.max_num, step=1
        )
        g["seed"] = gui.add_number("seed", app.choices.seed, min=0, step=1)
        g["overrides"] = gui.add_text("--set", "")
        g["run"] = gui.add_button("Run", color="green")
        g["command"] = gui.add_markdown("")

    g["playback"] = gui.add_folder("Playback", visible=False)
    with g["playback"]:
        g["world"] = gui.add_dropdown("world", ("0",), initial_value="0")
        g["frame"] = gui.add_slider("frame", 0, 1, 1, 0)
        g["play"] = gui.add_checkbox("play", False)
        g["results"] = gui.add_markdown("")
        export = gui.add_button("Export MP4")
        download_motion = gui.add_button("Download motion.npz")
        download_video = gui.add_button("Download video.mp4")

    # Callbacks: each one calls the public API, under app.guarded.
    def on_click(button, fn) -> None:
        button.on_click(lambda event: app.guarded(fn, event))

    def builtin_name(_event) -> None:
        seed = page_int(g["family_seed"].value, "seed", 0, 999_999)
        app.load_object(name=f"{g['family'].value}-{seed:04d}")

    on_click(load_builtin, builtin_name)
    on_click(load_path, lambda _: app.load_object(path=str(g["path"].value).strip() or None))
    upload.on_upload(
        lambda _: app.guarded(lambda: app.upload(upload.value.name, upload.value.content))
    )
    app._on(g["pieces"], lambda v: setattr(app._pieces, "visible", v))
    app._on(g["points"], lambda _v: app._draw_object())
    app._on(
        g["use_heading"],
        lambda v: app.set_heading(g["heading"].value if v else None),
    )
    app._on(g["heading"], lambda v: app.set_heading(v))
    app._on(g["use_rotation"], lambda v: app.set_rotation(g["rotation"].value if v else None))
    app._on(g["rotation"], lambda v: app.set_rotation(v))
    app._on(g["use_midpoint"], lambda v: app.set_midpoint(g["midpoint"].value if v else None))
    app._on(g["midpoint"], lambda v: app.set_midpoint(v))
    on_click(apply_selector, lambda _: app.set_graspable(str(g["selector"].value).strip() or None))
    on_click(clear, lambda _: app.clear_graspable())
    app._on(g["hand"], app.set_hand)
    app._on(g["controller"], lambda v: app.set_controller(v))
    app._on(g["num"], app.set_num)
    app._on(g["seed"], app.set_seed)
    app._on(g["mass"], app.set_mass)
    app._on(g["overrides"], app.set_overrides)
    on_click(g["run"], lambda _: app.run_in_background())
    app._on(g["world"], lambda v: app.show(int(v), app._frame[1]))
    app._on(g["frame"], lambda v: app.show(app._frame[0], int(v)))
    app._on(g["play"], lambda v: app._playing.set() if v else app._playing.clear())
    on_click(export, lambda _: app.export())

    def download(event, name: str) -> None:
        path = app.out_dir / name
        if name == "video.mp4" and not path.is_file() and not app.export():
            return
        if not path.is_file():
            app._fail(f"no {name} yet: press Run first")
            return
        event.client.send_file_download(name, path.read_bytes())

    on_click(download_motion, lambda e: download(e, "motion.npz"))
    on_click(download_video, lambda e: download(e, "video.mp4"))
    return g


def results_table(summary: dict) -> str:
    """Markdown: success and final errors per world of a `metrics.json` summary."""
    rows = [
        "| world | success | lift cm | midpoint cm | heading rad | rotation rad |",
        "|---|---|---|---|---|---|",
    ]

    def num(x, scale=1.0):
        return "-" if x is None else f"{scale * x:.2f}"

    for w in summary["worlds"]:
        ok = "blew up" if w.get("unstable") else ("yes" if w.get("success") else "no")
        rows.append(
            f"| {w['world']} | {ok} | {num(w['max_lift_m'], 100)} | "
            f"{num(w.get('midpoint_error_cm'))} | {num(w.get('heading_error_rad'))} | "
            f"{num(w.get('rotation_error_rad'))} |"
        )
    return "\n".join(rows)
