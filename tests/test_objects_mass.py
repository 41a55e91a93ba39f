"""Mass rules (issue 45): the shell rule on closed, hollow and open meshes, the paper's protocol,
a URDF's stated mass and the user's mass / density. Meshes are built here; one `prepare`."""

import dataclasses
import json

import numpy as np
import pytest
import trimesh

from graspxl_jax.objects import ObjectConfig, asset_id, load_mesh, prepare
from graspxl_jax.objects.cli import main
from graspxl_jax.objects.load import clean_mesh, from_parts
from graspxl_jax.objects.prepare import as_labelled_mesh, mass_properties, scaled

pytestmark = pytest.mark.xdist_group("objects")

WALL = ObjectConfig().wall_thickness
RHO = 1000.0


def _mass(source, config=None):
    """`prepare`'s mass properties of a source, without coacd: ``(props, mass_from)``."""
    config = config or ObjectConfig(apply_filter=False)
    mesh = clean_mesh(as_labelled_mesh(source))
    factor, _, _, surface, closed, reference, method = scaled(mesh, config)
    return mass_properties(config, mesh, surface, closed, reference, method, factor)


def _cup(r=0.04, h=0.1, wall=0.003, bottom=0.005, sections=128) -> trimesh.Trimesh:
    """A closed cup whose walls are modelled (as the procedural mug's body)."""
    profile = [(0, 0), (r, 0), (r, h), (r - wall, h), (r - wall, bottom), (0, bottom)]
    mesh = trimesh.creation.revolve(np.asarray(profile, float), sections=sections)
    mesh.fix_normals()
    return mesh


def _open_bowl(radius=0.06) -> trimesh.Trimesh:
    """A hemispherical sheet, open at the top, without thickness (as many CAD exports)."""
    sphere = trimesh.creation.icosphere(5, radius)
    keep = sphere.triangles_center[:, 2] < 0
    return trimesh.Trimesh(sphere.vertices, sphere.faces[keep], process=True)


def test_closed_mug_gets_the_mass_of_its_walls():
    r, h, wall, bottom = 0.04, 0.1, 0.003, 0.005
    props, mass_from = _mass(_cup(r, h, wall, bottom))
    shell_volume = np.pi * (r * r * h - (r - wall) ** 2 * (h - bottom))
    assert mass_from == "rule" and props.model == "solid"  # 3 mm walls: thinner than 4 mm
    assert props.mass == pytest.approx(RHO * shell_volume, rel=0.01)
    # The hull (what an open mug got before) is 4x heavier.
    assert props.mass < 0.3 * RHO * np.pi * r * r * h


@pytest.mark.parametrize("name", ["mug-0000", "bowl-0000"])
def test_procedural_mug_and_bowl_are_their_shells(name):
    """Their walls (4-6 and 3-6 mm) are modelled: the mass is that of the walls' volume, not of
    the hull (mug-0000: 0.20 kg, its hull 0.76 kg; bowl-0000: 0.13 kg)."""
    mesh = clean_mesh(as_labelled_mesh(f"procedural:{name}"))
    _, _, _, surface, closed, reference, method = scaled(mesh, ObjectConfig())
    props, _ = _mass(f"procedural:{name}")
    assert method == "union_of_parts" and props.mass == pytest.approx(RHO * reference.volume)
    assert props.mass < 0.3 * RHO * surface.convex_hull.volume


def test_open_bowl_is_a_sheet_of_the_wall_thickness():
    radius = 0.06
    bowl = _open_bowl(radius)
    props, _ = _mass(bowl)
    # The rim is closed (a dome), then hollowed: its own faces bear the wall, the lid does not.
    assert props.method == "mesh" and props.model == "hollow"
    assert props.mass == pytest.approx(RHO * bowl.area * WALL, rel=1e-6)
    assert props.mass == pytest.approx(RHO * 2 * np.pi * radius**2 * WALL, rel=0.02)
    assert props.mass < 0.25 * RHO * bowl.convex_hull.volume  # the old rule's: the dome's
    # The centre of mass: 3R/8 (the hollowed dome) to R/2 (a sheet) below the rim.
    assert -radius / 2 <= props.com[2] <= -3 * radius / 8


def test_open_sheet_that_cannot_be_closed():
    """A bowl sheet with a fin (an edge of three faces): no hole closing, the sheet rule."""
    radius = 0.06
    bowl = _open_bowl(radius)
    e = bowl.edges_unique[np.argmin(bowl.vertices[bowl.edges_unique].mean(axis=1)[:, 2])]
    fin = trimesh.Trimesh(
        np.vstack([bowl.vertices, bowl.vertices[e].mean(axis=0) - [0, 0, 1e-4]]),
        np.vstack([bowl.faces, [[e[0], e[1], len(bowl.vertices)]]]),
        process=False,
    )
    props, _ = _mass(fin)
    assert props.method == "convex_hull" and props.model == "sheet"
    assert props.mass == pytest.approx(RHO * fin.area * WALL, rel=1e-6)
    # A hemispherical sheet: centre of mass R/2 below the rim, I_axis = 2/3 m R^2.
    np.testing.assert_allclose(props.com, [0, 0, -radius / 2], atol=5e-3 * radius)
    i_axis = 2 / 3 * props.mass * radius**2
    assert np.min(np.abs(props.inertia - i_axis)) == pytest.approx(0, abs=0.02 * i_axis)


def test_nearly_closed_scan_uses_its_signed_volume():
    """A thick-walled cup that one non-manifold fin keeps from closing (as YCB's 065-d cups)."""
    cup = _cup()
    e = cup.edges_unique[0]
    fin = trimesh.Trimesh(
        np.vstack([cup.vertices, cup.vertices[e].mean(axis=0) + [0, 0, 1e-4]]),
        np.vstack([cup.faces, [[e[0], e[1], len(cup.vertices)]]]),
        process=False,
    )
    props, _ = _mass(fin)
    assert props.method == "surface"
    assert props.mass == pytest.approx(RHO * cup.volume, rel=0.01)


def test_closed_boxes_packaged_and_small():
    """A cracker-box-sized box is hollow (0.45 kg; YCB's weighs 0.41 kg, a solid one 2 kg);
    a 2 x 2 x 3 cm block is solid."""
    a, b, c = 0.06, 0.16, 0.21
    props, _ = _mass(trimesh.creation.box((a, b, c)))
    area = 2 * (a * b + a * c + b * c)
    assert props.model == "hollow" and props.mass == pytest.approx(RHO * area * WALL)
    assert 0.4 < props.mass < 0.5
    small, _ = _mass(trimesh.creation.box((0.02, 0.02, 0.03)))
    assert small.model == "solid" and small.mass == pytest.approx(RHO * 1.2e-5, rel=1e-6)


def test_hollow_sphere_has_the_thick_shell_inertia():
    radius = 0.05
    sphere = trimesh.creation.icosphere(5, radius)
    props, _ = _mass(sphere)
    assert props.model == "hollow" and props.mass == pytest.approx(RHO * sphere.area * WALL)
    s = (1 - sphere.area * WALL / sphere.volume) ** (1 / 3)  # inner radius / radius
    expected = 8 * np.pi / 15 * RHO * radius**5 * (1 - s**5)
    np.testing.assert_allclose(props.inertia, expected, rtol=0.01)
    assert props.mass == pytest.approx(RHO * 4 / 3 * np.pi * radius**3 * (1 - s**3), rel=0.01)


def test_paper_protocol_is_980_times_the_solid():
    paper = ObjectConfig(mass_rule="paper", apply_filter=False)
    box, _ = _mass(trimesh.creation.box((0.06, 0.16, 0.21)), paper)
    assert box.mass == pytest.approx(980.0 * 0.06 * 0.16 * 0.21, rel=1e-6)
    bowl = _open_bowl()
    props, _ = _mass(bowl, paper)  # the rim closed: a solid dome
    assert props.mass == pytest.approx(980.0 * props.volume, rel=1e-9)
    assert props.mass == pytest.approx(980.0 * bowl.convex_hull.volume, rel=0.02)


def _write_urdf(path, masses=(0.2, 0.1)):
    """Two box links (5 x 4 x 3 cm and 2 x 2 x 4 cm) with the given ``<inertial>`` masses."""
    inertial = [
        f'<inertial><mass value="{m}"/><inertia ixx="1" iyy="1" izz="0"/></inertial>'
        for m in masses
    ]
    path.write_text(
        f'<robot name="r"><link name="a">{inertial[0]}'
        '<collision><geometry><box size="0.05 0.04 0.03"/></geometry></collision></link>'
        f'<link name="b">{inertial[1]}'
        '<collision><geometry><box size="0.02 0.02 0.04"/></geometry></collision></link>'
        '<joint name="j" type="fixed"><parent link="a"/><child link="b"/>'
        '<origin xyz="0 0 0.035"/></joint></robot>'
    )
    return path


def test_urdf_inertial_mass_is_used(tmp_path):
    urdf = _write_urdf(tmp_path / "two.urdf")
    assert load_mesh(urdf).mass == pytest.approx(0.3)
    asset = prepare(urdf, cache_dir=tmp_path / "cache")
    rule, _ = _mass(urdf, ObjectConfig(source_mass=False))
    assert asset.mass == pytest.approx(0.3) and asset.meta["mass_from"] == "source"
    np.testing.assert_allclose(asset.inertia, rule.inertia * 0.3 / rule.mass, rtol=1e-5)
    # Scaled by the pipeline, the object keeps the stated density.
    half, _ = _mass(urdf, ObjectConfig(scale="0.5"))
    assert half.mass == pytest.approx(0.3 / 8)


def test_the_urdf_rule_joins_the_links_inertials(tmp_path):
    """``mass_rule="urdf"``: each link's mass, centre of mass (``<origin>``, turned with its
    ``rpy``) and inertia, joined by the parallel-axis rule, as the paper's simulator reads its
    objects; a link without a complete ``<inertial>`` takes the shell rule."""
    rpy = np.pi / 2  # link b's inertial turned 90 degrees about x: its iyy and izz swap
    tensor = '<inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.003"/>'
    urdf = tmp_path / "two.urdf"
    urdf.write_text(
        '<robot name="r"><link name="a"><inertial><origin xyz="0.01 0 0"/><mass value="0.3"/>'
        f"{tensor}</inertial>"
        '<collision><geometry><box size="0.05 0.04 0.03"/></geometry></collision></link>'
        f'<link name="b"><inertial><origin xyz="0 0 0.01" rpy="{rpy} 0 0"/><mass value="0.1"/>'
        f"{tensor}</inertial>"
        '<collision><geometry><box size="0.02 0.02 0.04"/></geometry></collision></link>'
        '<joint name="j" type="fixed"><parent link="a"/><child link="b"/>'
        '<origin xyz="0 0 0.035"/></joint></robot>'
    )
    ca, cb = np.array([0.01, 0, 0]), np.array([0, 0, 0.045])
    com = (0.3 * ca + 0.1 * cb) / 0.4
    want = np.diag([0.001, 0.002, 0.003]) + np.diag([0.001, 0.003, 0.002])
    for m, c in ((0.3, ca), (0.1, cb)):
        d = c - com
        want += m * (d @ d * np.eye(3) - np.outer(d, d))
    mass, got_com, got = load_mesh(urdf).inertial
    assert mass == pytest.approx(0.4)
    np.testing.assert_allclose(got_com, com, atol=1e-12)
    np.testing.assert_allclose(got, want, atol=1e-12)
    props, mass_from = _mass(urdf, ObjectConfig(mass_rule="urdf"))
    assert mass_from == "source" and props.model == "urdf" and props.mass == pytest.approx(0.4)
    np.testing.assert_allclose(props.com, com, atol=1e-9)
    np.testing.assert_allclose(np.sort(props.inertia), np.sort(np.linalg.eigvalsh(want)))
    half, _ = _mass(urdf, ObjectConfig(mass_rule="urdf", scale="0.5"))
    assert half.mass == pytest.approx(0.4 / 8) and half.com == pytest.approx(com / 2)
    # The shell rule's distribution for a URDF without the inertia values.
    props, mass_from = _mass(_write_urdf(tmp_path / "bare.urdf"), ObjectConfig(mass_rule="urdf"))
    assert load_mesh(tmp_path / "bare.urdf").inertial is None
    assert props.model != "urdf" and mass_from == "source" and props.mass == pytest.approx(0.3)


def test_user_mass_and_density_win(tmp_path):
    urdf = _write_urdf(tmp_path / "two.urdf")
    props, mass_from = _mass(urdf, ObjectConfig(mass=0.5))
    assert mass_from == "mass" and props.mass == pytest.approx(0.5)
    rule, _ = _mass(urdf, ObjectConfig(source_mass=False))
    dense, mass_from = _mass(urdf, ObjectConfig(density=500.0))
    assert mass_from == "density" and dense.mass == pytest.approx(rule.mass / 2)
    box = trimesh.creation.box((0.06, 0.16, 0.21))
    props, mass_from = _mass(box, ObjectConfig(mass=0.41))
    assert mass_from == "mass" and props.mass == pytest.approx(0.41)
    with pytest.raises(ValueError, match="mass"):
        ObjectConfig(mass=-1.0)
    with pytest.raises(ValueError, match="mass_rule"):
        ObjectConfig(mass_rule="water")


def test_the_cache_key_follows_the_mass_rule():
    mesh = from_parts({"mesh": trimesh.creation.box((0.05, 0.04, 0.03))}, "box")
    keys = {
        asset_id(mesh, config, None)
        for config in (
            ObjectConfig(),
            ObjectConfig(mass_rule="paper"),
            ObjectConfig(mass_rule="urdf"),
            ObjectConfig(density=700.0),
            ObjectConfig(mass=0.2),
            ObjectConfig(wall_thickness=0.002),
        )
    }
    assert len(keys) == 6


def test_cli_mass_flag(tmp_path):
    trimesh.creation.box((0.05, 0.04, 0.03)).export(tmp_path / "box.stl")
    args = [str(tmp_path / "box.stl"), "--out", str(tmp_path / "out"), "--jobs", "1"]
    assert main(["prepare", *args, "--mass", "0.25", "--cache-dir", str(tmp_path), "--quiet"]) == 0
    line = json.loads((tmp_path / "out" / "manifest.jsonl").read_text())
    assert line["status"] == "ok" and line["mass_kg"] == pytest.approx(0.25)


def test_a_tensor_no_body_can_have_falls_back_to_the_mass_over_the_surface(monkeypatch, tmp_path):
    """Two parts of the paper's PartNet test set (a mug's body and handle: a surface whose
    signed volume nearly cancels) gave moments (0, 0, 0.0019), which the scene refuses. The
    pipeline then spreads the same mass over the surface, and the cache prepares such an asset
    again rather than hand it out."""
    from graspxl_jax.objects import physics
    from graspxl_jax.objects.cache import ObjectCache

    assert physics.plausible_inertia([1.0, 1.0, 1.5])
    for bad in ([0.0, 0.0, 1.0], [1.0, 1.0, 2.5], [1.0, np.nan, 1.0], [-1.0, 1.0, 1.0]):
        assert not physics.plausible_inertia(bad)
    good, _ = _mass(_cup())
    real = physics.shell_mass_properties

    def broken(*args, **kwargs):
        return dataclasses.replace(real(*args, **kwargs), inertia=np.array([0.0, 0.0, 1e-3]))

    monkeypatch.setattr(physics, "shell_mass_properties", broken)
    props, _ = _mass(_cup())
    assert props.model == "sheet" and physics.plausible_inertia(props.inertia)
    assert props.mass == pytest.approx(good.mass)
    monkeypatch.undo()

    box = tmp_path / "box.obj"
    trimesh.creation.box((0.05, 0.05, 0.05)).export(box)
    asset = prepare(str(box), ObjectConfig(), cache_dir=tmp_path / "cache")
    cache = ObjectCache(tmp_path / "cache")
    assert cache.get(asset.id) is not None
    cache.put(dataclasses.replace(asset, inertia=np.array([0.0, 0.0, 1e-4], np.float32)))
    assert cache.get(asset.id) is None
