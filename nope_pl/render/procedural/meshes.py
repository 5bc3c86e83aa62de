"""Mesh preparation shared by every mesh source: shading normals, colours, normalisation.

The benchmark's object frame (docs/conventions.md): +z up, the mesh centred on its bounding-box centre
and scaled to a bounding-box diagonal of 1. Meshes leave this module as ``trimesh.Trimesh``
objects built with ``process=False`` (trimesh's vertex merging would undo the crease split),
carrying per-vertex RGBA colours and per-vertex normals that the renderer uses as they are.
"""

from __future__ import annotations

import numpy as np
import trimesh

__all__ = [
    "DEFAULT_CREASE_DEG",
    "split_creases",
    "normalise_vertices",
    "make_mesh",
    "mesh_vertex_colours",
    "prepare_mesh",
    "remove_degenerate_faces",
]

#: Faces meeting at more than this angle get separate vertices (a sharp edge when shading).
DEFAULT_CREASE_DEG = 40.0
#: Colour given to meshes that carry none (file meshes without materials).
DEFAULT_COLOUR = (0.72, 0.72, 0.74)


def remove_degenerate_faces(
    vertices: np.ndarray, faces: np.ndarray, eps: float = 1e-14
) -> np.ndarray:
    """Faces (F', 3) whose area is above ``eps`` (fan caps of zero-radius rings make some)."""
    tri = vertices[faces]
    area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    return faces[area2 > eps]


def split_creases(
    vertices: np.ndarray,
    faces: np.ndarray,
    crease_deg: float = DEFAULT_CREASE_DEG,
    group_by_position: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Duplicate vertices along sharp edges and give every vertex a crease-aware normal.

    A face corner's normal is the area-weighted mean of the normals of the faces around its
    vertex that are within ``crease_deg`` of the corner's own face; corners of one vertex with
    different normals become different vertices. With ``group_by_position`` corners are grouped
    by vertex *position* rather than index, so duplicated seam vertices (unmerged files) are
    smoothed across too.

    Args:
        vertices: (V, 3) float.
        faces: (F, 3) int.

    Returns:
        vertices (V', 3), faces (F, 3), normals (V', 3) unit, and source (V',) int: the index
        of the input vertex each output vertex copies (to carry colours over).
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    n_faces = len(faces)
    tri = vertices[faces]
    face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # length = 2 * area
    face_unit = face_n / np.maximum(np.linalg.norm(face_n, axis=1, keepdims=True), 1e-300)

    corner_vertex = faces.reshape(-1)
    corner_face = np.repeat(np.arange(n_faces), 3)
    if group_by_position:
        scale = max(float(np.ptp(vertices, axis=0).max()), 1e-12)
        q = np.round((vertices - vertices.min(0)) / (scale * 1e-6)).astype(np.int64)
        _, position_id = np.unique(
            (q[:, 0] * 1_000_003 + q[:, 1]) * 1_000_003 + q[:, 2], return_inverse=True
        )
        corner_pos = position_id.reshape(-1)[corner_vertex]
    else:
        corner_pos = corner_vertex

    # all (corner, other corner at the same position) pairs, built group by group
    order = np.argsort(corner_pos, kind="stable")
    sorted_pos = corner_pos[order]
    group_start = np.flatnonzero(np.r_[True, sorted_pos[1:] != sorted_pos[:-1]])
    group_size = np.diff(np.r_[group_start, len(order)])
    size_of = np.repeat(group_size, group_size)  # per sorted corner
    start_of = np.repeat(group_start, group_size)
    pair_i = np.repeat(np.arange(len(order)), size_of)
    pair_first = np.repeat(start_of, size_of)
    pair_offset = np.arange(len(pair_i)) - np.repeat(np.cumsum(size_of) - size_of, size_of)
    pair_j = pair_first + pair_offset
    fi, fj = corner_face[order[pair_i]], corner_face[order[pair_j]]
    smooth = np.einsum("ij,ij->i", face_unit[fi], face_unit[fj]) >= np.cos(np.radians(crease_deg))
    acc = np.zeros((len(order), 3))
    for k in range(3):
        acc[:, k] = np.bincount(pair_i[smooth], weights=face_n[fj[smooth], k], minlength=len(order))
    corner_normal = np.empty_like(acc)
    corner_normal[order] = acc
    norm = np.linalg.norm(corner_normal, axis=1, keepdims=True)
    corner_normal = np.where(
        norm > 0, corner_normal / np.maximum(norm, 1e-300), face_unit[corner_face]
    )

    # one output vertex per (input vertex, quantised normal)
    qn = np.round(corner_normal * 1000).astype(np.int64) + 1000  # each in [0, 2000]
    key = corner_vertex * 2001**3 + (qn[:, 0] * 2001 + qn[:, 1]) * 2001 + qn[:, 2]
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    return (
        vertices[corner_vertex[first]],
        inverse.reshape(n_faces, 3),
        corner_normal[first],
        corner_vertex[first],
    )


def normalise_vertices(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Centre (V, 3) on the bounding-box centre and scale to a bbox diagonal of 1.

    Returns the new vertices, the centre (3,) and the scale applied (new = (old - c) * s).
    """
    lo, hi = vertices.min(0), vertices.max(0)
    centre = (lo + hi) / 2
    diagonal = float(np.linalg.norm(hi - lo))
    if not np.isfinite(diagonal) or diagonal <= 0:
        raise ValueError("cannot normalise a mesh with an empty or degenerate bounding box")
    return (vertices - centre) / diagonal, centre, 1.0 / diagonal


def make_mesh(
    vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray, colours: np.ndarray
) -> trimesh.Trimesh:
    """A ``Trimesh`` (process=False) with vertex normals and RGB(A) colours in [0, 1] or uint8."""
    colours = np.asarray(colours)
    if colours.dtype != np.uint8:
        colours = np.round(np.clip(colours, 0, 1) * 255).astype(np.uint8)
    if colours.shape[1] == 3:
        colours = np.concatenate([colours, np.full((len(colours), 1), 255, np.uint8)], 1)
    return trimesh.Trimesh(
        vertices=vertices,
        faces=faces,
        vertex_normals=normals,
        vertex_colors=colours,
        process=False,
    )


def mesh_vertex_colours(mesh: trimesh.Trimesh) -> np.ndarray | None:
    """(V, 4) uint8 vertex colours of any trimesh visual, or None if it has none."""
    visual = mesh.visual
    if visual is None:
        return None
    if visual.kind == "texture":
        try:
            visual = visual.to_color()
        except Exception:  # a material without an image: trimesh cannot sample it
            return None
    if visual.kind in ("vertex", "face"):
        return np.asarray(visual.vertex_colors, dtype=np.uint8)
    return None


def prepare_mesh(
    mesh: trimesh.Trimesh | trimesh.Scene, crease_deg: float = DEFAULT_CREASE_DEG
) -> trimesh.Trimesh:
    """Any loaded mesh/scene -> normalised, crease-split, vertex-coloured ``Trimesh``.

    Scenes are flattened with their node transforms; each geometry keeps its own colours
    (textures are sampled at the vertices, which is coarse for low-poly textured models).
    """
    if isinstance(mesh, trimesh.Scene):
        geoms = []
        for node in mesh.graph.nodes_geometry:
            transform, name = mesh.graph[node]
            g = mesh.geometry[name]
            if isinstance(g, trimesh.Trimesh) and len(g.faces):
                g = g.copy()
                g.apply_transform(transform)
                geoms.append(g)
        if not geoms:
            raise ValueError("scene contains no triangle geometry")
    else:
        geoms = [mesh]
    parts_v, parts_f, parts_n, parts_c = [], [], [], []
    offset = 0
    for g in geoms:
        v = np.asarray(g.vertices, dtype=np.float64)
        f = remove_degenerate_faces(v, np.asarray(g.faces, dtype=np.int64))
        if not len(f):
            continue
        colours = mesh_vertex_colours(g)
        if colours is None or len(colours) != len(v):
            colours = np.tile(np.r_[np.round(np.array(DEFAULT_COLOUR) * 255), 255], (len(v), 1))
        v2, f2, n2, src = split_creases(v, f, crease_deg, group_by_position=True)
        parts_v.append(v2)
        parts_f.append(f2 + offset)
        parts_n.append(n2)
        parts_c.append(np.asarray(colours, dtype=np.uint8)[src])
        offset += len(v2)
    if not parts_f:
        raise ValueError("mesh has no non-degenerate faces")
    vertices, _, _ = normalise_vertices(np.concatenate(parts_v))
    return make_mesh(
        vertices, np.concatenate(parts_f), np.concatenate(parts_n), np.concatenate(parts_c)
    )
