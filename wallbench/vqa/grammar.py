"""The subtask grammar: a subtask sentence in the paper's wording (the cards' ``subtask`` texts,
what the experts say) as slots — verb, object, target — and the normal form both a truth and a
free-text answer are compared in.

    "Pick up the red socks and put it in the dirty clothes basket"
        -> Slots(verb="place", object="red socks", target="dirty clothes basket")
    "Turn the cup upright" -> Slots(verb="turn", object="cup", target="upright")

Verbs fall into classes (``VERBS``): *place* (put, place, drop, set, pick up ... and put), *pick*
(pick up, grab, grasp alone), *move*, *turn*, *adjust*. Phrases compare by :func:`phrase_key`:
the object categories they name (synonyms folded: mug = cup) and their remaining content words.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from wallbench.vqa.catalog import COLOR_ALIASES, find_mentions

VERBS: dict[str, tuple[str, ...]] = {
    "place": (
        "put down",
        "place down",
        "put",
        "place",
        "drop",
        "set down",
        "set",
        "throw",
        "toss",
        "lay",
        "insert",
        "deposit",
        "sort",
    ),
    "pick": ("pick up", "pick", "grab", "grasp", "take", "lift", "get"),
    "move": ("move", "push", "slide", "bring", "carry", "shift", "drag"),
    "turn": ("turn", "rotate", "flip", "reorient", "spin", "twist"),
    "adjust": ("adjust", "straighten", "arrange", "fix", "tidy"),
}
"""Verb class -> the words that say it (longest first within a class)."""
TARGET_PREPOSITIONS = (
    "on top of",
    "onto",
    "into",
    "in",
    "on",
    "to",
    "at",
    "inside",
    "toward",
    "towards",
    "next to",
    "beside",
)
STOPWORDS = frozenset("the a an of it its that so and then please robot should next now first".split())


@dataclass(frozen=True)
class Slots:
    verb: str | None
    object: str | None
    target: str | None


def _verb_at(words: str) -> tuple[str | None, str]:
    """(verb class, the rest) when ``words`` starts with a verb phrase."""
    best: tuple[int, str | None, str] = (0, None, words)
    for cls, forms in VERBS.items():
        for form in forms:
            if words == form or words.startswith(form + " "):
                if len(form) > best[0]:
                    best = (len(form), cls, words[len(form) :].strip())
    return best[1], best[2]


def _clean(text: str) -> str:
    text = text.lower().strip()
    text = re.sub(r"[^a-z0-9' ]+", " ", text)
    return re.sub(r"\s+", " ", text).strip()


def _split_target(rest: str) -> tuple[str, str | None]:
    """'the red ball on the red paper' -> ('the red ball', 'the red paper')."""
    best = None
    for prep in TARGET_PREPOSITIONS:
        m = re.search(rf"\b{re.escape(prep)}\b", rest)
        if m and m.start() > 0 and (best is None or m.start() < best[0]):
            best = (m.start(), m.end())
    if best is None:
        return rest, None
    return rest[: best[0]].strip(), rest[best[1] :].strip() or None


def parse_subtask(text: str) -> Slots:
    """Slots of one subtask sentence (the first sentence of a longer answer); unknown verbs give
    ``verb=None`` with the whole text as object."""
    first = re.split(r"[.\n;]", text.strip(), maxsplit=1)[0] if text.strip() else ""
    words = _clean(first)
    for lead in ("the robot should ", "next ", "it should ", "i should ", "you should ", "first "):
        if words.startswith(lead):
            words = words[len(lead) :]
    verb, rest = _verb_at(words)
    if verb is None:
        return Slots(None, words or None, None)
    target: str | None = None
    # "move to the left position and place the plate": the place is the target
    if rest.startswith("to ") and " and " in rest:
        place, _, tail = rest.partition(" and ")
        verb2, rest2 = _verb_at(tail.strip())
        if verb2 is not None:
            obj, tgt = _split_target(rest2)
            return Slots(verb2, obj or None, tgt or place[3:].strip() or None)
    # "pick up the X and put it in the Y": one placing
    if " and " in rest:
        head, _, tail = rest.partition(" and ")
        verb2, rest2 = _verb_at(tail.strip())
        if verb2 is not None:
            _, tgt = _split_target(rest2)
            obj, tgt_head = _split_target(head)
            return Slots(verb2 if verb == "pick" else verb, obj or None, tgt or tgt_head)
    if verb == "turn":
        # "turn the cup upright", "turn the cup so that its handle points to the right"
        m = re.match(r"(.*?\b(?:cup|mug|teacup|jug|it))\b\s*(.*)$", rest)
        if m and m.group(2):
            return Slots(verb, m.group(1).strip(), m.group(2).strip())
    obj, target = _split_target(rest)
    return Slots(verb, obj or None, target)


def phrase_key(text: str | None) -> tuple[tuple[str, ...], frozenset[str]] | None:
    """The normal form a phrase compares in: (categories named, in order; remaining content words,
    colour aliases folded). "the red ball of yarn" and "red yarn ball" -> (("yarn ball",), {"red"})."""
    if text is None:
        return None
    clean = _clean(text)
    cats: list[str] = []
    rest = clean
    for start, end, options in reversed(find_mentions(clean)):
        cats.insert(0, options[0])
        rest = rest[:start] + " " + rest[end:]
    words = frozenset(COLOR_ALIASES.get(w, w) for w in rest.split() if w not in STOPWORDS)
    return tuple(cats), words


def same_phrase(a: str | None, b: str | None) -> bool:
    """Whether two phrases name the same thing (:func:`phrase_key`); two missing slots agree."""
    ka, kb = phrase_key(a), phrase_key(b)
    if ka is None or kb is None:
        return ka is None and kb is None
    cats_a, cats_b = ka[0], kb[0]
    if cats_a or cats_b:
        return _same_categories(a or "", b or "") and ka[1] == kb[1]
    return ka[1] == kb[1]


def _same_categories(a: str, b: str) -> bool:
    ma = [set(o) for _, _, o in find_mentions(_clean(a))]
    mb = [set(o) for _, _, o in find_mentions(_clean(b))]
    return len(ma) == len(mb) and all(x & y for x, y in zip(ma, mb))


def slots_match(truth: Slots, answer: Slots) -> dict[str, bool]:
    """Per-slot agreement of an answer with a truth."""
    return {
        "verb": truth.verb == answer.verb,
        "object": same_phrase(truth.object, answer.object),
        "target": same_phrase(truth.target, answer.target),
    }
