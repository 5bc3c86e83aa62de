"""Handheld objects: rifle (training); bottle, guitar, mug, pistol (unseen).

Front (+x): a gun's muzzle, a guitar's strings, a mug's printed side (its handle on +y), a
bottle has no front (it is the benchmark's symmetric category: geometry and appearance are
invariant under rotations about +z).
"""

from __future__ import annotations

import numpy as np

from nope_pl.geometry import Symmetry
from nope_pl.render.procedural.assembly import Assembly
from nope_pl.render.procedural.categories.common import Materials, pick
from nope_pl.render.procedural.shapes import (
    arc_points,
    box,
    chaikin,
    cylinder,
    frustum,
    lathe,
    prism,
    rotation_y,
    sheet,
    tube,
)
from nope_pl.render.procedural.textures import hsv

__all__ = ["rifle", "bottle", "guitar", "mug", "pistol"]


def _smoothstep(x):
    x = np.clip(x, 0, 1)
    return x * x * (3 - 2 * x)


# -------------------------------------------------------------------------------------- rifle
def rifle(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    kind = pick(rng, ["hunting", "assault", "sniper"], p=[0.4, 0.4, 0.2])
    L = rng.uniform(0.9, 1.25)
    wood = kind == "hunting" or (kind == "sniper" and rng.random() < 0.4)
    stock_c = (
        m.wood() if wood else pick(rng, [(0.1, 0.1, 0.1), (0.55, 0.45, 0.3), (0.3, 0.33, 0.25)])
    )
    stock = m.grain(stock_c, (1, 0, 0)) if wood else m.solid(stock_c)
    metal_c = pick(rng, [(0.12, 0.12, 0.13), (0.25, 0.26, 0.28), (0.6, 0.6, 0.62)])
    metal = m.solid(m.distinct(metal_c, stock_c))
    muzzle = L / 2
    r_barrel = rng.uniform(0.008, 0.013)
    rec_len = rng.uniform(0.18, 0.26)
    rec_x0 = muzzle - L * rng.uniform(0.55, 0.62)  # receiver front
    rec_h = rng.uniform(0.045, 0.065)
    zb = 0.0  # barrel axis height
    a.add("barrel", cylinder(r_barrel, (rec_x0, 0, zb), (muzzle, 0, zb), 12), metal)
    a.add(
        "receiver", box([rec_len, 0.035, rec_h], (rec_x0 - rec_len / 2, 0, zb - rec_h * 0.2)), metal
    )
    butt = -L / 2
    rear = rec_x0 - rec_len
    drop = rng.uniform(0.02, 0.06)
    butt_h = rng.uniform(0.11, 0.15)
    if wood:  # one-piece stock with fore-end under the barrel
        fore = rec_x0 + rng.uniform(0.15, 0.3)
        prof = np.array(
            [
                [fore, zb - 0.005],
                [fore - 0.02, zb - 0.04],
                [rear + 0.02, zb - 0.05],
                [rear - 0.05, zb - 0.1],
                [butt, zb - drop - butt_h],
                [butt, zb - drop],
                [rear - 0.08, zb - 0.01],
                [rear, zb + 0.01],
            ]
        )
        a.add("stock", prism(prof, 0.04, "xz"), stock)
    else:
        prof = np.array(
            [
                [rear + 0.01, zb + 0.01],
                [rear + 0.01, zb - rec_h * 0.7],
                [butt, zb - drop - butt_h],
                [butt, zb - drop + 0.01],
            ]
        )
        a.add("stock", prism(prof, 0.035, "xz"), stock)
        grip = np.array(
            [
                [rear + 0.07, zb - rec_h * 0.6],
                [rear + 0.03, zb - rec_h * 0.6],
                [rear - 0.01, zb - 0.14],
                [rear + 0.03, zb - 0.145],
            ]
        )
        a.add("pistol_grip", prism(grip, 0.03, "xz"), stock)
        hg_len = rng.uniform(0.2, 0.32)
        a.add(
            "handguard",
            box([hg_len, 0.04, 0.045], (rec_x0 + hg_len / 2, 0, zb - 0.005)),
            m.solid(stock_c),
        )
    # magazine
    if kind == "assault":
        t = np.linspace(0, 1, 8)
        front = np.stack([rec_x0 - 0.03 + 0.06 * t**1.5, zb - rec_h * 0.7 - 0.16 * t], -1)
        back = front[::-1] - [0.035, 0]
        a.add("magazine", prism(np.concatenate([front, back]), 0.025, "xz"), metal)
    elif rng.random() < 0.5:
        a.add(
            "magazine", box([0.06, 0.025, 0.05], (rec_x0 - 0.06, 0, zb - rec_h * 0.7 - 0.02)), metal
        )
    # trigger and guard
    gx = rear + 0.06 + (0.04 if wood else 0.05)
    a.add(
        "trigger_guard",
        tube(arc_points((gx, 0, zb - rec_h * 0.7), 0.028, np.pi, 2 * np.pi, 10), 0.004, 6),
        metal,
    )
    a.add("trigger", box([0.006, 0.006, 0.02], (gx, 0, zb - rec_h * 0.7 - 0.01)), metal)
    # scope, sights, muzzle device, bipod
    if kind != "assault" or rng.random() < 0.35:
        sz = zb + rec_h * 0.6 + 0.02
        sx0, sx1 = rec_x0 + 0.02, rec_x0 - rec_len + 0.02
        body = m.solid(pick(rng, [(0.08, 0.08, 0.09), (0.35, 0.35, 0.3)]))
        a.add("scope", cylinder(0.013, (sx1, 0, sz), (sx0, 0, sz), 14), body)
        a.add("scope_objective", frustum(0.013, 0.022, (sx0, 0, sz), (sx0 + 0.07, 0, sz), 16), body)
        a.add("scope_eyepiece", frustum(0.013, 0.018, (sx1, 0, sz), (sx1 - 0.05, 0, sz), 16), body)
        a.add(
            "lens",
            cylinder(0.019, (sx0 + 0.07, 0, sz), (sx0 + 0.072, 0, sz), 16),
            m.solid((0.1, 0.2, 0.4), noise=0),
        )
        for x in (sx0 - 0.03, sx1 + 0.03):
            a.add("scope_mount", box([0.015, 0.02, 0.025], (x, 0, sz - 0.018)), metal)
    else:
        a.add(
            "rear_sight",
            box([0.03, 0.02, 0.03], (rec_x0 - rec_len * 0.8, 0, zb + rec_h * 0.5)),
            metal,
        )
    a.add("front_sight", box([0.012, 0.006, 0.03], (muzzle - 0.03, 0, zb + 0.02)), metal)
    if kind == "assault":
        a.add(
            "muzzle_brake",
            cylinder(r_barrel * 1.6, (muzzle - 0.05, 0, zb), (muzzle, 0, zb), 12),
            metal,
        )
    if kind == "sniper" and rng.random() < 0.6:
        for side in (1, -1):
            a.add(
                "bipod_leg",
                cylinder(
                    0.005,
                    (rec_x0 + 0.2, side * 0.02, zb - 0.03),
                    (rec_x0 + 0.26, side * 0.07, zb - 0.2),
                    6,
                ),
                metal,
            )
    return a


# ------------------------------------------------------------------------------------- pistol
def pistol(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    revolver = rng.random() < 0.3
    metal_c = pick(rng, [(0.1, 0.1, 0.11), (0.65, 0.66, 0.68), (0.3, 0.3, 0.32)])
    metal = m.solid(metal_c)
    wooden_grip = rng.random() < (0.6 if revolver else 0.2)
    grip_c = m.wood() if wooden_grip else pick(rng, [(0.08, 0.08, 0.08), (0.5, 0.42, 0.3), metal_c])
    grip_c = m.distinct(grip_c, metal_c, 0.12)
    grip_tex = (
        m.grain(grip_c, (0, 0, 1))
        if wooden_grip
        else m.blend(grip_c, m.shade(grip_c, 0.7), freq=40)
    )
    W = rng.uniform(0.024, 0.032)
    grip_angle = np.radians(rng.uniform(12, 22))
    dark = m.solid((0.02, 0.02, 0.02), noise=0)
    if revolver:
        bl = rng.uniform(0.08, 0.16)
        a.add("barrel", cylinder(0.009, (0.02, 0, 0.0), (0.02 + bl, 0, 0.0), 14), metal)
        a.add("barrel_rib", box([bl, 0.008, 0.01], (0.02 + bl / 2, 0, 0.01)), metal)
        a.add("muzzle", cylinder(0.005, (0.02 + bl, 0, 0), (0.0205 + bl, 0, 0), 10), dark)
        a.add("cylinder", cylinder(0.02, (-0.025, 0, -0.008), (0.02, 0, -0.008), 12), metal)
        a.add("frame", box([0.07, W * 0.7, 0.035], (-0.025, 0, -0.01)), metal)
        a.add(
            "hammer",
            box([0.012, 0.008, 0.02], (0, 0, 0.008)).transformed(
                rotation_y(-0.4), (-0.058, 0, 0.006)
            ),
            metal,
        )
        top_x, top_z = -0.05, -0.025
    else:
        sl = rng.uniform(0.16, 0.21)
        sh = rng.uniform(0.028, 0.036)
        x0 = -0.07
        slide_c = metal_c if rng.random() < 0.7 else m.metal()
        a.add(
            "slide",
            box([sl, W, sh], (x0 + sl / 2, 0, 0)),
            m.stripes(slide_c, m.shade(slide_c, 0.6), (1, 0, 0), 0.006, 0.4)
            if rng.random() < 0.5
            else m.solid(slide_c),
        )
        a.add(
            "frame",
            box([sl * 0.85, W * 0.95, 0.022], (x0 + sl * 0.44, 0, -sh / 2 - 0.011)),
            m.solid(grip_c if rng.random() < 0.5 else metal_c),
        )
        a.add("muzzle", cylinder(0.005, (x0 + sl, 0, 0.002), (x0 + sl + 0.001, 0, 0.002), 10), dark)
        a.add("front_sight", box([0.006, 0.004, 0.006], (x0 + sl - 0.01, 0, sh / 2 + 0.003)), metal)
        a.add("rear_sight", box([0.008, W * 0.8, 0.007], (x0 + 0.01, 0, sh / 2 + 0.0035)), metal)
        a.add(
            "ejection_port",
            box([0.03, 0.001, 0.012], (x0 + sl * 0.55, -W / 2 - 0.0005, 0.004)),
            dark,
        )
        top_x, top_z = x0 + 0.005, -sh / 2 - 0.01
    # grip: a quadrilateral raked back by grip_angle, and a trigger guard in front of it
    gl = rng.uniform(0.09, 0.12)
    gw = rng.uniform(0.03, 0.04)
    back = np.array([top_x, top_z])
    down = np.array([-np.sin(grip_angle), -np.cos(grip_angle)])
    fwd = np.array([np.cos(grip_angle), -np.sin(grip_angle)])
    poly = np.array(
        [back, back + down * gl, back + down * gl + fwd * gw, back + fwd * (gw + 0.012)]
    )
    if revolver:
        poly = chaikin(poly, 2)
    a.add("grip", prism(poly, W * 1.05, "xz"), grip_tex)
    gx = top_x + gw + 0.025
    a.add(
        "trigger_guard",
        tube(arc_points((gx, 0, top_z + 0.002), 0.021, np.pi * 1.05, 2 * np.pi, 10), 0.0035, 6),
        metal,
    )
    a.add("trigger", box([0.005, 0.005, 0.016], (gx - 0.004, 0, top_z - 0.006)), metal)
    if not revolver:
        a.add(
            "magazine_base",
            box(
                [gw + 0.006, W * 1.1, 0.006],
                tuple(np.r_[back + down * gl + fwd * gw / 2, 0.0][[0, 2, 1]]),
            ),
            dark,
        )
    return a


# ------------------------------------------------------------------------------------- guitar
def _acoustic_outline(rng, scale=1.0) -> np.ndarray:
    r1, r2 = rng.uniform(0.18, 0.21) * scale, rng.uniform(0.13, 0.16) * scale
    Hb = rng.uniform(0.48, 0.52) * scale
    waist = rng.uniform(0.1, 0.13) * scale
    z = np.linspace(0, Hb, 60)
    c1 = np.sqrt(np.clip(r1**2 - (z - r1) ** 2, 0, None))
    c2 = np.sqrt(np.clip(r2**2 - (z - (Hb - r2)) ** 2, 0, None))
    between = (z > r1) & (z < Hb - r2)
    hw = np.maximum(np.maximum(c1, c2), np.where(between, waist, 0))
    hw[0] = hw[-1] = 0
    right = np.stack([hw[1:-1], z[1:-1]], -1)
    left = np.stack([-hw[1:-1][::-1], z[1:-1][::-1]], -1)
    return np.concatenate([[[0, 0]], right, [[0, Hb]], left])


def _electric_outline(rng) -> np.ndarray:
    s = rng.uniform(0.9, 1.1)
    horn_r, horn_l = rng.uniform(0.06, 0.11), rng.uniform(0.02, 0.07)
    ctrl = (
        np.array(
            [
                [0.0, 0.0],
                [0.15, 0.02],
                [0.18, 0.12],
                [0.13, 0.22],
                [0.15, 0.3],
                [0.12, 0.3 + horn_r],
                [0.06, 0.31],
                [0.03, 0.28],
                [-0.03, 0.28],
                [-0.07, 0.3],
                [-0.11, 0.3 + horn_l],
                [-0.15, 0.29],
                [-0.13, 0.21],
                [-0.18, 0.12],
                [-0.15, 0.02],
            ]
        )
        * s
    )
    return chaikin(ctrl, 3)


def guitar(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    kind = pick(rng, ["acoustic", "electric", "bass"], p=[0.5, 0.38, 0.12])
    if kind == "acoustic":
        outline = _acoustic_outline(rng)
        depth = rng.uniform(0.09, 0.12)
        top_c = (
            hsv(rng.uniform(0.08, 0.12), rng.uniform(0.3, 0.6), rng.uniform(0.7, 0.9))
            if rng.random() < 0.7
            else m.paint()
        )
        body_tex = m.grain(top_c, (0, 0, 1))
    else:
        outline = _electric_outline(rng)
        depth = rng.uniform(0.04, 0.05)
        top_c = m.paint() if rng.random() < 0.7 else m.wood()
        body_tex = m.blend(top_c, m.shade(top_c, 0.45), freq=3, threshold=0.62)
    Hb = float(outline[:, 1].max())
    a.add("body", prism(outline, depth, "yz"), body_tex)
    front = depth / 2
    neck_len = rng.uniform(0.42, 0.48) * (1.3 if kind == "bass" else 1.0)
    nw = 0.045 if kind != "bass" else 0.05
    z_join = Hb - 0.04
    z_nut = z_join + neck_len
    neck_c = m.wood()
    a.add(
        "neck",
        box([0.025, nw, neck_len + 0.04], (front - 0.02, 0, z_join + (neck_len + 0.04) / 2)),
        m.grain(neck_c, (0, 0, 1)),
    )
    fb_z0 = Hb * 0.62 if kind == "acoustic" else Hb * 0.55
    a.add(
        "fretboard",
        box([0.006, nw * 0.98, z_nut - fb_z0], (front + 0.003, 0, (z_nut + fb_z0) / 2)),
        m.solid((0.12, 0.08, 0.06)),
    )
    for frac in (0.15, 0.27, 0.38, 0.48, 0.62, 0.7):
        z = z_nut - frac * neck_len * 0.85
        if z > fb_z0:
            a.add(
                "marker",
                cylinder(0.004, (front + 0.006, 0, z), (front + 0.0065, 0, z), 8),
                m.solid((0.92, 0.92, 0.88), noise=0),
            )
    # headstock with tuners
    hs_len = rng.uniform(0.15, 0.2)
    inline = kind != "acoustic" and rng.random() < 0.6
    hs_c = neck_c if rng.random() < 0.5 else (0.08, 0.08, 0.08)
    if inline:
        poly = np.array(
            [
                [-nw / 2, 0],
                [nw / 2, 0],
                [nw / 2 + 0.01, hs_len * 0.3],
                [nw * 0.9, hs_len],
                [-nw / 2 - 0.005, hs_len * 0.95],
            ]
        )
    else:
        poly = np.array([[-nw / 2, 0], [nw / 2, 0], [nw * 0.9, hs_len], [-nw * 0.9, hs_len]])
    a.add("headstock", prism(poly, 0.018, "yz", (front - 0.02, 0, z_nut)), m.solid(hs_c))
    tuner = m.solid(m.metal(dark=False))
    n_str = 4 if kind == "bass" else 6
    if inline:
        for k in range(n_str):
            z = z_nut + hs_len * (0.25 + 0.7 * k / n_str)
            a.add(
                "tuner",
                cylinder(0.005, (front - 0.02, nw / 2, z), (front - 0.02, nw / 2 + 0.03, z), 8),
                tuner,
            )
    else:
        per_side = n_str // 2
        for k in range(per_side):
            z = z_nut + hs_len * (0.25 + 0.65 * k / per_side)
            for side in (1, -1):
                y0 = side * nw * 0.7
                a.add(
                    "tuner",
                    cylinder(0.005, (front - 0.02, y0, z), (front - 0.02, y0 + side * 0.03, z), 8),
                    tuner,
                )
    # body furniture
    bridge_z = Hb * (0.22 if kind == "acoustic" else 0.2)
    a.add(
        "bridge",
        box([0.008, 0.09 if kind == "acoustic" else 0.07, 0.02], (front + 0.004, 0, bridge_z)),
        m.solid((0.1, 0.07, 0.05) if kind == "acoustic" else m.metal(dark=False)),
    )
    if kind == "acoustic":
        hole_z = Hb * 0.6
        hole_r = rng.uniform(0.04, 0.05)
        a.add(
            "soundhole",
            cylinder(hole_r, (front, 0, hole_z), (front + 0.001, 0, hole_z), 28),
            m.solid((0.03, 0.02, 0.02), noise=0),
        )
        ring = arc_points((front + 0.001, 0, hole_z), hole_r * 1.15, 0, 2 * np.pi, 28, "yz")[:-1]
        a.add("rosette", tube(ring, 0.004, 6, closed=True), m.solid(m.accent(top_c)))
        if rng.random() < 0.6:
            t = np.linspace(0, 1, 12)
            guard = np.stack(
                [-hole_r * 1.2 - 0.06 * np.sin(np.pi * t), hole_z - hole_r - 0.05 * t + 0.1 * t**2],
                -1,
            )
            guard = np.concatenate([guard, [[-hole_r * 0.6, hole_z - hole_r * 0.9]]])
            a.add(
                "pickguard",
                prism(chaikin(guard, 1), 0.002, "yz", (front + 0.001, 0, 0)),
                m.solid((0.15, 0.08, 0.05)),
            )
    else:
        n_pick = int(rng.integers(1, 4))
        for k in range(n_pick):
            z = bridge_z + 0.04 + k * 0.055
            a.add(
                "pickup",
                box([0.006, 0.07, 0.02], (front + 0.003, 0, z)),
                m.solid(pick(rng, [(0.05, 0.05, 0.05), (0.9, 0.9, 0.85), m.metal(dark=False)])),
            )
        for k in range(int(rng.integers(2, 5))):
            a.add(
                "knob",
                cylinder(
                    0.009,
                    (front, -0.09 - 0.01 * k, 0.06 + 0.035 * k),
                    (front + 0.012, -0.09 - 0.01 * k, 0.06 + 0.035 * k),
                    12,
                ),
                m.solid(pick(rng, [(0.05, 0.05, 0.05), (0.9, 0.9, 0.9)])),
            )
    string = m.solid((0.85, 0.85, 0.8), noise=0)
    for k in range(n_str):
        y = (k - (n_str - 1) / 2) * nw * 0.14
        a.add(
            "string",
            box([0.0015, 0.0015, z_nut - bridge_z], (front + 0.009, y, (z_nut + bridge_z) / 2)),
            string,
        )
    return a


# ------------------------------------------------------------------------------------- bottle
def bottle(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly(symmetry=Symmetry("continuous", (0.0, 0.0, 1.0)))
    kind = pick(rng, ["wine", "soda", "beer", "jar"], p=[0.35, 0.3, 0.2, 0.15])
    R = {"wine": 0.037, "soda": 0.034, "beer": 0.03, "jar": 0.045}[kind] * rng.uniform(0.85, 1.15)
    Hb = {"wine": 0.19, "soda": 0.16, "beer": 0.12, "jar": 0.12}[kind] * rng.uniform(0.85, 1.15)
    rn = {"wine": 0.013, "soda": 0.013, "beer": 0.012, "jar": 0.03}[kind] * rng.uniform(0.9, 1.1)
    shoulder = {"wine": 0.06, "soda": 0.05, "beer": 0.05, "jar": 0.015}[kind] * rng.uniform(
        0.8, 1.2
    )
    neck = {"wine": 0.08, "soda": 0.04, "beer": 0.07, "jar": 0.012}[kind] * rng.uniform(0.8, 1.2)
    z = np.linspace(0, Hb + shoulder + neck, 48)
    s = _smoothstep((z - Hb) / shoulder)
    r = R + (rn - R) * (s if kind != "soda" else s**0.7)
    if kind == "soda" and rng.random() < 0.7:  # moulded ribs on the body (still axisymmetric)
        r = r * (1 - 0.04 * (z < Hb * 0.9) * (0.5 + 0.5 * np.cos(z / Hb * 2 * np.pi * 5)))
    r[0] = R * 0.92
    prof = (
        [(0, 0)]
        + list(zip(r, z, strict=True))
        + [(rn * 1.15, z[-1]), (rn * 1.15, z[-1] + 0.006), (0, z[-1] + 0.006)]
    )
    glass_c = pick(
        rng,
        [(0.13, 0.4, 0.18), (0.4, 0.22, 0.08), (0.3, 0.5, 0.7), (0.72, 0.82, 0.82), m.paint()],
        p=[0.3, 0.25, 0.15, 0.15, 0.15],
    )
    a.add("glass", lathe(prof, 40), m.solid(glass_c, noise=0.04, axisymmetric=True))
    if rng.random() < 0.85:  # label: a band with printed stripes (bands only: symmetric)
        z0 = Hb * rng.uniform(0.15, 0.35)
        z1 = min(z0 + Hb * rng.uniform(0.3, 0.55), Hb * 0.95)
        zz = np.linspace(z0, z1, 6)
        rr = np.interp(zz, z, r) * 1.006
        c1, c2 = m.paint(), pick(rng, [(0.95, 0.93, 0.88), m.paint()])
        edges = np.sort(rng.uniform(z0, z1, int(rng.integers(1, 4))))
        cols = [c1 if k % 2 == 0 else c2 for k in range(len(edges) + 1)]
        a.add(
            "label",
            lathe(np.stack([rr, zz], -1), 40),
            m.bands((0, 0, 1), edges, cols, axisymmetric=True),
        )
    top = z[-1] + 0.006
    cap_c = pick(rng, [m.paint(), (0.8, 0.7, 0.3), (0.85, 0.85, 0.87), (0.1, 0.1, 0.1)])
    if kind == "wine":  # foil capsule over the top of the neck
        zz = np.linspace(top - neck * 0.6, top, 4)
        rr = np.interp(zz, z, r) * 1.02
        rr[-1] = rn * 1.2
        prof = list(zip(rr, zz, strict=True)) + [(0, top + 0.002)]
        a.add("capsule", lathe(prof, 40), m.solid(cap_c, axisymmetric=True))
    else:
        cap_h = 0.012 if kind != "jar" else 0.02
        cap_r = rn * (1.25 if kind != "jar" else 1.15)
        a.add(
            "cap",
            lathe(
                [
                    (0, top - cap_h * 0.3),
                    (cap_r, top - cap_h * 0.3),
                    (cap_r, top + cap_h * 0.7),
                    (0, top + cap_h * 0.7),
                ],
                40,
            ),
            m.solid(cap_c, axisymmetric=True),
        )
    return a


# ---------------------------------------------------------------------------------------- mug
def mug(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    R, H = rng.uniform(0.036, 0.05), rng.uniform(0.08, 0.11)
    R_top = R * rng.uniform(0.95, 1.15)
    t = rng.uniform(0.004, 0.006)
    body_c = m.paint() if rng.random() < 0.6 else (0.95, 0.95, 0.94)
    inner_c = body_c if rng.random() < 0.5 else (0.95, 0.95, 0.94)
    outer = [
        (0, 0),
        (R * 0.85, 0),
        (R, 0.008),
        (R_top, H),
        (R_top - t / 2, H + t * 0.3),
        (R_top - t, H),
    ]
    a.add("outer_wall", lathe(outer, 40), m.solid(body_c))
    inner = [(R_top - t, H), (R - t, 0.012), (R * 0.8, 0.008), (0, 0.008)]
    a.add("inner_wall", lathe(inner, 40), m.solid(m.shade(inner_c, 0.9)))
    # handle on +y: a D-shaped loop
    hw, hh = rng.uniform(0.022, 0.035), H * rng.uniform(0.28, 0.38)
    zc = H * rng.uniform(0.45, 0.55)
    ang = np.linspace(np.pi / 2 + 0.25, -np.pi / 2 - 0.25, 16)
    path = np.stack(
        [
            np.zeros_like(ang),
            R * 0.9 + hw * np.cos(ang) * np.where(np.cos(ang) > 0, 1, 0.2),
            zc + hh * np.sin(ang),
        ],
        -1,
    )
    a.add("handle", tube(path, rng.uniform(0.004, 0.007), 10), m.solid(body_c))
    # a printed decal on the front (+x) side: breaks the remaining symmetry
    a0, a1 = -rng.uniform(0.4, 0.9), rng.uniform(0.4, 0.9)
    z0 = H * rng.uniform(0.2, 0.35)
    z1 = H * rng.uniform(0.65, 0.85)
    zz = np.linspace(z0, z1, 6)
    rr = R + (R_top - R) * (zz - 0.008) / (H - 0.008) + 0.0008
    th = np.linspace(a0, a1, 12)
    grid = np.stack(
        [
            rr[:, None] * np.cos(th)[None],
            rr[:, None] * np.sin(th)[None],
            np.broadcast_to(zz[:, None], (6, 12)),
        ],
        -1,
    )
    a.add("decal", sheet(grid), m.blend(m.accent(body_c), m.paint(), freq=12, threshold=0.45))
    return a
