"""Solid volume, mass, inertia and decomposition fidelity, robust to non-watertight meshes."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import trimesh

from graspxl_jax.objects.errors import ObjectError


@dataclasses.dataclass(frozen=True)
class MassProperties:
    """Rigid-body properties of a solid of uniform density.

    Attributes:
      mass: kg.
      com: ``(3,)`` centre of mass in the mesh frame.
      inertia: ``(3,)`` principal moments (kg m^2) about ``com``.
      inertia_quat: ``(4,)`` w,x,y,z rotation from the mesh frame to the principal axes.
      volume: m^3 of the solid they come from (not of the material, which is mass / density).
      method: which solid gave them: ``mesh``, ``union_of_parts``, ``union_of_pieces``,
        ``convex_hull`` or (`shell_mass_properties`) ``surface``, the signed volume of a
        nearly closed surface; ``urdf``: a URDF's own ``<inertial>`` (the ``urdf`` rule).
      model: how the material fills it: ``solid``, ``hollow`` (a wall inside the solid),
        ``sheet`` (a wall behind each face of an open surface) or ``urdf`` (as the URDF says).
    """

    mass: float
    com: np.ndarray
    inertia: np.ndarray
    inertia_quat: np.ndarray
    volume: float
    method: str
    model: str = "solid"

    def scaled_to(self, mass: float) -> MassProperties:
        """The same distribution with another total mass (inertia scales with it)."""
        k = mass / self.mass
        return dataclasses.replace(self, mass=float(mass), inertia=self.inertia * k)


NEARLY_CLOSED = 1e-3
"""A surface whose vector area (the sum of its faces' outward area vectors, zero for a closed
surface) is below this share of its area encloses a volume: its signed volume (scans that one
non-manifold edge keeps from closing)."""


def reference_solid(mesh: trimesh.Trimesh) -> tuple[trimesh.Trimesh, str]:
    """The solid a mesh stands for, and how it was found.

    A watertight, consistently wound mesh is its own solid (its separately closed parts are
    united first, so that overlaps count once); any other mesh stands for its convex hull.

    Args:
      mesh: triangles in metres.

    Returns:
      ``(solid, method)`` with method ``mesh``, ``union_of_parts`` or ``convex_hull``.

    Raises:
      ObjectError: ``flat_mesh`` when even the convex hull has (almost) no volume.
    """
    size = float(np.max(mesh.extents))
    try:
        hull = mesh.convex_hull
        hull_ok = hull.volume > 1e-6 * size**3
    except Exception:  # qhull fails on coplanar input
        hull_ok = False
    if not hull_ok:
        raise ObjectError(
            "flat_mesh", f"the mesh has no volume (flat or a line); extents {mesh.extents} m"
        )
    if mesh.is_watertight and mesh.is_winding_consistent:
        solid = mesh.copy()
        if solid.volume < 0:
            solid.invert()
        bodies = solid.split(only_watertight=False)
        if len(bodies) > 1 and all(b.volume > 0 for b in bodies):
            try:
                union = trimesh.boolean.union(bodies, engine="manifold")
                if union.is_volume:
                    return union, "union_of_parts"
            except Exception:  # manifold rejects some inputs; the mesh itself still works
                pass
        if solid.volume > 1e-6 * size**3:
            return solid, "mesh"
    return hull, "convex_hull"


def close_holes(mesh: trimesh.Trimesh, face_part: np.ndarray):
    """Close the boundary loops of a manifold mesh with triangle fans around their centroids.

    Args:
      mesh: consistently wound triangles.
      face_part: ``(m,)`` part per face; a fan takes the part of the face along its hole.

    Returns:
      ``(closed_mesh, closed_face_part)`` with the original faces first, or None when the mesh
      has edges shared by more than two faces or stays open.
    """
    faces = np.asarray(mesh.faces)
    directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    _, inverse, counts = np.unique(
        np.sort(directed, axis=1), axis=0, return_inverse=True, return_counts=True
    )
    if counts.max() > 2:
        return None
    boundary = np.flatnonzero(counts[inverse.reshape(-1)] == 1)
    if len(boundary) == 0:
        return mesh, face_part
    nxt: dict[int, list] = {}  # boundary vertex -> outgoing boundary edges (b, face)
    for e in boundary:
        a, b = directed[e]
        nxt.setdefault(a, []).append((b, e // 3))
    vertices, new_faces, new_parts = list(mesh.vertices), [], []
    while nxt:
        start = next(iter(nxt))
        loop, a = [], start
        while a in nxt:
            b, face = nxt[a].pop()
            if not nxt[a]:
                del nxt[a]
            loop.append((a, b, face))
            a = b
            if a == start:
                break
        if a != start:
            return None
        centre = len(vertices)
        vertices.append(np.mean([mesh.vertices[a] for a, _, _ in loop], axis=0))
        new_faces += [[b, a, centre] for a, b, _ in loop]  # reversed edges keep the winding
        new_parts += [face_part[loop[0][2]]] * len(loop)
    closed = trimesh.Trimesh(
        np.asarray(vertices), np.concatenate([faces, new_faces]), process=False
    )
    if not (closed.is_watertight and closed.is_winding_consistent):
        return None
    return closed, np.concatenate([face_part, new_parts])


def union_of_pieces(pieces: list[np.ndarray]) -> trimesh.Trimesh:
    """One solid: the boolean union of the convex hulls of ``pieces`` (each ``(k_i, 3)``)."""
    hulls = [trimesh.Trimesh(p).convex_hull for p in pieces]
    if len(hulls) == 1:
        return hulls[0]
    try:
        union = trimesh.boolean.union(hulls, engine="manifold")
        if union.is_volume:
            return union
    except Exception:  # fall back to one hull rather than fail the object
        pass
    return trimesh.Trimesh(np.concatenate(pieces)).convex_hull


def principal(tensor: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(moments, quat)``: the principal moments ``(3,)`` (negative round-off clipped to 0) of
    an inertia ``tensor`` ``(3, 3)`` and the w,x,y,z quaternion of its principal axes (a right
    handed frame)."""
    moments, axes = np.linalg.eigh(tensor)
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, axes.flatten())
    return np.maximum(moments, 0.0), quat


def plausible_inertia(moments) -> bool:
    """Whether principal moments ``(3,)`` can be a body's: each positive (above 1e-6 of the
    largest) and none above the sum of the other two (a 1e-6 slack for round-off)."""
    m = np.asarray(moments, np.float64)
    if m.shape != (3,) or not np.isfinite(m).all() or m.max() <= 0:
        return False
    return bool(np.all(m > 1e-6 * m.max()) and np.all(m <= (m.sum() - m) * (1 + 1e-6)))


def mass_properties(solid: trimesh.Trimesh, density: float, method: str) -> MassProperties:
    """Mass, centre of mass and principal inertia of a closed solid of uniform ``density``.

    Args:
      solid: a closed, outward-wound mesh (metres).
      density: kg/m^3.
      method: label stored in the result.
    """
    volume = float(solid.volume)
    moments, quat = principal(density * np.asarray(solid.moment_inertia, np.float64))
    return MassProperties(
        mass=density * volume,
        com=np.asarray(solid.center_mass, np.float64),
        inertia=moments,
        inertia_quat=quat,
        volume=volume,
        method=method,
    )


def shell_mass_properties(
    surface: trimesh.Trimesh,
    solid: trimesh.Trimesh,
    method: str,
    density: float,
    wall: float,
    area: float | None = None,
) -> MassProperties:
    """The ``shell`` rule: material of ``density`` in a wall of thickness ``wall``.

    - A closed object (``method`` is not ``convex_hull``: ``solid`` is its own) is solid where
      it is thin, hollow where it is thick: when its ``area`` times ``wall`` is less than its
      volume V, it is the solid less a copy of itself scaled about the centre of mass by
      ``s = (1 - area * wall / V) ** (1/3)``, so that its mass is ``density * area * wall``
      (mass x (1 - s^3), inertia x (1 - s^5); exact for a sphere).
    - A surface that cannot be closed but has (almost) no vector area (`NEARLY_CLOSED`) is
      closed up to a defect: the same, with its signed volume (method ``surface``).
    - Any other surface is an open sheet: a wall of thickness ``wall`` behind each face, at most
      its convex hull's volume (``solid``), its mass spread over the surface.

    Args:
      surface: the outward-wound surface (holes closed where they could be), metres.
      solid: the reference solid (`reference_solid`).
      method: how ``solid`` was found.
      density: kg/m^3 of the wall material.
      wall: m.
      area: m^2 of the object's own faces, which bear the wall, or None for the surface's.
        `prepare` gives the smaller of the source's surface (without the faces that closed its
        holes: the rim of an open bowl is not closed by material) and the solid's (without
        faces of one part inside another).
    """
    area = float(surface.area if area is None else area)
    if method == "convex_hull" and _nearly_closed(surface, solid):
        solid, method = surface, "surface"
    if method == "convex_hull":
        mass = density * min(area * wall, solid.volume)
        return sheet(surface, mass, float(solid.volume), method)
    props = mass_properties(solid, density, method)
    material = area * wall
    if material >= props.volume:
        return props
    s = (1.0 - material / props.volume) ** (1.0 / 3.0)
    return dataclasses.replace(
        props, mass=density * material, inertia=props.inertia * (1.0 - s**5), model="hollow"
    )


def _nearly_closed(surface: trimesh.Trimesh, hull: trimesh.Trimesh) -> bool:
    vector_area = np.linalg.norm((surface.face_normals * surface.area_faces[:, None]).sum(axis=0))
    return vector_area <= NEARLY_CLOSED * surface.area and 0 < surface.volume <= hull.volume


def sheet(surface: trimesh.Trimesh, mass: float, volume: float, method: str) -> MassProperties:
    """`MassProperties` of ``mass`` kg spread evenly over the triangles."""
    tri = np.asarray(surface.triangles, np.float64)  # (m, 3, 3)
    area = np.asarray(surface.area_faces, np.float64)
    com = (area[:, None] * tri.mean(axis=1)).sum(axis=0) / area.sum()
    tri = tri - com
    corners = np.einsum("mki,mkj->mij", tri, tri)
    total = tri.sum(axis=1)
    second = np.einsum("m,mij->ij", area, corners + np.einsum("mi,mj->mij", total, total)) / 12
    second *= mass / area.sum()  # the second moment about the centre of mass
    moments, quat = principal(np.trace(second) * np.eye(3) - second)
    return MassProperties(
        mass=mass,
        com=com,
        inertia=moments,
        inertia_quat=quat,
        volume=volume,
        method=method,
        model="sheet",
    )


def fidelity(pieces_solid: trimesh.Trimesh, reference: trimesh.Trimesh) -> float:
    """Intersection over union of the pieces' solid and the reference solid (1 = exact).

    Returns NaN when the boolean fails.
    """
    try:
        inter = trimesh.boolean.intersection([pieces_solid, reference], engine="manifold")
        i = float(inter.volume) if len(inter.faces) else 0.0
    except Exception:  # report, never fail an object on a metric
        return float("nan")
    return i / (pieces_solid.volume + reference.volume - i)
