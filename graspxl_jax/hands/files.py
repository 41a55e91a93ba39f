"""Our own hands (the MANO-topology capsule hand, Faive) as MJCF files under ``hands/``.

The builders in `graspxl_jax.hands.mano` and `graspxl_jax.hands.faive` are the source; these
files are what they write (`write_hand_files`, ``python -m graspxl_jax.hands --write-files
hands``), so that a user can open a hand in MuJoCo's viewer or diff two versions of it, and
`tests/test_hand_files.py` checks that the committed files still compile to the builders'
models. Menagerie hands are fetched, never copied here.

Layout per hand ``H``: ``hands/H/H.xml`` (the bare hand as its builder makes it: the palm
fixed in the world, no wrist joints; the env mounts it on the 6-DoF wrist) and
``hands/H/scene.xml`` (it included, with a light and a floor, for
``python -m mujoco.viewer --mjcf hands/H/scene.xml``).
"""

from __future__ import annotations

import pathlib
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from graspxl_jax.hands.registry import hand_spec

OWN_HANDS = ("mano", "faive")
"""The hands whose models are ours (builder code), written as files."""

_SCENE = """<!-- Written by `python -m graspxl_jax.hands --write-files hands` from the {name}
     builder (graspxl_jax/hands/{name}.py); open: python -m mujoco.viewer --mjcf scene.xml -->
<mujoco model="{name} scene">
  <include file="{name}.xml"/>
  <visual>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>
  <worldbody>
    <light pos="0.4 0.3 0.8" dir="-0.4 -0.3 -0.8" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" size="0.5 0.5 0.01" pos="0 0 -0.12" rgba="0.8 0.8 0.8 1"
          contype="0" conaffinity="0"/>
  </worldbody>
</mujoco>
"""

_HEADER = (
    "<!-- Written by `python -m graspxl_jax.hands --write-files hands` from the {name} builder "
    "(graspxl_jax/hands/{name}.py): edit the builder, not this file. -->\n"
)


def hand_xml(name: str) -> str:
    """The bare hand's MJCF text, as its builder makes it (with a header comment)."""
    spec = hand_spec(name).build()
    return _HEADER.format(name=name) + _with_inertials(spec, spec.to_xml())


def _with_inertials(spec: mujoco.MjSpec, text: str) -> str:
    """``text`` with the explicit inertials `MjSpec.to_xml` leaves out (mujoco 3.17 drops a
    body's ``<inertial>`` when its position is the body frame's origin: Faive's massless
    rolling-joint bodies)."""
    explicit = {b.name: b for b in spec.bodies if b.explicitinertial}
    if not explicit:
        return text
    root = ET.fromstring(text)
    for element in root.iter("body"):
        body = explicit.get(element.get("name"))
        if body is None or element.find("inertial") is not None:
            continue
        inertial = ET.Element(
            "inertial",
            pos=" ".join(f"{x:g}" for x in np.nan_to_num(body.ipos)),  # unset: NaN
            mass=f"{body.mass:g}",
            diaginertia=" ".join(f"{x:g}" for x in body.inertia),
        )
        element.insert(0, inertial)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def scene_xml(name: str) -> str:
    """The viewer scene's MJCF text: ``<name>.xml`` included, a light and a floor."""
    return _SCENE.format(name=name)


def write_hand_files(out: str | pathlib.Path, names=OWN_HANDS) -> list[pathlib.Path]:
    """Write ``<out>/<name>/<name>.xml`` and ``<out>/<name>/scene.xml`` for each hand.

    Returns:
      The paths written.
    """
    written = []
    for name in names:
        folder = pathlib.Path(out) / name
        folder.mkdir(parents=True, exist_ok=True)
        for path, text in (
            (folder / f"{name}.xml", hand_xml(name)),
            (folder / "scene.xml", scene_xml(name)),
        ):
            path.write_text(text)
            written.append(path)
    return written
