"""Procedural appearance: per-vertex colour functions of design-frame positions.

A :class:`Texture` maps vertex positions (V, 3) to RGB in [0, 1] (V, 3). Geometric pattern
parameters (stripe periods, band edges) are in design units; noise frequencies are in cycles
per object diagonal (``scale`` = 1 / diagonal), so a noise setting looks alike on a mug and on a
bus. Meshes are refined where a texture changes (:mod:`nope_pl.render.procedural.refine`), so patterns
are resolved down to ``min_edge_fraction`` of the object. Value noise is seeded per texture, so
an object's appearance is a pure function of its seed.

``axisymmetric=True`` evaluates a texture on (radius, 0, z) instead of (x, y, z): the result is
invariant under rotations about +z, which symmetric categories (bottle) need so that their
recorded symmetry also holds for their appearance. ``mirror_y=True`` evaluates it on
(x, |y|, z): the same colour on both sides of the x-z plane, for mirror-symmetric objects.
"""

from __future__ import annotations

import colorsys
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = [
    "Texture",
    "Solid",
    "Stripes",
    "Checker",
    "Grain",
    "Bands",
    "Blend",
    "value_noise",
    "fbm",
    "hsv",
    "random_colour",
]

Colour = tuple[float, float, float]


def hsv(h: float, s: float, v: float) -> Colour:
    """RGB in [0, 1] from hue (turns, wraps), saturation and value in [0, 1]."""
    return colorsys.hsv_to_rgb(h % 1.0, float(np.clip(s, 0, 1)), float(np.clip(v, 0, 1)))


def random_colour(
    rng: np.random.Generator,
    hue: tuple[float, float] = (0.0, 1.0),
    sat: tuple[float, float] = (0.4, 0.9),
    val: tuple[float, float] = (0.4, 0.95),
) -> Colour:
    return hsv(rng.uniform(*hue), rng.uniform(*sat), rng.uniform(*val))


def _lattice_hash(ix: np.ndarray, iy: np.ndarray, iz: np.ndarray, perm: np.ndarray) -> np.ndarray:
    return perm[(perm[(perm[ix & 255] + iy) & 255] + iz) & 255] / 255.0


def value_noise(points: np.ndarray, seed: int) -> np.ndarray:
    """Smooth lattice value noise in [0, 1] at points (V, 3) (unit lattice spacing)."""
    perm = np.random.default_rng(seed).permutation(256)
    p = np.asarray(points, dtype=float)
    i = np.floor(p).astype(np.int64)
    f = p - i
    w = f * f * (3 - 2 * f)  # smoothstep weights
    out = np.zeros(len(p))
    for dx in (0, 1):
        wx = w[:, 0] if dx else 1 - w[:, 0]
        for dy in (0, 1):
            wy = w[:, 1] if dy else 1 - w[:, 1]
            for dz in (0, 1):
                wz = w[:, 2] if dz else 1 - w[:, 2]
                h = _lattice_hash(i[:, 0] + dx, i[:, 1] + dy, i[:, 2] + dz, perm)
                out += wx * wy * wz * h
    return out


def fbm(points: np.ndarray, seed: int, octaves: int = 3) -> np.ndarray:
    """Fractal sum of value noise, in [0, 1], first octave at unit frequency."""
    total, amp, norm = np.zeros(len(points)), 1.0, 0.0
    for o in range(octaves):
        total += amp * value_noise(points * (2.0**o), seed + 7919 * o)
        norm += amp
        amp *= 0.5
    return total / norm


@dataclass(frozen=True)
class Texture(ABC):
    """Base class: ``texture(points (V, 3)) -> colours (V, 3)`` in [0, 1]."""

    noise: float = 0.06  # amplitude of the low-frequency brightness noise (0 = none)
    noise_freq: float = 6.0  # cycles per object diagonal
    seed: int = 0
    axisymmetric: bool = False
    mirror_y: bool = False
    #: longest edge kept (fraction of the object diagonal): resolution of noise and shading
    max_edge_fraction: float = 0.1
    #: shortest edge split to sharpen a pattern boundary (fraction of the object diagonal)
    min_edge_fraction: float = 0.01

    #: False for textures whose pattern is one colour (only noise varies): nothing to refine
    has_pattern: bool = True

    def __call__(self, points: np.ndarray, scale: float = 1.0, noise: bool = True) -> np.ndarray:
        """Colours (V, 3) in [0, 1] at design-frame points (V, 3); scale = 1 / diagonal.

        ``noise=False`` gives the pattern alone (what mesh refinement follows).
        """
        p = np.asarray(points, dtype=float)
        if self.axisymmetric:
            p = np.stack([np.linalg.norm(p[:, :2], axis=1), np.zeros(len(p)), p[:, 2]], -1)
        elif self.mirror_y:
            p = np.stack([p[:, 0], np.abs(p[:, 1]), p[:, 2]], -1)
        colours = self._pattern(p, scale)
        if noise and self.noise > 0:
            n = fbm(p * (scale * self.noise_freq), self.seed) - 0.5
            colours = colours * (1 + 2 * self.noise * n)[:, None]
        return np.clip(colours, 0, 1)

    @abstractmethod
    def _pattern(self, p: np.ndarray, scale: float) -> np.ndarray:
        """(V, 3) colours in [0, 1] of the pattern at points ``p`` (V, 3)."""


@dataclass(frozen=True)
class Solid(Texture):
    colour: Colour = (0.7, 0.7, 0.7)
    max_edge_fraction: float = 0.15
    has_pattern: bool = False

    def _pattern(self, p: np.ndarray, scale: float) -> np.ndarray:
        return np.broadcast_to(np.asarray(self.colour, dtype=float), (len(p), 3)).copy()


@dataclass(frozen=True)
class Stripes(Texture):
    """Alternating ``colour`` / ``colour2`` bands of ``period`` along ``axis`` (a direction)."""

    colour: Colour = (0.8, 0.8, 0.8)
    colour2: Colour = (0.2, 0.2, 0.2)
    axis: Sequence[float] = (0.0, 0.0, 1.0)
    period: float = 0.1
    duty: float = 0.5  # fraction of each period in ``colour2``
    phase: float = 0.0

    def _pattern(self, p: np.ndarray, scale: float) -> np.ndarray:
        t = (p @ np.asarray(self.axis, dtype=float)) / self.period + self.phase
        second = (t - np.floor(t)) < self.duty
        return np.where(second[:, None], self.colour2, self.colour).astype(float)


@dataclass(frozen=True)
class Checker(Texture):
    colour: Colour = (0.8, 0.8, 0.8)
    colour2: Colour = (0.2, 0.2, 0.2)
    period: float = 0.1

    def _pattern(self, p: np.ndarray, scale: float) -> np.ndarray:
        k = np.floor(p / self.period).astype(np.int64).sum(1) % 2
        return np.where(k[:, None] == 1, self.colour2, self.colour).astype(float)


@dataclass(frozen=True)
class Grain(Texture):
    """Wood: streaks along ``axis`` (noise stretched along it) with darker growth rings."""

    colour: Colour = (0.55, 0.36, 0.2)
    axis: Sequence[float] = (1.0, 0.0, 0.0)
    freq: float = 14.0  # streaks per object diagonal across the grain
    contrast: float = 0.28
    min_edge_fraction: float = 0.02

    def _pattern(self, p: np.ndarray, scale: float) -> np.ndarray:
        a = np.asarray(self.axis, dtype=float)
        a = a / np.linalg.norm(a)
        along = p @ a
        across = p - along[:, None] * a
        f = self.freq * scale
        q = across * f + along[:, None] * a * (f / 12)
        n = fbm(q, self.seed + 17, octaves=2)
        rings = 0.5 + 0.5 * np.sin(2 * np.pi * (4 * n + along * scale * 2))
        shade = 1 - self.contrast * rings
        return np.asarray(self.colour, dtype=float)[None] * shade[:, None]


@dataclass(frozen=True)
class Bands(Texture):
    """Piecewise-constant colours along ``axis``: ``colours[k]`` on [edges[k-1], edges[k])."""

    axis: Sequence[float] = (0.0, 0.0, 1.0)
    edges: Sequence[float] = ()
    colours: Sequence[Colour] = ((0.7, 0.7, 0.7),)

    def _pattern(self, p: np.ndarray, scale: float) -> np.ndarray:
        t = p @ np.asarray(self.axis, dtype=float)
        k = np.searchsorted(np.asarray(self.edges, dtype=float), t, side="right")
        return np.asarray(self.colours, dtype=float)[k]


@dataclass(frozen=True)
class Blend(Texture):
    """Two colours mixed by thresholded noise: camouflage, speckle, marble-like patches."""

    colour: Colour = (0.7, 0.7, 0.7)
    colour2: Colour = (0.3, 0.3, 0.3)
    freq: float = 6.0  # patches per object diagonal
    threshold: float = 0.5
    softness: float = 0.2

    def _pattern(self, p: np.ndarray, scale: float) -> np.ndarray:
        n = fbm(p * (self.freq * scale), self.seed + 101, octaves=3)
        w = np.clip((n - self.threshold) / max(self.softness, 1e-6) + 0.5, 0, 1)[:, None]
        return (1 - w) * np.asarray(self.colour) + w * np.asarray(self.colour2)
