"""The picture-card library: enough words, every card renders non-blank and colourful at two sizes,
pictograms are mutually distinct, expression cards differ, and unknown words fail loudly."""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest
from PIL import Image

from wallbench.assets.pictograms import NUMBER_WORDS, PALETTE, PICTOGRAMS, draw_expression, draw_pictogram

WORDS = sorted(PICTOGRAMS)
CARD = np.array(PALETTE["card"], dtype=np.int32)

# Mean absolute difference (0..255 per channel) between any two pictograms at 24x24. When chosen,
# the closest pair was BONE / CLOUD at 16.0 (two pale, low-chroma shapes of quite different outline);
# the next pairs (CORN / TULIP, CUP / HEART, BELL / STAR) were at about 19.
MIN_PAIR_DIFFERENCE = 12.0


def _ink_fraction(image: np.ndarray) -> float:
    """Fraction of pixels that clearly differ from the card background."""
    return float((np.abs(image.astype(np.int32) - CARD).sum(axis=-1) > 30).mean())


def _colour_fraction(image: np.ndarray) -> float:
    """Fraction of clearly coloured (not grey, not card) pixels."""
    rgb = image.astype(np.int32)
    return float((rgb.max(axis=-1) - rgb.min(axis=-1) > 40).mean())


def test_vocabulary() -> None:
    assert len(PICTOGRAMS) >= 48
    for word in PICTOGRAMS:
        assert re.fullmatch(r"[A-Z]{3,5}", word), word
    assert NUMBER_WORDS == {
        i: w
        for i, w in enumerate(
            "ZERO ONE TWO THREE FOUR FIVE SIX SEVEN EIGHT NINE TEN ELEVEN TWELVE THIRTEEN FOURTEEN FIFTEEN "
            "SIXTEEN SEVENTEEN EIGHTEEN NINETEEN TWENTY".split()
        )
    }


@pytest.mark.parametrize("size", [256, 64])
@pytest.mark.parametrize("word", WORDS)
def test_pictogram_renders(word: str, size: int) -> None:
    image = draw_pictogram(word, size)
    assert image.shape == (size, size, 3) and image.dtype == np.uint8
    assert _ink_fraction(image) > 0.08, f"{word} at {size}px is nearly blank"
    assert _colour_fraction(image) > 0.015, f"{word} at {size}px has almost no colour"
    # the card itself: off-white corners inside a dark border
    assert np.abs(image[size // 20, size // 20].astype(int) - CARD).max() < 12
    assert image[0, size // 2].max() < 120


def test_pictograms_are_distinct() -> None:
    small = {
        w: np.asarray(Image.fromarray(draw_pictogram(w, 96)).resize((24, 24), Image.BOX), dtype=np.float64)
        for w in WORDS
    }
    pairs = sorted((float(np.abs(small[a] - small[b]).mean()), a, b) for a, b in itertools.combinations(WORDS, 2))
    closest = pairs[0]
    print(f"closest pictograms: {closest[1]} / {closest[2]} differ by {closest[0]:.1f}")
    assert closest[0] > MIN_PAIR_DIFFERENCE, pairs[:5]


def test_pictograms_are_deterministic_and_cache_safe() -> None:
    from wallbench.assets.pictograms import _render_pictogram

    first = draw_pictogram("CAT", 64)
    kept = first.copy()
    first[:] = 0  # a caller scribbling on its array must not change the cache
    again = draw_pictogram("cat", 64)
    assert again.any() and np.array_equal(again, kept)
    _render_pictogram.cache_clear()  # drawn afresh, the same pixels
    assert np.array_equal(draw_pictogram("CAT", 64), kept)


def test_expression_cards() -> None:
    a, b = draw_expression("2+3"), draw_expression("2+4")
    assert a.shape == (256, 256, 3) and a.dtype == np.uint8
    assert _ink_fraction(a) > 0.05
    assert np.abs(a.astype(int) - b.astype(int)).sum(axis=-1).astype(bool).mean() > 0.01
    for text in ("9-4", "3x2", "12+7"):
        small = draw_expression(text, 64)
        assert small.shape == (64, 64, 3) and _ink_fraction(small) > 0.03, text
    # the printed text stays inside the card, away from the border
    rows, cols = np.nonzero(np.abs(draw_expression("18+17").astype(int) - CARD).sum(axis=-1) > 30)
    inside = (rows > 8) & (rows < 248) & (cols > 8) & (cols < 248)
    assert cols[inside].min() > 0.04 * 256 and cols[inside].max() < 0.96 * 256


def test_unknown_word() -> None:
    with pytest.raises(KeyError) as err:
        draw_pictogram("XYZZY")
    assert "known words" in str(err.value) and "CAT" in str(err.value)
