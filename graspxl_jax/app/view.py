"""What the page draws in its 3D scene (viser): table, object parts and areas, convex pieces,
objective arrows and markers, and the hand of a motion frame.

Every function takes the `viser.SceneApi` and plain arrays; nothing here holds app state.
Colours: graspable faces green, non-graspable red, convex pieces in a palette.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import trimesh

from graspxl_jax.app import geometry
from graspxl_jax.objects.asset import ObjectAsset

GRASPABLE = (70, 180, 90)
NON_GRASPABLE = (215, 85, 75)
HEADING = (245, 170, 20)
SAMPLED = (120, 120, 230)
MIDPOINT = (30, 110, 230)
HAND = (235, 200, 170)
START_HAND = (150, 190, 235)
PALETTE = np.array(
    [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [127, 127, 127],
        [188, 189, 34],
        [23, 190, 207],
    ]
)
ARROW_LENGTH = 0.15
"""Length of a heading arrow (m)."""


@dataclasses.dataclass(frozen=True)
class ObjectGeometry:
    """The object as the page shows it, object frame.

    Attributes:
      mesh: the source mesh, scaled and centred (`graspxl_jax.rollout.export.object_mesh`).
      face_part: ``(m,)`` part index per face; part_names: the names.
      face_graspable: ``(m,)`` bool, the label of the nearest surface sample.
      pieces: the convex pieces as hull meshes.
    """

    mesh: trimesh.Trimesh
    face_part: np.ndarray
    part_names: tuple[str, ...]
    face_graspable: np.ndarray
    pieces: tuple[trimesh.Trimesh, ...]


def object_geometry(asset: ObjectAsset) -> ObjectGeometry:
    """The page's `ObjectGeometry` of a prepared asset (parts from its source mesh when it can
    be read again, else one part of the pieces' union)."""
    from graspxl_jax.objects.prepare import as_labelled_mesh
    from graspxl_jax.rollout.export import object_mesh

    mesh = object_mesh(asset)
    names = tuple(asset.meta.get("part_names") or ("mesh",))
    face_part = np.zeros(len(mesh.faces), np.int32)
    try:
        src = as_labelled_mesh(asset.meta["source"])
        if len(src.faces) == len(mesh.faces):
            face_part, names = np.asarray(src.face_part, np.int32), tuple(src.part_names)
    except Exception:  # the source moved: one part
        names = ("mesh",)
    labels = geometry.face_labels(mesh, asset.points, asset.point_graspable)
    pieces = tuple(trimesh.convex.convex_hull(np.asarray(p, np.float64)) for p in asset.pieces)
    return ObjectGeometry(mesh, face_part, names, labels, pieces)


def draw_table(scene, top: float = 0.5, half: float = 0.4) -> None:
    """The table top (grey slab), a floor grid, and the lights: viser's default lights and a
    hemisphere light, no environment map (its images come from a CDN, which a machine
    offline cannot reach; the page then looked washed out)."""
    scene.configure_environment_map(None)
    scene.add_light_hemisphere(
        "/light", sky_color=(255, 255, 255), ground_color=(120, 120, 130), intensity=1.2
    )
    scene.add_box(
        "/table",
        dimensions=(2 * half, 2 * half, 0.02),
        color=(200, 200, 205),
        position=(0.0, 0.0, top - 0.01),
        cast_shadow=False,
    )
    scene.add_grid("/floor", width=3.0, height=3.0, cell_size=0.1, position=(0.0, 0.0, 0.0))


def draw_object(scene, geo: ObjectGeometry, on_click, show_pieces: bool, show_points=None):
    """The object under ``/object`` (a frame: set its pose to move it): one clickable mesh per
    part and label, the convex pieces (``/object/pieces``), and surface samples.

    Args:
      scene: `viser.SceneApi`.
      geo: `object_geometry`.
      on_click: ``(event, part index) -> None`` for clicks on the object.
      show_pieces: show the convex pieces.
      show_points: ``(points (N, 3), graspable (N,))`` to draw as a point cloud, or None.

    Returns:
      ``(frame handle, pieces frame handle)``.
    """
    frame = scene.add_frame("/object", show_axes=False)
    for p, _name in enumerate(geo.part_names):
        for label, color in ((True, GRASPABLE), (False, NON_GRASPABLE)):
            faces = np.flatnonzero((geo.face_part == p) & (geo.face_graspable == label))
            if not len(faces):
                continue
            sub = geo.mesh.submesh([faces], append=True)
            handle = scene.add_mesh_simple(
                f"/object/part{p}_{'g' if label else 'n'}",
                vertices=np.asarray(sub.vertices, np.float32),
                faces=np.asarray(sub.faces, np.uint32),
                color=color,
                side="double",
            )
            handle.on_click(lambda event, p=p: on_click(event, p))
    pieces = scene.add_frame("/object/pieces", show_axes=False, visible=show_pieces)
    for i, hull in enumerate(geo.pieces):
        scene.add_mesh_simple(
            f"/object/pieces/{i}",
            vertices=np.asarray(hull.vertices, np.float32),
            faces=np.asarray(hull.faces, np.uint32),
            color=tuple(int(c) for c in PALETTE[i % len(PALETTE)]),
            opacity=0.55,
            flat_shading=True,
        )
    if show_points is not None:
        points, labels = show_points
        colors = np.where(np.asarray(labels, bool)[:, None], GRASPABLE, NON_GRASPABLE)
        scene.add_point_cloud(
            "/object/points",
            points=np.asarray(points, np.float32),
            colors=colors.astype(np.uint8),
            point_size=0.003,
        )
    return frame, pieces


def arrow_points(heading, target) -> np.ndarray:
    """``(1, 2, 3)`` tail and tip of the arrow of ``heading (3,)`` towards ``target (3,)``."""
    h = np.asarray(heading, np.float64)
    h = h / np.linalg.norm(h)
    tip = np.asarray(target, np.float64) - 0.015 * h
    return np.stack([tip - ARROW_LENGTH * h, tip])[None]


def draw_sampled(scene, headings: np.ndarray | None, targets: np.ndarray | None) -> None:
    """Arrows of the K sampled objectives under ``/sampled`` (None: remove them)."""
    scene.remove_by_name("/sampled")
    if headings is None:
        return
    scene.add_frame("/sampled", show_axes=False)
    for k, (h, t) in enumerate(zip(headings, targets, strict=True)):
        scene.add_arrows(
            f"/sampled/{k}",
            arrow_points(h, t),
            SAMPLED,
            shaft_radius=0.004,
            head_radius=0.009,
            head_length=0.02,
        )


def draw_heading_gizmo(scene, on_update):
    """The heading arrow on a rotation gizmo (``/heading``): the arrow lies along the gizmo's
    +x and ends at its origin; place the gizmo on the target point, turned by
    `geometry.quat_from_heading`. ``on_update(handle)`` runs when a drag ends."""
    gizmo = scene.add_transform_controls(
        "/heading",
        scale=0.1,
        disable_axes=True,
        disable_sliders=True,
        depth_test=False,
        line_width=2.0,
    )
    draw_heading_arrow(scene, 0.0)

    @gizmo.on_update
    def _(event):
        if getattr(event, "phase", "end") == "end":
            on_update(gizmo)

    return gizmo


def draw_heading_arrow(scene, gap: float) -> None:
    """The heading arrow in the gizmo's frame: along +x, its tip ``gap`` (m) plus 5 mm before
    the gizmo's origin (the target point), where the approach meets the surface."""
    tip = -(gap + 0.005) * geometry.ARROW_AXIS
    tail = tip - ARROW_LENGTH * geometry.ARROW_AXIS
    scene.add_arrows(
        "/heading/arrow",
        np.stack([tail, tip])[None],
        HEADING,
        shaft_radius=0.005,
        head_radius=0.012,
        head_length=0.03,
    )


def draw_midpoint_gizmo(scene, on_update):
    """The midpoint marker on a translation gizmo (``/midpoint``); ``on_update(handle)`` runs
    when a drag ends."""
    gizmo = scene.add_transform_controls(
        "/midpoint",
        scale=0.06,
        disable_rotations=True,
        depth_test=False,
        line_width=1.5,
    )
    scene.add_icosphere("/midpoint/marker", radius=0.006, color=MIDPOINT)

    @gizmo.on_update
    def _(event):
        if getattr(event, "phase", "end") == "end":
            on_update(gizmo)

    return gizmo


def draw_hand(
    scene, meshes: dict[int, trimesh.Trimesh], root: str = "/hand", poses=None
) -> dict[int, object]:
    """The hand's bodies under ``<root>/<body id>``: the motion's hand (``/hand``, hidden until
    a frame is shown), or the start pose's (``/start``, translucent blue, posed by ``poses``
    ``(B, 7)``)."""
    start = poses is not None
    scene.add_frame(root, show_axes=False)
    handles = {}
    for i, (b, mesh) in enumerate(meshes.items()):
        handles[b] = scene.add_mesh_simple(
            f"{root}/{b}",
            vertices=np.asarray(mesh.vertices, np.float32),
            faces=np.asarray(mesh.faces, np.uint32),
            color=START_HAND if start else HAND,
            opacity=0.45 if start else None,
            cast_shadow=not start,
            visible=start,
            position=poses[i, :3] if start else (0.0, 0.0, 0.0),
            wxyz=poses[i, 3:] if start else (1.0, 0.0, 0.0, 0.0),
        )
    return handles


def show_frame(server, handles: dict, poses: np.ndarray, object_frame, object_pose) -> None:
    """Pose the hand bodies (``poses (B, 7)`` in ``handles`` order) and the object
    (``object_pose (7,)``) in one batch of messages."""
    with server.atomic():
        for handle, pose in zip(handles.values(), poses, strict=True):
            handle.position, handle.wxyz = pose[:3], pose[3:]
            handle.visible = True
        object_frame.position, object_frame.wxyz = object_pose[:3], object_pose[3:]
