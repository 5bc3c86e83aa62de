"""Random upright composites of primitive parts: a shape family that is no benchmark category.

For training what should carry over to categories never seen (e.g. the reference-elevation
head's cues: the visible top faces, the foreshortening of a standing object), without the
look of any of the 23 categories. Each object stands on the ground (its base part rests on
z = 0 on a flat bottom) and grows upwards: a base, then 1-5 parts stacked on the part below or attached to its
side, each a box, cylinder, cone frustum, ellipsoid or lathe profile of random proportions,
with a random texture (solid, stripes, checker, grain, bands). The front (+x) is not defined
and the parts are placed off-axis, so in general no symmetry holds (``Symmetry()``: none is
claimed; an accidental one only makes some training pairs ambiguous).

``composite_object(seed)`` is a pure function of the seed: the mesh is normalised like every
procedural object (+z up, bbox centre at the origin, bbox diagonal 1).
"""

from __future__ import annotations

import numpy as np
import trimesh

from nope_pl.render.procedural.assembly import Assembly
from nope_pl.render.procedural.shapes import Geom, box, ellipsoid, frustum, lathe, rotation_z
from nope_pl.render.procedural.textures import (
    Bands,
    Checker,
    Grain,
    Solid,
    Stripes,
    Texture,
    random_colour,
)

__all__ = ["composite_object"]

_KINDS = ("box", "cylinder", "frustum", "ellipsoid", "lathe")
_BASE_KINDS = ("box", "cylinder", "frustum", "lathe")  # a flat bottom: the object stands


def _texture(rng: np.random.Generator) -> Texture:
    c1, c2 = random_colour(rng, sat=(0.0, 0.9), val=(0.25, 0.95)), random_colour(rng)
    kind = rng.choice(["solid", "solid", "stripes", "checker", "grain", "bands"])
    if kind == "stripes":
        axis = rng.normal(size=3)
        return Stripes(colour=c1, colour2=c2, axis=tuple(axis / np.linalg.norm(axis)),
                       period=rng.uniform(0.05, 0.2))
    if kind == "checker":
        return Checker(colour=c1, colour2=c2, period=rng.uniform(0.06, 0.2))
    if kind == "grain":
        return Grain(colour=c1)
    if kind == "bands":  # horizontal bands (design units: the object is about 1-2 tall)
        return Bands(edges=tuple(np.sort(rng.uniform(0.0, 1.5, 2))), colours=(c1, c2, c1))
    return Solid(colour=c1)


def _part(rng: np.random.Generator, kind: str, width: float, depth: float, height: float) -> Geom:
    """A primitive standing on z = 0, centred on the z axis, about ``width x depth x height``."""
    if kind == "box":
        return box((width, depth, height), (0.0, 0.0, height / 2))
    if kind == "cylinder":
        return frustum(width / 2, width / 2, (0, 0, 0), (0, 0, height))
    if kind == "frustum":
        return frustum(width / 2, width / 2 * rng.uniform(0.1, 0.9), (0, 0, 0), (0, 0, height))
    if kind == "ellipsoid":
        return ellipsoid((0.0, 0.0, height / 2), (width / 2, depth / 2, height / 2))
    # lathe: a random smooth profile of 4 radii
    radii = width / 2 * rng.uniform(0.3, 1.0, 4)
    heights = np.linspace(0.0, height, 4)
    return lathe(list(zip(radii, heights, strict=True)), 24, cap_bottom=True, cap_top=True)


def composite_object(seed: int) -> trimesh.Trimesh:
    """One random upright composite (see the module docstring)."""
    rng = np.random.default_rng([int(seed), 0xC0, 0x3D])
    asm = Assembly()
    # the base: wider than tall or a column, resting on the ground
    w, d, h = rng.uniform(0.3, 1.4), rng.uniform(0.3, 1.4), rng.uniform(0.1, 1.0)
    kind = str(rng.choice(_BASE_KINDS))
    asm.add("base", _part(rng, kind, w, d, h).transformed(rotation_z(rng.uniform(0, np.pi))), _texture(rng))
    tops = [(np.zeros(2), w, d, h)]  # (xy centre, width, depth, top height) of each part
    for i in range(int(rng.integers(1, 6))):
        centre, pw, pd, top = tops[int(rng.integers(len(tops)))]
        kind = str(rng.choice(_KINDS))
        w, d, h = pw * rng.uniform(0.3, 0.9), pd * rng.uniform(0.3, 0.9), rng.uniform(0.05, 0.5)
        if rng.uniform() < 0.65:  # stacked on top, off the parent's axis
            xy = centre + rng.uniform(-0.3, 0.3, 2) * np.array([pw, pd])
            z0 = top
        else:  # beside the parent: a side part, resting on the ground or part-way up
            angle = rng.uniform(0, 2 * np.pi)
            reach = max(pw, pd) / 2 * rng.uniform(0.5, 0.9) + min(w, d) * 0.25  # overlapping it
            xy = centre + reach * np.array([np.cos(angle), np.sin(angle)])
            z0 = top * rng.uniform(0.0, 0.6)
        geom = _part(rng, kind, w, d, h).transformed(rotation_z(rng.uniform(0, np.pi)), (xy[0], xy[1], z0))
        asm.add(f"part{i}", geom, _texture(rng))
        tops.append((xy, w, d, z0 + h))
    return asm.to_mesh()
