"""The pictogram drawings: what each picture card shows, as data for the painter in
:mod:`wallbench.assets.pictograms`.

**Pictogram format.** :data:`PICTOGRAMS` maps an UPPERCASE word to a tuple of drawing primitives,
painted in order. Coordinates are normalised to the drawing area (0..1, y down, inside a card
margin); angles are degrees, clockwise from +x (Pillow's convention); widths are fractions of the
drawing area; colours are :data:`PALETTE` names or RGB tuples:

``("rect", (x0, y0, x1, y1), colour)``
``("rrect", (x0, y0, x1, y1), colour, radius)``            rounded rectangle
``("ellipse", (x0, y0, x1, y1), colour)``
``("circle", (cx, cy, r), colour)``
``("polygon", [(x, y), ...], colour)``
``("line", [(x, y), ...], colour, width)``                 polyline, round caps and joints
``("arc", (x0, y0, x1, y1), start, end, colour, width)``   stroked elliptical arc
``("pieslice", (x0, y0, x1, y1), start, end, colour)``
``("chord", (x0, y0, x1, y1), start, end, colour)``
``("group", [primitive, ...])``                            members share one outer outline

Every shape gets a dark outline (see :data:`~wallbench.assets.pictograms.OUTLINE_FRAC`) so that
it reads at low resolution; a colour written ``"flat:NAME"`` (and the outline colour ``"ink"``)
is painted without one, for details such as stripes, highlights and whiskers.

The helpers below build point lists for polygons and polylines in the same normalised units.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["NUMBER_WORDS", "PALETTE", "PICTOGRAMS"]

Point = tuple[float, float]
Primitive = tuple[Any, ...]

#: Named flat colours (sRGB 0..255).
PALETTE: dict[str, tuple[int, int, int]] = {
    "ink": (38, 32, 40),
    "card": (246, 241, 228),
    "red": (222, 52, 46),
    "dkred": (160, 30, 35),
    "orange": (247, 140, 30),
    "yellow": (252, 214, 44),
    "gold": (232, 176, 32),
    "cream": (250, 236, 196),
    "ivory": (242, 228, 186),
    "green": (72, 176, 64),
    "dkgreen": (34, 116, 50),
    "lime": (176, 214, 62),
    "blue": (44, 110, 222),
    "navy": (36, 56, 130),
    "sky": (128, 196, 244),
    "pale": (196, 226, 250),
    "purple": (132, 70, 186),
    "violet": (176, 120, 222),
    "pink": (248, 160, 186),
    "rose": (232, 104, 146),
    "brown": (156, 94, 46),
    "dkbrown": (96, 56, 30),
    "tan": (212, 160, 96),
    "skin": (250, 206, 166),
    "white": (255, 255, 255),
    "grey": (168, 170, 176),
    "dkgrey": (92, 94, 100),
}


# --------------------------------------------------------------------------- geometry helpers


def _r(pts: Any) -> list[Point]:
    return [(round(float(x), 4), round(float(y), 4)) for x, y in pts]


def _arc_pts(cx: float, cy: float, rx: float, ry: float, start: float, end: float, n: int = 0) -> list[Point]:
    """Points along an elliptical arc from ``start`` to ``end`` degrees (end < start wraps)."""
    if end < start:
        end += 360.0
    n = n or max(6, int(abs(end - start) / 4) + 1)
    t = np.radians(np.linspace(start, end, n))
    return _r(zip(cx + rx * np.cos(t), cy + ry * np.sin(t)))


def _ell(cx: float, cy: float, rx: float, ry: float, angle: float = 0.0) -> list[Point]:
    """A rotated ellipse as a polygon."""
    return _rot(_arc_pts(cx, cy, rx, ry, 0, 356, 90), angle, (cx, cy))


def _rot(pts: list[Point], angle: float, centre: Point = (0.5, 0.5)) -> list[Point]:
    """Rotate points clockwise (on screen) by ``angle`` degrees about ``centre``."""
    a = math.radians(angle)
    c, s = math.cos(a), math.sin(a)
    cx, cy = centre
    return _r(((cx + (x - cx) * c - (y - cy) * s, cy + (x - cx) * s + (y - cy) * c) for x, y in pts))


def _star(cx: float, cy: float, r_out: float, r_in: float, n: int = 5, angle: float = -90.0) -> list[Point]:
    pts = []
    for k in range(2 * n):
        a = math.radians(angle + k * 180.0 / n)
        r = r_out if k % 2 == 0 else r_in
        pts.append((cx + r * math.cos(a), cy + r * math.sin(a)))
    return _r(pts)


def _lens(p0: Point, p1: Point, width: float, n: int = 24) -> list[Point]:
    """A pointed leaf shape from ``p0`` to ``p1``."""
    (x0, y0), (x1, y1) = p0, p1
    dx, dy = x1 - x0, y1 - y0
    length = math.hypot(dx, dy)
    nx, ny = -dy / length, dx / length
    t = np.linspace(0.0, 1.0, n)
    half = 0.5 * width * np.sin(np.pi * t) ** 0.8
    side_a = [(x0 + dx * u + nx * h, y0 + dy * u + ny * h) for u, h in zip(t, half)]
    side_b = [(x0 + dx * u - nx * h, y0 + dy * u - ny * h) for u, h in zip(t, half)]
    return _r(side_a + side_b[::-1][1:-1])


def _water(y: float, amp: float = 0.02, waves: float = 3.0, bottom: float = 1.0) -> list[Point]:
    """A band of water with a wavy top edge, from ``y`` down to ``bottom``."""
    x = np.linspace(0.0, 1.0, 49)
    top = y + amp * np.sin(2 * np.pi * waves * x)
    return _r(list(zip(x, top)) + [(1.0, bottom), (0.0, bottom)])


def _heart(cx: float, cy: float, scale: float) -> list[Point]:
    t = np.linspace(0, 2 * np.pi, 100, endpoint=False)
    x = 16 * np.sin(t) ** 3
    y = -(13 * np.cos(t) - 5 * np.cos(2 * t) - 2 * np.cos(3 * t) - np.cos(4 * t))
    return _r(zip(cx + scale * x / 17, cy + scale * (y + 2.5) / 17))


def _crescent(cx: float, cy: float, r: float, shift: float, r_cut: float, angle: float) -> list[Point]:
    """The part of circle (cx, cy, r) outside circle (cx + shift, cy, r_cut), rotated about the centre."""
    x = (shift**2 + r**2 - r_cut**2) / (2 * shift)
    y = math.sqrt(r**2 - x**2)
    t1 = math.degrees(math.atan2(y, x))
    t2 = math.degrees(math.atan2(y, x - shift))
    outer = _arc_pts(cx, cy, r, r, t1, 360 - t1)
    inner = _arc_pts(cx + shift, cy, r_cut, r_cut, t2, 360 - t2)[::-1][1:-1]
    return _rot(outer + inner, angle, (cx, cy))


def _spiral(cx: float, cy: float, r: float, turns: float) -> list[Point]:
    t = np.linspace(0.3, 2 * np.pi * turns, int(60 * turns))
    rr = r * t / t[-1]
    return _r(zip(cx + rr * np.cos(t), cy + rr * np.sin(t)))


def _sine(x0: float, x1: float, y: float, amp: float, periods: float, n: int = 40) -> list[Point]:
    x = np.linspace(x0, x1, n)
    return _r(zip(x, y + amp * np.sin(2 * np.pi * periods * (x - x0) / (x1 - x0))))


def _bowl(x0: float, x1: float, y: float, depth: float, start: float = 0, end: float = 180) -> list[Point]:
    """The lower half of an ellipse spanning ``x0..x1`` at height ``y``: a cup or hull body."""
    return _arc_pts((x0 + x1) / 2, y, (x1 - x0) / 2, depth, start, end)


# --------------------------------------------------------------------------- the pictograms


def _sun() -> tuple[Primitive, ...]:
    rays = []
    for k in range(8):
        a = math.radians(k * 45 + 22.5)
        tip = (0.5 + 0.49 * math.cos(a), 0.5 + 0.49 * math.sin(a))
        l_ = (0.5 + 0.31 * math.cos(a - 0.25), 0.5 + 0.31 * math.sin(a - 0.25))
        r_ = (0.5 + 0.31 * math.cos(a + 0.25), 0.5 + 0.31 * math.sin(a + 0.25))
        rays.append(("polygon", _r([tip, l_, r_]), "orange"))
    return (*rays, ("circle", (0.5, 0.5, 0.29), "yellow"))


def _grapes() -> tuple[Primitive, ...]:
    rows = [(0.36, 4), (0.52, 3), (0.68, 2), (0.83, 1)]
    berries = []
    for y, n in rows:
        for i in range(n):
            x = 0.5 + (i - (n - 1) / 2) * 0.19
            berries.append(("circle", (x, y, 0.1), "purple"))
            berries.append(("circle", (x - 0.035, y - 0.035, 0.025), "flat:violet"))
    return (
        ("line", [(0.5, 0.27), (0.52, 0.06)], "brown", 0.045),
        ("polygon", _lens((0.53, 0.16), (0.85, 0.08), 0.16), "green"),
        *berries,
    )


def _ball() -> tuple[Primitive, ...]:
    colours = ["red", "white", "yellow", "white", "blue", "white"]
    box = (0.08, 0.08, 0.92, 0.92)
    slices = [("pieslice", box, -90 + 60 * i, -30 + 60 * i, c) for i, c in enumerate(colours)]
    return (
        ("group", slices),
        ("circle", (0.5, 0.5, 0.09), "white"),
        ("arc", (0.17, 0.17, 0.83, 0.83), 195, 245, "flat:white", 0.04),
    )


def _clock() -> tuple[Primitive, ...]:
    ticks = []
    for k in range(12):
        a = math.radians(k * 30)
        r0 = 0.24 if k % 3 else 0.21
        ticks.append(
            (
                "line",
                _r(
                    [
                        (0.5 + r0 * math.cos(a), 0.55 + r0 * math.sin(a)),
                        (0.5 + 0.28 * math.cos(a), 0.55 + 0.28 * math.sin(a)),
                    ]
                ),
                "ink",
                0.02,
            )
        )
    return (
        ("line", [(0.28, 0.82), (0.2, 0.95)], "ink", 0.05),
        ("line", [(0.72, 0.82), (0.8, 0.95)], "ink", 0.05),
        ("chord", (0.06, 0.04, 0.38, 0.36), 150, 330, "gold"),
        ("chord", (0.62, 0.04, 0.94, 0.36), 210, 30, "gold"),
        ("circle", (0.5, 0.55, 0.4), "red"),
        ("circle", (0.5, 0.55, 0.32), "white"),
        *ticks,
        ("line", [(0.5, 0.55), (0.33, 0.45)], "ink", 0.045),
        ("line", [(0.5, 0.55), (0.66, 0.36)], "ink", 0.035),
        ("circle", (0.5, 0.55, 0.035), "red"),
    )


def _drum() -> tuple[Primitive, ...]:
    zig = [(0.15 + 0.0875 * i, 0.42 if i % 2 == 0 else 0.76) for i in range(9)]
    return (
        ("line", [(0.3, 0.08), (0.62, 0.3)], "tan", 0.04),
        ("line", [(0.7, 0.08), (0.38, 0.3)], "tan", 0.04),
        ("circle", (0.3, 0.08, 0.045), "tan"),
        ("circle", (0.7, 0.08, 0.045), "tan"),
        ("group", [("rect", (0.13, 0.38, 0.87, 0.8), "red"), ("ellipse", (0.13, 0.7, 0.87, 0.9), "red")]),
        ("line", zig, "flat:yellow", 0.03),
        ("arc", (0.13, 0.7, 0.87, 0.9), 0, 180, "flat:dkred", 0.05),
        ("ellipse", (0.13, 0.28, 0.87, 0.48), "cream"),
    )


def _crown() -> tuple[Primitive, ...]:
    tips = [(0.08, 0.28), (0.5, 0.16), (0.92, 0.28), (0.29, 0.44), (0.71, 0.44)]
    return (
        (
            "polygon",
            [(0.1, 0.8), (0.08, 0.28), (0.29, 0.48), (0.5, 0.16), (0.71, 0.48), (0.92, 0.28), (0.9, 0.8)],
            "yellow",
        ),
        *(("circle", (x, y, 0.045), "gold") for x, y in tips[:3]),
        ("rrect", (0.08, 0.66, 0.92, 0.84), "gold", 0.02),
        ("circle", (0.5, 0.75, 0.05), "red"),
        ("circle", (0.27, 0.75, 0.04), "blue"),
        ("circle", (0.73, 0.75, 0.04), "blue"),
        ("circle", (0.5, 0.48, 0.05), "green"),
    )


def _train() -> tuple[Primitive, ...]:
    wheels = []
    for cx, r in ((0.2, 0.1), (0.42, 0.1), (0.72, 0.13)):
        wheels += [("circle", (cx, 0.8, r), "red"), ("circle", (cx, 0.8, 0.03), "ink")]
    return (
        ("circle", (0.2, 0.14, 0.06), "flat:grey"),
        ("circle", (0.3, 0.06, 0.05), "flat:grey"),
        ("rect", (0.14, 0.22, 0.26, 0.46), "ink"),
        ("polygon", [(0.1, 0.22), (0.3, 0.22), (0.26, 0.3), (0.14, 0.3)], "dkgrey"),
        ("group", [("rect", (0.08, 0.44, 0.6, 0.76), "green"), ("rect", (0.56, 0.22, 0.92, 0.76), "green")]),
        ("rect", (0.52, 0.14, 0.96, 0.24), "red"),
        ("rect", (0.64, 0.3, 0.84, 0.48), "sky"),
        ("polygon", [(0.08, 0.7), (0.08, 0.86), (0.0, 0.86)], "red"),
        ("circle", (0.06, 0.54, 0.045), "yellow"),
        ("line", [(0.12, 0.8), (0.72, 0.8)], "flat:dkgrey", 0.025),
        *wheels,
    )


def _snail() -> tuple[Primitive, ...]:
    return (
        ("line", [(0.8, 0.5), (0.74, 0.26)], "lime", 0.03),
        ("line", [(0.86, 0.5), (0.94, 0.3)], "lime", 0.03),
        ("circle", (0.74, 0.26, 0.04), "ink"),
        ("circle", (0.94, 0.3, 0.04), "ink"),
        (
            "group",
            [("rrect", (0.06, 0.72, 0.95, 0.88), "lime", 0.08), ("polygon", _ell(0.84, 0.64, 0.09, 0.17, 15), "lime")],
        ),
        ("circle", (0.42, 0.5, 0.3), "orange"),
        ("line", _spiral(0.42, 0.5, 0.24, 2.4), "flat:dkbrown", 0.03),
        ("line", [(0.85, 0.66), (0.88, 0.68), (0.91, 0.66)], "ink", 0.015),
    )


def _snake() -> tuple[Primitive, ...]:
    body = _sine(0.24, 0.92, 0.62, 0.15, 1.4)
    spots = [("circle", (*body[i], 0.022), "flat:yellow") for i in range(4, len(body) - 2, 5)]
    return (
        ("line", [(0.05, 0.44), (0.0, 0.44), (-0.03, 0.4)], "red", 0.015),
        ("line", [(0.0, 0.44), (-0.03, 0.48)], "red", 0.015),
        ("line", [*body[::-1], (0.2, 0.5)], "green", 0.13),
        ("polygon", _ell(0.16, 0.45, 0.13, 0.09, -10), "green"),
        *spots,
        ("circle", (0.15, 0.4, 0.035), "white"),
        ("circle", (0.14, 0.4, 0.018), "ink"),
        ("circle", (0.06, 0.46, 0.01), "ink"),
    )


def _corn() -> tuple[Primitive, ...]:
    cx, cy, rx, ry = 0.5, 0.42, 0.17, 0.36
    rows = [
        (
            "line",
            _r((cx + rx * f * math.sin(t), cy - ry * math.cos(t)) for t in np.linspace(0.35, 2.8, 20)),
            "flat:gold",
            0.015,
        )
        for f in (-0.55, 0.0, 0.55)
    ]
    for y in np.linspace(0.14, 0.7, 8):
        half = rx * math.sqrt(1 - ((y - cy) / ry) ** 2) - 0.01
        rows.append(("line", _r([(cx - half, y), (cx + half, y)]), "flat:gold", 0.015))
    return (
        ("polygon", _ell(cx, cy, rx, ry), "yellow"),
        *rows,
        ("polygon", _lens((0.5, 0.96), (0.2, 0.3), 0.26), "green"),
        ("polygon", _lens((0.5, 0.96), (0.8, 0.3), 0.26), "green"),
        ("line", [(0.5, 0.9), (0.5, 0.98)], "dkgreen", 0.05),
    )


def _shirt() -> tuple[Primitive, ...]:
    neck = _arc_pts(0.5, 0.12, 0.09, 0.08, 180, 0)[::-1]
    return (
        (
            "polygon",
            [
                (0.3, 0.1),
                *neck[::-1],
                (0.7, 0.1),
                (0.96, 0.3),
                (0.84, 0.48),
                (0.76, 0.41),
                (0.76, 0.92),
                (0.24, 0.92),
                (0.24, 0.41),
                (0.16, 0.48),
                (0.04, 0.3),
            ],
            "green",
        ),
        ("arc", (0.41, 0.04, 0.59, 0.2), 0, 180, "flat:dkgreen", 0.03),
        ("rect", (0.57, 0.36, 0.69, 0.46), "lime"),
    )


PICTOGRAMS: dict[str, tuple[Primitive, ...]] = {
    # ----- sky and plants
    "SUN": _sun(),
    "MOON": (("polygon", _crescent(0.5, 0.5, 0.44, 0.26, 0.38, -25), "yellow"),),
    "STAR": (("polygon", _star(0.5, 0.54, 0.48, 0.2), "yellow"),),
    "CLOUD": (
        (
            "group",
            [
                ("circle", (0.32, 0.55, 0.17), "pale"),
                ("circle", (0.52, 0.43, 0.22), "pale"),
                ("circle", (0.72, 0.55, 0.16), "pale"),
                ("rrect", (0.1, 0.52, 0.9, 0.74), "pale", 0.11),
            ],
        ),
        ("arc", (0.38, 0.3, 0.6, 0.52), 200, 260, "flat:white", 0.03),
    ),
    "TREE": (
        ("rect", (0.41, 0.55, 0.59, 0.96), "brown"),
        (
            "group",
            [
                ("circle", (0.5, 0.27, 0.22), "green"),
                ("circle", (0.29, 0.45, 0.2), "green"),
                ("circle", (0.71, 0.45, 0.2), "green"),
                ("circle", (0.5, 0.55, 0.2), "green"),
            ],
        ),
        ("line", [(0.5, 0.96), (0.5, 0.82), (0.42, 0.74)], "flat:dkbrown", 0.02),
    ),
    "LEAF": (
        ("line", [(0.08, 0.94), (0.24, 0.78)], "dkgreen", 0.04),
        ("polygon", _lens((0.2, 0.82), (0.9, 0.1), 0.5), "green"),
        ("line", [(0.24, 0.78), (0.8, 0.2)], "flat:dkgreen", 0.025),
        *(
            ("line", [(0.3 + d, 0.72 - d), end], "flat:dkgreen", 0.018)
            for d in (0.1, 0.22, 0.34)
            for end in ((0.41 + d, 0.72 - d), (0.3 + d, 0.61 - d))
        ),
    ),
    "TULIP": (
        ("line", [(0.5, 0.5), (0.5, 0.96)], "green", 0.05),
        ("polygon", _lens((0.5, 0.94), (0.22, 0.52), 0.18), "green"),
        ("polygon", _lens((0.5, 0.94), (0.8, 0.6), 0.16), "green"),
        (
            "polygon",
            [
                (0.28, 0.12),
                (0.4, 0.28),
                (0.5, 0.06),
                (0.6, 0.28),
                (0.72, 0.12),
                (0.72, 0.38),
                *_arc_pts(0.5, 0.38, 0.22, 0.2, 0, 180),
                (0.28, 0.38),
            ],
            "red",
        ),
    ),
    "HEART": (
        ("polygon", _heart(0.5, 0.5, 0.46), "red"),
        ("polygon", _ell(0.3, 0.36, 0.05, 0.09, 35), "flat:pink"),
    ),
    # ----- animals
    "CAT": (
        ("polygon", [(0.14, 0.45), (0.16, 0.06), (0.46, 0.28)], "orange"),
        ("polygon", [(0.86, 0.45), (0.84, 0.06), (0.54, 0.28)], "orange"),
        ("polygon", [(0.22, 0.34), (0.22, 0.16), (0.38, 0.28)], "flat:pink"),
        ("polygon", [(0.78, 0.34), (0.78, 0.16), (0.62, 0.28)], "flat:pink"),
        ("ellipse", (0.12, 0.22, 0.88, 0.9), "orange"),
        ("line", [(0.44, 0.26), (0.44, 0.36)], "flat:dkred", 0.025),
        ("line", [(0.5, 0.24), (0.5, 0.36)], "flat:dkred", 0.025),
        ("line", [(0.56, 0.26), (0.56, 0.36)], "flat:dkred", 0.025),
        ("ellipse", (0.27, 0.42, 0.41, 0.6), "lime"),
        ("ellipse", (0.59, 0.42, 0.73, 0.6), "lime"),
        ("ellipse", (0.325, 0.44, 0.355, 0.58), "ink"),
        ("ellipse", (0.645, 0.44, 0.675, 0.58), "ink"),
        ("polygon", [(0.44, 0.64), (0.56, 0.64), (0.5, 0.7)], "pink"),
        ("line", [(0.4, 0.74), (0.45, 0.77), (0.5, 0.72), (0.55, 0.77), (0.6, 0.74)], "ink", 0.018),
        ("line", [(0.36, 0.68), (0.0, 0.62)], "ink", 0.012),
        ("line", [(0.36, 0.71), (0.0, 0.75)], "ink", 0.012),
        ("line", [(0.64, 0.68), (1.0, 0.62)], "ink", 0.012),
        ("line", [(0.64, 0.71), (1.0, 0.75)], "ink", 0.012),
    ),
    "DOG": (
        ("ellipse", (0.18, 0.12, 0.82, 0.86), "tan"),
        ("polygon", _ell(0.62, 0.36, 0.1, 0.09), "flat:brown"),
        ("polygon", _ell(0.19, 0.42, 0.11, 0.27, 18), "dkbrown"),
        ("polygon", _ell(0.81, 0.42, 0.11, 0.27, -18), "dkbrown"),
        ("ellipse", (0.44, 0.7, 0.56, 0.88), "rose"),
        ("ellipse", (0.3, 0.5, 0.7, 0.8), "cream"),
        ("ellipse", (0.41, 0.5, 0.59, 0.62), "ink"),
        ("line", [(0.5, 0.62), (0.5, 0.7)], "ink", 0.015),
        ("arc", (0.38, 0.6, 0.5, 0.72), 20, 160, "ink", 0.015),
        ("arc", (0.5, 0.6, 0.62, 0.72), 20, 160, "ink", 0.015),
        ("circle", (0.38, 0.38, 0.045), "ink"),
        ("circle", (0.62, 0.38, 0.045), "ink"),
        ("circle", (0.39, 0.37, 0.014), "flat:white"),
        ("circle", (0.63, 0.37, 0.014), "flat:white"),
    ),
    "PIG": (
        ("polygon", [(0.16, 0.42), (0.14, 0.08), (0.44, 0.2)], "rose"),
        ("polygon", [(0.84, 0.42), (0.86, 0.08), (0.56, 0.2)], "rose"),
        ("circle", (0.5, 0.54, 0.38), "pink"),
        ("ellipse", (0.33, 0.54, 0.67, 0.78), "rose"),
        ("ellipse", (0.4, 0.6, 0.46, 0.72), "flat:dkred"),
        ("ellipse", (0.54, 0.6, 0.6, 0.72), "flat:dkred"),
        ("circle", (0.36, 0.42, 0.04), "ink"),
        ("circle", (0.64, 0.42, 0.04), "ink"),
        ("circle", (0.22, 0.62, 0.05), "flat:rose"),
        ("circle", (0.78, 0.62, 0.05), "flat:rose"),
    ),
    "MOUSE": (
        ("line", [(0.84, 0.74), (0.94, 0.66), (0.96, 0.54), (0.9, 0.46), (0.82, 0.5)], "pink", 0.025),
        ("ellipse", (0.36, 0.84, 0.46, 0.92), "pink"),
        ("ellipse", (0.64, 0.84, 0.74, 0.92), "pink"),
        (
            "group",
            [
                ("ellipse", (0.28, 0.44, 0.88, 0.88), "grey"),
                ("polygon", [(0.06, 0.74), (0.4, 0.48), (0.44, 0.86)], "grey"),
            ],
        ),
        ("circle", (0.44, 0.4, 0.14), "grey"),
        ("circle", (0.44, 0.4, 0.08), "flat:pink"),
        ("circle", (0.26, 0.62, 0.03), "ink"),
        ("circle", (0.06, 0.74, 0.035), "rose"),
        ("line", [(0.12, 0.72), (0.04, 0.62)], "ink", 0.01),
        ("line", [(0.12, 0.76), (0.03, 0.82)], "ink", 0.01),
    ),
    "FROG": (
        ("ellipse", (0.12, 0.8, 0.38, 0.94), "dkgreen"),
        ("ellipse", (0.62, 0.8, 0.88, 0.94), "dkgreen"),
        (
            "group",
            [
                ("ellipse", (0.08, 0.32, 0.92, 0.9), "green"),
                ("circle", (0.3, 0.3, 0.15), "green"),
                ("circle", (0.7, 0.3, 0.15), "green"),
            ],
        ),
        ("ellipse", (0.3, 0.62, 0.7, 0.88), "flat:lime"),
        ("circle", (0.3, 0.3, 0.1), "white"),
        ("circle", (0.7, 0.3, 0.1), "white"),
        ("circle", (0.31, 0.32, 0.05), "ink"),
        ("circle", (0.69, 0.32, 0.05), "ink"),
        ("arc", (0.24, 0.36, 0.76, 0.62), 25, 155, "ink", 0.025),
        ("circle", (0.2, 0.55, 0.05), "flat:pink"),
        ("circle", (0.8, 0.55, 0.05), "flat:pink"),
    ),
    "FISH": (
        ("polygon", [(0.62, 0.5), (0.95, 0.24), (0.87, 0.5), (0.95, 0.76)], "red"),
        ("polygon", [(0.3, 0.34), (0.48, 0.14), (0.6, 0.36)], "red"),
        ("polygon", [(0.4, 0.66), (0.5, 0.82), (0.56, 0.66)], "red"),
        ("ellipse", (0.05, 0.26, 0.72, 0.74), "orange"),
        ("arc", (0.2, 0.34, 0.38, 0.66), -70, 70, "flat:dkred", 0.025),
        ("arc", (0.44, 0.3, 0.56, 0.7), -70, 70, "flat:yellow", 0.03),
        ("circle", (0.2, 0.44, 0.06), "white"),
        ("circle", (0.19, 0.44, 0.03), "ink"),
        ("arc", (0.04, 0.52, 0.14, 0.62), 300, 60, "ink", 0.015),
    ),
    "BIRD": (
        ("polygon", [(0.66, 0.56), (0.98, 0.4), (0.98, 0.58), (0.72, 0.72)], "navy"),
        ("line", [(0.44, 0.78), (0.42, 0.92), (0.36, 0.94)], "orange", 0.03),
        ("line", [(0.58, 0.78), (0.6, 0.92), (0.66, 0.94)], "orange", 0.03),
        ("polygon", [(0.2, 0.28), (0.02, 0.36), (0.2, 0.42)], "orange"),
        ("group", [("ellipse", (0.22, 0.36, 0.82, 0.84), "blue"), ("circle", (0.34, 0.34, 0.17), "blue")]),
        ("ellipse", (0.3, 0.55, 0.62, 0.8), "flat:sky"),
        ("polygon", _ell(0.6, 0.56, 0.21, 0.1, -25), "navy"),
        ("circle", (0.31, 0.3, 0.05), "white"),
        ("circle", (0.3, 0.3, 0.026), "ink"),
    ),
    "DUCK": (
        (
            "group",
            [
                ("ellipse", (0.08, 0.44, 0.84, 0.86), "yellow"),
                ("polygon", [(0.12, 0.66), (0.04, 0.38), (0.3, 0.52)], "yellow"),
                ("circle", (0.62, 0.32, 0.19), "yellow"),
            ],
        ),
        ("rrect", (0.72, 0.33, 0.97, 0.45), "orange", 0.05),
        ("line", [(0.76, 0.39), (0.93, 0.39)], "flat:dkred", 0.012),
        ("circle", (0.64, 0.26, 0.035), "ink"),
        ("polygon", _ell(0.42, 0.6, 0.2, 0.1, -12), "gold"),
        ("polygon", _water(0.8, 0.02, 3.0), "sky"),
    ),
    "BEE": (
        ("polygon", _ell(0.4, 0.27, 0.12, 0.18, -25), "pale"),
        ("polygon", _ell(0.58, 0.27, 0.12, 0.18, 25), "pale"),
        ("polygon", [(0.14, 0.55), (0.02, 0.6), (0.15, 0.65)], "ink"),
        ("line", [(0.8, 0.44), (0.82, 0.22), (0.9, 0.18)], "ink", 0.02),
        ("circle", (0.9, 0.18, 0.03), "ink"),
        ("ellipse", (0.1, 0.38, 0.8, 0.82), "yellow"),
        ("polygon", [(0.34, 0.4), (0.42, 0.39), (0.42, 0.81), (0.34, 0.8)], "flat:ink"),
        ("polygon", [(0.52, 0.39), (0.6, 0.4), (0.6, 0.8), (0.52, 0.81)], "flat:ink"),
        ("circle", (0.8, 0.56, 0.15), "ink"),
        ("circle", (0.85, 0.52, 0.045), "white"),
        ("circle", (0.86, 0.52, 0.022), "ink"),
    ),
    "SNAIL": _snail(),
    "SNAKE": _snake(),
    "WHALE": (
        ("line", [(0.32, 0.34), (0.32, 0.12)], "sky", 0.03),
        ("line", [(0.32, 0.18), (0.24, 0.08)], "sky", 0.03),
        ("line", [(0.32, 0.18), (0.4, 0.08)], "sky", 0.03),
        (
            "group",
            [
                ("ellipse", (0.04, 0.36, 0.74, 0.86), "blue"),
                ("polygon", [(0.5, 0.46), (0.8, 0.4), (0.84, 0.46), (0.62, 0.8)], "blue"),
                ("polygon", [(0.8, 0.44), (0.72, 0.24), (0.84, 0.32), (0.98, 0.22), (0.88, 0.46)], "blue"),
            ],
        ),
        ("chord", (0.04, 0.36, 0.74, 0.86), 30, 150, "flat:pale"),
        ("circle", (0.18, 0.56, 0.035), "ink"),
        ("arc", (0.04, 0.5, 0.36, 0.72), 40, 110, "ink", 0.015),
    ),
    "CRAB": (
        *(
            ("line", [(0.5 + s * 0.2, y), (0.5 + s * 0.38, y + 0.06), (0.5 + s * 0.42, y + 0.16)], "red", 0.035)
            for s in (-1, 1)
            for y in (0.62, 0.7)
        ),
        ("line", [(0.34, 0.58), (0.2, 0.42)], "red", 0.04),
        ("line", [(0.66, 0.58), (0.8, 0.42)], "red", 0.04),
        ("pieslice", (0.06, 0.16, 0.34, 0.44), 295, 245, "red"),
        ("pieslice", (0.66, 0.16, 0.94, 0.44), 295, 245, "red"),
        ("line", [(0.42, 0.54), (0.42, 0.38)], "red", 0.025),
        ("line", [(0.58, 0.54), (0.58, 0.38)], "red", 0.025),
        ("ellipse", (0.18, 0.48, 0.82, 0.84), "red"),
        ("circle", (0.42, 0.36, 0.055), "white"),
        ("circle", (0.58, 0.36, 0.055), "white"),
        ("circle", (0.42, 0.37, 0.027), "ink"),
        ("circle", (0.58, 0.37, 0.027), "ink"),
        ("arc", (0.4, 0.58, 0.6, 0.72), 20, 160, "ink", 0.018),
    ),
    # ----- food
    "APPLE": (
        ("line", [(0.5, 0.36), (0.54, 0.1)], "brown", 0.045),
        ("polygon", _lens((0.55, 0.2), (0.84, 0.12), 0.14), "green"),
        ("group", [("circle", (0.36, 0.58, 0.29), "red"), ("circle", (0.64, 0.58, 0.29), "red")]),
        ("polygon", _ell(0.27, 0.48, 0.045, 0.1, 25), "flat:pink"),
    ),
    "PEAR": (
        ("line", [(0.5, 0.28), (0.46, 0.06)], "brown", 0.04),
        ("polygon", _lens((0.48, 0.14), (0.76, 0.08), 0.13), "green"),
        (
            "group",
            [
                ("circle", (0.5, 0.38, 0.15), "lime"),
                ("circle", (0.5, 0.68, 0.27), "lime"),
                ("polygon", [(0.36, 0.36), (0.64, 0.36), (0.76, 0.6), (0.24, 0.6)], "lime"),
            ],
        ),
        ("polygon", _ell(0.36, 0.6, 0.04, 0.1, 15), "flat:cream"),
    ),
    "GRAPE": _grapes(),
    "CAKE": (
        ("ellipse", (0.04, 0.8, 0.96, 0.96), "sky"),
        *(
            item
            for x in (0.3, 0.5, 0.7)
            for item in (
                ("rect", (x - 0.03, 0.24, x + 0.03, 0.5), "blue"),
                ("polygon", [(x, 0.08), (x + 0.04, 0.18), (x, 0.22), (x - 0.04, 0.18)], "orange"),
            )
        ),
        ("rect", (0.14, 0.46, 0.86, 0.88), "pink"),
        ("line", [(0.14, 0.74), (0.86, 0.74)], "flat:rose", 0.04),
        (
            "group",
            [
                ("rrect", (0.12, 0.44, 0.88, 0.58), "white", 0.03),
                *(("circle", (x, 0.58, 0.045), "white") for x in (0.2, 0.35, 0.5, 0.65, 0.8)),
            ],
        ),
        ("circle", (0.5, 0.44, 0.05), "red"),
    ),
    "BREAD": (
        (
            "group",
            [
                ("circle", (0.31, 0.34, 0.22), "tan"),
                ("circle", (0.69, 0.34, 0.22), "tan"),
                ("rrect", (0.12, 0.34, 0.88, 0.9), "tan", 0.06),
            ],
        ),
        ("circle", (0.31, 0.35, 0.16), "flat:cream"),
        ("circle", (0.69, 0.35, 0.16), "flat:cream"),
        ("rrect", (0.18, 0.35, 0.82, 0.84), "flat:cream", 0.04),
        *(
            ("circle", (x, y, 0.012), "flat:tan")
            for x, y in [(0.34, 0.5), (0.6, 0.42), (0.5, 0.66), (0.7, 0.7), (0.3, 0.72)]
        ),
    ),
    "EGG": (
        (
            "polygon",
            _r(
                (0.5 + 0.28 * math.sin(t) * (1 - 0.12 * math.cos(t)), 0.48 - 0.38 * math.cos(t))
                for t in np.linspace(0, 2 * math.pi, 80, endpoint=False)
            ),
            "ivory",
        ),
        ("polygon", [*_bowl(0.24, 0.76, 0.58, 0.24), (0.24, 0.58)], "blue"),
        ("rect", (0.44, 0.8, 0.56, 0.88), "blue"),
        ("ellipse", (0.26, 0.84, 0.74, 0.96), "blue"),
        ("line", _sine(0.28, 0.72, 0.66, 0.02, 3), "flat:yellow", 0.03),
        ("polygon", _ell(0.38, 0.3, 0.04, 0.08, 20), "flat:white"),
    ),
    "PIZZA": (
        ("polygon", [(0.14, 0.2), (0.86, 0.2), (0.5, 0.95)], "yellow"),
        ("rrect", (0.08, 0.08, 0.92, 0.26), "tan", 0.08),
        *(("circle", c, "red") for c in [(0.36, 0.36, 0.07), (0.62, 0.38, 0.07), (0.5, 0.6, 0.065)]),
        ("circle", (0.44, 0.78, 0.03), "ink"),
        ("circle", (0.66, 0.52, 0.028), "green"),
        ("circle", (0.3, 0.5, 0.028), "green"),
    ),
    "CORN": _corn(),
    "BONE": (
        (
            "group",
            [
                ("line", [(0.26, 0.74), (0.74, 0.26)], "ivory", 0.16),
                *(
                    ("circle", (x, y, 0.11), "ivory")
                    for x, y in [(0.13, 0.73), (0.27, 0.87), (0.73, 0.13), (0.87, 0.27)]
                ),
            ],
        ),
    ),
    # ----- things
    "CUP": (
        ("ellipse", (0.04, 0.76, 0.86, 0.92), "white"),
        ("arc", (0.6, 0.36, 0.92, 0.68), 270, 90, "red", 0.07),
        ("polygon", [(0.16, 0.3), (0.76, 0.3), *_bowl(0.16, 0.76, 0.44, 0.38)[1:-1]], "red"),
        ("ellipse", (0.16, 0.24, 0.76, 0.36), "red"),
        ("ellipse", (0.2, 0.26, 0.72, 0.34), "dkbrown"),
        ("line", _rot(_sine(0.28, 0.44, 0.13, 0.02, 1.0), 90, (0.36, 0.13)), "flat:grey", 0.025),
        ("line", _rot(_sine(0.46, 0.62, 0.13, 0.02, 1.0), 90, (0.54, 0.13)), "flat:grey", 0.025),
    ),
    "HAT": (
        ("ellipse", (0.04, 0.7, 0.96, 0.9), "navy"),
        ("polygon", [(0.24, 0.12), (0.76, 0.12), (0.72, 0.8), (0.28, 0.8)], "navy"),
        ("ellipse", (0.24, 0.06, 0.76, 0.18), "navy"),
        ("polygon", [(0.27, 0.6), (0.73, 0.6), (0.72, 0.72), (0.28, 0.72)], "red"),
    ),
    "KEY": (
        (
            "group",
            [
                ("arc", (0.06, 0.32, 0.42, 0.68), 0, 360, "gold", 0.1),
                ("rect", (0.4, 0.45, 0.94, 0.55), "gold"),
                ("rect", (0.72, 0.55, 0.79, 0.7), "gold"),
                ("rect", (0.85, 0.55, 0.92, 0.66), "gold"),
            ],
        ),
    ),
    "BELL": (
        ("arc", (0.42, 0.02, 0.58, 0.18), 0, 360, "gold", 0.04),
        ("circle", (0.5, 0.84, 0.08), "gold"),
        (
            "polygon",
            [
                *_arc_pts(0.5, 0.38, 0.22, 0.22, 180, 360),
                (0.74, 0.56),
                (0.82, 0.7),
                (0.9, 0.78),
                (0.1, 0.78),
                (0.18, 0.7),
                (0.26, 0.56),
            ],
            "yellow",
        ),
        ("rrect", (0.06, 0.72, 0.94, 0.82), "gold", 0.04),
        ("arc", (0.34, 0.24, 0.54, 0.5), 190, 260, "flat:white", 0.03),
    ),
    "BOOK": (
        ("polygon", [(0.04, 0.2), (0.5, 0.3), (0.96, 0.2), (0.96, 0.84), (0.5, 0.92), (0.04, 0.84)], "red"),
        ("polygon", [(0.09, 0.14), (0.5, 0.24), (0.5, 0.86), (0.09, 0.77)], "white"),
        ("polygon", [(0.91, 0.14), (0.5, 0.24), (0.5, 0.86), (0.91, 0.77)], "white"),
        *(("line", [(0.15, y), (0.44, y + 0.07)], "flat:grey", 0.02) for y in (0.3, 0.42, 0.54, 0.66)),
        *(("line", [(0.56, y + 0.07), (0.85, y)], "flat:grey", 0.02) for y in (0.3, 0.42, 0.54, 0.66)),
    ),
    "KITE": (
        ("line", [(0.5, 0.72), (0.42, 0.8), (0.5, 0.88), (0.38, 0.96)], "ink", 0.012),
        ("polygon", [(0.44, 0.8), (0.36, 0.76), (0.38, 0.84)], "red"),
        ("polygon", [(0.48, 0.88), (0.56, 0.84), (0.56, 0.92)], "blue"),
        (
            "group",
            [
                ("polygon", [(0.5, 0.04), (0.5, 0.34), (0.22, 0.34)], "red"),
                ("polygon", [(0.5, 0.04), (0.78, 0.34), (0.5, 0.34)], "yellow"),
                ("polygon", [(0.22, 0.34), (0.5, 0.34), (0.5, 0.74)], "blue"),
                ("polygon", [(0.5, 0.34), (0.78, 0.34), (0.5, 0.74)], "green"),
            ],
        ),
        ("line", [(0.5, 0.04), (0.5, 0.74)], "flat:dkbrown", 0.015),
        ("line", [(0.22, 0.34), (0.78, 0.34)], "flat:dkbrown", 0.015),
    ),
    "DRUM": _drum(),
    "SHOE": (
        (
            "polygon",
            [
                (0.1, 0.76),
                (0.1, 0.26),
                (0.34, 0.26),
                (0.42, 0.4),
                (0.62, 0.48),
                *_arc_pts(0.8, 0.68, 0.16, 0.2, 270, 360)[1:],
                (0.96, 0.76),
            ],
            "red",
        ),
        *(
            ("line", [(0.36 + 0.08 * i, 0.4 + 0.035 * i), (0.46 + 0.08 * i, 0.34 + 0.035 * i)], "white", 0.02)
            for i in range(3)
        ),
        ("line", [(0.12, 0.34), (0.3, 0.34)], "flat:white", 0.03),
        ("rrect", (0.05, 0.72, 0.98, 0.86), "white", 0.05),
        ("line", [(0.1, 0.8), (0.94, 0.8)], "flat:grey", 0.015),
    ),
    "SOCK": (
        ("circle", (0.715, 0.745, 0.15), "red"),
        ("circle", (0.39, 0.655, 0.15), "red"),
        ("line", [(0.42, 0.22), (0.42, 0.62), (0.66, 0.72)], "green", 0.3),
        ("line", [(0.28, 0.34), (0.56, 0.34)], "flat:yellow", 0.04),
        ("line", [(0.28, 0.44), (0.56, 0.44)], "flat:yellow", 0.04),
        ("rect", (0.27, 0.06, 0.57, 0.22), "white"),
    ),
    "BALL": _ball(),
    "LAMP": (
        ("rect", (0.46, 0.44, 0.54, 0.86), "dkgrey"),
        ("ellipse", (0.24, 0.82, 0.76, 0.94), "brown"),
        ("line", [(0.64, 0.44), (0.64, 0.6)], "ink", 0.01),
        ("circle", (0.64, 0.61, 0.02), "ink"),
        ("polygon", [(0.28, 0.08), (0.72, 0.08), (0.9, 0.46), (0.1, 0.46)], "orange"),
        ("line", [(0.2, 0.4), (0.8, 0.4)], "flat:yellow", 0.03),
    ),
    "CLOCK": _clock(),
    "HOUSE": (
        ("rect", (0.64, 0.1, 0.76, 0.4), "brown"),
        ("rect", (0.18, 0.44, 0.82, 0.94), "yellow"),
        ("polygon", [(0.06, 0.5), (0.5, 0.08), (0.94, 0.5)], "red"),
        ("rect", (0.42, 0.64, 0.58, 0.94), "brown"),
        ("circle", (0.545, 0.8, 0.015), "ink"),
        ("rect", (0.24, 0.58, 0.36, 0.72), "sky"),
        ("rect", (0.64, 0.58, 0.76, 0.72), "sky"),
    ),
    "CHAIR": (
        ("rect", (0.24, 0.06, 0.32, 0.94), "brown"),
        ("rect", (0.68, 0.06, 0.76, 0.94), "brown"),
        ("rect", (0.24, 0.08, 0.76, 0.18), "tan"),
        ("rect", (0.24, 0.28, 0.76, 0.36), "tan"),
        ("polygon", [(0.24, 0.5), (0.76, 0.5), (0.88, 0.62), (0.12, 0.62)], "tan"),
        ("rect", (0.12, 0.62, 0.88, 0.68), "brown"),
        ("rect", (0.12, 0.68, 0.2, 0.96), "brown"),
        ("rect", (0.8, 0.68, 0.88, 0.96), "brown"),
    ),
    "BED": (
        ("rrect", (0.04, 0.2, 0.17, 0.92), "brown", 0.04),
        ("rrect", (0.83, 0.44, 0.96, 0.92), "brown", 0.04),
        ("rect", (0.12, 0.7, 0.88, 0.8), "dkbrown"),
        ("rect", (0.15, 0.54, 0.85, 0.7), "white"),
        ("ellipse", (0.17, 0.4, 0.4, 0.56), "white"),
        ("polygon", [(0.36, 0.5), (0.85, 0.5), (0.85, 0.76), (0.36, 0.76)], "blue"),
        ("line", [(0.36, 0.58), (0.85, 0.58)], "flat:sky", 0.03),
    ),
    "FLAG": (
        ("line", [(0.16, 0.1), (0.16, 0.96)], "brown", 0.05),
        ("circle", (0.16, 0.08, 0.05), "gold"),
        ("polygon", [*_sine(0.18, 0.92, 0.16, 0.04, 1.0), *_sine(0.18, 0.92, 0.6, 0.04, 1.0)[::-1]], "red"),
        ("polygon", [*_sine(0.18, 0.92, 0.31, 0.04, 1.0), *_sine(0.18, 0.92, 0.45, 0.04, 1.0)[::-1]], "flat:white"),
    ),
    "GIFT": (
        ("polygon", _ell(0.36, 0.2, 0.15, 0.08, 20), "yellow"),
        ("polygon", _ell(0.64, 0.2, 0.15, 0.08, -20), "yellow"),
        ("rect", (0.14, 0.42, 0.86, 0.94), "red"),
        ("rect", (0.08, 0.28, 0.92, 0.44), "red"),
        ("rect", (0.44, 0.28, 0.56, 0.94), "flat:yellow"),
        ("line", [(0.08, 0.44), (0.92, 0.44)], "ink", 0.01),
        ("circle", (0.5, 0.26, 0.06), "yellow"),
    ),
    "LOCK": (
        ("arc", (0.28, 0.08, 0.72, 0.6), 180, 360, "grey", 0.09),
        ("line", [(0.3, 0.34), (0.3, 0.46)], "grey", 0.09),
        ("line", [(0.7, 0.34), (0.7, 0.46)], "grey", 0.09),
        ("rrect", (0.14, 0.42, 0.86, 0.92), "gold", 0.06),
        ("circle", (0.5, 0.62, 0.06), "ink"),
        ("polygon", [(0.47, 0.64), (0.53, 0.64), (0.55, 0.78), (0.45, 0.78)], "ink"),
    ),
    "RING": (
        ("arc", (0.18, 0.34, 0.82, 0.96), 0, 360, "gold", 0.08),
        ("polygon", [(0.36, 0.24), (0.44, 0.12), (0.56, 0.12), (0.64, 0.24), (0.5, 0.42)], "sky"),
        ("line", [(0.36, 0.24), (0.64, 0.24)], "flat:blue", 0.015),
        ("line", [(0.44, 0.24), (0.5, 0.42), (0.56, 0.24)], "flat:blue", 0.015),
        ("rect", (0.4, 0.34, 0.6, 0.4), "gold"),
    ),
    "CROWN": _crown(),
    "TENT": (
        ("line", [(0.5, 0.14), (0.5, 0.02)], "dkbrown", 0.025),
        ("polygon", [(0.5, 0.02), (0.66, 0.06), (0.5, 0.1)], "red"),
        ("polygon", [(0.04, 0.88), (0.5, 0.12), (0.96, 0.88)], "orange"),
        ("polygon", [(0.5, 0.34), (0.66, 0.88), (0.34, 0.88)], "dkbrown"),
        ("polygon", [(0.5, 0.34), (0.6, 0.88), (0.74, 0.88)], "yellow"),
        ("line", [(0.0, 0.9), (1.0, 0.9)], "green", 0.03),
    ),
    "ROBOT": (
        ("line", [(0.5, 0.16), (0.5, 0.06)], "dkgrey", 0.025),
        ("circle", (0.5, 0.05, 0.04), "red"),
        ("rect", (0.12, 0.28, 0.2, 0.42), "grey"),
        ("rect", (0.8, 0.28, 0.88, 0.42), "grey"),
        ("rrect", (0.2, 0.14, 0.8, 0.5), "sky", 0.06),
        ("circle", (0.36, 0.3, 0.07), "white"),
        ("circle", (0.64, 0.3, 0.07), "white"),
        ("circle", (0.36, 0.3, 0.035), "ink"),
        ("circle", (0.64, 0.3, 0.035), "ink"),
        ("rect", (0.36, 0.4, 0.64, 0.45), "ink"),
        ("line", [(0.26, 0.62), (0.08, 0.78)], "grey", 0.05),
        ("line", [(0.74, 0.62), (0.92, 0.78)], "grey", 0.05),
        ("rect", (0.38, 0.82, 0.46, 0.96), "grey"),
        ("rect", (0.54, 0.82, 0.62, 0.96), "grey"),
        ("rrect", (0.26, 0.54, 0.74, 0.86), "blue", 0.04),
        ("circle", (0.4, 0.66, 0.04), "red"),
        ("circle", (0.52, 0.66, 0.04), "yellow"),
        ("rect", (0.36, 0.74, 0.64, 0.79), "flat:pale"),
    ),
    "SHIRT": _shirt(),
    "DRESS": (
        ("line", [(0.38, 0.2), (0.38, 0.06)], "purple", 0.04),
        ("line", [(0.62, 0.2), (0.62, 0.06)], "purple", 0.04),
        (
            "polygon",
            [
                (0.36, 0.18),
                (0.64, 0.18),
                (0.6, 0.46),
                (0.88, 0.9),
                *_sine(0.88, 0.12, 0.92, 0.025, 3)[1:-1],
                (0.12, 0.9),
                (0.4, 0.46),
            ],
            "purple",
        ),
        ("rect", (0.38, 0.42, 0.62, 0.49), "pink"),
        *(
            ("circle", c, "flat:violet")
            for c in [(0.4, 0.64, 0.03), (0.6, 0.62, 0.03), (0.3, 0.8, 0.03), (0.5, 0.78, 0.03), (0.7, 0.8, 0.03)]
        ),
    ),
    # ----- vehicles
    "CAR": (
        (
            "group",
            [
                ("rrect", (0.03, 0.44, 0.97, 0.74), "red", 0.08),
                ("polygon", [(0.2, 0.46), (0.32, 0.2), (0.68, 0.2), (0.82, 0.46)], "red"),
            ],
        ),
        ("polygon", [(0.27, 0.44), (0.35, 0.26), (0.48, 0.26), (0.48, 0.44)], "sky"),
        ("polygon", [(0.54, 0.44), (0.54, 0.26), (0.66, 0.26), (0.75, 0.44)], "sky"),
        ("rect", (0.88, 0.5, 0.97, 0.56), "yellow"),
        *(
            item
            for cx in (0.25, 0.75)
            for item in (("circle", (cx, 0.74, 0.12), "ink"), ("circle", (cx, 0.74, 0.05), "grey"))
        ),
    ),
    "BUS": (
        ("rrect", (0.03, 0.16, 0.97, 0.78), "yellow", 0.06),
        *(("rect", (x, 0.26, x + 0.14, 0.46), "sky") for x in (0.08, 0.26, 0.44, 0.62)),
        ("rect", (0.8, 0.26, 0.92, 0.72), "sky"),
        ("line", [(0.03, 0.56), (0.8, 0.56)], "flat:ink", 0.02),
        ("rect", (0.9, 0.6, 0.97, 0.66), "red"),
        *(
            item
            for cx in (0.22, 0.72)
            for item in (("circle", (cx, 0.8, 0.11), "ink"), ("circle", (cx, 0.8, 0.045), "grey"))
        ),
    ),
    "TRUCK": (
        ("rect", (0.03, 0.18, 0.62, 0.74), "blue"),
        ("polygon", [(0.64, 0.36), (0.84, 0.36), (0.97, 0.52), (0.97, 0.74), (0.64, 0.74)], "red"),
        ("polygon", [(0.7, 0.42), (0.82, 0.42), (0.91, 0.54), (0.7, 0.54)], "sky"),
        ("line", [(0.14, 0.3), (0.14, 0.62)], "flat:navy", 0.02),
        ("line", [(0.32, 0.3), (0.32, 0.62)], "flat:navy", 0.02),
        ("line", [(0.5, 0.3), (0.5, 0.62)], "flat:navy", 0.02),
        *(
            item
            for cx in (0.18, 0.44, 0.8)
            for item in (("circle", (cx, 0.78, 0.1), "ink"), ("circle", (cx, 0.78, 0.04), "grey"))
        ),
    ),
    "TRAIN": _train(),
    "PLANE": tuple(
        (kind, _rot(pts, 45), colour)
        for kind, pts, colour in (
            ("polygon", [(0.5, 0.36), (0.96, 0.6), (0.96, 0.68), (0.5, 0.56), (0.04, 0.68), (0.04, 0.6)], "blue"),
            ("polygon", [(0.5, 0.78), (0.72, 0.9), (0.72, 0.95), (0.5, 0.9), (0.28, 0.95), (0.28, 0.9)], "blue"),
            (
                "polygon",
                [
                    (0.44, 0.14),
                    *_arc_pts(0.5, 0.14, 0.06, 0.12, 180, 360)[1:-1],
                    (0.56, 0.14),
                    (0.56, 0.86),
                    *_arc_pts(0.5, 0.86, 0.06, 0.1, 0, 180)[1:-1],
                    (0.44, 0.86),
                ],
                "white",
            ),
            (
                "polygon",
                [
                    (0.47, 0.1),
                    *_arc_pts(0.5, 0.12, 0.03, 0.06, 180, 360)[1:-1],
                    (0.53, 0.1),
                    (0.53, 0.16),
                    (0.47, 0.16),
                ],
                "sky",
            ),
        )
    ),
    "BOAT": (
        ("line", [(0.5, 0.62), (0.5, 0.06)], "dkbrown", 0.03),
        ("polygon", [(0.5, 0.06), (0.66, 0.1), (0.5, 0.14)], "red"),
        ("polygon", [(0.54, 0.14), (0.54, 0.58), (0.86, 0.58)], "white"),
        ("polygon", [(0.46, 0.2), (0.46, 0.58), (0.18, 0.58)], "yellow"),
        ("polygon", [(0.06, 0.62), (0.94, 0.62), (0.78, 0.82), (0.22, 0.82)], "red"),
        ("polygon", _water(0.8, 0.025, 2.5), "blue"),
    ),
}

#: Number words for 0..20 (for cards whose answer is a number).
NUMBER_WORDS: dict[int, str] = dict(
    enumerate(
        "ZERO ONE TWO THREE FOUR FIVE SIX SEVEN EIGHT NINE TEN ELEVEN TWELVE THIRTEEN FOURTEEN FIFTEEN SIXTEEN "
        "SEVENTEEN EIGHTEEN NINETEEN TWENTY".split()
    )
)
