"""An object as named parts (geometry + texture), turned into one coloured, normalised mesh."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

from nope_pl.geometry import Symmetry
from nope_pl.render.procedural.meshes import (
    DEFAULT_CREASE_DEG,
    make_mesh,
    normalise_vertices,
    remove_degenerate_faces,
    split_creases,
)
from nope_pl.render.procedural.refine import refine
from nope_pl.render.procedural.shapes import Geom
from nope_pl.render.procedural.textures import Texture

__all__ = ["Part", "Assembly", "MAX_EDGE_FRACTION"]

#: Cap on every texture's ``max_edge_fraction`` (longest edge / object bbox diagonal).
MAX_EDGE_FRACTION = 0.15
#: Colour error (max channel, [0, 1]) above which an edge crossing a pattern is split.
COLOUR_TOL = 0.06


@dataclass
class Part:
    name: str
    geom: Geom
    texture: Texture


@dataclass
class Assembly:
    """What a category generator returns: parts in the design frame and the true symmetry.

    Design frame: +z up, +x the category's canonical front. Units are arbitrary; the mesh is
    normalised (bbox centre at the origin, bbox diagonal 1) by :meth:`to_mesh`.
    """

    parts: list[Part] = field(default_factory=list)
    symmetry: Symmetry = field(default_factory=Symmetry)

    def add(self, name: str, geom: Geom, texture: Texture) -> None:
        self.parts.append(Part(name, geom, texture))

    def to_mesh(
        self,
        max_edge_fraction: float = MAX_EDGE_FRACTION,
        crease_deg: float = DEFAULT_CREASE_DEG,
    ) -> trimesh.Trimesh:
        if not self.parts:
            raise ValueError("an assembly needs at least one part")
        all_v = np.concatenate([p.geom.vertices for p in self.parts])
        diagonal = float(np.linalg.norm(all_v.max(0) - all_v.min(0)))
        vs, fs, ns, cs = [], [], [], []
        offset = 0
        for part in self.parts:
            v, f = (
                part.geom.vertices,
                remove_degenerate_faces(
                    part.geom.vertices, part.geom.faces, eps=1e-12 * diagonal**2
                ),
            )
            # split creases on the coarse primitive (cheap), then refine carrying normals along
            v, f, n, _ = split_creases(v, f, crease_deg)
            tex = part.texture

            def pattern_fn(points, tex=tex):
                return tex(points, 1.0 / diagonal, noise=False)

            vn, f = refine(
                np.hstack([v, n]),
                f,
                max_edge=min(max_edge_fraction, tex.max_edge_fraction) * diagonal,
                min_edge=tex.min_edge_fraction * diagonal,
                colour_fn=pattern_fn if tex.has_pattern else None,
                colour_tol=COLOUR_TOL,
            )
            v, n = vn[:, :3], vn[:, 3:] / np.linalg.norm(vn[:, 3:], axis=1, keepdims=True)
            vs.append(v)
            fs.append(f + offset)
            ns.append(n)
            cs.append(tex(v, 1.0 / diagonal))
            offset += len(v)
        vertices, _, _ = normalise_vertices(np.concatenate(vs))
        return make_mesh(vertices, np.concatenate(fs), np.concatenate(ns), np.concatenate(cs))
