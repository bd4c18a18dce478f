"""Procedural textures (Pillow + numpy) and the *look* vocabulary used by task cards.

A **look** is a string that says how a surface appears; cards use them for floors, walls,
table tops, paper sheets, yarn balls and so on:

``tex:NAME``      a catalogue texture (see :data:`TEXTURES`), e.g. ``tex:wood_oak``
``color:NAME``    a plain named colour (see :data:`COLORS`), e.g. ``color:red``
``word:NAME``     white paper printed with the colour word in black, e.g. ``word:red``
``yarn:NAME``     a yarn-ball texture in a named colour
``block:STYLE/C`` a toy block's face: character ``C`` (A-Z, 0-9) in a block style (see
                  :data:`BLOCK_STYLES`), e.g. ``block:natural/F``
``picture:WORD``  a picture card showing the object ``WORD`` names (see
                  :mod:`wallbench.assets.pictograms`), e.g. ``picture:APPLE``
``sum:EXPR``      a card printed with an arithmetic expression, e.g. ``sum:2+3`` (``x`` multiplies)
``rgb:R,G,B``     a plain colour, components in [0, 1]

Textures are generated deterministically from their name (no episode randomness): assets are
fixed, and episodes vary by choosing among them.
"""

from __future__ import annotations

import hashlib
import string
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw, ImageFont

Image8 = NDArray[np.uint8]

#: Named colours (sRGB in [0, 1]) shared by objects, sheets and words.
COLORS: dict[str, tuple[float, float, float]] = {
    "red": (0.82, 0.12, 0.12),
    "green": (0.15, 0.62, 0.22),
    "blue": (0.13, 0.30, 0.80),
    "yellow": (0.95, 0.82, 0.12),
    "purple": (0.50, 0.20, 0.65),
    "orange": (0.96, 0.50, 0.08),
    "pink": (0.96, 0.52, 0.70),
    "cyan": (0.10, 0.75, 0.82),
    "brown": (0.45, 0.27, 0.12),
    "black": (0.06, 0.06, 0.07),
    "white": (0.95, 0.95, 0.93),
    "grey": (0.55, 0.56, 0.58),
}


def _rng(name: str) -> np.random.Generator:
    digest = hashlib.sha256(name.encode()).digest()
    return np.random.default_rng(int.from_bytes(digest[:8], "little"))


def _to_u8(img: NDArray[np.float64]) -> Image8:
    return (np.clip(img, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def _smooth_noise(rng: np.random.Generator, size: int, cells: int) -> NDArray[np.float64]:
    """Value noise in [0, 1]: random cells upsampled with bilinear filtering."""
    small = Image.fromarray((rng.random((cells, cells)) * 255).astype(np.uint8))
    return np.asarray(small.resize((size, size), Image.BILINEAR), dtype=np.float64) / 255.0


def wood(name: str, base: tuple[float, float, float], size: int = 256) -> Image8:
    rng = _rng(name)
    y = np.linspace(0, 1, size)[:, None]
    warp = _smooth_noise(rng, size, 6) * 0.35
    grain = 0.5 + 0.5 * np.sin((y * 38.0 + warp * 9.0) * np.pi)
    fine = _smooth_noise(rng, size, 64)
    shade = 0.80 + 0.14 * grain + 0.08 * fine
    return _to_u8(np.asarray(base)[None, None, :] * shade[..., None])


def tiles(
    name: str, a: tuple[float, float, float], b: tuple[float, float, float], n: int = 4, size: int = 256
) -> Image8:
    rng = _rng(name)
    idx = np.arange(size) * n // size
    checker = ((idx[:, None] + idx[None, :]) % 2).astype(np.float64)
    img = np.where(checker[..., None] > 0.5, np.asarray(b), np.asarray(a))
    grout = (np.arange(size) % (size // n)) < 3
    img[grout, :, :] *= 0.7
    img[:, grout, :] *= 0.7
    img *= (0.94 + 0.06 * _smooth_noise(rng, size, 32))[..., None]
    return _to_u8(img)


def plaster(name: str, base: tuple[float, float, float], size: int = 256) -> Image8:
    rng = _rng(name)
    shade = 0.90 + 0.07 * _smooth_noise(rng, size, 16) + 0.03 * _smooth_noise(rng, size, 96)
    return _to_u8(np.asarray(base)[None, None, :] * shade[..., None])


def planks(name: str, base: tuple[float, float, float], size: int = 256, n: int = 6) -> Image8:
    rng = _rng(name)
    img = wood(name + "/grain", base, size).astype(np.float64) / 255.0
    plank = np.arange(size) * n // size
    tint = 0.88 + 0.24 * rng.random(n)
    img *= tint[plank][:, None, None]
    seam = (np.arange(size) % (size // n)) < 2
    img[seam, :, :] *= 0.55
    return _to_u8(img)


def carpet(name: str, base: tuple[float, float, float], size: int = 256) -> Image8:
    rng = _rng(name)
    shade = 0.85 + 0.15 * _smooth_noise(rng, size, 128) + 0.05 * _smooth_noise(rng, size, 8)
    return _to_u8(np.asarray(base)[None, None, :] * shade[..., None])


def fabric(
    name: str,
    base: tuple[float, float, float],
    size: int = 128,
    stripe: tuple[float, float, float] | None = None,
    checks: bool = False,
) -> Image8:
    """Woven cloth: a fine weave, optional stripes or checks in a second colour."""
    rng = _rng(name)
    y, x = np.mgrid[0:size, 0:size]
    weave = 0.92 + 0.05 * ((x + y) % 4 < 2) + 0.03 * _smooth_noise(rng, size, 32)
    img = np.asarray(base)[None, None, :] * weave[..., None]
    if stripe is not None:
        band = (((x // 16) + (y // 16)) % 2 == 0) if checks else ((x // 16) % 2 == 0)
        img = np.where(band[..., None], np.asarray(stripe)[None, None, :] * weave[..., None], img)
    return _to_u8(img)


def wicker(name: str, base: tuple[float, float, float], size: int = 128) -> Image8:
    rng = _rng(name)
    y, x = np.mgrid[0:size, 0:size] / size
    over = (np.sin(x * 40 * np.pi) > 0) ^ (np.sin(y * 40 * np.pi) > 0)
    shade = 0.75 + 0.2 * over + 0.05 * _smooth_noise(rng, size, 16)
    return _to_u8(np.asarray(base)[None, None, :] * shade[..., None])


def crumpled(name: str, base: tuple[float, float, float], size: int = 128) -> Image8:
    """Crumpled paper or foil: sharp creases of light and shade."""
    rng = _rng(name)
    creases = np.abs(_smooth_noise(rng, size, 10) - 0.5) + np.abs(_smooth_noise(rng, size, 22) - 0.5)
    shade = 0.70 + 0.30 * (1.0 - creases)
    return _to_u8(np.asarray(base)[None, None, :] * shade[..., None])


def label(name: str, base: tuple[float, float, float], band: tuple[float, float, float], size: int = 128) -> Image8:
    """A printed can or carton: a coloured band across a base colour."""
    rng = _rng(name)
    y = np.arange(size)[:, None] * np.ones((1, size))
    img = np.where(((y > size * 0.3) & (y < size * 0.7))[..., None], np.asarray(band), np.asarray(base))
    return _to_u8(img * (0.95 + 0.05 * _smooth_noise(rng, size, 16))[..., None])


def tin(name: str, base: tuple[float, float, float], band: tuple[float, float, float], size: int = 128) -> Image8:
    """A food tin: bare metal with pressed ribs (bright and dark rings) and a narrow paper label
    between two thin rules in a darker shade of the label (unlike a can's printed band)."""
    rng = _rng(name)
    y = (np.arange(size)[:, None] + 0.5) / size * np.ones((1, size))
    ribs = 0.86 + 0.14 * np.sin(y * 2 * np.pi * 9) ** 2
    brushed = 0.94 + 0.06 * _smooth_noise(rng, size, 64)
    img = np.asarray(base)[None, None, :] * (ribs * brushed)[..., None]
    label_rows = (y > 0.40) & (y < 0.60)
    rules = ((y > 0.40) & (y < 0.43)) | ((y > 0.57) & (y < 0.60))
    img = np.where(label_rows[..., None], np.asarray(band)[None, None, :], img)
    img = np.where(rules[..., None], 0.55 * np.asarray(band)[None, None, :], img)
    return _to_u8(img)


def juice_box(
    name: str, base: tuple[float, float, float], panel: tuple[float, float, float], size: int = 128
) -> Image8:
    """A drink carton: a base colour with a pale rounded panel showing a fruit (a disc of the base
    colour with a green leaf), not a band across it."""
    rng = _rng(name)
    img = Image.new("RGB", (size, size), tuple(int(c * 255) for c in base))
    draw = ImageDraw.Draw(img)
    m = size // 8
    draw.rounded_rectangle(
        (m, 2 * m, size - 1 - m, size - 1 - 2 * m), radius=m, fill=tuple(int(c * 255) for c in panel)
    )
    fruit = tuple(int(c * 255 * 0.92) for c in base)
    r = size // 5
    cx, cy = size // 2, size // 2 + m // 2
    draw.ellipse((cx - r, cy - r, cx + r, cy + r), fill=fruit)
    draw.ellipse((cx + r // 4, cy - r - r // 2, cx + r + r // 4, cy - r + r // 6), fill=(60, 140, 50))
    arr = np.asarray(img, dtype=np.float64) / 255.0
    return _to_u8(arr * (0.95 + 0.05 * _smooth_noise(rng, size, 16))[..., None])


def yarn(name: str, base: tuple[float, float, float], size: int = 128) -> Image8:
    """Wound-yarn look: many thin diagonal strands with shading."""
    rng = _rng(name)
    y, x = np.mgrid[0:size, 0:size] / size
    strands = 0.5 + 0.5 * np.sin((x * 0.7 + y) * 90.0 + 4.0 * _smooth_noise(rng, size, 8))
    cross = 0.5 + 0.5 * np.sin((x - y * 0.6) * 70.0)
    shade = 0.68 + 0.22 * strands + 0.10 * cross
    return _to_u8(np.asarray(base)[None, None, :] * shade[..., None])


def printed_text(
    text: str,
    width: int = 320,
    height: int = 224,
    ink: tuple[float, float, float] = (0.05, 0.05, 0.05),
    paper: tuple[float, float, float] = (0.96, 0.96, 0.94),
    rotate: int = 0,
) -> Image8:
    """Paper with ``text`` printed as large as fits (legible in 224 px camera images).

    ``rotate`` turns the image by that many quarter turns counter-clockwise, to match how a
    geom's face maps the texture.
    """
    img = Image.new("RGB", (width, height), tuple(int(c * 255) for c in paper))
    draw = ImageDraw.Draw(img)
    font_size = int(height * 0.62)
    font = ImageFont.load_default(size=font_size)
    while draw.textlength(text, font=font) > width * 0.92 and font_size > 8:
        font_size -= 2
        font = ImageFont.load_default(size=font_size)
    draw.text(
        (width / 2, height / 2),
        text,
        font=font,
        fill=tuple(int(c * 255) for c in ink),
        anchor="mm",
        stroke_width=max(1, font_size // 28),
        stroke_fill=tuple(int(c * 255) for c in ink),
    )
    if rotate:
        img = img.rotate(90 * rotate, expand=True)
    return np.asarray(img, dtype=np.uint8).copy()


WORD_ROTATION = 3
"""Quarter turns that make printed words read left to right, upright, for a robot facing the sheet's +x."""


@dataclass(frozen=True)
class BlockStyle:
    """How a toy block looks: a face colour (a catalogue texture or a plain colour), ink and a frame."""

    face: str
    ink: tuple[float, float, float]
    frame: tuple[float, float, float]


#: Block styles, by name (``block:STYLE/C`` looks).
BLOCK_STYLES: dict[str, BlockStyle] = {
    "natural": BlockStyle("tex:wood_birch", (0.10, 0.16, 0.45), (0.45, 0.30, 0.16)),
    "cream": BlockStyle("rgb:0.93,0.90,0.80", (0.72, 0.10, 0.10), (0.72, 0.10, 0.10)),
    "sky": BlockStyle("rgb:0.55,0.75,0.92", (0.05, 0.05, 0.08), (0.10, 0.20, 0.45)),
    "mint": BlockStyle("rgb:0.62,0.86,0.68", (0.40, 0.10, 0.45), (0.20, 0.40, 0.22)),
    "white": BlockStyle("rgb:0.96,0.96,0.95", (0.10, 0.35, 0.15), (0.55, 0.55, 0.58)),
    "walnut": BlockStyle("tex:wood_walnut", (0.98, 0.88, 0.40), (0.15, 0.09, 0.05)),
    "red": BlockStyle("rgb:0.80,0.16,0.14", (0.98, 0.98, 0.96), (0.45, 0.06, 0.05)),
    "charcoal": BlockStyle("rgb:0.22,0.23,0.25", (0.40, 0.85, 0.95), (0.60, 0.60, 0.62)),
}
BLOCK_CHARS = frozenset(string.ascii_uppercase + string.digits)
SUM_CHARS = frozenset(string.digits + "+-x")


@lru_cache(maxsize=512)
def block_face(style: str, char: str, size: int = 64) -> Image8:
    """One face of a toy block: ``char`` in the style's ink, large and bold, inside a frame."""
    st = BLOCK_STYLES[style]
    face = parse_look(st.face)
    if face.image is not None:
        img = Image.fromarray(face.image).resize((size, size), Image.BILINEAR)
    else:
        img = Image.new("RGB", (size, size), tuple(int(c * 255) for c in face.rgba[:3]))
    draw = ImageDraw.Draw(img)
    frame = tuple(int(c * 255) for c in st.frame)
    border = max(2, size // 20)
    draw.rectangle(
        (border // 2, border // 2, size - 1 - border // 2, size - 1 - border // 2), outline=frame, width=border
    )
    ink = tuple(int(c * 255) for c in st.ink)
    font = ImageFont.load_default(size=int(size * 0.86))
    draw.text(
        (size / 2, size / 2), char, font=font, fill=ink, anchor="mm", stroke_width=max(1, size // 16), stroke_fill=ink
    )
    img = img.rotate(90 * WORD_ROTATION)
    return np.asarray(img, dtype=np.uint8).copy()


@dataclass(frozen=True)
class TextureEntry:
    maker: str
    base: tuple[float, float, float]
    other: tuple[float, float, float] | None = None
    checks: bool = False


#: The texture catalogue. Cards refer to these by name (``tex:NAME``).
TEXTURES: dict[str, TextureEntry] = {
    "wood_oak": TextureEntry("wood", (0.72, 0.52, 0.32)),
    "wood_walnut": TextureEntry("wood", (0.42, 0.27, 0.16)),
    "wood_birch": TextureEntry("wood", (0.86, 0.76, 0.58)),
    "wood_ebony": TextureEntry("wood", (0.20, 0.15, 0.12)),
    "laminate_white": TextureEntry("plaster", (0.92, 0.92, 0.90)),
    "laminate_green": TextureEntry("plaster", (0.35, 0.55, 0.42)),
    "marble_grey": TextureEntry("plaster", (0.70, 0.71, 0.73)),
    "tiles_grey": TextureEntry("tiles", (0.62, 0.63, 0.65), (0.55, 0.56, 0.58)),
    "tiles_checker": TextureEntry("tiles", (0.85, 0.85, 0.82), (0.18, 0.18, 0.20)),
    "tiles_terracotta": TextureEntry("tiles", (0.70, 0.38, 0.25), (0.64, 0.34, 0.22)),
    "planks_oak": TextureEntry("planks", (0.66, 0.48, 0.30)),
    "planks_grey": TextureEntry("planks", (0.52, 0.50, 0.48)),
    "carpet_blue": TextureEntry("carpet", (0.25, 0.32, 0.50)),
    "carpet_red": TextureEntry("carpet", (0.55, 0.20, 0.20)),
    "plaster_cream": TextureEntry("plaster", (0.88, 0.84, 0.74)),
    "plaster_white": TextureEntry("plaster", (0.93, 0.93, 0.92)),
    "plaster_sage": TextureEntry("plaster", (0.62, 0.70, 0.60)),
    "plaster_sky": TextureEntry("plaster", (0.60, 0.72, 0.85)),
    "plaster_mustard": TextureEntry("plaster", (0.82, 0.66, 0.28)),
    "plaster_charcoal": TextureEntry("plaster", (0.28, 0.29, 0.31)),
    "fabric_blue": TextureEntry("fabric", (0.22, 0.33, 0.62)),
    "fabric_red": TextureEntry("fabric", (0.70, 0.16, 0.16)),
    "fabric_green": TextureEntry("fabric", (0.22, 0.52, 0.30)),
    "fabric_grey": TextureEntry("fabric", (0.50, 0.50, 0.52)),
    "fabric_striped": TextureEntry("fabric", (0.92, 0.92, 0.90), (0.20, 0.30, 0.65)),
    "fabric_plaid": TextureEntry("fabric", (0.70, 0.18, 0.16), (0.15, 0.15, 0.18), checks=True),
    "denim": TextureEntry("fabric", (0.20, 0.27, 0.45), (0.24, 0.32, 0.52)),
    "fabric_yellow": TextureEntry("fabric", (0.90, 0.75, 0.22)),
    "fabric_pink": TextureEntry("fabric", (0.90, 0.55, 0.65)),
    "bedding_white": TextureEntry("fabric", (0.93, 0.93, 0.92)),
    "bedding_blue": TextureEntry("fabric", (0.62, 0.72, 0.86), (0.92, 0.92, 0.94)),
    "bedding_floral": TextureEntry("fabric", (0.95, 0.88, 0.80), (0.80, 0.55, 0.55), checks=True),
    "wicker_light": TextureEntry("wicker", (0.78, 0.63, 0.42)),
    "wicker_dark": TextureEntry("wicker", (0.45, 0.32, 0.20)),
    "plastic_grey": TextureEntry("plaster", (0.45, 0.46, 0.48)),
    "plastic_green": TextureEntry("plaster", (0.25, 0.50, 0.30)),
    "metal_steel": TextureEntry("crumpled", (0.72, 0.73, 0.75)),
    "paper_crumpled": TextureEntry("crumpled", (0.93, 0.93, 0.90)),
    "newsprint": TextureEntry("crumpled", (0.80, 0.79, 0.74)),
    "foil": TextureEntry("crumpled", (0.82, 0.82, 0.85)),
    "cardboard": TextureEntry("plaster", (0.66, 0.50, 0.32)),
    "can_red": TextureEntry("label", (0.78, 0.10, 0.12), (0.92, 0.92, 0.92)),
    "can_blue": TextureEntry("label", (0.15, 0.30, 0.72), (0.85, 0.85, 0.85)),
    "can_green": TextureEntry("label", (0.12, 0.50, 0.25), (0.95, 0.85, 0.20)),
    "carton_milk": TextureEntry("label", (0.95, 0.95, 0.95), (0.30, 0.50, 0.85)),
    "carton_juice": TextureEntry("label", (0.95, 0.65, 0.15), (0.25, 0.60, 0.20)),
    "tin_silver": TextureEntry("tin", (0.80, 0.81, 0.83), (0.93, 0.88, 0.72)),
    "juicebox_orange": TextureEntry("juice_box", (0.98, 0.56, 0.10), (0.97, 0.95, 0.88)),
}

#: The look of each surface (floor, wall, table top) when a card's ``textures`` axis names none.
DEFAULT_LOOKS: dict[str, str] = {"floor": "tex:planks_oak", "wall": "tex:plaster_cream", "table": "tex:wood_oak"}


@lru_cache(maxsize=256)
def catalogue_texture(name: str) -> Image8:
    entry = TEXTURES[name]
    if entry.maker == "wood":
        return wood(name, entry.base)
    if entry.maker == "tiles":
        return tiles(name, entry.base, entry.other or entry.base)
    if entry.maker == "planks":
        return planks(name, entry.base)
    if entry.maker == "carpet":
        return carpet(name, entry.base)
    if entry.maker == "fabric":
        return fabric(name, entry.base, stripe=entry.other, checks=entry.checks)
    if entry.maker == "wicker":
        return wicker(name, entry.base)
    if entry.maker == "crumpled":
        return crumpled(name, entry.base)
    if entry.maker == "label":
        return label(name, entry.base, entry.other or entry.base)
    if entry.maker == "tin":
        return tin(name, entry.base, entry.other or entry.base)
    if entry.maker == "juice_box":
        return juice_box(name, entry.base, entry.other or entry.base)
    return plaster(name, entry.base)


@dataclass(frozen=True)
class Look:
    """A parsed look: either a plain colour (``image is None``) or an image texture."""

    key: str
    rgba: tuple[float, float, float, float]
    image: Image8 | None = None
    repeat: tuple[float, float] = (1.0, 1.0)


def parse_look(key: str) -> Look:
    """Parse a look string (module docstring). Raises ``ValueError`` naming what is allowed."""
    kind, _, value = key.partition(":")
    if kind == "tex":
        if value not in TEXTURES:
            raise ValueError(f"unknown texture {value!r}; known textures: {sorted(TEXTURES)}")
        return Look(key, (1.0, 1.0, 1.0, 1.0), catalogue_texture(value))
    if kind in ("color", "word", "yarn"):
        if value not in COLORS:
            raise ValueError(f"unknown colour {value!r} in look {key!r}; known colours: {sorted(COLORS)}")
        rgb = COLORS[value]
        if kind == "color":
            return Look(key, (*rgb, 1.0))
        if kind == "word":
            return Look(key, (1.0, 1.0, 1.0, 1.0), printed_text(value, rotate=WORD_ROTATION))
        return Look(key, (1.0, 1.0, 1.0, 1.0), yarn(key, rgb))
    if kind == "block":
        style, _, char = value.partition("/")
        if style not in BLOCK_STYLES:
            raise ValueError(f"look {key!r}: unknown block style {style!r}; styles: {sorted(BLOCK_STYLES)}")
        if len(char) != 1 or char not in BLOCK_CHARS:
            raise ValueError(f"look {key!r}: a block shows one character, A-Z or 0-9 (e.g. 'block:natural/F')")
        return Look(key, (1.0, 1.0, 1.0, 1.0), block_face(style, char))
    if kind == "picture":
        from wallbench.assets.pictograms import PICTOGRAMS, draw_pictogram

        if value not in PICTOGRAMS:
            raise ValueError(f"look {key!r}: no pictogram for {value!r}; pictograms: {', '.join(sorted(PICTOGRAMS))}")
        return Look(key, (1.0, 1.0, 1.0, 1.0), _turned(draw_pictogram(value, 192)))
    if kind == "sum":
        from wallbench.assets.pictograms import draw_expression

        if not value or not set(value) <= SUM_CHARS or len(value) > 9:
            raise ValueError(f"look {key!r}: an expression of digits and + - x, at most 9 characters (e.g. 'sum:2+3')")
        return Look(key, (1.0, 1.0, 1.0, 1.0), _turned(draw_expression(value, 192)))
    if kind == "rgb":
        try:
            parts = tuple(float(v) for v in value.split(","))
        except ValueError:
            parts = ()
        if len(parts) != 3 or not all(0.0 <= p <= 1.0 for p in parts):
            raise ValueError(f"look {key!r}: rgb needs three numbers in [0, 1], e.g. 'rgb:0.8,0.1,0.1'")
        return Look(key, (*parts, 1.0))
    raise ValueError(
        f"unknown look {key!r}; a look is tex:NAME, color:NAME, word:NAME, yarn:NAME, block:STYLE/C, "
        "picture:WORD, sum:EXPR or rgb:R,G,B"
    )


def _turned(image: Image8) -> Image8:
    """An image turned to read upright on a flat card for a robot facing the card's +x."""
    return np.rot90(image, k=WORD_ROTATION).copy()
