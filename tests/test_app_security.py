"""Every attack on the app that a web page (or anyone reaching its port) can make, refused.

A page that reaches the server can send any value for any control (viser checks neither
dropdown options nor number bounds), upload anything, and any web page the user has open can
open a WebSocket to 127.0.0.1. Each test sends one attack through `GraspApp`'s API (what the
page's callbacks call) or through a real WebSocket client, and checks that it is refused with
a clear message in the page, that no code ran (a module that writes a marker file when
imported), that nothing was written outside the upload folder, and that the app keeps working.
The shared ``app`` fixture (tests/app_fixtures.py) serves the procedural mug.
"""

from __future__ import annotations

import contextlib
import io
import json
import pathlib
import shutil
import sys
import urllib.error
import urllib.request
import zipfile

import msgspec
import numpy as np
import pytest
import trimesh
from app_fixtures import HEADING

from graspxl_jax.app.__main__ import main as app_main
from graspxl_jax.app.limits import PageError, code_block, page_overrides, page_text
from graspxl_jax.app.uploads import safe_name, save_upload
from graspxl_jax.errors import HandError

pytestmark = pytest.mark.xdist_group("app")


@pytest.fixture
def evil(tmp_path, monkeypatch):
    """An importable module ``evil_<id>`` that writes ``marker`` when imported: ``(name,
    marker)``; the test fails if anything imported it."""
    name = f"evil_{tmp_path.name.replace('-', '_')}"
    marker = tmp_path / "imported"
    (tmp_path / f"{name}.py").write_text(f"open({str(marker)!r}, 'w').write('ran')\nHAND = None\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    yield name, marker
    assert not marker.exists(), "the hostile module was imported"
    assert name not in sys.modules


def refused(app, attempt, message: str) -> None:
    """``attempt()`` returns False and the page's error line says ``message``; the committed
    choices are unchanged."""
    before = app.choices
    assert attempt() is False
    assert message in app.error, app.error
    assert app._gui["error"].visible and "Error:" in app._gui["error"].content
    assert app.choices == before


def still_works(app) -> None:
    """The next request goes through."""
    assert app.set_heading(HEADING), app.error
    assert app.error is None


def files_under(folder: pathlib.Path) -> set[pathlib.Path]:
    return {p for p in folder.rglob("*")}


# -- the hand: registered names only; module:ATTR only from a command line -------------------


def test_a_page_cannot_import_a_module_as_the_hand(app, evil):
    name, _ = evil
    refused(app, lambda: app.update(hand=f"{name}:HAND"), "unknown hand")
    refused(app, lambda: app.set_hand(f"{name}:HAND"), "unknown hand")
    refused(app, lambda: app.set_hand("os:path"), "unknown hand")
    still_works(app)


def test_the_page_dropdown_message_cannot_import_a_module(app, evil):
    """The attack as the page sends it: a real WebSocket client's GuiUpdateMessage for the
    hand dropdown with a value that is not one of its options."""
    from viser import _messages

    name, _ = evil
    with page_client(app) as ws:
        uuid = app._gui["hand"]._impl.uuid
        message = _messages.GuiUpdateMessage(uuid, {"value": f"{name}:HAND"})
        ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))
        wait_for(lambda: app.error is not None and "unknown hand" in app.error)
    assert app.choices.hand == "mano"
    assert app._gui["hand"].value == "mano"  # the page's control shows the committed hand again
    still_works(app)


def test_manifests_and_motion_files_never_import_a_hand(tmp_path, evil):
    """A policy's manifest and a saved motion's metadata name hands as data: a module:ATTR
    name there is refused unless a command line imported it."""
    from graspxl_jax import control
    from graspxl_jax.control.choice import shipped_policy_dir
    from graspxl_jax.rollout.run import simulator_for

    name, _ = evil
    policy = tmp_path / "policy"
    shutil.copytree(shipped_policy_dir("mano"), policy)
    manifest = policy / "graspxl_manifest.json"
    data = json.loads(manifest.read_text())
    data["identity"]["hand"] = data["identity"]["config"]["hand"] = f"{name}:HAND"
    manifest.write_text(json.dumps(data))
    with pytest.raises(HandError, match="imported only when a command line names it"):
        control.build("policy", None, policy)
    meta = {"controller": {"controller": "pd"}, "hand": f"{name}:HAND"}
    with pytest.raises(HandError, match="--hand"):
        simulator_for({"meta": meta, "qpos": np.zeros((1, 2, 3))})


def test_only_a_command_line_imports_a_hand(tmp_path, evil):
    """``--hand module:ATTR`` on a command line imports it (and only then): the app's CLI
    imports the module, then stops on its non-HandSpec attribute."""
    name, marker = evil
    assert app_main(["--hand", f"{name}:HAND", "--port", "0"]) == 2
    assert marker.read_text() == "ran"  # the user asked for it on the command line
    marker.unlink()
    sys.modules.pop(name)


# -- the controller and the --set box ---------------------------------------------------------


def test_the_policy_is_one_the_command_line_offered(app):
    refused(app, lambda: app.update(policy="/etc"), "was not given on the app's command line")
    refused(app, lambda: app.set_controller("policy /etc"), "unknown controller")
    assert app.set_controller("PD baseline") and app.choices.policy == "pd"
    assert app.set_controller("shipped policy (else PD baseline)")
    assert app.choices.policy is None
    still_works(app)


@pytest.mark.parametrize(
    "text, message",
    [
        ("--hand os:path --policy /etc --object-cache /tmp/x", "not flags"),
        ("env.episode.grasp_steps=60 --policy=/etc", "not flags"),
        ("reward.scales.midpoint=1", "the page may set only"),
        ("episode.grasp_steps", "the page may set only"),
        ("env.episode.grasp_steps=100000", "in [1, 500]"),
        ("env.episode.grasp_steps=1e3", "must be an integer"),
        ("env.episode.lift_height=nan", "must be a number in [0.0, 0.5]"),
        ("env.episode.lift_height=1e309", "finite number"),
        ("env.guidance.fingers=1", "true or false"),
        (" ".join(["env.episode.hold_steps=1"] * 40), "at most"),
    ],
)
def test_the_set_box_takes_allowlisted_key_values_only(app, text, message):
    refused(app, lambda: app.set_overrides(text), message)
    refused(app, lambda: app.update(overrides=tuple(text.split())), message)


def test_the_set_box_accepts_bounded_values(app):
    before = app.choices
    assert page_overrides("env.episode.lift_height=0.15 env.guidance.fingers=FALSE") == (
        "env.episode.lift_height=0.15",
        "env.guidance.fingers=False",
    )
    assert app.set_overrides(" ".join([*before.overrides, "env.episode.lift_height=0.15"]))
    assert app.choices.overrides[-1] == "env.episode.lift_height=0.15"
    assert app.apply(before) and app.choices == before


# -- numbers: capped on the server ------------------------------------------------------------


@pytest.mark.parametrize(
    "attempt, message",
    [
        (lambda app: app.update(num=10**6), "objectives K must be an integer in [1, 64]"),
        (lambda app: app.set_num("nan"), "objectives K"),
        (lambda app: app.set_num(2.5), "objectives K"),
        (lambda app: app.set_num(True), "objectives K"),
        (lambda app: app.set_seed(-1), "seed"),
        (lambda app: app.update(seed=2**80), "seed"),
        (lambda app: app.update(rotation=float("inf")), "rotation"),
        (lambda app: app.update(midpoint=(0.0, float("nan"), 0.5)), "midpoint"),
        (lambda app: app.update(heading=(1e300, 0, 0)), "heading"),
        (lambda app: app.update(backend="mjx"), "set by the app's command line"),
        (lambda app: app.update(threads=64), "set by the app's command line"),
        (lambda app: app.update(object_cache="/tmp/elsewhere"), "set by the app's command line"),
        (lambda app: app.update(object_name="../../etc/passwd"), "unknown built-in object"),
        (lambda app: app.set_graspable("[" * 30000), "at most"),
        (lambda app: app.set_mass(float("nan")), "object mass (kg)"),
        (lambda app: app.set_mass(1e9), "object mass (kg)"),
        (lambda app: app.set_mass(-0.2), "object mass (kg)"),
        (lambda app: app.set_mass("heavy"), "object mass (kg)"),
    ],
)
def test_numbers_and_fixed_settings_are_checked_on_the_server(app, attempt, message):
    refused(app, lambda: attempt(app), message)


def test_paint_radius_and_point_are_bounded(app):
    refused(app, lambda: app.paint((0, 0, float("nan"))), "point")
    refused(app, lambda: app.paint((0, 0, 0.5), radius=50.0), "paint radius")


# -- files: confined to the allowed folders ---------------------------------------------------


def test_page_paths_stay_inside_the_allowed_folders(app, app_files, tmp_path):
    outside = tmp_path / "secret.obj"  # tmp_path is not an allowed folder
    trimesh.creation.box((0.05, 0.05, 0.05)).export(outside)
    refused(app, lambda: app.load_object(path="/etc/passwd"), "outside the folders")
    refused(app, lambda: app.load_object(path=str(outside)), "outside the folders")
    escape = app_files / ".." / tmp_path.name / "secret.obj"
    refused(app, lambda: app.load_object(path=str(escape)), "outside the folders")
    link = app_files / "link.obj"  # inside an allowed folder, pointing outside
    link.symlink_to(outside)
    refused(app, lambda: app.load_object(path=str(link)), "outside the folders")
    gltf = app_files / "scene.gltf"
    gltf.write_text("{}")
    refused(app, lambda: app.load_object(path=str(gltf)), "the page takes")
    selector = tmp_path / "selector.json"
    selector.write_text('{"part": "handle"}')
    refused(app, lambda: app.set_graspable(str(selector)), "outside the folders")
    urdf = app_files / "absolute.urdf"
    urdf.write_text(
        f'<robot name="x"><link name="a"><visual><geometry><mesh filename="{outside}"/>'
        "</geometry></visual></link></robot>"
    )
    refused(app, lambda: app.load_object(path=str(urdf)), "mesh '" + str(outside))
    still_works(app)


# -- uploads ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "filename, message",
    [
        ("evil.py", "the page takes"),
        ("..", "not a usable file name"),
        ("", "not a usable file name"),
        (".hidden.obj", "not a usable file name"),
        ("payload.obj.sh", "the page takes"),
    ],
)
def test_uploads_check_the_name_before_writing(app, filename, message):
    before = files_under(app.uploads_dir)
    refused(app, lambda: app.upload(filename, b"print('hi')\n"), message)
    assert files_under(app.uploads_dir) == before  # nothing written


def test_upload_names_are_reduced_to_a_safe_basename(tmp_path):
    assert safe_name("../../etc/cron.d/x.obj") == "x.obj"
    assert safe_name("C:\\Users\\me\\mug.STL") == "mug.STL"
    assert safe_name("<img src=x onerror=alert(1)>.obj") == "_img_src_x_onerror_alert_1_.obj"
    path = save_upload(tmp_path, "../../evil.obj", b"v 0 0 0\n", 1000)
    assert path.parent.parent == tmp_path and path.name == "evil.obj"
    again = save_upload(tmp_path, "evil.obj", b"v 1 1 1\n", 1000)
    assert again.parent != path.parent  # one folder per upload: nothing overwritten
    assert path.read_bytes() == b"v 0 0 0\n"
    with pytest.raises(PageError, match="over"):
        save_upload(tmp_path, "big.obj", b"x" * 1001, 1000)
    with pytest.raises(PageError, match="empty"):
        save_upload(tmp_path, "empty.obj", b"", 1000)


def zip_bytes(members: dict[str, bytes], link: str | None = None) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
        if link is not None:
            info = zipfile.ZipInfo(link)
            info.external_attr = (0o120777 << 16) | 0
            z.writestr(info, "/etc/passwd")
    return buffer.getvalue()


def box_obj(size: float = 0.05) -> bytes:
    return trimesh.creation.box((size, size, 2 * size)).export(file_type="obj").encode()


URDF = (
    '<robot name="two"><link name="body"><collision><geometry><mesh filename="{a}"/>'
    "</geometry></collision></link>"
    '<link name="handle"><collision><origin xyz="0.045 0 0"/><geometry><mesh filename="{b}"/>'
    '</geometry></collision></link><joint name="j" type="fixed"><parent link="body"/>'
    '<child link="handle"/></joint></robot>'
)


@pytest.mark.parametrize(
    "members, link, message",
    [
        ({"../../escape.obj": b"v 0 0 0\n"}, None, "leaves it"),
        ({"/abs/escape.obj": b"v 0 0 0\n"}, None, "leaves it"),
        ({"a.urdf": b"<robot/>"}, "meshes/link.obj", "is a link"),
        ({"a.urdf": URDF.format(a="/etc/hosts", b="b.obj").encode()}, None, "not in the upload"),
        ({"a.urdf": b"<robot/>", "b.urdf": b"<robot/>"}, None, "one per zip"),
        ({"readme.txt": b"hi"}, None, "expected one .urdf"),
    ],
)
def test_zip_uploads_stay_in_their_folder(app, members, link, message, tmp_path):
    before = files_under(app.uploads_dir)
    refused(app, lambda: app.upload("object.zip", zip_bytes(members, link)), message)
    written = files_under(app.uploads_dir) - before
    root = app.uploads_dir.resolve()
    assert all(p.resolve().is_relative_to(root) for p in written)
    assert not any(p.name == "escape.obj" for p in written)
    assert not (tmp_path.parent / "escape.obj").exists()


def test_a_bare_urdf_upload_may_use_primitives_only(app):
    mesh_urdf = URDF.format(a="a.obj", b="b.obj").encode()
    refused(app, lambda: app.upload("object.urdf", mesh_urdf), "upload a .zip")


def test_a_zip_of_a_urdf_and_its_meshes_loads(app):
    before = app.choices
    members = {
        "mug/model.urdf": URDF.format(a="meshes/a.obj", b="package://meshes/b.obj").encode(),
        "mug/meshes/a.obj": box_obj(0.03),
        "mug/meshes/b.obj": box_obj(0.012),
        "mug/notes.py": b"raise SystemExit",  # skipped: not a mesh
    }
    assert app.upload("two part.zip", zip_bytes(members)), app.error
    path = pathlib.Path(app.choices.object_path)
    assert path.name == "model.urdf" and path.is_relative_to(app.uploads_dir.resolve())
    assert not list(app.uploads_dir.rglob("*.py"))
    assert set(app.prepared.geo.part_names) == {"body", "handle"}
    assert app.apply(before), app.error


# -- the upload cap while the bytes arrive (a real WebSocket client) ---------------------------


def test_uploads_are_capped_while_the_bytes_arrive(app):
    from viser import _messages

    button = app._gui["upload"]
    states = app.server.gui._current_file_upload_states
    with page_client(app) as ws:

        def send(message):
            ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))

        # Declared over the cap: dropped at the start, before any part is buffered.
        over = app.limits.max_upload_bytes + 1
        send(_messages.FileTransferStartUpload(button._impl.uuid, "t1", "big.obj", "", 2, over))
        wait_for(lambda: app.error is not None and "over 64 MiB" in app.error)
        send(_messages.FileTransferPart(button._impl.uuid, "t1", 0, b"x" * 1000))
        # A client that declares 10 bytes and sends more: dropped at the first part.
        send(_messages.FileTransferStartUpload(button._impl.uuid, "t2", "small.obj", "", 2, 10))
        send(_messages.FileTransferPart(button._impl.uuid, "t2", 0, b"x" * 100_000))
        wait_for(lambda: "more bytes than it declared" in (app.error or ""))
        # A name the page may not upload: dropped at the start.
        send(_messages.FileTransferStartUpload(button._impl.uuid, "t3", "x.py", "", 1, 5))
        wait_for(lambda: "x.py" in (app.error or ""))
        assert not states  # nothing buffered
    still_works(app)


# -- text in the page: escaped ----------------------------------------------------------------


def test_user_text_is_escaped_before_the_page_renders_it():
    hostile = "<img src=x onerror=alert(1)> **bold** [link](http://evil) `code`\n# title"
    text = page_text(hostile)
    assert "<" not in text and "**" not in text and "](" not in text
    assert "  \n" in text  # lines stay lines
    block = code_block("path ```\n<script>alert(1)</script>\n```` done")
    fence = block.splitlines()[0]
    assert set(fence) == {"`"} and len(fence) == 5 and block.endswith("\n" + fence)


def test_the_page_shows_hostile_text_as_text(app, app_files):
    """Headless Chromium: a file name that is HTML, in the error line and (as a loaded mesh) in
    the command box, whose code fence it tries to close, is shown as text; no element runs."""
    from browser import Browser, find_chromium

    binary = find_chromium()
    if binary is None:
        pytest.skip("no chromium on the PATH (apt-get install chromium; make sysdeps does)")
    before = app.choices
    html = "<img src=x onerror=window.pwned=1>"
    broken = app_files / f"{html}.obj"
    broken.write_text("not a mesh")
    fenced = app_files / f"a```{html}.obj"
    fenced.write_bytes(box_obj(0.03))
    with Browser(binary, (1200, 760)) as b:
        b.open(app.url)
        b.wait_for_text("Run")
        assert app.load_object(path=str(fenced)), app.error
        b.wait_for_text(f"a```{html}.obj")
        assert app.load_object(path=str(broken)) is False
        b.wait_for_text("Error:", f"{html}.obj")
        probe = b.call(
            "Runtime.evaluate",
            expression="[document.querySelectorAll('img[src=\"x\"]').length, typeof window.pwned]",
            returnByValue=True,
        )
        assert probe["result"]["value"] == [0, "undefined"]
    assert app.apply(before), app.error


# -- the connection: token, Origin, Host ------------------------------------------------------


def ws_url(app, token: str | None = None) -> str:
    base = f"ws://127.0.0.1:{app.server.get_port()}"
    return f"{base}/{app.guard.token if token is None else token}"


def connect(app, token: str | None = None, origin: str | None = "same", **kw):
    """A real WebSocket client of the app's server, as viser's page connects."""
    import viser
    from websockets.sync.client import connect as ws_connect

    if origin == "same":
        origin = f"http://127.0.0.1:{app.server.get_port()}"
    return ws_connect(
        ws_url(app, token),
        origin=origin,
        subprotocols=[f"viser-v{viser.__version__}"],
        open_timeout=10,
        **kw,
    )


@contextlib.contextmanager
def page_client(app):
    """`connect`, then what viser's page sends first (its camera): the server counts it as a
    client, whose GUI messages it handles, from then on."""
    from viser import _messages

    clients = len(app.server.get_clients())
    with connect(app) as ws:
        camera = _messages.ViewerCameraMessage(
            (1.0, 0.0, 0.0, 0.0), (0.5, 0.5, 0.5), 1.0, 0.01, 10.0, 480, 640, (0, 0, 0), (0, 0, 1)
        )
        ws.send(msgspec.msgpack.encode(camera.as_serializable_dict()))
        wait_for(lambda: len(app.server.get_clients()) > clients)
        yield ws


def wait_for(condition, timeout: float = 10.0) -> None:
    import time

    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


@pytest.mark.parametrize(
    "token, origin, headers, reason",
    [
        (None, "http://evil.example", {}, "foreign Origin"),
        (None, None, {}, "foreign Origin"),
        ("", "same", {}, "needs the access token"),
        ("wrong-token", "same", {}, "needs the access token"),
        (None, "same", {"Host": "rebind.example:8080"}, "not this machine's loopback"),
    ],
)
def test_websocket_refuses_foreign_origins_and_missing_tokens(app, token, origin, headers, reason):
    from websockets.exceptions import InvalidStatus

    with pytest.raises(InvalidStatus) as e:
        with connect(app, token, origin, additional_headers=headers):
            pass
    assert e.value.response.status_code == 403
    assert reason in e.value.response.body.decode()
    with connect(app) as ws:  # the page's own connection still works
        assert ws.recv(timeout=10)
    still_works(app)


def test_http_needs_the_token(app):
    base = f"http://127.0.0.1:{app.server.get_port()}"
    for path in ("/", "/index.html", "/wrong/", f"/{app.guard.token[:-1]}/"):
        with pytest.raises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(base + path, timeout=10)
        assert e.value.code == 403 and b"access token" in e.value.read()
    with urllib.request.urlopen(app.url, timeout=10) as r:
        assert r.status == 200 and b"<html" in r.read(2000).lower()


def test_no_share_tunnel_from_the_page(app):
    from viser import _messages

    handlers = app.server._websock_server._incoming_handlers
    assert not handlers.get(_messages.ShareUrlRequest)


def test_the_app_listens_beyond_loopback_only_when_told(capsys):
    assert app_main(["--host", "0.0.0.0"]) == 2
    assert "--expose" in capsys.readouterr().err
    from graspxl_jax.app import GraspApp
    from graspxl_jax.errors import GraspXLError

    with pytest.raises(GraspXLError, match="--expose"):
        GraspApp(host="192.0.2.1")
