"""MJCF geoms as triangle meshes in their own frames, with the colour the model gives them."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np
import trimesh

PLANE_HALF_M = 3.0  # drawn half-extent of planes at least, metres: the floor reaches the horizon


@dataclass(frozen=True)
class GeomMesh:
    """One geom's surface.

    vertices: (V, 3) float32, metres, geom frame. faces: (F, 3) uint32.
    rgb: (3,) uint8 colour. key: geoms with equal keys share one mesh (batched drawing).
    """

    vertices: np.ndarray
    faces: np.ndarray
    rgb: tuple[int, int, int]
    key: tuple[object, ...]


def geom_rgb(model: mujoco.MjModel, geom: int) -> tuple[int, int, int]:
    """The colour a renderer shows: the material's (or its texture's mean) over geom_rgba."""
    rgba = model.geom_rgba[geom]
    mat = int(model.geom_matid[geom])
    if mat >= 0:
        rgba = model.mat_rgba[mat]
        tex = int(model.mat_texid[mat][int(mujoco.mjtTextureRole.mjTEXROLE_RGB)])
        if tex >= 0:
            adr, n = int(model.tex_adr[tex]), int(model.tex_nchannel[tex])
            size = int(model.tex_width[tex] * model.tex_height[tex])
            texels = model.tex_data[adr : adr + size * n].reshape(-1, n)[:, :3]
            rgba = np.concatenate([texels.mean(axis=0) / 255.0 * rgba[:3], rgba[3:]])
    return (int(rgba[0] * 255), int(rgba[1] * 255), int(rgba[2] * 255))


def _plane(size: np.ndarray) -> trimesh.Trimesh:
    half_x = max(size[0], PLANE_HALF_M)
    half_y = max(size[1], PLANE_HALF_M)
    box = trimesh.creation.box(extents=(2 * half_x, 2 * half_y, 1e-4))
    box.apply_translation((0.0, 0.0, -5e-5))  # top face at the plane
    return box


def _ellipsoid(size: np.ndarray) -> trimesh.Trimesh:
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    mesh.apply_scale(size)
    return mesh


_G = mujoco.mjtGeom
PRIMITIVES: dict[int, Callable[[np.ndarray], trimesh.Trimesh]] = {
    int(_G.mjGEOM_BOX): lambda s: trimesh.creation.box(extents=2 * s),
    int(_G.mjGEOM_SPHERE): lambda s: trimesh.creation.icosphere(subdivisions=2, radius=s[0]),
    int(_G.mjGEOM_ELLIPSOID): _ellipsoid,
    int(_G.mjGEOM_CAPSULE): lambda s: trimesh.creation.capsule(
        height=2 * s[1], radius=s[0], count=[16, 8]
    ),
    int(_G.mjGEOM_CYLINDER): lambda s: trimesh.creation.cylinder(
        radius=s[0], height=2 * s[1], sections=24
    ),
    int(_G.mjGEOM_PLANE): _plane,
}


def _primitive(model: mujoco.MjModel, geom: int) -> trimesh.Trimesh | None:
    kind = int(model.geom_type[geom])
    if kind == _G.mjGEOM_MESH:
        mesh_id = int(model.geom_dataid[geom])
        v0, nv = int(model.mesh_vertadr[mesh_id]), int(model.mesh_vertnum[mesh_id])
        f0, nf = int(model.mesh_faceadr[mesh_id]), int(model.mesh_facenum[mesh_id])
        return trimesh.Trimesh(
            model.mesh_vert[v0 : v0 + nv].copy(), model.mesh_face[f0 : f0 + nf].copy()
        )
    build = PRIMITIVES.get(kind)
    return None if build is None else build(model.geom_size[geom])  # hfield, SDF: not drawn


def geom_mesh(model: mujoco.MjModel, geom: int) -> GeomMesh | None:
    """The mesh of geom `geom` in its frame, or None for a type that is not drawn."""
    mesh = _primitive(model, geom)
    if mesh is None:
        return None
    rgb = geom_rgb(model, geom)
    key = (
        int(model.geom_type[geom]),
        tuple(np.round(model.geom_size[geom], 7).tolist()),
        int(model.geom_dataid[geom]),
        rgb,
    )
    return GeomMesh(
        np.asarray(mesh.vertices, dtype=np.float32),
        np.asarray(mesh.faces, dtype=np.uint32),
        rgb,
        key,
    )
