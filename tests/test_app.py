"""The browser app (`graspxl_jax.app`) through its Python API, and in headless Chromium.

One app serves on a free local port for the whole file: the procedural mug, a user heading,
K = 2 worlds of 90-step episodes (long enough for the hand to reach the mug), the PD fallback.
The run is checked against ``python -m graspxl_jax.rollout`` run in-process with the flags the
page shows: the motion and the metrics must be equal. Bad inputs (an unreadable mesh, a zero
heading, an empty graspable set, a midpoint off the object) must show their error in the page
and leave the app working. The browser test (Chromium from Debian's ``chromium`` package;
skipped without it) screenshots the page before and after the run; with
``GRASPXL_APP_SCREENSHOTS=DIR`` it writes them to DIR (docs/img/ holds the shipped ones).
"""

from __future__ import annotations

import json
import os
import pathlib

import numpy as np
import pytest
from app_fixtures import HEADING, K

from graspxl_jax.app import Choices, geometry
from graspxl_jax.app.choices import fmt_number, unit_heading
from graspxl_jax.app.limits import page_text
from graspxl_jax.errors import ObjectiveError
from graspxl_jax.rollout import load_motion
from graspxl_jax.rollout.cli import RolloutOptions

pytestmark = pytest.mark.xdist_group("app")


# -- pure parts: no server ---------------------------------------------------------------------


def test_choices_are_the_rollout_options():
    """The page's choices build the rollout command's options directly (no command line is
    parsed); the command line shown is those options' flags, which the command reads back."""
    c = Choices(
        hand="shadow",
        policy="pd",
        object_name="bottle-0003",
        heading=(0, -1, -0.3),
        rotation=-0.5,
        midpoint=(0.01, -0.02, 0.55),
        graspable={"part": ["body"]},
        num=3,
        seed=4,
        overrides=("env.episode.grasp_steps=20",),
    )
    opts = c.options(out="o")
    assert isinstance(opts, RolloutOptions)
    assert opts.object == "procedural:bottle-0003"
    assert (opts.heading, opts.rotation) == ("0,-1,-0.3", "-0.5")
    assert c.argv(out="o") == [
        "--hand",
        "shadow",
        "--policy",
        "pd",
        "--object",
        "procedural:bottle-0003",
        "--heading",
        "0,-1,-0.3",
        "--rotation=-0.5",
        "--midpoint",
        "0.01,-0.02,0.55",
        "--graspable",
        '{"part":["body"]}',
        "--num",
        "3",
        "--seed",
        "4",
        "--out",
        "o",
        "--set",
        "env.episode.grasp_steps=20",
    ]
    assert RolloutOptions.parse(c.argv(out="o")) == opts  # the command reads the same back
    assert json.loads(opts.graspable) == {"part": ["body"]}
    assert c.command_line().startswith("python -m graspxl_jax.rollout --hand shadow")
    inputs = c.inputs()
    assert inputs.user.heading == (0.0, -1.0, -0.3) and inputs.num == 3
    assert inputs.source == "procedural:bottle-0003"
    assert int(inputs.config.episode.grasp_steps) == 20


def test_choices_build_the_options_without_argparse(monkeypatch):
    """`Choices.inputs` never parses a command line: argparse is not called."""
    import argparse

    def refuse(*a, **k):
        raise AssertionError("the app parsed a command line")

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", refuse)
    monkeypatch.setattr(argparse.ArgumentParser, "parse_known_args", refuse)
    inputs = Choices(policy="pd", object_name="mug-0001", num=2).inputs()
    assert inputs.source == "procedural:mug-0001" and inputs.num == 2


def test_heading_helpers():
    with pytest.raises(ObjectiveError, match="non-zero"):
        unit_heading((0, 0, 0))
    h = unit_heading((0, -2, -0.6))
    assert abs(np.linalg.norm(h) - 1) < 1e-3 and fmt_number(-0.0) == "0"
    rng = np.random.default_rng(0)
    for v in [*rng.normal(size=(20, 3)), (1, 0, 0), (-1, 0, 0)]:
        v = np.asarray(v) / np.linalg.norm(v)
        np.testing.assert_allclose(
            geometry.heading_from_quat(geometry.quat_from_heading(v)), v, atol=1e-9
        )


def test_selectors_of_parts_and_spots():
    assert geometry.selector_of(None, []) is None
    assert geometry.selector_of(["handle"], []) == {"part": ["handle"]}
    assert geometry.selector_of([], []) == {"part": []}
    sel = geometry.selector_of([], [((0.1, 0.2, 0.3), 0.02)])
    assert sel == {"any": [{"part": []}, {"sphere": {"center": [0.1, 0.2, 0.3], "radius": 0.02}}]}


# -- the app -----------------------------------------------------------------------------------


def test_browser_screenshots(app, request, tmp_path):
    """Headless Chromium: the object and the heading arrow; after the run, the hand on the
    object; a bad input's error in the page's text."""
    from browser import Browser, find_chromium

    binary = find_chromium()
    if binary is None:
        pytest.skip("no chromium on the PATH (apt-get install chromium; make sysdeps does)")
    out = pathlib.Path(os.environ.get("GRASPXL_APP_SCREENSHOTS") or tmp_path)
    out.mkdir(parents=True, exist_ok=True)
    assert app.load_object(name="mug-0000") and app.set_heading(HEADING), app.error
    app.frame_camera()
    size = (1200, 760)
    with Browser(binary, size) as b:
        b.open(app.url)
        b.wait_for_text("mug-0000", "Run", "--heading 0,-0.9578,-0.2873")
        b.wait_idle_scene()
        first = b.screenshot(str(out / "app_objective.png"))
    # The mug and the arrow; the start pose's hand, not yet the motion's (measured: about 4300
    # green, 650 orange, 4800 blue and 130 skin-like pixels, the arrow's shading).
    assert colour_pixels(first, "green") > 1000 and colour_pixels(first, "orange") > 200
    assert colour_pixels(first, "blue") > 1000 and colour_pixels(first, "skin") < 1000
    # The run (and the CLI's) with no browser open: its software WebGL would slow it down.
    request.getfixturevalue("ran")
    with Browser(binary, size) as b:
        b.open(app.url)
        b.wait_for_text("successful", "Playback")
        b.wait_idle_scene()
        second = b.screenshot(str(out / "app_result.png"))
        assert not app.set_heading((0, 0, 0))
        b.wait_for_text("Error:", "heading must be a finite non-zero 3-vector")
        assert app.set_heading(HEADING)
    assert colour_pixels(second, "skin") > 1000  # the hand (about 4700)


def colour_pixels(png: str, hue: str) -> int:
    """How many pixels of the 3D view (the screenshot without the panel on the right and the
    notifications on the top left) have ``hue``: ``"green"`` (the graspable mug),
    ``"orange"`` (the heading arrow), ``"skin"`` (the hand) or ``"blue"`` (the start pose's
    translucent hand)."""
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB"), np.int32)
    r, g, b = np.moveaxis(img[160:, : img.shape[1] - 345], -1, 0)
    near = {
        "green": (g > r + 30) & (g > b + 20),
        "orange": (r > g + 15) & (g > b + 40),
        "skin": (r > g + 10) & (g > b + 5) & (r - b < 110) & (r > 150),
        "blue": (b > r + 25) & (b > g + 8) & (r > 120),
    }[hue]
    return int(near.sum())


def test_run_equals_the_cli(ran):
    result, cli_out = ran
    cli = load_motion(cli_out / "motion.npz")
    mine = load_motion(result.paths["motion"])
    assert set(cli) == set(mine)
    for key in cli:
        if key == "meta":
            continue
        np.testing.assert_array_equal(mine[key], cli[key], err_msg=key)
    assert {k: v for k, v in mine["meta"].items()} == cli["meta"]
    a = json.loads(result.paths["metrics"].read_text())
    b = json.loads((cli_out / "metrics.json").read_text())
    a.pop("seconds"), b.pop("seconds")
    assert a == b
    # The motion is a grasp of the user's objective: K worlds, the heading given, the hand
    # brought to the mug (midpoint error shrinks), the same success as the CLI's.
    heading = np.asarray(HEADING) / np.linalg.norm(HEADING)
    np.testing.assert_allclose(mine["objective_heading"], np.tile(heading, (K, 1)), atol=1e-4)
    err = mine["metric_midpoint_error_cm"]
    assert mine["qpos"].shape[:2] == (K, 91) and (err[:, 60] < 0.5 * err[:, 0]).all()
    assert result.summary["summary"]["n"] == K


def test_playback_and_export(app, ran):
    result, _ = ran
    app.show(1, 30)
    assert app._frame == (1, 30)
    pose = app.playback.bodies[1, 30, 0]
    handle = next(iter(app._hand_handles.values()))
    np.testing.assert_allclose(handle.position, pose[:3], atol=1e-6)
    paths = app.export()
    assert app.error is None, app.error
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(paths["video"]))
    meta = next(reader)
    w, h = meta["size"]
    assert w >= 2 * 640 and h >= 480  # K = 2 tiles of 640 x 480 or more
    assert sum(1 for _ in reader) == result.motion["qpos"].shape[1]
    assert (paths["graspxl"] / "layout.json").is_file()


def test_clicks_and_drags_on_the_object(app, ran):
    """What the page's pointer events do (the viser callbacks, given synthetic events)."""
    from types import SimpleNamespace

    before = app.choices
    rest = app.prepared.rest[:3]
    # A ray from the -x side at the object's height: the hand approaches along +x.
    ray = SimpleNamespace(ray_origin=tuple(rest - [0.5, 0, 0]), ray_direction=(1.0, 0.0, 0.0))
    app._gui["click"].value = "heading"
    app._object_clicked(ray, 0)
    assert app.error is None and app.choices.heading[0] > 0.5  # against the face hit
    app._gui["click"].value = "midpoint"
    app._object_clicked(ray, 0)
    mid = np.asarray(app.choices.midpoint)
    assert app.error is None and mid[0] < rest[0] and abs(mid[1] - rest[1]) < 0.01
    assert "--midpoint" in app.choices.command_line()
    # Dragging the gizmos sets the same choices.
    app._heading_dragged(SimpleNamespace(wxyz=geometry.quat_from_heading((0.0, 1.0, 0.0))))
    assert app.choices.heading == (0.0, 1.0, 0.0)
    app._midpoint_dragged(SimpleNamespace(position=rest + [0.0, 0.0, 3.0]))
    assert "from the object" in app.error  # dragged far off: refused, shown
    assert app.apply(before) and app.choices == before and app.error is None


def test_bad_inputs_show_errors_and_the_app_keeps_working(app, ran, app_files):
    before = app.choices
    bad = app_files / "broken.obj"
    bad.write_text("this is not a mesh\nv 1 2\n")
    cases = [
        (lambda: app.load_object(path=str(bad)), "unreadable"),
        (lambda: app.upload("junk.stl", b"\x00\x01 not an stl"), "junk.stl"),
        (lambda: app.load_object(path=str(app_files / "missing.obj")), "does not exist"),
        (lambda: app.set_heading((0, 0, 0)), "non-zero"),
        (lambda: app.set_graspable({"part": []}), "empty_graspable"),
        (lambda: app.set_graspable({"part": ["spout"]}), "unknown part"),
        (lambda: app.set_midpoint((0.0, 0.0, 2.0)), "from the object"),
    ]
    for attempt, message in cases:
        assert attempt() is False
        assert message in app.error
        shown = app._gui["error"].content  # markdown: the message escaped
        assert page_text(message) in shown and app._gui["error"].visible
        assert app.choices == before  # nothing changed
    # Un-picking both parts of the mug is an empty graspable set too.
    assert app.toggle_part("body") and app.choices.graspable == {"part": ["handle"]}
    assert app.toggle_part("handle") is False and "empty_graspable" in app.error
    assert app.clear_graspable() and app.error is None and app.choices == before
    # Still working: the same run again gives the same motion.
    again = app.run()
    assert again is not None and app.error is None
    np.testing.assert_array_equal(again.motion["qpos"], ran[0].motion["qpos"])
