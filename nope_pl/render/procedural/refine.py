"""Texture-adaptive mesh refinement: split edges that are long or cross a colour change.

Vertex colours can only show a pattern where the mesh has vertices. Uniform subdivision fine
enough for crisp stripes costs tens of thousands of triangles per object, and the CPU
rasteriser's time grows with the triangle count. Instead, edges are bisected where they are
longer than ``max_edge`` or where the texture at the edge midpoint differs from the mean of its
end colours (the edge crosses a pattern boundary), down to ``min_edge``. Flat-coloured regions
stay coarse; pattern boundaries get sharp.

Each edge is split at one shared midpoint, so both faces of an edge agree (no cracks), and
faces with one, two or three split edges are re-triangulated by fixed templates.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["refine"]


def _unique_edges(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique undirected edges (E, 2) and, per face edge (v0v1, v1v2, v2v0), its index (F, 3)."""
    e = np.stack([faces, np.roll(faces, -1, axis=1)], -1).reshape(-1, 2)
    e.sort(axis=1)
    key = e[:, 0].astype(np.int64) * (int(faces.max()) + 1) + e[:, 1]
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    return e[first], inverse.reshape(-1, 3)


def refine(
    attributes: np.ndarray,
    faces: np.ndarray,
    max_edge: float,
    min_edge: float,
    colour_fn: Callable[[np.ndarray], np.ndarray] | None = None,
    colour_tol: float = 0.04,
    max_iter: int = 12,
) -> tuple[np.ndarray, np.ndarray]:
    """Bisect edges until none is longer than ``max_edge`` or crosses a colour change.

    Args:
        attributes: (V, D) per-vertex data, xyz first; every column is interpolated linearly
            at midpoints (normals are re-normalised by the caller).
        faces: (F, 3) int.
        max_edge: edges longer than this are always split.
        min_edge: edges shorter than this are never split for colour.
        colour_fn: texture, positions (P, 3) -> colours (P, 3); None refines by length only.
        colour_tol: split if the midpoint colour differs from the mean of the end colours by
            more than this (max over channels, colours in [0, 1]).

    Returns:
        attributes (V', D) and faces (F', 3).
    """
    attributes = np.asarray(attributes, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    colours = colour_fn(attributes[:, :3]) if colour_fn is not None else None
    # An edge's fate depends only on its end points, so a face none of whose edges is split
    # is final; only faces made by the last round of splits need another look.
    done: list[np.ndarray] = []
    active = faces
    for _ in range(max_iter):
        if not len(active):
            break
        edges, face_edge = _unique_edges(active)
        a, b = attributes[edges[:, 0]], attributes[edges[:, 1]]
        length = np.linalg.norm(a[:, :3] - b[:, :3], axis=1)
        split = length > max_edge
        mid = (a + b) / 2
        mid_colour = None
        if colours is not None:
            candidates = ~split & (length > min_edge)
            todo = candidates | split
            mid_colour = np.zeros((len(edges), 3))
            if todo.any():
                mid_colour[todo] = colour_fn(mid[todo, :3])
                expected = (colours[edges[:, 0]] + colours[edges[:, 1]]) / 2
                err = np.abs(mid_colour - expected).max(axis=1)
                split |= candidates & (err > colour_tol)
        if not split.any():
            break
        new_index = np.full(len(edges), -1, dtype=np.int64)
        new_index[split] = len(attributes) + np.arange(int(split.sum()))
        attributes = np.concatenate([attributes, mid[split]])
        if colours is not None:
            colours = np.concatenate([colours, mid_colour[split]])
        face_mid = new_index[face_edge]
        untouched = (face_mid < 0).all(axis=1)
        done.append(active[untouched])
        active = _split_faces(active[~untouched], face_mid[~untouched])
    return attributes, np.concatenate([*done, active])


def _split_faces(faces: np.ndarray, mid: np.ndarray) -> np.ndarray:
    """Re-triangulate faces (F, 3) given the midpoint index of each edge (F, 3), -1 = unsplit.

    Edge k of a face joins corner k to corner k + 1.
    """
    count = (mid >= 0).sum(axis=1)
    out = [faces[count == 0]]
    # one split edge: rotate so it is edge 0 (a-b), fan from its midpoint p to c
    sel = count == 1
    if sel.any():
        f, m = faces[sel], mid[sel]
        k = np.argmax(m >= 0, axis=1)
        r = np.arange(len(k))
        a, b, c = f[r, k], f[r, (k + 1) % 3], f[r, (k + 2) % 3]
        p = m[r, k]
        out += [np.stack([a, p, c], 1), np.stack([p, b, c], 1)]
    # two split edges: rotate so edge 2 (c-a) is the unsplit one: p on a-b, q on b-c
    sel = count == 2
    if sel.any():
        f, m = faces[sel], mid[sel]
        k = (np.argmin(m >= 0, axis=1) + 1) % 3
        r = np.arange(len(k))
        a, b, c = f[r, k], f[r, (k + 1) % 3], f[r, (k + 2) % 3]
        p, q = m[r, k], m[r, (k + 1) % 3]
        out += [np.stack([p, b, q], 1), np.stack([a, p, q], 1), np.stack([a, q, c], 1)]
    # three split edges: the regular 1 -> 4 split
    sel = count == 3
    if sel.any():
        f, m = faces[sel], mid[sel]
        a, b, c = f.T
        p, q, s = m.T
        out += [np.stack(t, 1) for t in ([a, p, s], [p, b, q], [s, q, c], [p, q, s])]
    return np.concatenate(out)
