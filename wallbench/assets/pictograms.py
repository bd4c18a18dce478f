"""Procedural picture cards: bold flat-shaded pictograms and arithmetic expressions (Pillow + numpy).

Used by the "spell the word with letter blocks" tasks: a card lying on the table shows a picture
(:func:`draw_pictogram`) or a sum (:func:`draw_expression`), and the robot spells the answer.

This module is the painter; the drawings are data, in :mod:`wallbench.assets.pictogram_table`
(whose docstring gives their format). Every shape not painted flat gets a dark outline, a dilation
of ``OUTLINE_FRAC`` of the card size. Drawing is done supersampled and box-filtered down, is fully
deterministic and loads no files.
"""

from __future__ import annotations

import math
import re
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw, ImageFont

from wallbench.assets.pictogram_table import NUMBER_WORDS, PALETTE, PICTOGRAMS, Point, Primitive, _arc_pts

__all__ = ["NUMBER_WORDS", "PALETTE", "PICTOGRAMS", "draw_expression", "draw_pictogram"]

Image8 = NDArray[np.uint8]

CARD_MARGIN = 0.1  # drawing area inset, fraction of the card
OUTLINE_FRAC = 0.013  # outline width, fraction of the card
BORDER_FRAC = 0.012  # card border width, fraction of the card
SUPERSAMPLE = 4


# --------------------------------------------------------------------------- interpreter


def _colour(name: Any) -> tuple[tuple[int, int, int], bool]:
    """Resolve a colour; also says whether the shape gets an outline."""
    if isinstance(name, str):
        flat = name.startswith("flat:")
        key = name.removeprefix("flat:")
        return PALETTE[key], not flat and key != "ink"
    r, g, b = (int(c) for c in name)
    return (r, g, b), True


def _shape(prim: Primitive) -> tuple[list[Point], float, Any]:
    """A primitive as (points, stroke width or 0 for a filled polygon, colour), in normalised units."""
    kind = prim[0]
    if kind in ("rect", "ellipse", "rrect"):
        (x0, y0, x1, y1), colour = prim[1], prim[2]
        if kind == "rect":
            return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)], 0.0, colour
        if kind == "ellipse":
            return _arc_pts((x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2, 0, 356, 90), 0.0, colour
        r = min(prim[3], (x1 - x0) / 2, (y1 - y0) / 2)
        pts = []
        for cx, cy, a in ((x1 - r, y0 + r, 270), (x1 - r, y1 - r, 0), (x0 + r, y1 - r, 90), (x0 + r, y0 + r, 180)):
            pts += _arc_pts(cx, cy, r, r, a, a + 90, 8)
        return pts, 0.0, colour
    if kind == "circle":
        (cx, cy, r), colour = prim[1], prim[2]
        return _arc_pts(cx, cy, r, r, 0, 356, 90), 0.0, colour
    if kind == "polygon":
        return list(prim[1]), 0.0, prim[2]
    if kind == "line":
        return list(prim[1]), float(prim[3]), prim[2]
    if kind in ("arc", "pieslice", "chord"):
        (x0, y0, x1, y1), start, end, colour = prim[1:5]
        cx, cy, rx, ry = (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2
        pts = _arc_pts(cx, cy, rx, ry, start, end)
        if kind == "arc":
            return pts, float(prim[5]), colour
        return ([(cx, cy), *pts] if kind == "pieslice" else pts), 0.0, colour
    raise ValueError(f"unknown pictogram primitive {kind!r}")


class _Painter:
    """Paints primitives onto a square canvas of ``px`` pixels (the whole card)."""

    def __init__(self, image: Image.Image) -> None:
        self.draw = ImageDraw.Draw(image)
        self.px = image.size[0]
        self.inner = self.px * (1 - 2 * CARD_MARGIN)
        self.outline = OUTLINE_FRAC * self.px

    def _xy(self, pts: list[Point]) -> list[tuple[float, float]]:
        off = CARD_MARGIN * self.px
        return [(off + x * self.inner, off + y * self.inner) for x, y in pts]

    def _disc(self, p: tuple[float, float], radius: float, fill: tuple[int, int, int]) -> None:
        if radius >= 0.5:
            self.draw.ellipse((p[0] - radius, p[1] - radius, p[0] + radius, p[1] + radius), fill=fill)

    def _stroke(self, xy: list[tuple[float, float]], width: float, fill: tuple[int, int, int]) -> None:
        """A polyline with round caps and joints, segment by segment (Pillow's wide lines leave seams)."""
        half = width / 2
        for (x0, y0), (x1, y1) in zip(xy, xy[1:]):
            length = math.hypot(x1 - x0, y1 - y0)
            if length > 0:
                nx, ny = -(y1 - y0) / length * half, (x1 - x0) / length * half
                self.draw.polygon(
                    [(x0 + nx, y0 + ny), (x1 + nx, y1 + ny), (x1 - nx, y1 - ny), (x0 - nx, y0 - ny)], fill
                )
        for p in xy:
            self._disc(p, half, fill)

    def _paint(self, pts: list[Point], width: float, fill: tuple[int, int, int], grow: float) -> None:
        xy = self._xy(pts)
        if width > 0:
            self._stroke(xy, width * self.inner + 2 * grow, fill)
            return
        self.draw.polygon(xy, fill=fill)
        if grow > 0:  # dilate: stroke the boundary, centred on it
            self._stroke([*xy, xy[0]], 2 * grow, fill)

    def paint(self, prim: Primitive) -> None:
        members = prim[1] if prim[0] == "group" else [prim]
        shapes = [_shape(m) for m in members]
        ink = PALETTE["ink"]
        for pts, width, colour in shapes:  # outlines of all members first, then all fills
            if _colour(colour)[1]:
                self._paint(pts, width, ink, self.outline)
        for pts, width, colour in shapes:
            self._paint(pts, width, _colour(colour)[0], 0.0)


def _blank_card(px: int) -> Image.Image:
    image = Image.new("RGB", (px, px), PALETTE["card"])
    ImageDraw.Draw(image).rectangle(
        (0, 0, px - 1, px - 1), outline=(70, 64, 70), width=max(SUPERSAMPLE, round(BORDER_FRAC * px))
    )
    return image


def _finish(image: Image.Image, size: int) -> Image8:
    arr = np.asarray(image.resize((size, size), Image.BOX), dtype=np.uint8).copy()
    arr.flags.writeable = False
    return arr


def _check_size(size: int) -> None:
    if int(size) != size or size < 8:
        raise ValueError(f"card size must be an integer >= 8, got {size!r}")


@lru_cache(maxsize=512)
def _render_pictogram(word: str, size: int) -> Image8:
    image = _blank_card(size * SUPERSAMPLE)
    painter = _Painter(image)
    for prim in PICTOGRAMS[word]:
        painter.paint(prim)
    return _finish(image, size)


def draw_pictogram(word: str, size: int = 256) -> Image8:
    """The picture card for ``word`` (case-insensitive) as an RGB uint8 array of shape (size, size, 3).

    Raises ``KeyError`` for a word without a pictogram.
    """
    key = word.strip().upper()
    if key not in PICTOGRAMS:
        raise KeyError(f"no pictogram for {word!r}; known words: {', '.join(sorted(PICTOGRAMS))}")
    _check_size(size)
    return _render_pictogram(key, int(size)).copy()


@lru_cache(maxsize=8)
def _has_glyph(char: str) -> bool:
    """Whether Pillow's default font draws ``char`` (rather than its missing-glyph box)."""
    font = ImageFont.load_default(size=48)

    def ink(c: str) -> Image8:
        image = Image.new("L", (96, 96))
        ImageDraw.Draw(image).text((16, 16), c, font=font, fill=255)
        return np.asarray(image)

    return not np.array_equal(ink(char), ink("\ue000"))


@lru_cache(maxsize=256)
def _render_expression(text: str, size: int) -> Image8:
    times = "\u00d7" if _has_glyph("\u00d7") else "x"
    tokens = [times if t in "xX*" else t for t in re.findall(r"\d+|\S", text)]
    px = size * SUPERSAMPLE
    image = _blank_card(px)
    draw = ImageDraw.Draw(image)
    font_px = int(px * 0.62)
    while True:  # lay out numbers and operators with a gap between them; shrink until the line fits
        font = ImageFont.load_default(size=font_px)
        stroke, gap = max(1, round(font_px * 0.04)), font_px * 0.06
        boxes = [draw.textbbox((0, 0), t, font=font, stroke_width=stroke) for t in tokens]
        width = sum(b[2] - b[0] for b in boxes) + gap * (len(tokens) - 1)
        top, bottom = min(b[1] for b in boxes), max(b[3] for b in boxes)
        if (width <= 0.9 * px and bottom - top <= 0.8 * px) or font_px <= 8:
            break
        font_px = int(font_px * 0.93)
    x, y = (px - width) / 2, px / 2 - (top + bottom) / 2
    ink = PALETTE["ink"]
    for token, (x0, _, x1, _) in zip(tokens, boxes):
        draw.text((x - x0, y), token, font=font, fill=ink, stroke_width=stroke, stroke_fill=ink)
        x += x1 - x0 + gap
    return _finish(image, size)


def draw_expression(text: str, size: int = 256) -> Image8:
    """A card with an arithmetic expression such as ``"2+3"``, ``"9-4"`` or ``"3x2"`` printed large and bold.

    ``x`` (or ``*``) is shown as a multiplication sign when the font has one. Returns an RGB uint8
    array of shape (size, size, 3) in the same card style as :func:`draw_pictogram`.
    """
    if not text.strip():
        raise ValueError("empty expression")
    _check_size(size)
    return _render_expression(text, int(size)).copy()
