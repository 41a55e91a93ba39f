"""``python -m graspxl_jax.hands [--json] [--render DIR] [--write-files DIR]``: the hand table
(and pictures); ``--write-files hands`` rewrites our own hands' MJCF files (`hands.files`)."""

from __future__ import annotations

import collections
import json
import pathlib
import sys

import mujoco

from graspxl_jax.cli import fail
from graspxl_jax.errors import HandError
from graspxl_jax.hands.registry import HANDS, load_hand
from graspxl_jax.hands.spec import HAND_PREFIX, WRIST_JOINTS
from graspxl_jax.options import Options, frozen, option

_DOF = {0: 6, 1: 3, 2: 1, 3: 1}  # free, ball, slide, hinge


@frozen
class HandsOptions(Options):
    """The hands command's options."""

    PROG = "python -m graspxl_jax.hands"

    json: bool = option(False, help="print a JSON list instead")
    render: str | None = option(None, metavar="DIR", help="also write <DIR>/<hand>.png")
    write_files: str | None = option(
        None,
        metavar="DIR",
        help="write DIR/<hand>/<hand>.xml and scene.xml of our own hands (mano, faive), and stop",
    )
    hands: tuple[str, ...] = option(
        default_factory=lambda: tuple(HANDS),
        positional=True,
        nargs="*",
        help="hands (default: all)",
    )


def describe(name: str) -> dict:
    """One row of the hand table: DoF, actuators, links and collision geoms of a hand."""
    hand = load_hand(name)
    model = hand.compile()
    wrist = {model.joint(j).id for j in WRIST_JOINTS}
    finger_joints = [j for j in range(model.njnt) if j not in wrist]
    wrist_act = {model.actuator(f"act_{j}").id for j in WRIST_JOINTS}
    geoms = collections.Counter(
        mujoco.mjtGeom(model.geom_type[g]).name.removeprefix("mjGEOM_").lower()
        for g in range(model.ngeom)
        if model.geom_contype[g] or model.geom_conaffinity[g]
    )
    hull = [
        int(model.mesh_vertnum[model.geom_dataid[g]])
        for g in range(model.ngeom)
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH
        and (model.geom_contype[g] or model.geom_conaffinity[g])
    ]
    return dict(
        name=name,
        finger_dof=sum(_DOF[int(model.jnt_type[j])] for j in finger_joints),
        wrist_dof=len(wrist),
        n_actuators=int(model.nu),
        finger_actuators=int(model.nu) - len(wrist_act),
        n_links=len(hand.info.links),
        n_fingertips=len(hand.info.fingertips),
        collision_geoms=dict(sorted(geoms.items())),
        max_hull_vertices=max(hull, default=0),
        source=hand.info.source,
        licence=hand.info.licence,
    )


def render_open_pose(name: str, path: pathlib.Path, size: int = 360) -> None:
    """Write a PNG of the hand at its open pose, fingertip and midpoint sites shown."""
    import mediapy

    from graspxl_jax.render import framing_camera, render_frames

    hand = load_hand(name)
    spec = hand.spec
    spec.worldbody.add_light(pos=[0.4, 0.3, 0.8], dir=[-0.4, -0.3, -0.8], diffuse=[0.9] * 3)
    spec.worldbody.add_light(pos=[-0.4, -0.3, 0.6], dir=[0.4, 0.3, -0.6], diffuse=[0.5] * 3)
    spec.visual.headlight.ambient = [0.4, 0.4, 0.4]
    model = spec.compile()
    data = mujoco.MjData(model)
    for joint, angle in hand.info.open_pose:
        data.qpos[model.jnt_qposadr[model.joint(HAND_PREFIX + joint).id]] = angle
    mujoco.mj_forward(model, data)
    cam = framing_camera(data.xpos[1:], azimuth=160.0, elevation=-20.0)
    image = render_frames(model, data.qpos[None], size, size, cam)[0]
    mediapy.write_image(path, image)


def main(argv: list[str] | None = None) -> int:
    """Print the hand table (or JSON); returns the exit status (2 on a HandError)."""
    args = HandsOptions.parse(argv)
    if args.write_files:
        from graspxl_jax.hands.files import write_hand_files

        for path in write_hand_files(args.write_files):
            print(path)
        return 0
    try:
        rows = [describe(n) for n in args.hands]
        if args.render:
            out = pathlib.Path(args.render)
            out.mkdir(parents=True, exist_ok=True)
            for n in args.hands:
                render_open_pose(n, out / f"{n}.png")
    except HandError as e:
        return fail(e)
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    cols = ["name", "finger_dof", "wrist_dof", "n_actuators", "n_links", "max_hull_vertices"]
    print(" | ".join(f"{c:>17s}" for c in [*cols, "collision geoms"]) + " | source (licence)")
    for r in rows:
        geoms = " ".join(f"{k}:{v}" for k, v in r["collision_geoms"].items())
        cells = [f"{r[c]!s:>17s}" for c in cols] + [f"{geoms:>17s}"]
        print(" | ".join(cells) + f" | {r['source']} ({r['licence']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
