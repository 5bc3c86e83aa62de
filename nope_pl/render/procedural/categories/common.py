"""Helpers shared by the category generators: materials and recurring parts.

Design frame of every generator: +z up, +x the canonical front (the side a person faces:
a car's bonnet, a chair's seat edge, a display's screen), +y the object's left as seen from
the front. Units are metres-ish; assemblies are normalised afterwards.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from nope_pl.render.procedural.assembly import Assembly
from nope_pl.render.procedural.shapes import cylinder, ellipsoid, frustum, tube
from nope_pl.render.procedural.textures import (
    Bands,
    Blend,
    Colour,
    Grain,
    Solid,
    Stripes,
    Texture,
    hsv,
)

__all__ = ["Materials", "add_wheel", "add_driver", "pick"]


def pick(rng: np.random.Generator, options: Sequence, p: Sequence[float] | None = None):
    """One element of ``options`` (probabilities ``p``), keeping its Python type."""
    return options[int(rng.choice(len(options), p=p))]


class Materials:
    """Seeded texture factory with the palettes the categories draw from."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def _seed(self) -> int:
        return int(self.rng.integers(0, 2**31 - 1))

    # colours ------------------------------------------------------------------------------
    def paint(self) -> Colour:
        """A saturated paint colour (car body, toy, appliance accent)."""
        r = self.rng
        if r.random() < 0.25:  # whites, silvers and blacks are common paints too
            return hsv(r.uniform(0, 1), r.uniform(0, 0.12), pick(r, [0.15, 0.55, 0.85]))
        return hsv(r.uniform(0, 1), r.uniform(0.55, 0.95), r.uniform(0.45, 0.9))

    def fabric(self) -> Colour:
        r = self.rng
        return hsv(r.uniform(0, 1), r.uniform(0.15, 0.6), r.uniform(0.35, 0.8))

    def wood(self) -> Colour:
        r = self.rng
        return hsv(r.uniform(0.05, 0.11), r.uniform(0.45, 0.75), r.uniform(0.35, 0.8))

    def metal(self, dark: bool | None = None) -> Colour:
        r = self.rng
        dark = r.random() < 0.4 if dark is None else dark
        v = r.uniform(0.18, 0.35) if dark else r.uniform(0.6, 0.85)
        return hsv(r.uniform(0.55, 0.65), r.uniform(0.02, 0.1), v)

    def plastic(self) -> Colour:
        r = self.rng
        if r.random() < 0.5:
            return hsv(0.6, 0.03, pick(r, [0.1, 0.2, 0.85, 0.93]))
        return hsv(r.uniform(0, 1), r.uniform(0.4, 0.8), r.uniform(0.5, 0.9))

    def glass(self) -> Colour:
        r = self.rng
        return hsv(r.uniform(0.55, 0.62), r.uniform(0.3, 0.6), r.uniform(0.12, 0.25))

    def rubber(self) -> Colour:
        return hsv(0.0, 0.0, self.rng.uniform(0.07, 0.14))

    def accent(self, colour: Colour) -> Colour:
        """A colour contrasting with ``colour`` (rotated hue, shifted value)."""
        import colorsys

        h, s, v = colorsys.rgb_to_hsv(*colour)
        r = self.rng
        return hsv(h + r.uniform(0.3, 0.7), max(s, 0.5), 1.1 - v if abs(v - 0.5) > 0.2 else 0.9)

    def distinct(self, colour: Colour, reference: Colour, min_diff: float = 0.15) -> Colour:
        """``colour``, lightened or darkened until it differs from ``reference`` by at least
        ``min_diff`` in some channel, so neighbouring parts stay distinguishable."""
        c, ref = np.asarray(colour, dtype=float), np.asarray(reference, dtype=float)
        if np.abs(c - ref).max() >= min_diff:
            return tuple(float(x) for x in c)
        if ref.mean() < 0.5:
            out = np.clip(np.maximum(c, ref) + min_diff + 0.1, 0, 1)
        else:
            out = np.clip(np.minimum(c, ref) - min_diff - 0.1, 0, 1)
        return tuple(float(x) for x in out)

    def shade(self, colour: Colour, factor: float) -> Colour:
        return tuple(float(np.clip(c * factor, 0, 1)) for c in colour)

    # textures -----------------------------------------------------------------------------
    def solid(self, colour: Colour, noise: float = 0.06, **kw) -> Texture:
        return Solid(colour=colour, noise=noise, seed=self._seed(), **kw)

    def grain(self, colour: Colour, axis: Sequence[float] = (1, 0, 0), **kw) -> Texture:
        kw.setdefault("noise", 0.05)
        return Grain(colour=colour, axis=tuple(axis), seed=self._seed(), **kw)

    def blend(self, c1: Colour, c2: Colour, freq: float = 6.0, **kw) -> Texture:
        kw.setdefault("noise", 0.04)
        return Blend(colour=c1, colour2=c2, freq=freq, seed=self._seed(), **kw)

    def stripes(self, c1: Colour, c2: Colour, axis, period: float, duty: float = 0.5, **kw):
        kw.setdefault("noise", 0.04)
        return Stripes(
            colour=c1,
            colour2=c2,
            axis=tuple(axis),
            period=period,
            duty=duty,
            seed=self._seed(),
            **kw,
        )

    def bands(self, axis, edges: Sequence[float], colours: Sequence[Colour], **kw) -> Texture:
        kw.setdefault("noise", 0.04)
        return Bands(
            axis=tuple(axis), edges=tuple(edges), colours=tuple(colours), seed=self._seed(), **kw
        )


def add_wheel(
    a: Assembly,
    m: Materials,
    centre: Sequence[float],
    radius: float,
    width: float,
    tyre: Texture,
    hub: Texture,
    outward: float = 1.0,
    sections: int = 24,
) -> None:
    """A wheel with its axle along y: a tyre cylinder and a hub disc on the outer side."""
    c = np.asarray(centre, dtype=float)
    half = np.array([0, width / 2, 0])
    a.add("tyre", cylinder(radius, c - half, c + half, sections), tyre)
    rim_c = c + outward * np.array([0, width / 2 + 0.002 * radius / 0.3, 0])
    a.add("hub", cylinder(radius * 0.6, rim_c - half * 0.1, rim_c + half * 0.1, sections), hub)


def add_driver(
    a: Assembly,
    m: Materials,
    centre: Sequence[float],
    radius: float,
    cone: Texture,
    surround: Texture,
) -> None:
    """A loudspeaker driver facing +x: surround ring, recessed cone and dust cap."""
    c = np.asarray(centre, dtype=float)
    theta = np.linspace(0, 2 * np.pi, 28, endpoint=False)
    ring = c + radius * np.stack([np.zeros_like(theta), np.cos(theta), np.sin(theta)], -1)
    a.add("surround", tube(ring, radius * 0.12, sections=8, closed=True), surround)
    a.add(
        "cone",
        frustum(radius * 0.95, radius * 0.35, c + [0.002, 0, 0], c - [radius * 0.25, 0, 0], 28),
        cone,
    )
    a.add(
        "dust_cap",
        ellipsoid(c - [radius * 0.2, 0, 0], [radius * 0.15, radius * 0.3, radius * 0.3]),
        surround,
    )
