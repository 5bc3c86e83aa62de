"""Appliances and electronics: display, loudspeaker, telephone (training); clock, dishwasher,
washer (unseen).

Front (+x) is the working face: the screen, the drivers, the dial, the door.
"""

from __future__ import annotations

import numpy as np

from nope_pl.render.procedural.assembly import Assembly
from nope_pl.render.procedural.categories.common import Materials, add_driver, pick
from nope_pl.render.procedural.shapes import (
    box,
    cylinder,
    ellipsoid,
    frustum,
    lathe,
    loft,
    prism,
    ring_at,
    rotation_x,
    rotation_y,
    rounded_rect,
    superellipse,
    tube,
)

__all__ = ["display", "loudspeaker", "telephone", "clock", "dishwasher", "washer"]

_DARK = (0.06, 0.06, 0.07)


def _ring_x(centre, radius, n=32) -> np.ndarray:
    """(n, 3) circle in the yz plane (facing +x) around ``centre``."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.asarray(centre, dtype=float) + radius * np.stack(
        [np.zeros_like(t), np.cos(t), np.sin(t)], -1
    )


def _disc_x(centre, radius, thickness, sections=32):
    """A disc facing +x: a cylinder along x of ``thickness`` centred at ``centre``."""
    c = np.asarray(centre, dtype=float)
    h = np.array([thickness / 2, 0, 0])
    return cylinder(radius, c - h, c + h, sections)


def _screen_content(a: Assembly, m: Materials, x, width, height, zc, yc=0.0, windows=True):
    """Wallpaper plus a couple of 'windows' and a task bar, so a screen shows its orientation."""
    wall = m.blend(m.glass(), m.shade(m.paint(), 0.6), freq=3, noise=0.02)
    a.add("screen", box([0.002, width, height], (x, yc, zc)), wall)
    if not windows:
        return
    a.add(
        "taskbar",
        box([0.003, width, height * 0.06], (x + 0.0005, yc, zc - height * 0.47)),
        m.solid((0.15, 0.15, 0.18), noise=0),
    )
    for _ in range(int(m.rng.integers(1, 3))):
        ww, wh = width * m.rng.uniform(0.25, 0.5), height * m.rng.uniform(0.3, 0.6)
        wy = yc + m.rng.uniform(-width / 2 + ww / 2, width / 2 - ww / 2)
        wz = zc + m.rng.uniform(-height * 0.4 + wh / 2, height / 2 - wh / 2)
        a.add(
            "window",
            box([0.003, ww, wh], (x + 0.001, wy, wz)),
            m.bands((0, 0, 1), [wz + wh / 2 - wh * 0.12], [(0.92, 0.92, 0.94), m.paint()], noise=0),
        )


# ------------------------------------------------------------------------------------ display
def display(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    bezel_c = pick(rng, [(0.08, 0.08, 0.09), (0.75, 0.76, 0.78), (0.92, 0.92, 0.92)])
    bezel = m.solid(bezel_c)
    if rng.random() < 0.2:  # CRT monitor
        W, Hs = rng.uniform(0.36, 0.45), rng.uniform(0.3, 0.38)
        D = rng.uniform(0.35, 0.45)
        base_h = 0.06
        zc = base_h + Hs / 2 + 0.01
        a.add("front", box([0.08, W, Hs], (0.04, 0, zc)), bezel)
        xs = np.linspace(0, -D, 6)
        t = np.linspace(0, 1, 6)
        rings = [
            ring_at(
                superellipse(W / 2 * (1 - 0.45 * ti), Hs / 2 * (1 - 0.4 * ti), 6.0, 24),
                (x, 0, zc + 0.02 * ti),
                "yz",
            )
            for x, ti in zip(xs, t, strict=True)
        ]
        a.add("tube", loft(np.stack(rings)), m.solid(m.shade(bezel_c, 0.9)))
        _screen_content(a, m, 0.081, W * 0.82, Hs * 0.78, zc + 0.01)
        a.add(
            "base", prism(superellipse(0.15, 0.15, 2.5, 24), 0.04, "xy", (-D * 0.3, 0, 0.03)), bezel
        )
        a.add(
            "button",
            box([0.01, 0.03, 0.012], (0.085, -W * 0.35, zc - Hs * 0.44)),
            m.solid((0.2, 0.7, 0.3), noise=0),
        )
        return a
    W = rng.uniform(0.45, 0.75)
    aspect = pick(rng, [16 / 9, 16 / 10, 4 / 3, 21 / 9], p=[0.5, 0.2, 0.15, 0.15])
    Hs = W / aspect
    D = rng.uniform(0.015, 0.04)
    b = rng.uniform(0.008, 0.03)
    stand = pick(rng, ["neck", "feet", "arm"], p=[0.6, 0.25, 0.15])
    lift = rng.uniform(0.08, 0.2) if stand != "feet" else rng.uniform(0.03, 0.08)
    zc = lift + Hs / 2
    a.add("panel", box([D, W, Hs], (0, 0, zc)), bezel)
    a.add(
        "back_cover",
        box([D * 1.5, W * 0.6, Hs * 0.55], (-D * 1.2, 0, zc)),
        m.solid(m.shade(bezel_c, 0.9)),
    )
    _screen_content(a, m, D / 2 + 0.001, W - 2 * b, Hs - 2 * b, zc)
    a.add(
        "led",
        box([0.004, 0.008, 0.004], (D / 2 + 0.002, W / 2 - b * 1.5, zc - Hs / 2 + b / 2)),
        m.solid(pick(rng, [(0.2, 0.9, 0.3), (0.2, 0.5, 1.0), (1.0, 0.6, 0.1)]), noise=0),
    )
    stand_c = m.solid(pick(rng, [bezel_c, m.metal()]))
    base_x = -D * 2
    if stand == "neck":
        neck_w = rng.uniform(0.04, 0.08)
        a.add("neck", box([0.02, neck_w, zc - 0.01], (base_x, 0, (zc - 0.01) / 2 + 0.01)), stand_c)
        shape = pick(rng, ["round", "rect"])
        if shape == "round":
            foot = prism(superellipse(0.1, rng.uniform(0.1, 0.16), 2.0, 28), 0.012, "xy")
        else:
            foot = prism(rounded_rect(0.18, rng.uniform(0.2, 0.3), 0.02), 0.012, "xy")
        a.add("foot", foot.transformed(t=(base_x + 0.02, 0, 0.006)), stand_c)
    elif stand == "feet":
        for y in (W * 0.38, -W * 0.38):
            g = prism(np.array([[0.08, 0], [-0.1, 0], [0.0, lift + 0.02]]), 0.02, "xz", (0, y, 0))
            a.add("foot", g, stand_c)
    else:  # arm: a bent support from a rear base
        p = [[-0.15, 0, 0.01], [-0.15, 0, zc * 0.6], [base_x, 0, zc]]
        a.add("arm", tube(p, 0.012, 10), stand_c)
        a.add(
            "foot",
            prism(superellipse(0.09, 0.09, 2.0, 24), 0.015, "xy", (-0.15, 0, 0.008)),
            stand_c,
        )
    return a


# -------------------------------------------------------------------------------- loudspeaker
def loudspeaker(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    kind = pick(rng, ["bookshelf", "tower", "sub"], p=[0.45, 0.4, 0.15])
    W = rng.uniform(0.18, 0.3)
    D = rng.uniform(0.2, 0.34)
    H = {
        "bookshelf": rng.uniform(0.28, 0.45),
        "tower": rng.uniform(0.8, 1.1),
        "sub": rng.uniform(0.3, 0.45),
    }[kind]
    if kind == "sub":
        W = D = H
    lift = 0.03 if kind == "tower" else 0.0
    wood = rng.random() < 0.5
    cab_c = m.wood() if wood else pick(rng, [(0.08, 0.08, 0.09), (0.9, 0.9, 0.9), m.paint()])
    cab = m.grain(cab_c, (0, 0, 1)) if wood else m.solid(cab_c)
    r = rng.uniform(0.005, 0.03)
    a.add("cabinet", prism(rounded_rect(D, W, r), H, "xy", (0, 0, lift + H / 2)), cab)
    baffle_c = cab_c if rng.random() < 0.4 else (0.07, 0.07, 0.08)
    a.add("baffle", box([0.006, W - 0.01, H - 0.01], (D / 2, 0, lift + H / 2)), m.solid(baffle_c))
    cone = m.solid(
        pick(rng, [(0.12, 0.12, 0.13), (0.75, 0.75, 0.7), (0.8, 0.6, 0.2), (0.25, 0.3, 0.45)])
    )
    surround = m.solid((0.05, 0.05, 0.05))
    x = D / 2 + 0.004
    if kind == "sub":
        add_driver(a, m, (x, 0, lift + H / 2), W * 0.38, cone, surround)
    else:
        rw = W * rng.uniform(0.32, 0.4)
        n_woofers = 1 if kind == "bookshelf" else int(rng.integers(2, 4))
        z_tw = lift + H - rw * 0.9
        add_driver(a, m, (x, 0, z_tw), rw * 0.3, m.solid(m.metal(dark=False)), surround)
        z = z_tw - rw * 0.6
        for _ in range(n_woofers):
            z -= rw * 1.15
            add_driver(a, m, (x, 0, z), rw, cone, surround)
            z -= rw * 1.1
        z_port = lift + min(rw * 1.0, z - lift + rw) if kind == "tower" else lift + 0.05
        if rng.random() < 0.6:
            a.add(
                "port_ring",
                tube(_ring_x((x, 0, max(z_port, lift + 0.04)), 0.025), 0.005, 6, closed=True),
                surround,
            )
            a.add(
                "port",
                _disc_x((x - 0.001, 0, max(z_port, lift + 0.04)), 0.025, 0.002),
                m.solid((0.01, 0.01, 0.01)),
            )
    a.add(
        "logo",
        box([0.002, W * 0.18, 0.012], (x, -W * 0.25, lift + 0.02)),
        m.solid(m.metal(dark=False), noise=0),
    )
    if kind == "tower":
        for px in (D / 2 - 0.03, -D / 2 + 0.03):
            for py in (W / 2 - 0.03, -W / 2 + 0.03):
                a.add(
                    "spike",
                    frustum(0.012, 0.002, (px, py, lift), (px, py, 0.0), 8),
                    m.solid(m.metal()),
                )
    return a


# ---------------------------------------------------------------------------------- telephone
def telephone(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    keypad = rng.random() < 0.25
    w = rng.uniform(0.062, 0.08) * (0.8 if keypad else 1.0)
    h = rng.uniform(0.13, 0.165) * (0.8 if keypad else 1.0)
    t = rng.uniform(0.007, 0.011) * (1.6 if keypad else 1.0)
    r = rng.uniform(0.006, 0.012)
    body_c = pick(rng, [(0.1, 0.1, 0.11), (0.8, 0.8, 0.82), (0.85, 0.75, 0.6), m.paint()])
    a.add("body", prism(rounded_rect(w, h, r), t, "yz", (0, 0, h / 2)), m.solid(body_c))
    front = t / 2
    if keypad:
        sh = h * 0.38
        sz = h * 0.72
        _screen_content(a, m, front + 0.0005, w * 0.75, sh, sz)
        key = m.solid(pick(rng, [(0.85, 0.85, 0.85), (0.2, 0.2, 0.22), m.paint()]))
        kw, kh = w * 0.22, h * 0.06
        for row in range(4):
            for col in range(3):
                a.add(
                    "key",
                    box(
                        [0.002, kw, kh],
                        (front + 0.001, (col - 1) * w * 0.27, h * 0.38 - row * h * 0.085),
                    ),
                    key,
                )
        a.add("nav", _disc_x((front + 0.001, 0, h * 0.47), w * 0.12, 0.002), m.solid(m.metal()))
        for side in (1, -1):
            a.add(
                "call_key",
                box([0.002, kw, kh * 0.8], (front + 0.001, side * w * 0.3, h * 0.47)),
                m.solid((0.2, 0.7, 0.2) if side > 0 else (0.8, 0.15, 0.1), noise=0),
            )
    else:
        m_side = rng.uniform(0.003, 0.006)
        sw, sh = w - 2 * m_side, h - 2 * m_side - rng.uniform(0, 0.012)
        screen = prism(
            rounded_rect(sw, sh, max(r - m_side, 0.002)), 0.001, "yz", (front + 0.0005, 0, h / 2)
        )
        a.add("screen_glass", screen, m.solid((0.02, 0.02, 0.03), noise=0))
        _screen_content(a, m, front + 0.0012, sw * 0.92, sh * 0.92, h / 2, windows=False)
        # app icons: a grid near the top and a dock near the bottom
        rows, cols = int(rng.integers(3, 6)), 4
        icon = sw * 0.14
        for i in range(rows):
            for j in range(cols):
                a.add(
                    "icon",
                    box(
                        [0.001, icon, icon],
                        (front + 0.0025, (j - 1.5) * sw * 0.22, h / 2 + sh * 0.38 - i * sw * 0.24),
                    ),
                    m.solid(m.paint(), noise=0),
                )
        for j in range(cols):
            a.add(
                "dock_icon",
                box([0.001, icon, icon], (front + 0.0025, (j - 1.5) * sw * 0.22, h / 2 - sh * 0.4)),
                m.solid(m.paint(), noise=0),
            )
        a.add(
            "speaker",
            box([0.001, w * 0.2, 0.0015], (front + 0.001, 0, h - m_side * 0.6)),
            m.solid((0.1, 0.1, 0.1), noise=0),
        )
    # back: a camera bump in the top corner (-x face), buttons on the +y side
    bump_w = w * rng.uniform(0.3, 0.45)
    cam_y = w / 2 - bump_w / 2 - 0.005
    cam_z = h - bump_w / 2 - 0.006
    a.add(
        "camera_bump",
        prism(
            rounded_rect(bump_w, bump_w * rng.uniform(1.0, 1.6), 0.006),
            0.002,
            "yz",
            (-t / 2 - 0.001, cam_y, cam_z - bump_w * 0.2),
        ),
        m.solid(m.shade(body_c, 0.8)),
    )
    for k in range(int(rng.integers(1, 4))):
        zc = cam_z - k * bump_w * 0.4
        a.add(
            "lens",
            cylinder(bump_w * 0.17, (-t / 2 - 0.001, cam_y, zc), (-t / 2 - 0.0035, cam_y, zc), 16),
            m.solid((0.02, 0.02, 0.05), noise=0),
        )
    a.add(
        "logo",
        box([0.001, w * 0.15, w * 0.15], (-t / 2 - 0.0006, 0, h * 0.5)),
        m.solid(m.metal(dark=False), noise=0),
    )
    for k in range(int(rng.integers(1, 4))):
        a.add(
            "side_button",
            box([t * 0.4, 0.002, h * 0.08], (0, w / 2 + 0.0008, h * (0.75 - 0.12 * k))),
            m.solid(m.shade(body_c, 0.85)),
        )
    return a


# -------------------------------------------------------------------------------------- clock
def _dial(a: Assembly, m: Materials, centre, R, rng):
    """Face disc, hour marks and hands at a random time, facing +x at ``centre``."""
    c = np.asarray(centre, dtype=float)
    face_c = pick(rng, [(0.95, 0.94, 0.9), (0.92, 0.92, 0.92), (0.1, 0.1, 0.12), m.paint()])
    ink = (0.05, 0.05, 0.05) if np.mean(face_c) > 0.4 else (0.95, 0.95, 0.95)
    a.add("face", _disc_x(c, R, 0.004, 40), m.solid(face_c, noise=0.03))
    mark = m.solid(ink, noise=0)
    for k in range(12):
        ang = 2 * np.pi * k / 12
        big = k % 3 == 0
        ln = R * (0.16 if big else 0.09)
        wd = R * (0.05 if big else 0.025)
        if k == 0:  # 12 o'clock: a double mark
            for dy in (-wd * 1.2, wd * 1.2):
                a.add("mark", box([0.003, wd, ln], (c[0] + 0.003, c[1] + dy, c[2] + R * 0.8)), mark)
            continue
        g = box([0.003, wd, ln], (0, 0, R * 0.8)).transformed(
            rotation_x(-ang), (c[0] + 0.003,) + tuple(c[1:])
        )
        a.add("mark", g, mark)
    hour, minute = rng.uniform(0, 12), rng.uniform(0, 60)
    for name, ang, ln, wd, dx in (
        ("hour_hand", hour / 12 * 2 * np.pi, 0.5, 0.06, 0.005),
        ("minute_hand", minute / 60 * 2 * np.pi, 0.75, 0.035, 0.007),
    ):
        g = box([0.002, R * wd, R * ln], (0, 0, R * ln / 2 - R * 0.08)).transformed(
            rotation_x(-ang), (c[0] + dx, c[1], c[2])
        )
        a.add(name, g, mark)
    if rng.random() < 0.5:
        ang = rng.uniform(0, 2 * np.pi)
        g = box([0.002, R * 0.012, R * 0.85], (0, 0, R * 0.35)).transformed(
            rotation_x(-ang), (c[0] + 0.009,) + tuple(c[1:])
        )
        a.add("second_hand", g, m.solid((0.85, 0.1, 0.1), noise=0))
    a.add("centre_cap", _disc_x(c + [0.01, 0, 0], R * 0.04, 0.004, 12), mark)


def clock(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    kind = pick(rng, ["wall", "alarm", "mantel", "grandfather"], p=[0.35, 0.2, 0.25, 0.2])
    case_c = pick(rng, [m.wood(), m.paint(), m.metal()])
    case = m.grain(case_c, (0, 0, 1)) if rng.random() < 0.5 else m.solid(case_c)
    if kind in ("wall", "alarm"):
        R = rng.uniform(0.1, 0.18) if kind == "wall" else rng.uniform(0.05, 0.07)
        depth = R * rng.uniform(0.2, 0.5) if kind == "wall" else R * 0.7
        zc = R + (0.02 if kind == "alarm" else 0.0)
        a.add("body", _disc_x((0, 0, zc), R * 1.02, depth, 40), case)
        a.add(
            "rim",
            tube(_ring_x((depth / 2, 0, zc), R * 1.02, 40), R * 0.06, 8, closed=True),
            m.solid(m.shade(case_c, 0.8)),
        )
        _dial(a, m, (depth / 2 + 0.001, 0, zc), R * 0.95, rng)
        if kind == "alarm":
            bell = m.solid(m.metal(dark=False))
            for side in (1, -1):
                ang = np.radians(35) * side
                p = np.array([0, np.sin(ang) * R * 1.05, zc + np.cos(ang) * R * 1.05])
                a.add("bell", ellipsoid(p, [R * 0.35, R * 0.4, R * 0.3]), bell)
                a.add(
                    "foot",
                    cylinder(
                        R * 0.08, (0, side * R * 0.6, zc - R * 0.8), (0.02, side * R * 0.75, 0.0), 8
                    ),
                    bell,
                )
            a.add(
                "handle",
                tube(
                    [
                        [0, R * 0.6, zc + R * 1.2],
                        [0, 0, zc + R * 1.45],
                        [0, -R * 0.6, zc + R * 1.2],
                    ],
                    R * 0.05,
                    8,
                ),
                bell,
            )
        return a
    if kind == "mantel":
        W, H, D = rng.uniform(0.22, 0.4), rng.uniform(0.2, 0.35), rng.uniform(0.08, 0.14)
        t = np.linspace(0, np.pi, 20)
        arch = rng.uniform(0.0, 0.5) * W / 2
        top = np.stack([W / 2 * np.cos(t), H + arch * np.sin(t)], -1)
        outline = np.concatenate([[[-W / 2, 0.03], [W / 2, 0.03]], top])
        a.add("case", prism(outline, D, "yz", (0, 0, 0)), case)
        a.add("plinth", box([D * 1.2, W * 1.1, 0.03], (0, 0, 0.015)), m.solid(m.shade(case_c, 0.7)))
        R = min(W * 0.35, H * 0.4)
        _dial(a, m, (D / 2 + 0.001, 0, H * 0.58), R, rng)
        return a
    # grandfather clock: tall case, hood with the dial, glazed trunk with a pendulum
    W, D, H = rng.uniform(0.4, 0.55), rng.uniform(0.25, 0.32), rng.uniform(1.8, 2.1)
    a.add("plinth", box([D * 1.1, W * 1.1, H * 0.2], (0, 0, H * 0.1)), case)
    a.add("trunk", box([D, W * 0.85, H * 0.5], (0, 0, H * 0.45)), case)
    a.add("hood", box([D * 1.05, W, H * 0.3], (0, 0, H * 0.85)), case)
    t = np.linspace(0, np.pi, 16)
    crown = np.concatenate(
        [
            [[-W / 2, 0]],
            np.stack([W / 2 * np.cos(t[::-1]) * -1, 0.08 * H * np.sin(t)], -1)[1:-1],
            [[W / 2, 0]],
        ]
    )
    a.add("crown", prism(crown, D * 1.05, "yz", (0, 0, H)), case)
    R = W * 0.36
    _dial(a, m, (D * 0.525 + 0.001, 0, H * 0.86), R, rng)
    a.add(
        "trunk_glass",
        box([0.004, W * 0.5, H * 0.38], (D / 2 + 0.002, 0, H * 0.45)),
        m.solid(m.glass()),
    )
    brass = m.solid((0.8, 0.65, 0.3))
    a.add("pendulum_rod", box([0.004, 0.01, H * 0.25], (D / 2 + 0.005, 0, H * 0.55)), brass)
    a.add("pendulum_bob", _disc_x((D / 2 + 0.006, 0, H * 0.41), W * 0.12, 0.006, 24), brass)
    return a


# --------------------------------------------------------------------------------- dishwasher
def dishwasher(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    W = pick(rng, [0.6, 0.45], p=[0.8, 0.2]) * rng.uniform(0.97, 1.03)
    D, H = rng.uniform(0.56, 0.63), rng.uniform(0.8, 0.87)
    finish = pick(rng, ["steel", "white", "black"], p=[0.5, 0.3, 0.2])
    body_c = {"steel": (0.72, 0.73, 0.75), "white": (0.93, 0.93, 0.93), "black": (0.1, 0.1, 0.11)}[
        finish
    ]
    side_c = (0.55, 0.56, 0.58) if finish == "steel" else body_c
    door = (
        m.grain(body_c, (0, 1, 0), contrast=0.08, freq=30) if finish == "steel" else m.solid(body_c)
    )
    kick = rng.uniform(0.08, 0.12)
    a.add("body", box([D, W, H - kick], (0, 0, kick + (H - kick) / 2)), m.solid(side_c))
    a.add("kick_plate", box([0.02, W * 0.98, kick], (D / 2 - 0.04, 0, kick / 2)), m.solid(_DARK))
    panel_top = rng.random() < 0.4  # controls hidden on the top edge of the door
    panel_h = 0.0 if panel_top else rng.uniform(0.08, 0.12)
    door_h = H - kick - panel_h - 0.005
    a.add("door", box([0.03, W * 0.99, door_h], (D / 2 + 0.015, 0, kick + door_h / 2)), door)
    x = D / 2 + 0.03
    panel_c = pick(rng, [_DARK, body_c, (0.3, 0.3, 0.32)])
    if panel_top:
        a.add(
            "control_strip",
            box([0.06, W * 0.9, 0.005], (D / 2 - 0.02, 0, H + 0.002)),
            m.solid((0.15, 0.15, 0.16)),
        )
        for k in range(int(rng.integers(3, 7))):
            a.add(
                "button",
                box([0.015, 0.02, 0.004], (D / 2 - 0.02, W * (0.35 - 0.08 * k), H + 0.006)),
                m.solid(m.metal(dark=False), noise=0),
            )
        a.add("handle_pocket", box([0.005, W * 0.3, 0.03], (x, 0, H - 0.03)), m.solid(_DARK))
    else:
        zc = H - panel_h / 2
        a.add(
            "control_panel",
            box([0.03, W * 0.99, panel_h], (D / 2 + 0.015, 0, zc)),
            m.solid(panel_c),
        )
        side = pick(rng, [1, -1])
        a.add(
            "display",
            box([0.003, W * 0.15, panel_h * 0.4], (x, side * W * 0.3, zc)),
            m.solid((0.05, 0.15, 0.25), noise=0),
        )
        for k in range(int(rng.integers(3, 7))):
            a.add(
                "button",
                _disc_x((x, -side * (W * 0.05 + k * W * 0.07), zc), panel_h * 0.12, 0.004, 12),
                m.solid(m.metal(dark=finish != "black"), noise=0),
            )
        if rng.random() < 0.7:
            a.add(
                "handle",
                cylinder(
                    0.01,
                    (x + 0.03, W * 0.35, H - panel_h - 0.05),
                    (x + 0.03, -W * 0.35, H - panel_h - 0.05),
                    10,
                ),
                m.solid(m.metal(dark=False)),
            )
            for y in (W * 0.33, -W * 0.33):
                a.add(
                    "handle_post",
                    box([0.03, 0.015, 0.015], (x + 0.015, y, H - panel_h - 0.05)),
                    m.solid(m.metal(dark=False)),
                )
        else:
            a.add(
                "handle_pocket",
                box([0.004, W * 0.3, 0.03], (x, 0, H - panel_h - 0.03)),
                m.solid(_DARK),
            )
    a.add("logo", box([0.002, W * 0.12, 0.015], (x, 0, kick + 0.06)), m.solid(m.metal(), noise=0))
    return a


# ------------------------------------------------------------------------------------- washer
def washer(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    W, D, H = rng.uniform(0.58, 0.62), rng.uniform(0.5, 0.65), rng.uniform(0.82, 0.88)
    body_c = pick(
        rng,
        [(0.94, 0.94, 0.94), (0.55, 0.56, 0.6), (0.12, 0.12, 0.13), m.paint()],
        p=[0.6, 0.2, 0.1, 0.1],
    )
    body = m.solid(body_c, noise=0.03)
    trim_c = pick(rng, [(0.7, 0.72, 0.75), (0.2, 0.2, 0.22), (0.9, 0.9, 0.9)])
    a.add("body", box([D, W, H - 0.02], (0, 0, 0.01 + (H - 0.02) / 2)), body)
    x = D / 2
    for y in (W / 2 - 0.05, -W / 2 + 0.05):
        a.add("foot", cylinder(0.02, (x - 0.05, y, 0), (x - 0.05, y, 0.015), 8), m.solid(_DARK))
    knob_c = m.solid(m.metal(dark=False))
    if rng.random() < 0.75:  # front loader: round door, control strip with drawer and knob
        panel_h = rng.uniform(0.1, 0.15)
        zc = H - panel_h / 2
        a.add(
            "panel",
            box([0.01, W * 0.98, panel_h], (x + 0.005, 0, zc)),
            m.solid(pick(rng, [body_c, trim_c])),
        )
        drawer_side = pick(rng, [1, -1])
        a.add(
            "drawer",
            box([0.012, W * 0.3, panel_h * 0.7], (x + 0.01, drawer_side * W * 0.3, zc)),
            m.solid(m.shade(body_c, 0.92)),
        )
        a.add(
            "display",
            box([0.004, W * 0.16, panel_h * 0.4], (x + 0.012, 0, zc)),
            m.solid((0.05, 0.1, 0.15), noise=0),
        )
        a.add(
            "knob",
            cylinder(
                panel_h * 0.3,
                (x, -drawer_side * W * 0.3, zc),
                (x + 0.03, -drawer_side * W * 0.3, zc),
                20,
            ),
            knob_c,
        )
        a.add(
            "knob_pointer",
            box(
                [0.004, 0.006, panel_h * 0.2],
                (x + 0.031, -drawer_side * W * 0.3, zc + panel_h * 0.12),
            ),
            m.solid(_DARK, noise=0),
        )
        R = rng.uniform(0.17, 0.23)
        dz = (H - panel_h) * rng.uniform(0.48, 0.55)
        a.add(
            "door_ring",
            tube(_ring_x((x + 0.02, 0, dz), R), R * 0.16, 10, closed=True),
            m.solid(trim_c),
        )
        a.add(
            "door_glass",
            lathe([(0, 0), (R * 0.85, 0), (R * 0.75, 0.03), (0, 0.035)], 32).transformed(
                rotation_y(np.pi / 2), (x + 0.01, 0, dz)
            ),
            m.blend((0.15, 0.2, 0.3), (0.3, 0.35, 0.45), freq=8),
        )
        hinge = -drawer_side
        a.add(
            "door_handle",
            box([0.03, 0.03, R * 0.5], (x + 0.03, hinge * -(R * 1.1), dz)),
            m.solid(trim_c),
        )
    else:  # top loader: lid on top and a console at the back
        a.add(
            "lid",
            box([D * 0.7, W * 0.9, 0.015], (0.02, 0, H + 0.0075)),
            m.solid(m.shade(body_c, 0.95)),
        )
        a.add(
            "lid_handle",
            box([0.03, W * 0.3, 0.01], (D * 0.35 + 0.005, 0, H + 0.02)),
            m.solid(trim_c),
        )
        ch = rng.uniform(0.1, 0.16)
        cons_x = -D / 2 + 0.05
        a.add("console", box([0.1, W, ch], (cons_x, 0, H + ch / 2)), m.solid(trim_c))
        for _k, y in enumerate((W * 0.35, -W * 0.35)):
            a.add(
                "knob",
                cylinder(
                    ch * 0.25, (cons_x + 0.05, y, H + ch / 2), (cons_x + 0.075, y, H + ch / 2), 20
                ),
                knob_c,
            )
        a.add(
            "display",
            box([0.004, W * 0.25, ch * 0.4], (cons_x + 0.052, W * 0.05, H + ch / 2)),
            m.solid((0.05, 0.1, 0.15), noise=0),
        )
    a.add(
        "logo",
        box([0.003, W * 0.12, 0.02], (x + 0.005, W * 0.3, 0.08)),
        m.solid(m.metal(), noise=0),
    )
    return a
