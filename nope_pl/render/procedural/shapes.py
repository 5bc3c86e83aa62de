"""Mesh primitives for the procedural categories, in plain numpy.

Every primitive returns a :class:`Geom` (vertices (V, 3) float64, faces (F, 3) int64) in the
"design" frame of a generator: +z up, +x the object's front. Face winding is not relied on
(the renderer lights both sides), but primitives keep it outward where it is cheap to.

The building blocks are few: a *grid surface* between successive rings of points (which gives
lathes, lofts and tubes), fan caps, boxes, and prisms of a 2D polygon (ear-clipped caps).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = [
    "Geom",
    "box",
    "cylinder",
    "frustum",
    "ellipsoid",
    "lathe",
    "loft",
    "sheet",
    "tube",
    "prism",
    "rounded_rect",
    "chaikin",
    "superellipse",
    "ring_at",
    "arc_points",
    "triangulate_polygon",
    "rotation_x",
    "rotation_y",
    "rotation_z",
]


@dataclass
class Geom:
    """A triangle mesh in design units: vertices (V, 3) float64, faces (F, 3) int64."""

    vertices: np.ndarray
    faces: np.ndarray

    def transformed(self, R: np.ndarray | None = None, t: Sequence[float] = (0, 0, 0)) -> Geom:
        """``R @ v + t`` for every vertex (R: (3, 3), t: (3,))."""
        v = self.vertices if R is None else self.vertices @ np.asarray(R, dtype=float).T
        return Geom(v + np.asarray(t, dtype=float), self.faces)

    def scaled(self, s: Sequence[float] | float) -> Geom:
        return Geom(self.vertices * np.asarray(s, dtype=float), self.faces)

    def mirrored_y(self) -> Geom:
        """The reflection across the x-z plane (y -> -y), faces re-wound to stay outward."""
        return Geom(self.vertices * [1.0, -1.0, 1.0], self.faces[:, ::-1].copy())

    @staticmethod
    def concatenate(geoms: Sequence[Geom]) -> Geom:
        offsets = np.cumsum([0] + [len(g.vertices) for g in geoms[:-1]])
        return Geom(
            np.concatenate([g.vertices for g in geoms]),
            np.concatenate([g.faces + o for g, o in zip(geoms, offsets, strict=True)]),
        )


def rotation_x(angle_rad: float) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rotation_y(angle_rad: float) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rotation_z(angle_rad: float) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _frame_from_z(direction: np.ndarray) -> np.ndarray:
    """(3, 3) rotation whose third column is the unit ``direction`` (columns: x, y, z)."""
    z = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def _grid_faces(n_rings: int, n_around: int, closed: bool) -> np.ndarray:
    """Quads (as two triangles) between consecutive rings of ``n_around`` points each."""
    i = np.arange(n_rings - 1)[:, None]
    j = np.arange(n_around if closed else n_around - 1)[None, :]
    j1 = (j + 1) % n_around
    a = i * n_around + j
    b = i * n_around + j1
    c = (i + 1) * n_around + j1
    d = (i + 1) * n_around + j
    return np.concatenate([np.stack([a, b, c], -1), np.stack([a, c, d], -1)]).reshape(-1, 3)


def _fan(ring_start: int, n_around: int, centre_index: int, reverse: bool) -> np.ndarray:
    j = np.arange(n_around)
    a, b = ring_start + j, ring_start + (j + 1) % n_around
    c = np.full(n_around, centre_index)
    return np.stack([a, c, b] if reverse else [a, b, c], -1)


def loft(rings: np.ndarray, cap_start: bool = True, cap_end: bool = True) -> Geom:
    """Surface through closed rings (R, M, 3), capped by fans at the first and last ring."""
    rings = np.asarray(rings, dtype=float)
    n_rings, m = rings.shape[:2]
    vertices = [rings.reshape(-1, 3)]
    faces = [_grid_faces(n_rings, m, closed=True)]
    n = n_rings * m
    if cap_start:
        vertices.append(rings[0].mean(0, keepdims=True))
        faces.append(_fan(0, m, n, reverse=True))
        n += 1
    if cap_end:
        vertices.append(rings[-1].mean(0, keepdims=True))
        faces.append(_fan((n_rings - 1) * m, m, n, reverse=False))
    return Geom(np.concatenate(vertices), np.concatenate(faces))


def sheet(grid: np.ndarray) -> Geom:
    """An open surface through a (R, M, 3) grid of points (rows and columns not closed)."""
    grid = np.asarray(grid, dtype=float)
    n_rows, m = grid.shape[:2]
    return Geom(grid.reshape(-1, 3), _grid_faces(n_rows, m, closed=False))


def chaikin(poly: np.ndarray, iterations: int = 3) -> np.ndarray:
    """Smooth a closed 2D polygon (M, 2) by Chaikin corner cutting (M * 2**iterations points)."""
    p = np.asarray(poly, dtype=float)
    for _ in range(iterations):
        q = np.roll(p, -1, axis=0)
        p = np.stack([0.75 * p + 0.25 * q, 0.25 * p + 0.75 * q], 1).reshape(-1, 2)
    return p


def ring_at(profile_2d: np.ndarray, centre: Sequence[float], axes: str = "yz") -> np.ndarray:
    """Place a closed 2D polygon (M, 2) in the plane spanned by ``axes`` at ``centre``: (M, 3)."""
    idx = {"x": 0, "y": 1, "z": 2}
    ring = np.zeros((len(profile_2d), 3))
    ring[:, idx[axes[0]]] = profile_2d[:, 0]
    ring[:, idx[axes[1]]] = profile_2d[:, 1]
    return ring + np.asarray(centre, dtype=float)


def lathe(
    profile: Sequence[Sequence[float]],
    sections: int = 32,
    cap_bottom: bool = False,
    cap_top: bool = False,
    centre: Sequence[float] = (0, 0, 0),
) -> Geom:
    """Surface of revolution about +z of a profile of (radius, z) points, bottom to top."""
    profile = np.asarray(profile, dtype=float)
    theta = np.linspace(0, 2 * np.pi, sections, endpoint=False)
    circle = np.stack([np.cos(theta), np.sin(theta)], -1)  # (M, 2)
    rings = np.zeros((len(profile), sections, 3))
    rings[..., :2] = profile[:, None, :1] * circle[None]
    rings[..., 2] = profile[:, None, 1]
    g = loft(rings, cap_start=cap_bottom, cap_end=cap_top)
    return g.transformed(t=centre)


def tube(
    path: Sequence[Sequence[float]],
    radius: float | Sequence[float],
    sections: int = 12,
    caps: bool = True,
    closed: bool = False,
) -> Geom:
    """A tube of circular cross-section along a polyline path (P, 3), parallel-transport frames.

    ``radius`` may vary per path point. ``closed`` joins the last point back to the first (a
    ring, e.g. a torus) and disables the caps.
    """
    path = np.asarray(path, dtype=float)
    radii = np.broadcast_to(np.asarray(radius, dtype=float), (len(path),))
    if closed:
        tangents = np.roll(path, -1, 0) - np.roll(path, 1, 0)
    else:
        tangents = np.gradient(path, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    frame = _frame_from_z(tangents[0])
    normal = frame[:, 0]
    theta = np.linspace(0, 2 * np.pi, sections, endpoint=False)
    rings = []
    for k, tk in enumerate(tangents):
        normal = normal - tk * (normal @ tk)  # parallel transport: remove the tangent part
        normal /= np.linalg.norm(normal)
        binormal = np.cross(tk, normal)
        offsets = np.cos(theta)[:, None] * normal + np.sin(theta)[:, None] * binormal
        rings.append(path[k] + radii[k] * offsets)
    rings = np.stack(rings)
    if closed:
        rings = np.concatenate([rings, rings[:1]])
    return loft(rings, cap_start=caps and not closed, cap_end=caps and not closed)


def cylinder(
    radius: float,
    p0: Sequence[float],
    p1: Sequence[float],
    sections: int = 24,
    caps: bool = True,
) -> Geom:
    """Closed cylinder of ``radius`` from point ``p0`` to point ``p1``."""
    return frustum(radius, radius, p0, p1, sections, caps)


def frustum(
    r0: float,
    r1: float,
    p0: Sequence[float],
    p1: Sequence[float],
    sections: int = 24,
    caps: bool = True,
) -> Geom:
    """Truncated cone with radius ``r0`` at ``p0`` and ``r1`` at ``p1``."""
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    g = lathe([(r0, 0.0), (r1, length)], sections, cap_bottom=caps, cap_top=caps)
    return g.transformed(_frame_from_z(axis), p0)


def ellipsoid(
    centre: Sequence[float], radii: Sequence[float] | float, rings: int = 12, sections: int = 24
) -> Geom:
    """Ellipsoid as a latitude/longitude lathe with closed poles."""
    phi = np.linspace(0, np.pi, rings + 1)[1:-1]
    profile = np.stack([np.sin(phi), -np.cos(phi)], -1)
    g = lathe(profile, sections, cap_bottom=False, cap_top=False)
    m = sections
    n = len(g.vertices)
    south, north = n, n + 1
    faces = np.concatenate(
        [g.faces, _fan(0, m, south, reverse=True), _fan(n - m, m, north, reverse=False)]
    )
    vertices = np.concatenate([g.vertices, [[0, 0, -1.0], [0, 0, 1.0]]])
    return Geom(vertices, faces).scaled(np.broadcast_to(radii, (3,))).transformed(t=centre)


def box(
    size: Sequence[float], centre: Sequence[float] = (0, 0, 0), R: np.ndarray | None = None
) -> Geom:
    """Axis-aligned box of ``size`` (sx, sy, sz) centred at ``centre``, optionally rotated by R.

    Each face has its own 4 vertices, so the box shades flat.
    """
    h = np.asarray(size, dtype=float) / 2
    corners = np.array(
        [[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float
    )  # index = 4 * (x > 0) + 2 * (y > 0) + (z > 0)
    quads = [
        (0, 1, 3, 2),  # -x
        (4, 6, 7, 5),  # +x
        (0, 4, 5, 1),  # -y
        (2, 3, 7, 6),  # +y
        (0, 2, 6, 4),  # -z
        (1, 5, 7, 3),  # +z
    ]
    vertices = np.concatenate([corners[list(q)] for q in quads]) * h
    faces = np.concatenate(
        [[[4 * k, 4 * k + 1, 4 * k + 2], [4 * k, 4 * k + 2, 4 * k + 3]] for k in range(6)]
    )
    return Geom(vertices, faces).transformed(R, centre)


def _signed_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def triangulate_polygon(poly: np.ndarray) -> np.ndarray:
    """Ear-clipping triangulation of a simple polygon (M, 2) -> (M - 2, 3) indices (CCW)."""
    poly = np.asarray(poly, dtype=float)
    idx = list(range(len(poly)))
    if _signed_area(poly) < 0:
        idx.reverse()
    triangles = []

    def is_convex(a, b, c) -> bool:
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) > 1e-12

    def inside(p, a, b, c) -> bool:
        d1 = (p[0] - b[0]) * (a[1] - b[1]) - (a[0] - b[0]) * (p[1] - b[1])
        d2 = (p[0] - c[0]) * (b[1] - c[1]) - (b[0] - c[0]) * (p[1] - c[1])
        d3 = (p[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (p[1] - a[1])
        neg = (d1 < 0) or (d2 < 0) or (d3 < 0)
        pos = (d1 > 0) or (d2 > 0) or (d3 > 0)
        return not (neg and pos)

    guard = 0
    while len(idx) > 3 and guard < 10 * len(poly) ** 2:
        guard += 1
        n = len(idx)
        for k in range(n):
            i0, i1, i2 = idx[(k - 1) % n], idx[k], idx[(k + 1) % n]
            a, b, c = poly[i0], poly[i1], poly[i2]
            if not is_convex(a, b, c):
                continue
            if any(inside(poly[j], a, b, c) for j in idx if j not in (i0, i1, i2)):
                continue
            triangles.append((i0, i1, i2))
            idx.pop(k)
            break
        else:  # degenerate input (collinear points): clip anyway rather than loop forever
            triangles.append((idx[-1], idx[0], idx[1]))
            idx.pop(0)
    triangles.append(tuple(idx))
    return np.asarray(triangles, dtype=np.int64)


def prism(
    polygon: np.ndarray,
    thickness: float,
    axes: str = "xy",
    centre: Sequence[float] = (0, 0, 0),
) -> Geom:
    """Extrude a simple 2D polygon (M, 2) by ``thickness`` along the axis not in ``axes``.

    The polygon's coordinates map to ``axes`` (e.g. "xz": polygon x -> x, polygon y -> z); the
    prism is centred on ``centre`` along the third axis.
    """
    polygon = np.asarray(polygon, dtype=float)
    m = len(polygon)
    tri = triangulate_polygon(polygon)
    idx = {"x": 0, "y": 1, "z": 2}
    a0, a1 = idx[axes[0]], idx[axes[1]]
    a2 = 3 - a0 - a1
    rings = np.zeros((2, m, 3))
    rings[..., a0] = polygon[:, 0]
    rings[..., a1] = polygon[:, 1]
    rings[0, :, a2] = -thickness / 2
    rings[1, :, a2] = thickness / 2
    # caps get their own vertices so the side/cap crease stays sharp
    side = Geom(rings.reshape(-1, 3), _grid_faces(2, m, closed=True))
    bottom = Geom(rings[0].copy(), tri[:, ::-1].copy())
    top = Geom(rings[1].copy(), tri.copy())
    return Geom.concatenate([side, bottom, top]).transformed(t=centre)


def arc_points(
    centre: Sequence[float],
    radius: float,
    start_rad: float,
    end_rad: float,
    n: int = 16,
    axes: str = "xz",
) -> np.ndarray:
    """(n, 3) points on a circular arc in the plane of ``axes`` (angle from the first axis)."""
    t = np.linspace(start_rad, end_rad, n)
    pts2 = np.stack([radius * np.cos(t), radius * np.sin(t)], -1)
    return ring_at(pts2, centre, axes)


def rounded_rect(width: float, height: float, radius: float, per_corner: int = 6) -> np.ndarray:
    """(M, 2) CCW rounded rectangle centred on the origin."""
    radius = min(radius, width / 2 * 0.999, height / 2 * 0.999)
    cx, cy = width / 2 - radius, height / 2 - radius
    pts = []
    for k, (sx, sy) in enumerate([(1, 1), (-1, 1), (-1, -1), (1, -1)]):
        t = np.linspace(0, np.pi / 2, per_corner) + k * np.pi / 2
        pts.append(np.stack([sx * cx + radius * np.cos(t), sy * cy + radius * np.sin(t)], -1))
    return np.concatenate(pts)


def superellipse(a: float, b: float, exponent: float = 4.0, n: int = 32) -> np.ndarray:
    """(n, 2) CCW superellipse |x/a|^e + |y/b|^e = 1 (e=2 ellipse, large e -> rectangle)."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    c, s = np.cos(t), np.sin(t)
    return np.stack(
        [
            a * np.sign(c) * np.abs(c) ** (2 / exponent),
            b * np.sign(s) * np.abs(s) ** (2 / exponent),
        ],
        -1,
    )
