"""Load any mesh trimesh reads, or a URDF pointing at meshes, into one part-labelled mesh.

Scene parts (glTF nodes, OBJ ``o``/``g`` groups, URDF links) are merged into one triangle soup
that keeps, per face, the index of the part it came from. Watertightness is not required.
"""

from __future__ import annotations

import dataclasses
import hashlib
import pathlib
import re
import xml.etree.ElementTree as ET

import numpy as np
import trimesh

from graspxl_jax.objects.errors import ObjectError

MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb", ".gltf")
"""File types `load_mesh` reads as meshes (plus ``.urdf``)."""


@dataclasses.dataclass(frozen=True)
class LabelledMesh:
    """A triangle mesh whose faces remember their part.

    Attributes:
      vertices: ``(n, 3)`` float64, in the source's units and frame.
      faces: ``(m, 3)`` int64 vertex indices.
      face_part: ``(m,)`` int32 index into ``part_names``.
      part_names: one name per part (``("mesh",)`` for a plain single mesh).
      name: human name (file stem, or procedural family and seed).
      digest: sha256 hex of the bytes that defined the mesh.
      face_label: ``(m,)`` bool graspable label per face, or None (not given).
      mass: kg the source states (a URDF's ``<inertial><mass>``, summed over its links), or
        None.
      inertial: a URDF's links' ``<inertial>`` joined as one rigid body, in the source frame:
        ``(mass, com (3,), inertia (3, 3) about com)``, or None (not a URDF, or a link
        without a complete ``<inertial>``).
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_part: np.ndarray
    part_names: tuple[str, ...]
    name: str
    digest: str
    face_label: np.ndarray | None = None
    mass: float | None = None
    inertial: tuple[float, np.ndarray, np.ndarray] | None = None

    @property
    def extents(self) -> np.ndarray:
        """``(3,)`` axis-aligned bounding-box size."""
        return np.ptp(self.vertices, axis=0)

    def to_trimesh(self) -> trimesh.Trimesh:
        """The geometry as a `trimesh.Trimesh` (no processing, same vertex and face order)."""
        return trimesh.Trimesh(self.vertices, self.faces, process=False)

    def with_labels(self, labels: np.ndarray) -> LabelledMesh:
        """Attach graspable labels given per face ``(m,)`` or per vertex ``(n,)``.

        A face is graspable when at least two of its three vertices are.

        Raises:
          ObjectError: ``bad_labels`` when the length matches neither faces nor vertices.
        """
        labels = np.asarray(labels).astype(bool).ravel()
        if len(labels) == len(self.faces):
            face_label = labels
        elif len(labels) == len(self.vertices):
            face_label = labels[self.faces].sum(axis=1) >= 2
        else:
            raise ObjectError(
                "bad_labels",
                f"{len(labels)} labels match neither the {len(self.faces)} faces nor the "
                f"{len(self.vertices)} vertices of {self.name}",
            )
        return dataclasses.replace(self, face_label=face_label)


def from_parts(parts: dict[str, trimesh.Trimesh], name: str, digest: str | None = None):
    """Merge named trimesh parts into one `LabelledMesh` (digest from the geometry if None)."""
    verts, faces, face_part, offset = [], [], [], 0
    for i, mesh in enumerate(parts.values()):
        verts.append(np.asarray(mesh.vertices, np.float64))
        faces.append(np.asarray(mesh.faces, np.int64) + offset)
        face_part.append(np.full(len(mesh.faces), i, np.int32))
        offset += len(mesh.vertices)
    if not verts:
        raise ObjectError("empty_mesh", f"{name}: no triangles found")
    vertices, faces = np.concatenate(verts), np.concatenate(faces)
    if digest is None:
        h = hashlib.sha256()
        for part, mesh in parts.items():
            h.update(part.encode())
            h.update(np.ascontiguousarray(mesh.vertices, np.float64).tobytes())
            h.update(np.ascontiguousarray(mesh.faces, np.int64).tobytes())
        digest = h.hexdigest()
    return LabelledMesh(vertices, faces, np.concatenate(face_part), tuple(parts), name, digest)


def load_mesh(path: str | pathlib.Path, clean: bool = True) -> LabelledMesh:
    """Read a mesh file or a URDF into one `LabelledMesh`.

    Args:
      path: ``.obj .stl .ply .off .glb .gltf`` or ``.urdf`` (collision meshes, else visual ones,
        and box / cylinder / sphere primitives, posed by the joint tree at zero angles).
      clean: merge duplicate vertices and drop degenerate faces (see `clean_mesh`).

    Raises:
      ObjectError: ``missing_file``, ``empty_file``, ``unsupported_format``, ``unreadable``,
        ``missing_mesh`` (URDF), ``empty_mesh``, ``bad_vertices``.
    """
    path = pathlib.Path(path)
    if not path.is_file():
        raise ObjectError("missing_file", f"{path} does not exist")
    if path.stat().st_size == 0:
        raise ObjectError("empty_file", f"{path} is empty (0 bytes)")
    suffix = path.suffix.lower()
    if suffix == ".urdf":
        mesh = _load_urdf(path)
    elif suffix in MESH_SUFFIXES:
        parts = _read_parts(path)
        name = path.parent.name if path.stem == "model" else path.stem  # scanned layout
        mesh = from_parts(parts, name, _digest([path]))
    else:
        raise ObjectError(
            "unsupported_format", f"{path}: expected one of {MESH_SUFFIXES + ('.urdf',)}"
        )
    return clean_mesh(mesh) if clean else mesh


def clean_mesh(mesh: LabelledMesh) -> LabelledMesh:
    """Merge duplicate vertices, drop degenerate and repeated faces and unused vertices.

    Raises:
      ObjectError: ``bad_vertices`` (NaN / inf / bad indices) or ``empty_mesh``.
    """
    v, f = mesh.vertices, mesh.faces
    if len(v) == 0 or len(f) == 0:
        raise ObjectError("empty_mesh", f"{mesh.name}: no triangles")
    if not np.isfinite(v).all():
        bad = int((~np.isfinite(v)).any(axis=1).sum())
        raise ObjectError("bad_vertices", f"{mesh.name}: {bad} vertices are NaN or infinite")
    if f.min() < 0 or f.max() >= len(v):
        raise ObjectError("bad_vertices", f"{mesh.name}: face indices outside the vertex list")
    # Merge vertices closer than 1e-9 of the object size (texture seams split them).
    quantum = 1e-9 * max(float(np.ptp(v, axis=0).max()), 1e-12)
    _, first, inverse = np.unique(
        np.round(v / quantum).astype(np.int64), axis=0, return_index=True, return_inverse=True
    )
    f = inverse.reshape(-1)[f]
    v = v[first]
    # Drop faces with repeated corners, zero area, or that repeat another face.
    area2 = np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    keep = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
    keep &= area2 > (quantum * 1e3) ** 2
    _, unique_faces = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
    keep &= np.isin(np.arange(len(f)), unique_faces)
    if not keep.any():
        raise ObjectError("empty_mesh", f"{mesh.name}: every face is degenerate")
    f = f[keep]
    used, f = np.unique(f, return_inverse=True)
    return dataclasses.replace(
        mesh,
        vertices=v[used],
        faces=f.reshape(-1, 3).astype(np.int64),
        face_part=mesh.face_part[keep],
        face_label=None if mesh.face_label is None else mesh.face_label[keep],
    )


def _digest(paths: list[pathlib.Path]) -> str:
    h = hashlib.sha256()
    for p in paths:
        h.update(p.read_bytes())
    return h.hexdigest()


def _read_parts(path: pathlib.Path) -> dict[str, trimesh.Trimesh]:
    """Named triangle meshes of one file, posed in the file's frame."""
    if path.suffix.lower() == ".obj":
        groups = _obj_groups(path)
        if groups is not None:
            return groups
    try:
        loaded = trimesh.load(str(path), process=False)
    except Exception as e:  # trimesh raises many types on bad files
        raise ObjectError("unreadable", f"{path}: {type(e).__name__}: {e}") from e
    if isinstance(loaded, trimesh.Trimesh):
        return {"mesh": loaded}
    if isinstance(loaded, trimesh.Scene):
        parts = {}
        for node in loaded.graph.nodes_geometry:
            transform, geom_name = loaded.graph[node]
            geom = loaded.geometry[geom_name]
            if isinstance(geom, trimesh.Trimesh) and len(geom.faces):
                parts[node] = trimesh.Trimesh(geom.vertices, geom.faces, process=False)
                parts[node].apply_transform(transform)
        if parts:
            return parts
    raise ObjectError("unreadable", f"{path}: no triangle mesh inside ({type(loaded).__name__})")


_OBJ_FACE = re.compile(r"^f\s")


def _obj_groups(path: pathlib.Path) -> dict[str, trimesh.Trimesh] | None:
    """Split an OBJ by its ``o`` / ``g`` names, or None when it has fewer than two."""
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError as e:
        raise ObjectError("unreadable", f"{path}: {e}") from e
    names = {
        ln.split(maxsplit=1)[1].strip() for ln in lines if ln[:2] in ("o ", "g ") and ln[2:].strip()
    }
    if len(names) < 2:
        return None
    verts, group, faces = [], "mesh", {}
    try:
        for ln in lines:
            if ln.startswith("v "):
                verts.append([float(x) for x in ln.split()[1:4]])
            elif ln[:2] in ("o ", "g ") and ln[2:].strip():
                group = ln[2:].strip()
            elif _OBJ_FACE.match(ln):
                idx = [int(tok.split("/")[0]) for tok in ln.split()[1:]]
                idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
                faces.setdefault(group, []).extend(
                    [idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1)
                )
    except (ValueError, IndexError) as e:
        raise ObjectError("unreadable", f"{path}: malformed OBJ line: {e}") from e
    v = np.asarray(verts, np.float64).reshape(-1, 3)
    return {
        name: trimesh.Trimesh(v, np.asarray(fs, np.int64), process=False)
        for name, fs in faces.items()
    }


def _rpy_matrix(xyz: str, rpy: str) -> np.ndarray:
    """``(4, 4)`` transform of a URDF ``<origin xyz rpy>`` (fixed-axis roll, pitch, yaw)."""
    r, p, y = (float(a) for a in rpy.split())
    m = trimesh.transformations.euler_matrix(r, p, y, "sxyz")
    m[:3, 3] = [float(a) for a in xyz.split()]
    return m


def _origin(elem: ET.Element | None) -> np.ndarray:
    o = None if elem is None else elem.find("origin")
    if o is None:
        return np.eye(4)
    return _rpy_matrix(o.get("xyz", "0 0 0"), o.get("rpy", "0 0 0"))


def _load_urdf(path: pathlib.Path) -> LabelledMesh:
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise ObjectError("unreadable", f"{path}: not valid XML: {e}") from e
    links = {link.get("name"): link for link in root.iter("link")}
    if not links:
        raise ObjectError("unreadable", f"{path}: a URDF without <link>")
    # Pose every link at zero joint angles by walking the joint tree from the root link.
    child_of = {}
    for joint in root.iter("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is not None and child is not None:
            child_of[child.get("link")] = (parent.get("link"), _origin(joint))
    pose_cache: dict[str, np.ndarray] = {}

    def pose(name: str, depth: int = 0) -> np.ndarray:
        if name not in pose_cache:
            if name not in child_of or depth > len(links):
                pose_cache[name] = np.eye(4)
            else:
                parent, t = child_of[name]
                pose_cache[name] = pose(parent, depth + 1) @ t
        return pose_cache[name]

    parts, files = {}, [path]
    for link_name, link in links.items():
        geoms = link.findall("collision") or link.findall("visual")
        for k, geo_elem in enumerate(geoms):
            mesh = _urdf_geometry(path, geo_elem.find("geometry"), files)
            if mesh is None:
                continue
            mesh.apply_transform(pose(link_name) @ _origin(geo_elem))
            parts[link_name if len(geoms) == 1 else f"{link_name}_{k}"] = mesh
    if not parts:
        raise ObjectError("empty_mesh", f"{path}: no mesh or primitive geometry in any link")
    mesh = from_parts(parts, path.stem, _digest(files))
    return dataclasses.replace(
        mesh, mass=_urdf_mass(path, links.values()), inertial=_urdf_inertial(links, pose)
    )


def _urdf_inertial(links: dict, pose) -> tuple[float, np.ndarray, np.ndarray] | None:
    """The links' ``<inertial>`` (mass, ``<origin>``, ``<inertia>``) joined as one rigid body
    at zero joint angles: ``(mass, com (3,), inertia (3, 3) about com)`` in the URDF's frame,
    or None when a link lacks a positive mass or any of the six inertia values."""
    masses, coms, tensors = [], [], []
    for name, link in links.items():
        elem = link.find("inertial")
        if elem is None:
            return None
        mass, inertia = elem.find("mass"), elem.find("inertia")
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        try:
            m = float(mass.get("value", ""))
            xx, xy, xz, yy, yz, zz = (float(inertia.get(k, "")) for k in keys)
        except (AttributeError, ValueError):
            return None
        if not (0 < m < float("inf")):
            return None
        frame = pose(name) @ _origin(elem)
        r = frame[:3, :3]
        masses.append(m)
        coms.append(frame[:3, 3])
        tensors.append(r @ np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]) @ r.T)
    total = float(sum(masses))
    com = sum(m * c for m, c in zip(masses, coms, strict=True)) / total
    inertia = np.zeros((3, 3))
    for m, c, t in zip(masses, coms, tensors, strict=True):
        d = c - com
        inertia += t + m * (d @ d * np.eye(3) - np.outer(d, d))  # parallel axes
    if not np.isfinite(inertia).all():
        return None
    return total, np.asarray(com, np.float64), inertia


def _urdf_mass(path: pathlib.Path, links) -> float | None:
    """The sum of the links' ``<inertial><mass value>`` (kg), or None when no link has one or
    the sum is not positive. (The ``<inertia>`` is not read: the object's inertia is the mass
    rule's, scaled to this mass.)"""
    masses = []
    for link in links:
        elem = link.find("inertial/mass")
        if elem is None:
            continue
        try:
            masses.append(float(elem.get("value", "")))
        except ValueError:
            raise ObjectError(
                "unreadable", f"{path}: link {link.get('name')!r} has a mass that is no number"
            ) from None
    total = sum(masses)
    return total if masses and 0 < total < float("inf") else None


def urdf_mesh_file(urdf: pathlib.Path, filename: str) -> pathlib.Path | None:
    """The file a URDF's ``<mesh filename>`` names: relative to the URDF's folder (a
    ``package://`` or ``file://`` prefix dropped), else its base name there; None if neither
    exists. An absolute name stays absolute (the app confines these, `urdf_mesh_files`)."""
    rel = re.sub(r"^(package|file)://", "", filename)
    candidates = [urdf.parent / rel, urdf.parent / pathlib.Path(rel).name]
    return next((c for c in candidates if c.is_file()), None)


def urdf_mesh_files(path: str | pathlib.Path) -> list[tuple[str, pathlib.Path | None]]:
    """Every ``<mesh filename>`` of a URDF and the file `load_mesh` would read for it (None:
    missing), without reading any mesh.

    Raises:
      ObjectError: ``unreadable`` for invalid XML.
    """
    path = pathlib.Path(path)
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as e:
        raise ObjectError("unreadable", f"{path}: not valid XML: {e}") from e
    names = [m.get("filename", "") for m in root.iter("mesh")]
    return [(name, urdf_mesh_file(path, name)) for name in names]


def _urdf_geometry(urdf: pathlib.Path, geom: ET.Element | None, files: list) -> trimesh.Trimesh:
    """One URDF ``<geometry>`` as a mesh in its link's frame (None for unknown kinds)."""
    if geom is None:
        return None
    if (m := geom.find("mesh")) is not None:
        filename = m.get("filename", "")
        found = urdf_mesh_file(urdf, filename)
        if found is None:
            raise ObjectError(
                "missing_mesh", f"{urdf} points at mesh {filename!r}, which does not exist"
            )
        files.append(found)
        parts = _read_parts(found)
        mesh = trimesh.util.concatenate(list(parts.values()))
        scale = [float(s) for s in m.get("scale", "1 1 1").split()]
        mesh.apply_transform(np.diag([*(scale * 3)[:3], 1.0]))
        return mesh
    if (b := geom.find("box")) is not None:
        return trimesh.creation.box([float(s) for s in b.get("size").split()])
    if (c := geom.find("cylinder")) is not None:
        r, h = float(c.get("radius")), float(c.get("length"))
        return trimesh.creation.cylinder(r, h, sections=48)
    if (s := geom.find("sphere")) is not None:
        return trimesh.creation.icosphere(3, float(s.get("radius")))
    return None
