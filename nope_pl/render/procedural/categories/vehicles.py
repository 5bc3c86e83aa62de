"""Vehicles: airplane, car, watercraft (training); bus, train, skateboard (unseen).

Front (+x) is the direction of travel: an airplane's nose, a car's bonnet, a ship's bow,
a skateboard's nose. +y is the vehicle's left.
"""

from __future__ import annotations

import numpy as np

from nope_pl.render.procedural.assembly import Assembly
from nope_pl.render.procedural.categories.common import Materials, add_wheel, pick
from nope_pl.render.procedural.shapes import (
    box,
    cylinder,
    ellipsoid,
    frustum,
    loft,
    prism,
    ring_at,
    rotation_x,
    rounded_rect,
    superellipse,
    tube,
)

__all__ = ["airplane", "car", "watercraft", "bus", "train", "skateboard"]


def _lofted_body(xs, widths, z_bottoms, z_tops, exponent=5.0, n_around=28) -> np.ndarray:
    """Rings (len(xs), n_around, 3) of superellipse sections in yz planes along x."""
    base = superellipse(0.5, 0.5, exponent, n_around)
    rings = []
    for x, w, zb, zt in zip(xs, widths, z_bottoms, z_tops, strict=True):
        sec = base * np.array([max(w, 1e-3), max(zt - zb, 1e-3)])
        rings.append(ring_at(sec, (x, 0.0, (zb + zt) / 2), "yz"))
    return np.stack(rings)


# --------------------------------------------------------------------------------- airplane
def _wing(x_le_root, chord_root, chord_tip, half_span, sweep_rad, thickness, side):
    """Trapezoidal wing panel in the xy plane from y=0 to y=side*half_span."""
    x_le_tip = x_le_root - np.tan(sweep_rad) * half_span
    poly = np.array(
        [
            [x_le_root, 0.0],
            [x_le_root - chord_root, 0.0],
            [x_le_tip - chord_tip, side * half_span],
            [x_le_tip, side * half_span],
        ]
    )
    return prism(poly, thickness, "xy")


def airplane(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    L = 1.0
    R = rng.uniform(0.04, 0.07)
    propeller = rng.random() < 0.3
    n_engines = 0 if propeller else int(pick(rng, [2, 4, 2, 0], p=[0.55, 0.2, 0.15, 0.1]))
    # fuselage: elliptic nose, long straight cabin, tapered and raised tail cone
    t = np.linspace(0, 1, 26)
    nose_len, tail_len = rng.uniform(0.08, 0.16), rng.uniform(0.25, 0.35)
    r = np.full_like(t, R)
    nose = t < nose_len
    r[nose] = R * np.sqrt(np.clip(1 - (1 - t[nose] / nose_len) ** 2, 0.004, 1))
    s = np.clip((t - (1 - tail_len)) / tail_len, 0, 1)
    r *= 1 - 0.78 * s
    zc = R * 0.55 * s**1.5
    xs = L / 2 - t * L
    rings = _lofted_body(xs, 2 * r, zc - r, zc + r * 1.04, exponent=2.0, n_around=24)
    main = pick(rng, [(0.93, 0.93, 0.94), m.paint(), (0.8, 0.82, 0.86)], p=[0.45, 0.4, 0.15])
    livery = m.paint()
    belly = m.shade(main, 0.75) if rng.random() < 0.5 else (0.6, 0.62, 0.66)
    a.add(
        "fuselage",
        loft(rings),
        m.bands(
            (0, 0, 1),
            [-0.25 * R, -0.05 * R, 0.12 * R, 0.3 * R],
            [belly, livery, main, (0.12, 0.14, 0.2), main],
        ),
    )
    a.add(
        "cockpit",
        ellipsoid([L / 2 - nose_len * L * 0.75, 0, R * 0.45], [0.03, R * 0.62, R * 0.38]),
        m.solid(m.glass()),
    )
    # main wings
    wing_tex = m.solid(pick(rng, [(0.75, 0.77, 0.8), main]))
    sweep = np.radians(rng.uniform(0, 8) if propeller else rng.uniform(18, 38))
    half_span = rng.uniform(0.38, 0.55) * L
    chord_root = rng.uniform(0.14, 0.24) * L
    chord_tip = chord_root * rng.uniform(0.25, 0.55)
    x_wing = rng.uniform(0.02, 0.12) * L
    z_wing = pick(rng, [-0.55, 0.0, 0.75], p=[0.6, 0.15, 0.25]) * R
    dihedral = np.radians(rng.uniform(0, 7) if z_wing <= 0 else rng.uniform(-3, 2))
    for side in (1, -1):
        w = _wing(x_wing + chord_root / 2, chord_root, chord_tip, half_span, sweep, 0.012, side)
        a.add("wing", w.transformed(rotation_x(side * dihedral), (0, 0, z_wing)), wing_tex)
    # tail: horizontal stabiliser (or T-tail) and vertical fin
    tail_tex = m.solid(livery if rng.random() < 0.7 else main)
    fin_h = rng.uniform(2.2, 3.4) * R
    fin_root = rng.uniform(0.12, 0.18) * L
    x_fin = -L / 2 + fin_root + 0.01
    z_tail = R * 0.55
    fin_sweep = np.radians(rng.uniform(25, 45))
    fin = np.array(
        [
            [x_fin, 0],
            [x_fin - fin_root, 0],
            [x_fin - fin_root + fin_h * np.tan(fin_sweep) * 0.5, fin_h],
            [x_fin - fin_root + fin_h * np.tan(fin_sweep) * 0.5 + fin_root * 0.45, fin_h],
        ]
    )
    a.add("fin", prism(fin, 0.01, "xz", (0, 0, z_tail)), tail_tex)
    t_tail = rng.random() < 0.2
    stab_z = z_tail + (fin_h * 0.97 if t_tail else 0.1 * R)
    stab_x = x_fin - fin_root * 0.3 + (fin_h * np.tan(fin_sweep) * 0.5 if t_tail else 0)
    stab_span = rng.uniform(0.13, 0.2) * L
    for side in (1, -1):
        st = _wing(stab_x, fin_root * 0.8, fin_root * 0.4, stab_span, sweep * 1.1, 0.008, side)
        a.add("stabiliser", st.transformed(t=(0, 0, stab_z)), wing_tex)
    # engines or propeller
    engine_tex = m.solid(pick(rng, [(0.55, 0.57, 0.6), main, (0.25, 0.26, 0.3)]))
    r_eng = rng.uniform(0.45, 0.7) * R
    spans = {2: [0.33], 4: [0.28, 0.58], 0: []}[n_engines]
    for frac in spans:
        y = frac * half_span
        x_le = x_wing + chord_root / 2 - np.tan(sweep) * y
        z = z_wing + np.tan(dihedral) * y - r_eng * 1.1
        for side in (1, -1):
            p0 = np.array([x_le + 0.05 * L, side * y, z])
            p1 = p0 - [0.22 * L, 0, 0]
            a.add("engine", frustum(r_eng, r_eng * 0.75, p0, p1, 18), engine_tex)
            a.add(
                "intake",
                cylinder(r_eng * 0.8, p0, p0 + [0.004, 0, 0], 18),
                m.solid((0.1, 0.1, 0.12)),
            )
    if propeller:
        tip = np.array([L / 2 + 0.005, 0, 0])
        a.add("spinner", frustum(R * 0.45, 0.005, tip, tip + [0.06, 0, 0], 16), m.solid(livery))
        n_blades = int(rng.integers(2, 5))
        for k in range(n_blades):
            ang = 2 * np.pi * k / n_blades + rng.uniform(0, 1)
            blade = box([0.008, 0.025, 2.6 * R], (tip[0] + 0.02, 0, 1.3 * R))
            a.add("blade", blade.transformed(rotation_x(ang)), m.solid((0.15, 0.15, 0.17)))
    return a


# -------------------------------------------------------------------------------------- car
def car(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    style = pick(
        rng,
        ["sedan", "hatch", "suv", "sports", "pickup", "van"],
        p=[0.3, 0.2, 0.2, 0.12, 0.1, 0.08],
    )
    L = rng.uniform(3.8, 5.0) * (0.85 if style == "hatch" else 1.0)
    W = rng.uniform(1.7, 1.95)
    wheel_r = rng.uniform(0.3, 0.34) * (1.15 if style in ("suv", "pickup") else 1.0)
    clearance = wheel_r * (0.75 if style in ("suv", "pickup") else 0.5)
    belt = wheel_r * 2 + rng.uniform(0.2, 0.35) * (0.8 if style == "sports" else 1.0)
    if style in ("suv", "pickup", "van"):
        belt += 0.15
    roof = belt + {
        "sedan": 0.5,
        "hatch": 0.55,
        "suv": 0.68,
        "sports": 0.38,
        "pickup": 0.62,
        "van": 0.9,
    }[style] * rng.uniform(0.9, 1.1)
    hood = belt - rng.uniform(0.02, 0.12)
    # lower body: rounded box whose top follows bumper -> bonnet -> belt -> boot -> bumper
    xs = np.linspace(-L / 2, L / 2, 18)
    bump = belt - rng.uniform(0.25, 0.4)
    z_top = np.interp(
        xs,
        [-L / 2, -L / 2 + 0.3, L / 2 - 0.5, L / 2 - 0.05, L / 2],
        [bump, belt, hood, bump + 0.05, bump - 0.05],
    )
    end = np.clip(1 - (L / 2 - np.abs(xs)) / 0.35, 0, 1)
    widths = W * (1 - 0.12 * end**2)
    z_bot = clearance + 0.08 * end
    paint = m.paint()
    trim = (0.12, 0.12, 0.13)
    body_tex = m.bands((0, 0, 1), [clearance + 0.14], [trim, paint])
    a.add("body", loft(_lofted_body(xs, widths, z_bot, z_top, exponent=6.0)), body_tex)
    # cabin (greenhouse): glass with a painted roof
    x_ws = L / 2 - rng.uniform(1.3, 1.7) * (0.9 if style == "van" else 1.0)
    if style in ("suv", "van", "hatch"):
        x_back = -L / 2 + 0.15
    elif style == "pickup":
        x_back = x_ws - 1.5
    else:
        x_back = -L / 2 + rng.uniform(0.7, 1.0)
    ws_len = rng.uniform(0.5, 0.8) * (1.3 if style == "sports" else 1.0)
    rear_len = 0.12 if style in ("suv", "van", "pickup") else rng.uniform(0.4, 0.8)
    cx = np.linspace(x_back, x_ws, 14)
    prof = np.minimum(np.clip((x_ws - cx) / ws_len, 0, 1), np.clip((cx - x_back) / rear_len, 0, 1))
    c_top = belt - 0.01 + (roof - belt) * np.maximum(prof, 0.03) ** 0.7
    c_w = W * 0.9 - 0.15 * prof
    cabin_tex = m.bands((0, 0, 1), [roof - 0.07], [m.glass(), paint])
    a.add(
        "cabin", loft(_lofted_body(cx, c_w, np.full_like(cx, belt - 0.05), c_top, 4.0)), cabin_tex
    )
    if style == "pickup":  # open bed: walls on the rear deck
        bed_len = x_back - (-L / 2 + 0.15)
        bx = -L / 2 + 0.15 + bed_len / 2
        for y in (W / 2 - 0.05, -W / 2 + 0.05):
            a.add(
                "bed_wall", box([bed_len, 0.06, 0.3], (bx, y * 0.98, belt + 0.12)), m.solid(paint)
            )
        a.add(
            "tailgate", box([0.06, W * 0.96, 0.3], (-L / 2 + 0.18, 0, belt + 0.12)), m.solid(paint)
        )
        a.add("bed_floor", box([bed_len, W * 0.9, 0.02], (bx, 0, belt)), m.solid(trim))
    # wheels
    wheelbase = L * rng.uniform(0.58, 0.64)
    tyre, hub = m.solid(m.rubber()), m.solid(m.metal(dark=rng.random() < 0.3))
    x_front = wheelbase / 2 + rng.uniform(-0.1, 0.1)
    for x in (x_front, x_front - wheelbase):
        for side in (1, -1):
            add_wheel(
                a, m, (x, side * (W / 2 - 0.1), wheel_r), wheel_r, 0.22, tyre, hub, outward=side
            )
    # lights and grille: front white/yellow, rear red
    lamp = m.solid((1.0, 0.95, 0.75), noise=0)
    for side in (1, -1):
        a.add(
            "headlight",
            ellipsoid((L / 2 - 0.08, side * W * 0.33, hood - 0.12), [0.08, 0.16, 0.06]),
            lamp,
        )
        a.add(
            "taillight",
            box([0.05, 0.3, 0.1], (-L / 2 + 0.04, side * W * 0.35, belt - 0.12)),
            m.solid((0.8, 0.05, 0.05), noise=0),
        )
    a.add("grille", box([0.05, W * 0.35, 0.16], (L / 2 - 0.02, 0, bump - 0.02)), m.solid(trim))
    return a


# ------------------------------------------------------------------------------- watercraft
def _hull(L, B, D, n=22, bow_power=1.6, transom=0.75, exponent=3.0):
    """Hull rings from stern (-L/2) to bow (+L/2): U-sections below a flat deck at z=0."""
    t = np.linspace(0, 1, n)  # 0 stern, 1 bow
    half_w = (
        B
        / 2
        * np.where(
            t < 0.45,
            transom + (1 - transom) * np.sin(t / 0.45 * np.pi / 2),
            np.clip(1 - (np.clip(t - 0.45, 0, None) / 0.55) ** bow_power, 0.004, 1) ** 0.6,
        )
    )
    depth = D * (1 - 0.35 * t**2)
    theta = np.linspace(0, np.pi, 17)
    c, s = np.cos(theta), np.sin(theta)
    rings = []
    for x, w, d in zip(L / 2 - (1 - t) * L, half_w, depth, strict=True):
        yb = w * np.sign(c) * np.abs(c) ** (2 / exponent)
        zb = -d * np.abs(s) ** (2 / exponent)
        deck_y = np.linspace(-w, w, 7)[1:-1]
        ring = np.concatenate([np.stack([yb, zb], -1), np.stack([deck_y, np.zeros(5)], -1)])
        rings.append(ring_at(ring[::-1], (x, 0, 0), "yz"))
    return np.stack(rings), half_w


def watercraft(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    kind = pick(rng, ["sailboat", "yacht", "ship", "speedboat"], p=[0.3, 0.3, 0.25, 0.15])
    L = 1.0
    B = L * {"sailboat": 0.3, "yacht": 0.27, "ship": 0.16, "speedboat": 0.33}[kind]
    B *= rng.uniform(0.85, 1.15)
    D = B * rng.uniform(0.35, 0.55)
    rings, half_w = _hull(L, B, D, transom=rng.uniform(0.6, 0.85))
    hull_colour = pick(rng, [(0.92, 0.92, 0.93), m.paint(), (0.1, 0.12, 0.2)])
    bottom = pick(rng, [(0.6, 0.1, 0.08), (0.15, 0.15, 0.17), (0.2, 0.3, 0.55)])
    stripe = m.accent(hull_colour)
    a.add(
        "hull",
        loft(rings),
        m.bands(
            (0, 0, 1), [-0.55 * D, -0.45 * D], [bottom, stripe, hull_colour], max_edge_fraction=0.02
        ),
    )
    # deck: hull outline at deck level
    xs = np.linspace(-L / 2, L / 2, len(half_w))
    outline = np.concatenate(
        [np.stack([xs, half_w * 0.97], -1), np.stack([xs[::-1], -half_w[::-1] * 0.97], -1)]
    )
    deck_colour = pick(rng, [m.wood(), (0.8, 0.8, 0.78), (0.45, 0.47, 0.5)])
    a.add("deck", prism(outline[:-1], 0.006, "xy", (0, 0, 0.002)), m.grain(deck_colour))
    glass = m.glass()
    white = (0.93, 0.93, 0.92)
    if kind == "sailboat":
        cab_l = L * rng.uniform(0.25, 0.35)
        a.add(
            "cabin",
            prism(
                rounded_rect(cab_l, B * 0.55, B * 0.15), B * 0.12, "xy", (-0.05 * L, 0, B * 0.06)
            ),
            m.bands((0, 0, 1), [B * 0.06], [white, glass]),
        )
        mast_x = L * rng.uniform(0.05, 0.15)
        mast_h = L * rng.uniform(0.9, 1.3)
        metal = m.solid(m.metal(dark=False))
        a.add("mast", cylinder(0.006, (mast_x, 0, 0), (mast_x, 0, mast_h), 8), metal)
        boom_z = B * 0.35
        boom_len = L * rng.uniform(0.35, 0.45)
        a.add(
            "boom", cylinder(0.005, (mast_x, 0, boom_z), (mast_x - boom_len, 0, boom_z), 8), metal
        )
        sail = m.solid(pick(rng, [(0.96, 0.95, 0.9), m.paint()]), noise=0.03)
        main_sail = np.array(
            [
                [mast_x - 0.004, boom_z + 0.01],
                [mast_x - boom_len, boom_z + 0.01],
                [mast_x - 0.004, mast_h * 0.97],
            ]
        )
        a.add("mainsail", prism(main_sail, 0.003, "xz"), sail)
        if rng.random() < 0.8:
            jib = np.array(
                [
                    [mast_x + 0.004, mast_h * 0.8],
                    [mast_x + 0.006, B * 0.15],
                    [L / 2 - 0.03, B * 0.1],
                ]
            )
            a.add("jib", prism(jib, 0.003, "xz", (0, 0.01, 0)), sail)
    elif kind in ("yacht", "speedboat"):
        tiers = 1 if kind == "speedboat" else int(rng.integers(2, 4))
        length, x0, z0 = L * rng.uniform(0.45, 0.6), -0.08 * L, 0.0
        for k in range(tiers):
            h = B * rng.uniform(0.2, 0.3) * (0.7 if kind == "speedboat" else 1.0)
            outline = rounded_rect(length, B * (0.75 - 0.1 * k), B * 0.12)
            outline[:, 0] += np.where(outline[:, 0] > 0, length * 0.15, 0)  # raked front
            a.add(
                "superstructure",
                prism(outline, h, "xy", (x0, 0, z0 + h / 2)),
                m.bands((0, 0, 1), [z0 + h * 0.4, z0 + h * 0.85], [white, glass, white]),
            )
            z0 += h
            length *= rng.uniform(0.6, 0.8)
            x0 -= 0.04 * L
        if rng.random() < 0.6:
            a.add(
                "radar_arch",
                tube(
                    [[x0 - 0.02, B * 0.3, z0], [x0, 0.0, z0 + B * 0.2], [x0 - 0.02, -B * 0.3, z0]],
                    0.008,
                    8,
                ),
                m.solid(white),
            )
    else:  # ship: bridge block at the stern, funnel, cargo on the fore deck
        bx = -L * rng.uniform(0.3, 0.36)
        bh = B * rng.uniform(0.6, 1.0)
        a.add(
            "bridge",
            box([L * 0.12, B * 0.85, bh], (bx, 0, bh / 2)),
            m.bands((0, 0, 1), [bh * 0.72, bh * 0.86], [white, glass, white]),
        )
        funnel_colour = m.paint()
        fx = bx - L * 0.08
        a.add(
            "funnel",
            cylinder(B * 0.12, (fx, 0, bh * 0.5), (fx, 0, bh * 1.25), 16),
            m.bands((0, 0, 1), [bh * 1.1], [funnel_colour, (0.1, 0.1, 0.1)]),
        )
        n_stacks = int(rng.integers(3, 7))
        for k in range(n_stacks):
            cx = bx + L * 0.1 + k * (L * 0.55 / n_stacks)
            h = B * rng.uniform(0.2, 0.45)
            a.add(
                "containers",
                box([L * 0.5 / n_stacks, B * 0.8, h], (cx, 0, h / 2)),
                m.stripes(m.paint(), m.paint(), (0, 1, 0), B * 0.2, 0.5),
            )
    return a


# -------------------------------------------------------------------------------------- bus
def bus(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    L = rng.uniform(9.0, 13.0)
    W = 2.55
    decks = 2 if rng.random() < 0.25 else 1
    clearance = 0.35
    H = (4.2 if decks == 2 else rng.uniform(2.9, 3.3)) - clearance
    paint, skirt, roof_c = m.paint(), m.paint(), (0.9, 0.9, 0.9)
    body = prism(rounded_rect(L, H, rng.uniform(0.15, 0.4)), W, "xz", (0, 0, clearance + H / 2))
    a.add(
        "body",
        body,
        m.bands((0, 0, 1), [clearance + 0.5, clearance + H - 0.3], [skirt, paint, roof_c]),
    )
    glass = m.solid(m.glass(), noise=0.02)
    pillar = m.solid(paint, noise=0.02)
    win_rows = [(1.25, 2.35)] if decks == 1 else [(1.2, 2.1), (2.65, 3.55)]
    front_gap = 2.4  # leave room for the front door
    for z0, z1 in win_rows:
        x0, x1 = -L / 2 + 0.4, L / 2 - front_gap
        for side in (1, -1):
            y = side * (W / 2 + 0.005)
            a.add(
                "windows", box([x1 - x0, 0.02, z1 - z0], ((x0 + x1) / 2, y, (z0 + z1) / 2)), glass
            )
            n_panes = max(int((x1 - x0) / rng.uniform(1.1, 1.6)), 2)
            for k in range(n_panes + 1):
                px = x0 + k * (x1 - x0) / n_panes
                a.add("pillar", box([0.12, 0.04, z1 - z0 + 0.02], (px, y, (z0 + z1) / 2)), pillar)
    # right-hand (-y) doors, windscreen, destination sign, rear window
    a.add("door", box([1.1, 0.03, 2.1], (L / 2 - 1.3, -W / 2 - 0.01, clearance + 1.1)), glass)
    if rng.random() < 0.6:
        a.add(
            "door",
            box([1.1, 0.03, 2.1], (rng.uniform(-1.5, 1.0), -W / 2 - 0.01, clearance + 1.1)),
            glass,
        )
    a.add("driver_window", box([1.3, 0.02, 1.0], (L / 2 - 1.2, W / 2 + 0.005, 1.85)), glass)
    ws_top = clearance + (2.45 if decks == 1 else 2.2)
    a.add(
        "windscreen",
        box([0.03, W - 0.2, ws_top - 1.0], (L / 2 + 0.005, 0, (ws_top + 1.0) / 2)),
        glass,
    )
    sign_z = ws_top + 0.22 if decks == 1 else 3.1
    a.add(
        "destination",
        box([0.03, W * 0.7, 0.25], (L / 2 + 0.01, 0, sign_z)),
        m.solid((1.0, 0.6, 0.1), noise=0),
    )
    if decks == 2:
        a.add("upper_windscreen", box([0.03, W - 0.3, 0.8], (L / 2 + 0.005, 0, 3.25)), glass)
    a.add("rear_window", box([0.03, W - 0.6, 0.7], (-L / 2 - 0.005, 0, H - 0.2)), glass)
    # wheels (two or three axles)
    tyre, hub = m.solid(m.rubber()), m.solid(m.metal(dark=False))
    axles = [L / 2 - 2.4, -L / 2 + 2.8]
    if L > 11.5 and rng.random() < 0.6:
        axles.append(-L / 2 + 4.1)
    for x in axles:
        for side in (1, -1):
            add_wheel(a, m, (x, side * (W / 2 - 0.2), 0.5), 0.5, 0.35, tyre, hub, outward=side)
    for side in (1, -1):
        a.add(
            "headlight",
            box([0.04, 0.35, 0.18], (L / 2 + 0.01, side * (W / 2 - 0.35), 0.75)),
            m.solid((1, 0.95, 0.8), noise=0),
        )
        a.add(
            "taillight",
            box([0.04, 0.2, 0.4], (-L / 2 - 0.01, side * (W / 2 - 0.2), 1.0)),
            m.solid((0.85, 0.05, 0.05), noise=0),
        )
    if rng.random() < 0.7:
        a.add(
            "roof_unit",
            box([2.0, 1.6, 0.25], (-L * 0.15, 0, clearance + H + 0.12)),
            m.solid((0.8, 0.8, 0.82)),
        )
    return a


# ------------------------------------------------------------------------------------ train
def train(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    kind = pick(rng, ["highspeed", "locomotive", "tram"], p=[0.4, 0.4, 0.2])
    W, H = 3.0, rng.uniform(3.6, 4.2)
    clearance = 0.9 if kind != "tram" else 0.45
    L = rng.uniform(16, 24) if kind != "tram" else rng.uniform(12, 18)
    n_cars = 1 if rng.random() < 0.6 else 2
    paint, stripe = m.paint(), m.paint()
    white = (0.92, 0.92, 0.92)
    main = pick(rng, [white, paint])
    glass = m.glass()
    wz0, wz1 = clearance + H * 0.42, clearance + H * 0.7
    body_tex = m.bands(
        (0, 0, 1),
        [clearance + H * 0.3, clearance + H * 0.36, wz0, wz1],
        [stripe, main, stripe, glass, main],
    )
    x_front = L / 2
    for car_idx in range(n_cars):
        x_mid = x_front - L / 2
        t = np.linspace(0, 1, 22)  # 0 rear .. 1 front
        xs = x_mid - L / 2 + t * L
        zb = np.full_like(t, clearance)
        zt = np.full_like(t, clearance + H)
        w = np.full_like(t, W)
        if car_idx == 0 and kind == "highspeed":
            nose = rng.uniform(0.2, 0.3)
            s = np.clip((t - (1 - nose)) / nose, 0, 1)
            zt = clearance + H * (1 - 0.75 * s**1.6)
            w = W * (1 - 0.55 * s**2.5)
            zb = clearance + 0.3 * s**2
        elif car_idx == 0:  # a sloped windscreen face on locomotives and trams
            s = np.clip((t - 0.97) / 0.03, 0, 1)
            zt = clearance + H * (1 - 0.12 * s)
        exponent = 4.0 if kind == "highspeed" else 8.0
        a.add("car_body", loft(_lofted_body(xs, w, zb, zt, exponent, 28)), body_tex)
        if kind == "locomotive" and car_idx == 0:
            a.add(
                "windscreen",
                box([0.05, W * 0.8, 0.9], (xs[-1] + 0.01, 0, wz0 + 0.6)),
                m.solid(glass),
            )
        # bogies with wheels
        bogie = m.solid((0.18, 0.18, 0.2))
        for bx in (x_mid + L / 2 - 3.0, x_mid - L / 2 + 3.0):
            a.add("bogie", box([2.8, W * 0.8, 0.5], (bx, 0, clearance - 0.3)), bogie)
            for dx in (-0.9, 0.9):
                for side in (1, -1):
                    a.add(
                        "wheel",
                        cylinder(
                            0.45, (bx + dx, side * 0.72, 0.45), (bx + dx, side * 0.85, 0.45), 16
                        ),
                        bogie,
                    )
        if rng.random() < 0.5 or kind == "tram":
            a.add(
                "roof_box",
                box([L * 0.25, W * 0.6, 0.3], (x_mid - L * 0.1, 0, clearance + H + 0.1)),
                m.solid((0.55, 0.56, 0.6)),
            )
        x_front -= L + 1.0
    if kind in ("highspeed", "tram") or rng.random() < 0.4:  # pantograph
        px = L / 2 - L * 0.35
        top = clearance + H + 0.05
        pts = [[px - 1.0, 0, top], [px, 0, top + 1.0], [px - 0.6, 0, top + 1.6]]
        arm = m.solid((0.3, 0.3, 0.3))
        a.add("pantograph", tube(pts, 0.05, 6), arm)
        a.add("pantograph_head", box([0.2, 1.6, 0.06], (pts[-1][0], 0, pts[-1][2])), arm)
    for side in (1, -1):
        a.add(
            "headlight",
            ellipsoid((L / 2 - 0.05, side * W * 0.3, clearance + 0.6), [0.05, 0.18, 0.12]),
            m.solid((1, 0.95, 0.8), noise=0),
        )
    return a


# ------------------------------------------------------------------------------- skateboard
def skateboard(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    L, Wd = rng.uniform(0.76, 0.84), rng.uniform(0.19, 0.22)
    thick = 0.012
    kick_nose, kick_tail = np.radians(rng.uniform(14, 22)), np.radians(rng.uniform(18, 28))
    truck_x = L / 2 - rng.uniform(0.15, 0.19)
    xs = np.linspace(-L / 2, L / 2, 30)
    tip = np.abs(xs) - (L / 2 - Wd / 2)
    w = Wd * np.sqrt(np.clip(1 - (np.clip(tip, 0, None) / (Wd / 2)) ** 2, 0.02, 1))
    kick_start = truck_x - 0.03
    z = np.where(xs > 0, np.tan(kick_nose), np.tan(kick_tail)) * np.clip(
        np.abs(xs) - kick_start, 0, None
    )
    base = superellipse(0.5, 0.5, 8.0, 20)
    grip_rings, deck_rings = [], []
    for x, wi, zi in zip(xs, w, z, strict=True):
        deck_rings.append(ring_at(base * [wi, thick], (x, 0, zi), "yz"))
        grip_rings.append(ring_at(base * [wi * 0.985, 0.002], (x, 0, zi + thick / 2 + 0.001), "yz"))
    graphic = m.blend(m.paint(), m.paint(), freq=rng.uniform(6, 14), threshold=0.5)
    a.add("deck", loft(np.stack(deck_rings)), graphic)
    grip = m.solid((0.1, 0.1, 0.11), noise=0.15, noise_freq=40)
    a.add("grip_tape", loft(np.stack(grip_rings)), grip)
    if rng.random() < 0.7:  # a logo on the grip near the nose
        a.add(
            "logo",
            box([0.05, Wd * 0.5, 0.002], (truck_x - 0.09, 0, thick / 2 + 0.003)),
            m.solid(m.paint(), noise=0),
        )
    metal = m.solid(m.metal(dark=rng.random() < 0.3))
    wheel = m.solid(m.plastic())
    wr, ww = rng.uniform(0.025, 0.03), rng.uniform(0.03, 0.04)
    axle_z = -thick / 2 - 0.045
    for tx in (truck_x, -truck_x):
        a.add("baseplate", box([0.06, 0.055, 0.01], (tx, 0, -thick / 2 - 0.005)), metal)
        a.add("kingpin", box([0.03, 0.03, 0.035], (tx, 0, -thick / 2 - 0.025)), metal)
        half = rng.uniform(0.08, 0.1)
        a.add("hanger", cylinder(0.009, (tx, -half, axle_z), (tx, half, axle_z), 10), metal)
        for side in (1, -1):
            c = np.array([tx, side * (half + ww / 2), axle_z])
            a.add("wheel", cylinder(wr, c - [0, ww / 2, 0], c + [0, ww / 2, 0], 18), wheel)
    return a
