"""What every pool object of the task cards is, for questions and captions: category, name,
colour, material (data in ``objects.toml``, beside this module), and the category synonyms by
which a free-text answer may name it."""

from __future__ import annotations

import functools
import re
import sys
from dataclasses import dataclass
from importlib import resources
from typing import Any

from wallbench.assets.textures import COLORS
from wallbench.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

COLOR_WORDS: tuple[str, ...] = tuple(
    sorted(
        set(COLORS) | {"white", "grey", "gray", "silver", "brown", "dark brown", "clear", "striped", "plaid", "wooden"},
        key=lambda w: (-len(w), w),
    )
)
"""Colour words an answer may use (the looks' named colours and the catalogue's), longest first."""
COLOR_ALIASES = {"gray": "grey", "wooden": "wood"}


@dataclass(frozen=True)
class ObjectInfo:
    """One pool object as the benchmark describes it."""

    pool: str
    category: str
    name: str
    """The fullest plain name (e.g. "milk carton"; the category when the catalogue gives none)."""
    color: str
    """A colour word, or ``"look"``: the episode's look of the object decides (:func:`look_color`)."""
    material: str


@functools.cache
def _data() -> dict[str, Any]:
    text = resources.files("wallbench.vqa").joinpath("objects.toml").read_text()
    return tomllib.loads(text)


@functools.cache
def categories() -> dict[str, tuple[str, ...]]:
    """Category -> its synonyms (lower case; the category itself first)."""
    out = {}
    for cat, syns in _data()["categories"].items():
        out[cat] = tuple(dict.fromkeys([cat, *(s.lower() for s in syns)]))
    return out


@functools.cache
def _synonym_pattern() -> tuple[re.Pattern[str], dict[str, tuple[str, ...]]]:
    table: dict[str, list[str]] = {}
    for cat, syns in categories().items():
        for s in syns:
            table.setdefault(s, []).append(cat)
    words = sorted(table, key=lambda w: (-len(w), w))
    pattern = re.compile(r"\b(" + "|".join(re.escape(w) for w in words) + r")(?:e?s)?\b")
    return pattern, {w: tuple(c) for w, c in table.items()}


def find_mentions(text: str) -> list[tuple[int, int, tuple[str, ...]]]:
    """Every object mention in ``text``: (start, end, the categories it may mean), longest
    synonym first, plurals included ("two cups" -> cup)."""
    pattern, table = _synonym_pattern()
    return [(m.start(), m.end(), table[m.group(1)]) for m in pattern.finditer(text.lower())]


def object_info(pool: str) -> ObjectInfo:
    objects = _data()["objects"]
    if pool not in objects:
        raise ConfigError(f"pool object {pool!r} is not in the VQA catalogue (wallbench/vqa/objects.toml)")
    row = objects[pool]
    cat = row["category"]
    if cat not in categories():
        raise ConfigError(f"objects.toml: {pool!r} has category {cat!r}, which [categories] does not list")
    return ObjectInfo(pool, cat, row.get("name", cat), row["color"], row["material"])


def look_color(look: str | None) -> str | None:
    """The colour word a look shows: ``yarn:red``/``color:red`` -> red, ``word:red`` -> white (the
    sheet is white, printed with the word), ``block:natural/A`` -> wood, ``rgb:`` -> the nearest
    named colour; None when the look names no colour."""
    if not look:
        return None
    kind, _, value = look.partition(":")
    if kind in ("yarn", "color"):
        return value
    if kind == "word":
        return "white"
    if kind == "block":
        style = value.partition("/")[0]
        return "wood" if style == "natural" else style if style in COLORS else None
    if kind == "rgb":
        rgb = tuple(float(v) for v in value.split(","))
        return min(COLORS, key=lambda c: sum((a - b) ** 2 for a, b in zip(COLORS[c], rgb)))
    return None


def all_pool_objects() -> tuple[str, ...]:
    return tuple(_data()["objects"])
