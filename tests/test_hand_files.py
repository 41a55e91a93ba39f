"""``hands/<hand>/``: our own hands' MJCF files open in MuJoCo and are what the builders make
today (`graspxl_jax.hands.files`); a builder change without ``make hands`` fails here."""

import pathlib

import mujoco
import numpy as np
import pytest

from graspxl_jax.hands.files import OWN_HANDS
from graspxl_jax.hands.registry import hand_spec

HANDS_DIR = pathlib.Path(__file__).resolve().parents[1] / "hands"
FIELDS = (
    "body_pos", "body_quat", "body_mass", "body_inertia", "body_ipos", "jnt_type", "jnt_axis",
    "jnt_pos", "jnt_range", "dof_armature", "dof_damping", "geom_type", "geom_size",
    "geom_pos", "geom_quat", "geom_contype", "geom_conaffinity", "site_pos",
    "actuator_gainprm", "actuator_biasprm", "actuator_ctrlrange", "eq_type",
)  # fmt: skip
NAMED = {"body": "nbody", "joint": "njnt", "geom": "ngeom", "site": "nsite", "actuator": "nu"}


@pytest.mark.parametrize("name", OWN_HANDS)
def test_hand_files_are_the_builders_models(name):
    """The committed ``<hand>.xml`` compiles to the builder's model: the same names and, to
    the 6 significant digits `MjSpec.to_xml` writes, the same numbers (joint ranges in
    radians differ by up to 4e-6); ``scene.xml`` (the viewer's) loads with it."""
    path = HANDS_DIR / name / f"{name}.xml"
    hint = "regenerate with `make hands` (python -m graspxl_jax.hands --write-files hands)"
    assert path.is_file(), f"{path} is missing: {hint}"
    filed = mujoco.MjModel.from_xml_path(str(path))
    built = hand_spec(name).build().compile()
    for kind, count in NAMED.items():
        got = [getattr(filed, kind)(i).name for i in range(getattr(filed, count))]
        want = [getattr(built, kind)(i).name for i in range(getattr(built, count))]
        assert got == want, f"{name}: {kind} names differ; {hint}"
    for field in FIELDS:
        np.testing.assert_allclose(
            getattr(filed, field), getattr(built, field), rtol=1e-5, atol=1e-5,
            err_msg=f"{name}.{field}: {hint}",
        )  # fmt: skip
    # Joint equalities' polynomial (Faive's rolling joints); the XML parser fills the unused
    # weld torque scale (column 10) with its default 1 where the spec leaves 0.
    np.testing.assert_allclose(filed.eq_data[:, :5], built.eq_data[:, :5], atol=1e-5)
    scene = mujoco.MjModel.from_xml_path(str(HANDS_DIR / name / "scene.xml"))
    assert scene.nbody == built.nbody and scene.nu == built.nu
    data = mujoco.MjData(scene)
    mujoco.mj_step(scene, data)
    assert np.isfinite(data.qpos).all()
