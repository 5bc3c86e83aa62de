"""Furniture: bench, cabinet, chair, lamp, sofa, table (all training categories).

Front (+x) is the side a person uses: where one sits on a chair, bench or sofa, the doors of a
cabinet, the knee side of a desk. Lamps face +x with their switch and cord.
"""

from __future__ import annotations

import numpy as np

from nope_pl.render.procedural.assembly import Assembly
from nope_pl.render.procedural.categories.common import Materials, pick
from nope_pl.render.procedural.shapes import (
    arc_points,
    box,
    cylinder,
    ellipsoid,
    frustum,
    lathe,
    prism,
    rotation_y,
    rotation_z,
    rounded_rect,
    superellipse,
    tube,
)

__all__ = ["bench", "cabinet", "chair", "lamp", "sofa", "table"]


def _leg(a, m, tex, x, y, z0, z1, width, round_leg, taper=1.0):
    if round_leg:
        a.add("leg", frustum(width / 2 * taper, width / 2, (x, y, z0), (x, y, z1), 12), tex)
    else:
        a.add("leg", box([width, width, z1 - z0], (x, y, (z0 + z1) / 2)), tex)


# -------------------------------------------------------------------------------------- chair
def chair(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    style = pick(rng, ["four_leg", "office"], p=[0.72, 0.28])
    sw, sd = rng.uniform(0.42, 0.56), rng.uniform(0.4, 0.52)
    sh = rng.uniform(0.42, 0.5)
    st = rng.uniform(0.03, 0.08)
    wooden = rng.random() < 0.6
    frame_colour = m.wood() if wooden else m.metal()
    frame = m.grain(frame_colour, (0, 0, 1)) if wooden else m.solid(frame_colour)
    cushion = rng.random() < 0.55 or style == "office"
    if cushion:
        seat_colour = m.distinct(m.fabric(), frame_colour)
        seat_tex = m.solid(seat_colour)
    elif wooden:  # a wooden chair with a wooden seat
        seat_colour = frame_colour
        seat_tex = m.grain(seat_colour, (1, 0, 0))
    else:  # a metal frame with a plastic or plywood seat
        seat_colour = m.distinct(pick(rng, [m.plastic(), m.wood()]), frame_colour)
        seat_tex = m.solid(seat_colour)
    a.add(
        "seat",
        prism(rounded_rect(sd, sw, 0.03 + 0.04 * cushion), st, "xy", (0, 0, sh - st / 2)),
        seat_tex,
    )
    back_h = rng.uniform(0.32, 0.55)
    tilt = np.radians(rng.uniform(2, 16))
    back_x = -sd / 2 + 0.02
    R_tilt = rotation_y(-tilt)  # top of the back leans towards -x

    def back_part(name, size, centre_above_seat, tex):
        c = np.asarray(centre_above_seat, dtype=float)
        g = box(size, (0, c[1], c[2])).transformed(R_tilt, (back_x + c[0], 0, sh))
        a.add(name, g, tex)

    if style == "four_leg":
        leg_w = rng.uniform(0.025, 0.045)
        round_leg = rng.random() < 0.4
        inset = leg_w / 2 + 0.01
        for x in (sd / 2 - inset, -sd / 2 + inset):
            for y in (sw / 2 - inset, -sw / 2 + inset):
                _leg(a, m, frame, x, y, 0.0, sh - st, leg_w, round_leg, rng.uniform(0.6, 1.0))
        if rng.random() < 0.5:  # stretchers between the legs
            z = sh * rng.uniform(0.2, 0.35)
            for y in (sw / 2 - inset, -sw / 2 + inset):
                a.add(
                    "stretcher", box([sd - 2 * inset, leg_w * 0.6, leg_w * 0.6], (0, y, z)), frame
                )
        back = pick(rng, ["panel", "slats", "rails"])
        post_w = leg_w
        for y in (sw / 2 - inset, -sw / 2 + inset):
            back_part("back_post", [post_w, post_w, back_h], (0, y, back_h / 2), frame)
        if back == "panel":
            ph = back_h * rng.uniform(0.45, 0.8)
            back_part(
                "back_panel",
                [0.025, sw - 2 * inset, ph],
                (0, 0, back_h - ph / 2),
                seat_tex if cushion else frame,
            )
        else:
            back_part("top_rail", [0.025, sw - 2 * inset, 0.06], (0, 0, back_h - 0.03), frame)
            n = int(rng.integers(2, 6))
            for k in range(n):
                if back == "slats":
                    y = (k + 1) / (n + 1) * (sw - 2 * inset) - (sw / 2 - inset)
                    back_part(
                        "slat", [0.015, 0.03, back_h - 0.06], (0, y, (back_h - 0.06) / 2), frame
                    )
                else:
                    z = (k + 1) / (n + 1) * (back_h - 0.06)
                    back_part("rail", [0.018, sw - 2 * inset, 0.03], (0, 0, z), frame)
        if rng.random() < 0.3:  # armrests on front posts
            arm_z = sh + rng.uniform(0.18, 0.26)
            for y in (sw / 2 - inset, -sw / 2 + inset):
                a.add("armrest", box([sd * 0.9, 0.05, 0.025], (-0.02, y, arm_z)), frame)
                a.add(
                    "arm_post",
                    box([0.025, 0.025, arm_z - sh], (sd / 2 - 0.06, y, (arm_z + sh) / 2)),
                    frame,
                )
    else:  # office chair: gas lift, five-star base with casters, padded back on a bar
        metal = m.solid(m.metal())
        a.add("gas_lift", cylinder(0.025, (0, 0, 0.1), (0, 0, sh - st), 14), metal)
        n_arms = 5
        phase = rng.uniform(0, 2 * np.pi / n_arms)
        arm_len = rng.uniform(0.28, 0.34)
        base_tex = m.solid(pick(rng, [(0.1, 0.1, 0.1), m.metal(dark=False)]))
        for k in range(n_arms):
            ang = phase + 2 * np.pi * k / n_arms
            g = box([arm_len, 0.04, 0.03], (arm_len / 2, 0, 0.08)).transformed(rotation_z(ang))
            a.add("star_arm", g, base_tex)
            tip = np.array([np.cos(ang), np.sin(ang), 0]) * (arm_len - 0.01)
            a.add(
                "caster", ellipsoid(tip + [0, 0, 0.03], [0.03, 0.018, 0.03]), m.solid((0.08,) * 3)
            )
        back_colour = seat_colour if rng.random() < 0.7 else m.fabric()
        panel = prism(superellipse(sw * 0.45, back_h * 0.5, 3.5, 28), 0.05, "yz")
        g = panel.transformed(R_tilt @ np.eye(3), (0, 0, 0)).transformed(
            t=(back_x - 0.03, 0, sh + 0.08 + back_h / 2)
        )
        a.add("back", g, m.solid(back_colour))
        a.add("back_bar", box([0.04, 0.05, 0.14], (back_x - 0.03, 0, sh)), metal)
        if rng.random() < 0.6:
            for y in (sw / 2 + 0.02, -sw / 2 - 0.02):
                a.add("arm_post", box([0.03, 0.03, 0.2], (0, y, sh + 0.08)), metal)
                a.add(
                    "armrest", box([0.24, 0.06, 0.03], (0, y, sh + 0.19)), m.solid((0.1, 0.1, 0.1))
                )
    return a


# -------------------------------------------------------------------------------------- bench
def bench(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    Lb, D = rng.uniform(1.1, 2.0), rng.uniform(0.36, 0.5)
    sh = rng.uniform(0.4, 0.48)
    wood_c = m.wood()
    frame_c = pick(rng, [m.metal(dark=True), (0.1, 0.25, 0.15), wood_c, m.metal(dark=False)])
    frame = m.solid(frame_c)
    has_back = rng.random() < 0.6
    n_slats = int(rng.integers(3, 7))
    gap = rng.uniform(0.005, 0.02)
    slat_d = (D - gap * (n_slats - 1)) / n_slats
    for k in range(n_slats):
        x = -D / 2 + slat_d / 2 + k * (slat_d + gap)
        a.add("seat_slat", box([slat_d, Lb, 0.03], (x, 0, sh - 0.015)), m.grain(wood_c, (0, 1, 0)))
    style = pick(rng, ["frames", "legs"])
    ends = [Lb / 2 - rng.uniform(0.05, 0.15), -Lb / 2 + rng.uniform(0.05, 0.15)]
    if Lb > 1.6 and rng.random() < 0.5:
        ends.append(0.0)
    for y in ends:
        if style == "frames":  # a side frame: two legs joined under the seat
            prof = np.array(
                [
                    [D / 2, 0],
                    [D / 2 - 0.06, 0],
                    [0, sh - 0.12],
                    [-D / 2 + 0.06, 0],
                    [-D / 2, 0],
                    [-D / 2 + 0.02, sh - 0.03],
                    [D / 2 - 0.02, sh - 0.03],
                ]
            )
            a.add("side_frame", prism(prof, 0.04, "xz", (0, y, 0)), frame)
        else:
            for x in (D / 2 - 0.05, -D / 2 + 0.05):
                a.add("leg", box([0.05, 0.05, sh - 0.03], (x, y, (sh - 0.03) / 2)), frame)
            a.add("apron", box([D - 0.04, 0.04, 0.06], (0, y, sh - 0.06)), frame)
    if has_back:
        tilt = np.radians(rng.uniform(8, 20))
        bh = rng.uniform(0.3, 0.45)
        R = rotation_y(-tilt)
        for y in ends:
            g = box([0.04, 0.04, bh], (0, 0, bh / 2)).transformed(R, (-D / 2 + 0.02, y, sh - 0.03))
            a.add("back_support", g, frame)
        n_back = int(rng.integers(2, 4))
        for k in range(n_back):
            z = bh * (0.35 + 0.6 * k / max(n_back - 1, 1))
            g = box([0.025, Lb, rng.uniform(0.06, 0.1)], (0, 0, z)).transformed(
                R, (-D / 2 - 0.005, 0, sh - 0.03)
            )
            a.add("back_slat", g, m.grain(wood_c, (0, 1, 0)))
        if rng.random() < 0.5:
            for y in (Lb / 2 - 0.03, -Lb / 2 + 0.03):
                a.add("armrest", box([D * 0.9, 0.05, 0.03], (0, y, sh + 0.22)), frame)
                a.add("arm_post", box([0.04, 0.04, 0.22], (D / 2 - 0.05, y, sh + 0.11)), frame)
    return a


# ------------------------------------------------------------------------------------ cabinet
def cabinet(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    W, D = rng.uniform(0.4, 1.2), rng.uniform(0.35, 0.6)
    H = rng.uniform(0.5, 2.0)
    base = pick(rng, ["plinth", "legs"])
    base_h = rng.uniform(0.04, 0.1) if base == "plinth" else rng.uniform(0.1, 0.22)
    painted = rng.random() < 0.45
    body_c = m.paint() if painted else m.wood()
    body = m.solid(body_c) if painted else m.grain(body_c, (0, 0, 1))
    front_c = body_c if rng.random() < 0.6 else (m.paint() if painted else m.shade(body_c, 0.75))
    front = m.solid(front_c) if painted else m.grain(front_c, (0, 0, 1))
    metal = m.solid(m.metal(dark=rng.random() < 0.5))
    body_h = H - base_h
    a.add("carcass", box([D, W, body_h - 0.025], (0, 0, base_h + (body_h - 0.025) / 2)), body)
    over = rng.uniform(0.0, 0.03)
    a.add("top", box([D + over, W + 2 * over, 0.025], (over / 2, 0, H - 0.0125)), body)
    if base == "plinth":
        a.add(
            "plinth",
            box([D - 0.04, W - 0.04, base_h], (-0.01, 0, base_h / 2)),
            m.solid(m.shade(body_c, 0.5)),
        )
    else:
        for x in (D / 2 - 0.04, -D / 2 + 0.04):
            for y in (W / 2 - 0.04, -W / 2 + 0.04):
                _leg(a, m, metal if rng.random() < 0.5 else body, x, y, 0, base_h, 0.035, True, 0.6)
    # front layout: drawer rows on top, doors below (or all drawers / all doors)
    n_cols = 1 if W < 0.55 else int(rng.integers(1, 3)) if W < 0.9 else int(rng.integers(2, 4))
    layout = pick(rng, ["drawers", "doors", "mixed"])
    z0, z1 = base_h + 0.01, H - 0.035
    fx = D / 2 + 0.01
    g = 0.006
    if layout == "drawers":
        n_rows = max(int(body_h / rng.uniform(0.15, 0.25)), 1)
        drawer_rows, door_h = n_rows, 0.0
    elif layout == "doors":
        drawer_rows, door_h = 0, z1 - z0
    else:
        drawer_rows = int(rng.integers(1, 3))
        door_h = (z1 - z0) * rng.uniform(0.5, 0.75)
    drawer_h = (z1 - z0 - door_h) / max(drawer_rows, 1)
    col_w = W / n_cols
    handle_kind = pick(rng, ["bar", "knob"])

    def handle(x, y, z, vertical):
        if handle_kind == "knob":
            a.add("knob", cylinder(0.012, (x, y, z), (x + 0.025, y, z), 10), metal)
        else:
            size = [0.02, 0.015, 0.1] if vertical else [0.02, min(0.12, col_w * 0.4), 0.015]
            a.add("handle", box(size, (x + 0.015, y, z)), metal)

    for c in range(n_cols):
        yc = W / 2 - col_w * (c + 0.5)
        for r in range(drawer_rows):
            zc = z1 - drawer_h * (r + 0.5)
            a.add("drawer", box([0.02, col_w - 2 * g, drawer_h - 2 * g], (fx, yc, zc)), front)
            handle(fx + 0.01, yc, zc + drawer_h * 0.15, False)
        if door_h > 0:
            zc = z0 + door_h / 2
            glass = H > 1.3 and rng.random() < 0.3
            a.add("door", box([0.02, col_w - 2 * g, door_h - 2 * g], (fx, yc, zc)), front)
            if glass:
                a.add(
                    "door_glass",
                    box([0.005, col_w * 0.7, door_h * 0.75], (fx + 0.011, yc, zc)),
                    m.solid(m.glass()),
                )
            # hinge on the outer side: the handle goes near the column's inner edge
            side = -1 if (c % 2 == 0) else 1
            if n_cols == 1:
                side = pick(rng, [-1, 1])
            handle(fx + 0.01, yc + side * (col_w / 2 - 0.05), zc + door_h * 0.25, True)
    return a


# --------------------------------------------------------------------------------------- sofa
def sofa(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    L, D = rng.uniform(1.4, 2.5), rng.uniform(0.78, 1.0)
    leg_h = rng.uniform(0.04, 0.15)
    base_h = rng.uniform(0.18, 0.28)
    cushion_t = rng.uniform(0.1, 0.18)
    fabric_c = m.fabric()
    fabric = m.blend(fabric_c, m.shade(fabric_c, 0.85), freq=30, noise=0.03)
    cushion_c = fabric_c if rng.random() < 0.7 else m.fabric()
    arm_w = rng.uniform(0.1, 0.25)
    arm_h = leg_h + base_h + cushion_t + rng.uniform(0.08, 0.22)
    back_t = rng.uniform(0.15, 0.25)
    back_top = rng.uniform(0.75, 0.95)
    a.add("base", box([D, L, base_h], (0, 0, leg_h + base_h / 2)), fabric)
    a.add(
        "back",
        box([back_t, L, back_top - leg_h], (-D / 2 + back_t / 2, 0, (back_top + leg_h) / 2)),
        fabric,
    )
    has_arms = [rng.random() < 0.92, rng.random() < 0.92]
    chaise = rng.random() < 0.2
    chaise_side = pick(rng, [1, -1])
    for k, side in enumerate((1, -1)):
        if not has_arms[k] or (chaise and side == chaise_side):
            continue
        y = side * (L / 2 - arm_w / 2)
        a.add("arm", box([D, arm_w, arm_h - leg_h], (0, y, (arm_h + leg_h) / 2)), fabric)
        if rng.random() < 0.35:  # rolled arm
            a.add(
                "arm_roll",
                cylinder(arm_w * 0.55, (D / 2, y, arm_h), (-D / 2 + back_t, y, arm_h), 16),
                fabric,
            )
    inner_l = L - arm_w * (has_arms[0] + has_arms[1])
    y_mid = (arm_w * has_arms[1] - arm_w * has_arms[0]) / 2
    n_seats = int(rng.integers(1, 4)) if inner_l > 1.2 else int(rng.integers(1, 3))
    seat_d = D - back_t
    seat_z = leg_h + base_h + cushion_t / 2
    for k in range(n_seats):
        w = inner_l / n_seats
        y = y_mid + inner_l / 2 - w * (k + 0.5)
        tex = m.solid(m.shade(cushion_c, rng.uniform(0.9, 1.05)))
        a.add(
            "seat_cushion",
            prism(
                rounded_rect(seat_d - 0.02, w - 0.02, 0.04),
                cushion_t,
                "xy",
                (D / 2 - seat_d / 2, y, seat_z),
            ),
            tex,
        )
        if rng.random() < 0.75:
            bh = back_top - seat_z - cushion_t / 2 - 0.02
            g = box([0.14, w - 0.03, bh], (0, 0, bh / 2)).transformed(
                rotation_y(-np.radians(10)), (-D / 2 + back_t + 0.07, y, seat_z + cushion_t / 2)
            )
            a.add("back_cushion", g, tex)
    if chaise:
        cw = rng.uniform(0.6, 0.8)
        ext = rng.uniform(0.5, 0.8)
        y = chaise_side * (L / 2 - cw / 2)
        a.add("chaise", box([ext, cw, base_h], (D / 2 + ext / 2, y, leg_h + base_h / 2)), fabric)
        a.add(
            "chaise_cushion",
            box(
                [ext + seat_d - 0.02, cw - 0.02, cushion_t],
                (D / 2 + ext / 2 - seat_d / 2 + 0.01 + 0.0, y, seat_z),
            ),
            m.solid(cushion_c),
        )
    if rng.random() < 0.4:  # a throw pillow in one corner
        side = pick(rng, [1, -1])
        g = box([0.12, 0.38, 0.38], (0, 0, 0)).transformed(
            rotation_y(-np.radians(20)) @ rotation_z(side * np.radians(25)),
            (
                -D / 2 + back_t + 0.12,
                side * (inner_l / 2 - 0.25) + y_mid,
                seat_z + cushion_t / 2 + 0.17,
            ),
        )
        a.add("pillow", g, m.solid(m.accent(fabric_c)))
    leg = m.solid(pick(rng, [m.wood(), m.metal(), (0.1, 0.1, 0.1)]))
    for x in (D / 2 - 0.06, -D / 2 + 0.06):
        for y in (L / 2 - 0.06, -L / 2 + 0.06):
            _leg(a, m, leg, x, y, 0, leg_h, 0.045, rng.random() < 0.5, 0.7)
    return a


# -------------------------------------------------------------------------------------- table
def table(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    kind = pick(rng, ["dining", "coffee", "desk", "round", "side"], p=[0.3, 0.2, 0.2, 0.2, 0.1])
    H = {"dining": 0.75, "coffee": 0.42, "desk": 0.74, "round": 0.74, "side": 0.55}[kind]
    H *= rng.uniform(0.92, 1.08)
    if kind == "round":
        Lx = Ly = rng.uniform(0.7, 1.3)
    elif kind == "side":
        Lx = Ly = rng.uniform(0.4, 0.6)
    else:
        Lx = rng.uniform(0.55, 0.95) if kind != "coffee" else rng.uniform(0.5, 0.7)
        Ly = rng.uniform(1.1, 2.0) if kind != "coffee" else rng.uniform(0.9, 1.3)
    th = rng.uniform(0.02, 0.05)
    wooden = rng.random() < 0.7
    top_c = m.wood() if wooden else m.paint()
    top = m.grain(top_c, (0, 1, 0)) if wooden else m.solid(top_c)
    elliptic = kind == "round" or (kind == "coffee" and rng.random() < 0.3)
    if elliptic:
        outline = superellipse(Lx / 2, Ly / 2, 2.0, 40)
    else:
        outline = rounded_rect(Lx, Ly, rng.uniform(0.005, 0.08))
    a.add("top", prism(outline, th, "xy", (0, 0, H - th / 2)), top)
    leg_c = top_c if (wooden and rng.random() < 0.5) else m.distinct(m.metal(), top_c)
    leg_tex = m.grain(leg_c, (0, 0, 1)) if leg_c == top_c and wooden else m.solid(leg_c)
    legs = "pedestal" if kind == "round" and rng.random() < 0.5 else "four"
    leg_w = rng.uniform(0.03, 0.07)
    round_leg = rng.random() < 0.4
    if legs == "pedestal":
        a.add(
            "column", cylinder(rng.uniform(0.04, 0.08), (0, 0, 0.03), (0, 0, H - th), 18), leg_tex
        )
        if rng.random() < 0.5:
            a.add(
                "foot",
                lathe([(0.0, 0), (Lx * 0.3, 0), (Lx * 0.28, 0.03), (0.0, 0.04)], 28),
                leg_tex,
            )
        else:
            n_feet = int(rng.integers(3, 5))
            for k in range(n_feet):
                ang = 2 * np.pi * k / n_feet + rng.uniform(-0.05, 0.05)
                a.add(
                    "foot",
                    box([Lx * 0.32, 0.05, 0.04], (Lx * 0.16, 0, 0.02)).transformed(rotation_z(ang)),
                    leg_tex,
                )
        return a
    if kind == "round":
        r = Lx / 2 * 0.65
        n_legs = int(rng.integers(3, 5))
        for k in range(n_legs):
            ang = 2 * np.pi * k / n_legs + np.pi / 4
            _leg(a, m, leg_tex, r * np.cos(ang), r * np.sin(ang), 0, H - th, leg_w, round_leg)
        return a
    inset = leg_w / 2 + rng.uniform(0.01, 0.06)
    if elliptic:  # legs on a rectangle inscribed in the ellipse
        xs = (Lx / 2 * np.sqrt(0.5) - 0.02 - leg_w / 2, -(Lx / 2 * np.sqrt(0.5) - 0.02 - leg_w / 2))
        ys = (Ly / 2 * np.sqrt(0.5) - 0.02 - leg_w / 2, -(Ly / 2 * np.sqrt(0.5) - 0.02 - leg_w / 2))
    else:
        xs, ys = (Lx / 2 - inset, -Lx / 2 + inset), (Ly / 2 - inset, -Ly / 2 + inset)
    if kind == "desk":  # a drawer pedestal on one side, legs on the other
        ped_side = pick(rng, [1, -1])
        pw = rng.uniform(0.35, 0.45)
        py = ped_side * (Ly / 2 - pw / 2 - 0.01)
        a.add("pedestal", box([Lx - 0.04, pw, H - th], (0, py, (H - th) / 2)), leg_tex)
        n_dr = int(rng.integers(2, 4))
        dh = (H - th - 0.06) / n_dr
        for k in range(n_dr):
            z = H - th - 0.02 - dh * (k + 0.5)
            a.add(
                "drawer",
                box([0.015, pw - 0.03, dh - 0.012], (Lx / 2 - 0.012, py, z)),
                m.solid(m.shade(top_c, 0.8)),
            )
            a.add(
                "handle",
                box([0.015, 0.1, 0.015], (Lx / 2 + 0.003, py, z + dh * 0.2)),
                m.solid(m.metal()),
            )
        for x in xs:
            _leg(a, m, leg_tex, x, -ped_side * (Ly / 2 - inset), 0, H - th, leg_w, round_leg)
        if rng.random() < 0.5:
            a.add(
                "modesty_panel",
                box(
                    [0.02, Ly - pw - 0.1, H * 0.4],
                    (-Lx / 2 + 0.05, -ped_side * (pw / 2), H - th - H * 0.2),
                ),
                leg_tex,
            )
        return a
    for x in xs:
        for y in ys:
            _leg(a, m, leg_tex, x, y, 0, H - th, leg_w, round_leg, rng.uniform(0.55, 1.0))
    span_x, span_y = xs[0] - xs[1], ys[0] - ys[1]  # between leg centres
    if rng.random() < 0.5:  # apron
        ah = rng.uniform(0.05, 0.1)
        z = H - th - ah / 2
        for x in xs:
            a.add("apron", box([0.02, span_y, ah], (x, 0, z)), leg_tex)
        for y in ys:
            a.add("apron", box([span_x, 0.02, ah], (0, y, z)), leg_tex)
    if kind in ("coffee", "side") and rng.random() < 0.5:  # lower shelf
        a.add("shelf", box([span_x + leg_w, span_y + leg_w, 0.02], (0, 0, H * 0.25)), top)
    return a


# --------------------------------------------------------------------------------------- lamp
def lamp(rng: np.random.Generator) -> Assembly:
    m, a = Materials(rng), Assembly()
    kind = pick(rng, ["table", "floor", "desk"], p=[0.45, 0.25, 0.3])
    metal_c = pick(rng, [(0.75, 0.6, 0.3), m.metal(dark=False), (0.1, 0.1, 0.1), m.paint()])
    metal = m.solid(metal_c)
    accent = m.solid(m.distinct(m.metal(), metal_c))  # joints, knobs: a second colour
    shade_c = pick(rng, [(0.95, 0.92, 0.82), (0.9, 0.9, 0.9), m.fabric(), m.paint()])
    shade = m.solid(shade_c, noise=0.08)
    bulb = m.solid((1.0, 0.97, 0.85), noise=0)
    if kind == "desk":
        base_r = rng.uniform(0.07, 0.11)
        if rng.random() < 0.5:
            a.add(
                "base", lathe([(0, 0), (base_r, 0), (base_r * 0.95, 0.025), (0, 0.03)], 28), metal
            )
        else:
            a.add("base", box([base_r * 2, base_r * 1.6, 0.03], (0, 0, 0.015)), metal)
        l1, l2 = rng.uniform(0.25, 0.4), rng.uniform(0.25, 0.4)
        a1 = np.radians(rng.uniform(60, 85))  # first arm leans back (-x)
        a2 = np.radians(rng.uniform(-20, 25))  # second arm reaches forward (+x)
        p0 = np.array([0, 0, 0.03])
        p1 = p0 + l1 * np.array([-np.cos(a1), 0, np.sin(a1)])
        p2 = p1 + l2 * np.array([np.cos(a2), 0, np.sin(a2)])
        for y in (0.012, -0.012):
            a.add("arm", cylinder(0.006, p0 + [0, y, 0], p1 + [0, y, 0], 8), metal)
            a.add("arm", cylinder(0.006, p1 + [0, y, 0], p2 + [0, y, 0], 8), metal)
        a.add("joint", cylinder(0.015, p1 - [0, 0.025, 0], p1 + [0, 0.025, 0], 12), accent)
        a.add("knob", cylinder(0.012, p0 + [0, -0.03, 0.01], p0 + [0, 0.03, 0.01], 12), accent)
        head_r = rng.uniform(0.06, 0.09)
        tilt = np.radians(rng.uniform(30, 70))  # head points forward and down
        axis = np.array([np.sin(tilt), 0, -np.cos(tilt)])
        a.add(
            "head",
            frustum(0.02, head_r, p2, p2 + axis * head_r * 1.4, 24, caps=False),
            m.solid(metal_c if rng.random() < 0.6 else shade_c),
        )
        a.add("bulb", ellipsoid(p2 + axis * head_r * 0.8, head_r * 0.4), bulb)
        return a
    H = rng.uniform(0.4, 0.7) if kind == "table" else rng.uniform(1.3, 1.8)
    base_r = rng.uniform(0.07, 0.13) if kind == "table" else rng.uniform(0.13, 0.2)
    base_style = pick(rng, ["disc", "vase"]) if kind == "table" else "disc"
    if base_style == "vase":
        vh = H * rng.uniform(0.35, 0.5)
        prof = [
            (0, 0),
            (base_r * 0.7, 0),
            (base_r, vh * 0.35),
            (base_r * 0.8, vh * 0.75),
            (base_r * 0.3, vh * 0.95),
            (base_r * 0.3, vh),
            (0, vh),
        ]
        a.add("base", lathe(prof, 28), m.blend(m.paint(), m.paint(), freq=4))
        stem_z0 = vh
    else:
        a.add(
            "base",
            lathe([(0, 0), (base_r, 0), (base_r, 0.02), (base_r * 0.6, 0.04), (0, 0.045)], 28),
            metal,
        )
        stem_z0 = 0.04
    shade_h = rng.uniform(0.15, 0.28) * (1.2 if kind == "floor" else 1.0)
    r_bot = rng.uniform(0.12, 0.2) * (1.2 if kind == "floor" else 1.0)
    if kind == "table":
        r_bot = min(r_bot, 0.4 * H)
    r_top = r_bot * rng.uniform(0.5, 0.9)
    shade_z0 = H - shade_h
    a.add(
        "stem",
        cylinder(
            0.008 if kind == "table" else 0.012,
            (0, 0, stem_z0),
            (0, 0, shade_z0 + shade_h * 0.4),
            10,
        ),
        metal,
    )
    a.add("shade", lathe([(r_bot, shade_z0), (r_top, H)], 32), shade)
    a.add("bulb", ellipsoid((0, 0, shade_z0 + shade_h * 0.35), [0.03, 0.03, 0.045]), bulb)
    # asymmetric fittings that a real lamp has: a switch on the +x side and a cord to the back
    sw_z = stem_z0 + 0.06 if kind == "floor" else shade_z0 - 0.02
    a.add("switch", box([0.02, 0.025, 0.035], (0.02, 0, sw_z)), m.solid((0.1, 0.1, 0.1)))
    cord = arc_points((-base_r, 0, 0.03), 0.03, np.pi / 2, np.pi, 6, "xz")
    cord = np.concatenate([cord, [[-base_r - 0.1, 0.02, 0.004], [-base_r - 0.2, -0.03, 0.004]]])
    a.add(
        "cord",
        tube(cord, 0.004, 6),
        m.solid((0.1, 0.1, 0.1) if rng.random() < 0.5 else (0.9, 0.9, 0.9)),
    )
    if kind == "floor" and rng.random() < 0.35:  # a reading arm
        p = np.array([0, 0, H * 0.6])
        q = p + [0.22, 0.05, 0.05]
        a.add("reading_arm", tube([p, p + [0.1, 0.02, 0.08], q], 0.008, 8), metal)
        a.add("reading_head", frustum(0.015, 0.05, q, q + [0.05, 0, -0.06], 18, caps=False), metal)
    return a
