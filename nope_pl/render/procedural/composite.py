"""Random upright composites of primitive parts: shape families that are no benchmark category.

For training what should carry over to categories never seen (e.g. the reference-elevation
head's cues: the visible top faces, the foreshortening of a standing object), without the
look of any of the 23 categories. Each object stands on the ground (its base part rests on
z = 0 on a flat bottom) and grows upwards: a base, then 1-5 parts stacked on the part below or attached to its
side, each a box, cylinder, cone frustum, ellipsoid or lathe profile of random proportions,
with a random texture (solid, stripes, checker, grain, bands). The front (+x) is not defined
and the parts are placed off-axis, so in general no symmetry holds (``Symmetry()``: none is
claimed; an accidental one only makes some training pairs ambiguous).

A second grammar, ``framed_object`` (``render --source framed``), makes what the first never
does: objects that do NOT stand on a flat base. A body (a slab, block, ellipsoid, drum or bowl)
is held off the ground by 3-5 thin legs (straight or splayed), one pedestal column on a foot,
or two runners; then 0-3 attachments: a thin upright or leaning plate on one edge, tilted rods,
a handle arc, a part on top. Thin parts, gaps under the object and overhangs: the ground
contact and the visible underside change with the elevation in ways a stacked composite
cannot show.

A third grammar, ``bilateral_object`` (``render --source bilateral``), makes objects that are
mirror-symmetric, like most made things (and most of the 13 training categories), yet on random
shapes: a spine of 2-4 parts of unequal sizes along x on the plane y = 0 (so the two ends
differ), pairs of side parts mirrored across that plane (each side part anywhere, tilted, its
twin the exact reflection), and textures evaluated on (x, |y|, z). Seen from one side it is
the mirror image of the other side, and its front is not its back: the view turned 180 degrees
about the vertical is the reference's mirror image, a rule the U-Net can learn on shapes of no
benchmark category.

A fourth grammar, ``faced_object`` (``render --source faced``), makes objects whose outline
does not tell the front from the back: a plain body (a box, a rounded block, a drum or a
near-round lathe profile, symmetric under x -> -x, sometimes on four small feet) whose front
face at +x carries 1-4 details in colours far from the body's (a large one first: a panel, a
speaker cone, a grille or a frame; then knobs, smaller panels, a handle bar), the back and the
sides at most one plain detail each in the body's own hue, sometimes a part on top; the whole
turned about +z at random. Seen from behind it has the front's silhouette mirrored and none of
its details: what tells a front view from a back view is what is on the surface, the cue a
front/back flip of a box-like object (a cabinet, a loudspeaker, a display) shows unused (the
family's effect is judged on held-out training categories, docs/results.md).

``composite_object(seed)``, ``framed_object(seed)``, ``bilateral_object(seed)`` and
``faced_object(seed)`` are pure functions of the seed (separate random streams): the mesh is normalised like every procedural object (+z up, bbox
centre at the origin, bbox diagonal 1). :data:`COMPOSITE_FAMILIES` maps each family's name (its
``--source`` and its one category) to its generator.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import trimesh

from nope_pl.render.procedural.assembly import Assembly
from nope_pl.render.procedural.shapes import (
    Geom,
    box,
    cylinder,
    ellipsoid,
    frustum,
    lathe,
    prism,
    rotation_x,
    rotation_y,
    rotation_z,
    superellipse,
    tube,
)
from nope_pl.render.procedural.textures import (
    Bands,
    Checker,
    Colour,
    Grain,
    Solid,
    Stripes,
    Texture,
    random_colour,
)

__all__ = ["COMPOSITE_FAMILIES", "bilateral_object", "composite_object", "faced_object", "framed_object"]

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


_BODY_KINDS = ("slab", "block", "ellipsoid", "drum", "bowl")


def _body(rng: np.random.Generator, kind: str, w: float, d: float, h: float) -> Geom:
    """The raised body, its bottom at z = 0, centred on the z axis."""
    if kind in ("slab", "block", "ellipsoid"):  # the stacked grammar's primitives (no draw)
        return _part(rng, "box" if kind != "ellipsoid" else "ellipsoid", w, d, h)
    if kind == "drum":
        return frustum(w / 2, w / 2 * rng.uniform(0.7, 1.2), (0, 0, 0), (0, 0, h))
    # bowl: narrow at the bottom, open-looking wide top (closed, so it renders solid)
    return lathe([(w / 2 * 0.35, 0.0), (w / 2 * 0.8, h * 0.45), (w / 2, h)], 24, cap_bottom=True, cap_top=True)


def _supports(rng: np.random.Generator, w: float, d: float, lift: float, reach: float) -> list[Geom]:
    """What holds the body ``lift`` above the ground: legs, a pedestal or runners, each
    reaching ``reach`` above ``lift`` into the body (a curved body's bottom rises off-axis)."""
    kind = rng.choice(["legs", "legs", "pedestal", "runners"])
    thick = rng.uniform(0.02, 0.07)
    if kind == "pedestal":
        foot_r = min(w, d) / 2 * rng.uniform(0.4, 0.9)
        foot_h = lift * rng.uniform(0.05, 0.15)
        foot = (frustum(foot_r, foot_r * rng.uniform(0.2, 0.6), (0, 0, 0), (0, 0, foot_h)) if rng.uniform() < 0.5
                else box((foot_r * 2, foot_r * rng.uniform(0.3, 2.0), foot_h), (0, 0, foot_h / 2)))
        return [foot, cylinder(thick * rng.uniform(1.0, 2.5), (0, 0, foot_h * 0.5), (0, 0, lift + reach))]
    if kind == "runners":  # two bars on the ground along x, posts up to the body
        parts = []
        for sy in (-1, 1):
            y = sy * d / 2 * rng.uniform(0.5, 0.9)
            parts.append(box((w * rng.uniform(0.8, 1.2), thick * 1.5, thick * 1.5), (0, y, thick * 0.75)))
            for sx in (-1, 1):
                x = sx * w / 2 * rng.uniform(0.4, 0.8)
                parts.append(cylinder(thick * 0.7, (x, y, thick), (x, y, lift + reach)))
        return parts
    n = int(rng.integers(3, 6))
    splay = rng.uniform(0.0, 0.25) if rng.uniform() < 0.5 else 0.0
    square = n == 4 and rng.uniform() < 0.6
    parts = []
    for k in range(n):
        if square:
            top = np.array([(1 if k in (0, 3) else -1) * w / 2, (1 if k < 2 else -1) * d / 2]) * 0.85
        else:
            angle = 2 * np.pi * k / n + rng.uniform(-0.2, 0.2)
            top = np.array([np.cos(angle) * w / 2, np.sin(angle) * d / 2]) * 0.8
        foot = top * (1 + splay * 2)
        parts.append(cylinder(thick / 2, (foot[0], foot[1], 0.0), (top[0], top[1], lift + reach))
                     if rng.uniform() < 0.7 else
                     box((thick, thick, lift + reach), (top[0], top[1], (lift + reach) / 2)))
    return parts


def _attachment(rng: np.random.Generator, w: float, d: float, z0: float, h: float) -> Geom:
    """One part on the raised body (bottom at ``z0``, top at ``z0 + h``), off its axis."""
    kind = rng.choice(["plate", "plate", "rods", "handle", "top"])
    if kind == "plate":  # a thin upright or leaning plate along one edge (a back, a screen)
        side, ph, pt = rng.choice([-1, 1]), rng.uniform(0.3, 1.2), rng.uniform(0.02, 0.06)
        lean = side * rng.uniform(-0.1, 0.35)  # outwards (a chair back) more often than in
        if rng.uniform() < 0.5:  # along x, on the +-y edge, leaning about x
            plate = box((w * rng.uniform(0.5, 1.0), pt, ph), (0.0, 0.0, ph / 2)).transformed(rotation_x(-lean))
            return plate.transformed(None, (0.0, side * d / 2 * 0.9, z0 + h))
        plate = box((pt, d * rng.uniform(0.5, 1.0), ph), (0.0, 0.0, ph / 2)).transformed(rotation_y(lean))
        return plate.transformed(None, (side * w / 2 * 0.9, 0.0, z0 + h))
    if kind == "rods":  # 1-3 tilted rods out of the top (arms, antennae, spouts)
        rods = []
        for _ in range(int(rng.integers(1, 4))):
            base = np.array([rng.uniform(-0.4, 0.4) * w, rng.uniform(-0.4, 0.4) * d, z0 + h])
            direction = rng.normal(size=3)
            direction[2] = abs(direction[2]) * rng.uniform(0.2, 1.5)
            direction /= np.linalg.norm(direction)
            rods.append(cylinder(rng.uniform(0.01, 0.035), base, base + direction * rng.uniform(0.2, 0.7)))
        return Geom.concatenate(rods)
    if kind == "handle":  # an arc over the top or out of one side
        r = min(w, d) / 2 * rng.uniform(0.4, 0.9)
        t = np.linspace(0, np.pi, 12)
        over = rng.uniform() < 0.5
        if over:
            path = np.stack([r * np.cos(t), np.zeros_like(t), z0 + h + r * np.sin(t) * rng.uniform(0.5, 1.2)], -1)
        else:
            x0 = w / 2 * 0.9
            path = np.stack([x0 + r * 0.6 * np.sin(t), np.zeros_like(t), z0 + h * 0.5 + r * 0.5 * np.cos(t)], -1)
        return tube(path, rng.uniform(0.015, 0.04)).transformed(rotation_z(rng.uniform(0, 2 * np.pi)))
    pw, pd, ph = w * rng.uniform(0.2, 0.6), d * rng.uniform(0.2, 0.6), rng.uniform(0.05, 0.4)
    xy = rng.uniform(-0.3, 0.3, 2) * np.array([w, d])
    return _part(rng, str(rng.choice(_KINDS)), pw, pd, ph).transformed(None, (xy[0], xy[1], z0 + h))


def framed_object(seed: int) -> trimesh.Trimesh:
    """One random raised composite (see the module docstring)."""
    rng = np.random.default_rng([int(seed), 0xF7, 0xA3])
    w, d = rng.uniform(0.4, 1.4), rng.uniform(0.3, 1.2)
    kind = str(rng.choice(_BODY_KINDS))
    h = rng.uniform(0.03, 0.12) if kind == "slab" else rng.uniform(0.15, 0.7)
    lift = rng.uniform(0.15, 1.2)
    leg_texture = _texture(rng)
    reach = h * 0.5 if kind in ("ellipsoid", "bowl", "drum") else h * 0.25
    parts = [(f"support{i}", g, leg_texture) for i, g in enumerate(_supports(rng, w, d, lift, reach))]
    parts.append(("body", _body(rng, kind, w, d, h).transformed(None, (0.0, 0.0, lift)), _texture(rng)))
    for i in range(int(rng.integers(0, 4))):
        parts.append((f"part{i}", _attachment(rng, w, d, lift, h), _texture(rng)))
    # the whole object turned about +z: no family-wide front (the body's long side is along x)
    turn = rotation_z(rng.uniform(0, 2 * np.pi))
    asm = Assembly()
    for name, geom, texture in parts:
        asm.add(name, geom.transformed(turn), texture)
    return asm.to_mesh()


def bilateral_object(seed: int) -> trimesh.Trimesh:
    """One random mirror-symmetric composite (see the module docstring): symmetric across the
    x-z plane in shape and colour, its +x and -x ends unlike."""
    rng = np.random.default_rng([int(seed), 0xB1, 0x5E])
    asm = Assembly()

    def mirrored_texture() -> Texture:
        return replace(_texture(rng), mirror_y=True)

    # the spine: parts on y = 0 (z-axis primitives turned by a right angle about z and tilted
    # about y stay symmetric across the x-z plane), each overlapping the one before along x
    spine = []  # (x centre, length along x, width along y, bottom, top) of each spine part
    x_end = 0.0
    for i in range(int(rng.integers(2, 5))):
        kind = str(rng.choice(_KINDS if i else _BASE_KINDS))
        length, width, h = rng.uniform(0.15, 0.9), rng.uniform(0.15, 0.8), rng.uniform(0.08, 0.8)
        if i and rng.uniform() < 0.3:  # on top of an earlier spine part
            xc, plen, _, _, ptop = spine[int(rng.integers(len(spine)))]
            x, z0 = xc + rng.uniform(-0.3, 0.3) * plen, ptop
        else:  # in front of the spine so far, on the ground or part-way up
            x = x_end + length / 2 - rng.uniform(0.1, 0.4) * length if i else 0.0
            z0 = 0.0 if not i or rng.uniform() < 0.5 else rng.uniform(0.0, 0.5) * spine[-1][4]
        geom = _part(rng, kind, length, width, h)
        if rng.uniform() < 0.5:  # a right angle about z (lengthwise or crosswise)
            geom = geom.transformed(rotation_z(np.pi / 2))
        if i and rng.uniform() < 0.3:  # lying or leaning in the x-z plane
            geom = geom.transformed(rotation_y(rng.uniform(-np.pi / 2, np.pi / 2)), (0.0, 0.0, h / 2))
        asm.add(f"spine{i}", geom.transformed(None, (x, 0.0, z0)), mirrored_texture())
        spine.append((x, length, width, z0, z0 + h))
        x_end = max(x_end, x + length / 2)
    # 0-3 pairs of side parts: one anywhere on the +y side, its twin the reflection
    for i in range(int(rng.integers(0, 4))):
        xc, plen, pwid, bottom, top = spine[int(rng.integers(len(spine)))]
        kind = str(rng.choice(_KINDS))
        w, d, h = rng.uniform(0.05, 0.4), rng.uniform(0.05, 0.4), rng.uniform(0.05, 0.5)
        geom = _part(rng, kind, w, d, h).transformed(rotation_z(rng.uniform(0, np.pi)))
        geom = geom.transformed(rotation_x(-rng.uniform(0.0, 0.8)))  # leaning outwards
        at = (xc + rng.uniform(-0.45, 0.45) * plen, pwid / 2 * rng.uniform(0.6, 1.0) + d * 0.3,
              bottom + (top - bottom) * rng.uniform(-0.2, 0.8))
        side = geom.transformed(None, at)
        texture = mirrored_texture()
        asm.add(f"side{i}", side, texture)
        asm.add(f"side{i}_twin", side.mirrored_y(), texture)
    return asm.to_mesh()


_FACED_BODIES = ("box", "box", "rounded", "drum", "lathe")
_FACE_DETAILS = ("panel", "panel", "knobs", "cone", "grille", "frame", "bar")
_LARGE_DETAILS = ("panel", "panel", "cone", "grille", "frame")


def _contrasting_texture(rng: np.random.Generator, body: Colour) -> Texture:
    """A solid colour (or, a quarter of the time, a two-colour pattern) whose value (HSV) is at
    least 0.35 from the body's: a detail that shows at 64 px."""
    v_body = max(body)
    val = (0.05, v_body - 0.35) if v_body > 0.55 else (v_body + 0.35, 1.0)
    colour = random_colour(rng, sat=(0.0, 1.0), val=val)
    if rng.uniform() < 0.75:
        return Solid(colour=colour)
    return Stripes(colour=colour, colour2=random_colour(rng, sat=(0.0, 1.0), val=val),
                   axis=(0.0, 0.0, 1.0), period=rng.uniform(0.04, 0.12))


def _face_detail(rng: np.random.Generator, kind: str, x0: float, wy: float, h: float, z_mid: float,
                 large: bool = False) -> Geom:
    """One detail standing out of the face x = ``x0`` (outward +x) of a body ``wy`` wide and
    ``h`` tall, centred on the face's height ``z_mid``: what a front carries (a screen, a door,
    knobs, a speaker cone, a grille, a frame, a handle bar); ``large``: half the face or more."""
    lo = 0.5 if large else 0.25
    sy, sz = wy * rng.uniform(lo, 0.9), h * rng.uniform(lo, 0.85)
    y = rng.uniform(-0.5, 0.5) * (wy - sy)
    z = z_mid + rng.uniform(-0.5, 0.5) * (h - sz)
    t = rng.uniform(0.015, 0.05)
    if kind == "panel":
        return box((t, sy, sz), (x0 + t / 2, y, z))
    if kind == "knobs":  # a row of 1-4 short cylinders along x
        n, r = int(rng.integers(1, 5)), min(wy, h) * rng.uniform(0.04, 0.09)
        ys = y + (np.arange(n) - (n - 1) / 2) * r * rng.uniform(2.5, 4.0)
        return Geom.concatenate([cylinder(r, (x0 - 0.01, yk, z), (x0 + r * rng.uniform(0.5, 1.5), yk, z), 16)
                                 for yk in ys])
    if kind == "cone":  # a speaker cone or a lens: a wide disc narrowing outwards
        r = min(sy, sz) / 2
        return frustum(r, r * rng.uniform(0.3, 0.8), (x0 - 0.01, y, z), (x0 + r * rng.uniform(0.2, 0.6), y, z))
    if kind == "grille":  # 3-6 bars across the face
        n = int(rng.integers(3, 7))
        zs = z + (np.arange(n) - (n - 1) / 2) * sz / n
        return Geom.concatenate([box((t, sy, sz / n * 0.45), (x0 + t / 2, y, zk)) for zk in zs])
    if kind == "frame":  # the rim of a door or a screen
        w = min(sy, sz) * rng.uniform(0.08, 0.18)
        return Geom.concatenate([
            box((t, sy, w), (x0 + t / 2, y, z + (sz - w) / 2)), box((t, sy, w), (x0 + t / 2, y, z - (sz - w) / 2)),
            box((t, w, sz), (x0 + t / 2, y + (sy - w) / 2, z)), box((t, w, sz), (x0 + t / 2, y - (sy - w) / 2, z)),
        ])
    # bar: a handle standing off the face on two posts, upright or across
    gap, r = rng.uniform(0.04, 0.12), rng.uniform(0.01, 0.03)
    if rng.uniform() < 0.5:
        a, b = (x0 + gap, y, z - sz / 2), (x0 + gap, y, z + sz / 2)
    else:
        a, b = (x0 + gap, y - sy / 2, z), (x0 + gap, y + sy / 2, z)
    posts = [cylinder(r * 0.8, (x0 - 0.01, p[1], p[2]), p, 12) for p in (a, b)]
    return Geom.concatenate([cylinder(r, a, b, 12), *posts])


def faced_object(seed: int) -> trimesh.Trimesh:
    """One random object with a face (see the module docstring): front and back alike in
    outline, told apart by the details on the front; turned about +z at random."""
    rng = faced_stream(seed)
    asm = faced_assembly(rng)
    turn = rotation_z(rng.uniform(0, 2 * np.pi))  # no family-wide front
    for part in asm.parts:
        part.geom = part.geom.transformed(turn)
    return asm.to_mesh()


def faced_stream(seed: int) -> np.random.Generator:
    """The random stream of :func:`faced_object` for ``seed``: :func:`faced_assembly` draws the
    design-frame parts from it first, then the object's turn about +z."""
    return np.random.default_rng([int(seed), 0xFA, 0xCE])


def faced_assembly(rng: np.random.Generator) -> Assembly:
    """The parts of one object with a face in its design frame, before the turn: the body
    (part ``body``, symmetric under x -> -x) on the ground, its front details (parts
    ``front*``, colours far from the body's) out of the face at +x."""
    dx, wy, h = rng.uniform(0.25, 1.1), rng.uniform(0.4, 1.4), rng.uniform(0.3, 1.4)
    lift = rng.uniform(0.03, 0.15) if rng.uniform() < 0.3 else 0.0  # on four small feet
    kind = str(rng.choice(_FACED_BODIES))
    body_colour = random_colour(rng, sat=(0.0, 0.8), val=(0.2, 0.95))
    body_texture: Texture = Solid(colour=body_colour) if rng.uniform() < 0.7 else Grain(colour=body_colour)
    if kind == "box":
        body = box((dx, wy, h), (0.0, 0.0, lift + h / 2))
    elif kind == "rounded":  # a rounded footprint, extruded upwards
        body = prism(superellipse(dx / 2, wy / 2, rng.uniform(2.5, 6.0), 32), h, "xy", (0.0, 0.0, lift + h / 2))
    elif kind == "drum":  # a vertical cylinder: the front is wherever the details are
        dx = wy
        body = frustum(wy / 2, wy / 2 * rng.uniform(0.85, 1.0), (0, 0, lift), (0, 0, lift + h))
    else:  # a lathe profile, nearly round: its outline the same from every side
        dx = wy
        radii = wy / 2 * rng.uniform(0.6, 1.0, 4)
        radii[int(np.argmax(radii))] = wy / 2
        body = lathe(list(zip(radii, lift + np.linspace(0.0, h, 4), strict=True)), 24, cap_bottom=True, cap_top=True)
    asm = Assembly()
    asm.add("body", body, body_texture)
    if lift:  # four feet of one dark colour
        fr, foot = min(dx, wy) * 0.08, Solid(colour=random_colour(rng, sat=(0.0, 0.3), val=(0.05, 0.4)))
        for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
            x, y = sx * dx * 0.3, sy * wy * 0.3
            asm.add(f"foot{i}", cylinder(fr, (x, y, 0.0), (x, y, lift + 0.01), 12), foot)
    # the face sits a little inside a curved body's outline, so its details meet the surface
    flat = kind in ("box", "rounded")
    x_face, face_w = dx / 2 * (0.97 if flat else 0.9), wy * (0.9 if flat else 0.6)
    for i in range(int(rng.integers(1, 5))):  # the first one large: the front shows at 64 px
        kinds = _LARGE_DETAILS if i == 0 else _FACE_DETAILS
        detail = _face_detail(rng, str(rng.choice(kinds)), x_face, face_w, h * 0.9, lift + h / 2, large=i == 0)
        asm.add(f"front{i}", detail, _contrasting_texture(rng, body_colour))
    # the back and the sides: plainer (at most one detail each, in the body's own hue)
    for name, turn, extent in (("back", np.pi, wy), ("left", np.pi / 2, dx), ("right", -np.pi / 2, dx)):
        if rng.uniform() < (0.35 if name == "back" else 0.2):
            face = (dx if name == "back" else wy) / 2 * (0.97 if flat else 0.9)
            detail = _face_detail(rng, str(rng.choice(("panel", "grille", "knobs"))), face, extent * 0.6, h * 0.5,
                                  lift + h / 2)
            shade = tuple(float(c) * rng.uniform(0.6, 0.9) for c in body_colour)
            asm.add(name, detail.transformed(rotation_z(turn)), Solid(colour=shade))
    if rng.uniform() < 0.3:  # a part on top (a lid, a button, a handle's grip)
        tw, td = min(dx, wy) * rng.uniform(0.15, 0.5), min(dx, wy) * rng.uniform(0.15, 0.5)
        xy = rng.uniform(-0.25, 0.25, 2) * np.array([dx, wy])
        asm.add("top", _part(rng, str(rng.choice(("box", "cylinder"))), tw, td, rng.uniform(0.03, 0.15))
                .transformed(None, (xy[0], xy[1], lift + h - 0.005)), _texture(rng))
    return asm


#: family name (its ``render --source`` and its one category) -> generator of a seed
COMPOSITE_FAMILIES = {
    "composite": composite_object, "framed": framed_object, "bilateral": bilateral_object, "faced": faced_object,
}
