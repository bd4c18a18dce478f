"""The unified answer format (the WALL-OSS paper's): grounding answers as tags, everything else in
natural language.

    <box>[x1,y1,x2,y2]</box>     a box: top-left and bottom-right corners, x2, y2 inclusive
    <point>[x,y]</point>         a point

Coordinates are pixels of the image the question names, x to the right and y down from the
top-left corner; :func:`format_box` and :func:`format_point` write integers, the parsers also read
floats, spaces, parentheses instead of brackets and upper-case tags. Short answers (yes/no,
left/right, a number, one of the offered choices) are read by :func:`normalise_choice`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

from wallbench.errors import ConfigError

_NUM = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"
_SEP = r"\s*(?:,|\s)\s*"


def _tag_pattern(tag: str, count: int) -> re.Pattern[str]:
    numbers = _SEP.join([f"({_NUM})"] * count)
    return re.compile(rf"<{tag}>\s*[\[(]?\s*{numbers}\s*[\])]?\s*</{tag}>", re.IGNORECASE)


_BOX = _tag_pattern("box", 4)
_POINT = _tag_pattern("point", 2)
_BOX_OPEN = re.compile(r"<box>", re.IGNORECASE)
_POINT_OPEN = re.compile(r"<point>", re.IGNORECASE)

NUMBER_WORDS: dict[str, int] = {
    w: i
    for i, w in enumerate(
        "zero one two three four five six seven eight nine ten eleven twelve thirteen fourteen fifteen "
        "sixteen seventeen eighteen nineteen twenty".split()
    )
}
"""Number words :func:`normalise_choice` reads (``kind="number"``), zero to twenty."""
CHOICE_KINDS = ("yes_no", "left_right", "number", "choice")
_ARTICLES = ("the ", "a ", "an ")


def to_pixel(v: float) -> int:
    """The integer pixel a coordinate (pixels) falls in: pixel centres are at integers (pixel i
    covers [i - 0.5, i + 0.5)), so 9.6 -> 10 and 9.5 -> 10."""
    return math.floor(v + 0.5)


def format_box(box: Sequence[float]) -> str:
    """``<box>[x1,y1,x2,y2]</box>`` of a box in pixels (x2, y2 inclusive), rounded to integers."""
    if len(box) != 4:
        raise ConfigError(f"a box is [x1, y1, x2, y2] (4 numbers), not {list(box)!r}")
    x1, y1, x2, y2 = (to_pixel(float(v)) for v in box)
    return f"<box>[{x1},{y1},{x2},{y2}]</box>"


def format_point(x: float, y: float) -> str:
    """``<point>[x,y]</point>`` of a point in pixels, rounded to integers."""
    return f"<point>[{to_pixel(float(x))},{to_pixel(float(y))}]</point>"


def _first_tag(text: str, opening: re.Pattern[str], full: re.Pattern[str]) -> tuple[float, ...] | None:
    """The numbers of the first ``<tag>`` in ``text``; None when that first tag is malformed."""
    start = opening.search(text)
    if start is None:
        return None
    m = full.match(text, start.start())
    if m is None:
        return None
    values = tuple(float(g) for g in m.groups())
    return values if all(math.isfinite(v) for v in values) else None


def parse_box(text: str) -> tuple[float, float, float, float] | None:
    """The first ``<box>`` of ``text`` as (x1, y1, x2, y2) in pixels; None when there is none, it
    is malformed, or its corners are swapped (x2 < x1 or y2 < y1)."""
    values = _first_tag(text, _BOX_OPEN, _BOX)
    if values is None:
        return None
    x1, y1, x2, y2 = values
    if x2 < x1 or y2 < y1:
        return None
    return x1, y1, x2, y2


def parse_point(text: str) -> tuple[float, float] | None:
    """The first ``<point>`` of ``text`` as (x, y) in pixels; None when there is none or it is
    malformed."""
    values = _first_tag(text, _POINT_OPEN, _POINT)
    if values is None:
        return None
    x, y = values
    return x, y


def _words(text: str) -> list[str]:
    return re.findall(r"[a-z0-9]+", text.lower())


def normalise_choice(text: str, kind: str) -> str | int | None:
    """A short answer in the form its truth is stored in.

    * ``yes_no``: "yes" or "no", the first of the two words in ``text``;
    * ``left_right``: "left" or "right", the first of the two;
    * ``number``: the first number, digits ("3") or a word zero..twenty ("three"), as an int;
    * ``choice``: the text lower-cased, stripped, without trailing punctuation or a leading
      article ("The red cup." -> "red cup").

    None when ``text`` holds no such answer (an empty choice included).
    """
    if kind == "yes_no" or kind == "left_right":
        options = ("yes", "no") if kind == "yes_no" else ("left", "right")
        return next((w for w in _words(text) if w in options), None)
    if kind == "number":
        for token in re.findall(r"\d+|[a-z]+", text.lower()):
            if token.isdigit():
                return int(token)
            if token in NUMBER_WORDS:
                return NUMBER_WORDS[token]
        return None
    if kind == "choice":
        out = re.sub(r"\s+", " ", text.lower()).strip()
        out = re.sub(r"[\s.,;:!?\"')\]]+$", "", out)
        out = re.sub(r"^[\s\"'(\[]+", "", out)
        for article in _ARTICLES:
            if out.startswith(article):
                out = out[len(article) :].lstrip()
                break
        return out or None
    raise ConfigError(f"unknown answer kind {kind!r}; kinds: {', '.join(CHOICE_KINDS)}")
