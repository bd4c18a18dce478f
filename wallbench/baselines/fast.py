"""FAST action tokens (Pertsch et al., 2025): a normalised action chunk as a short sequence of
discrete tokens, the WALL-OSS Inspiration stage's discrete action targets.

A chunk ``(H, D)`` (normalised to [-1, 1]) goes through the orthonormal DCT-II along time, each
coefficient is rounded after scaling by ``scale`` (10: a step of 0.1 in coefficient space), the
integers are laid out lowest frequency first (every dimension's frequency 0, then frequency 1,
...) and written as characters, and a byte-pair encoding trained on the demonstrations' chunks
(``vocab_size`` 1024) merges frequent runs into tokens. Decoding inverts each step; since the DCT
is orthonormal, the round trip's error is the rounding error: at most ``0.5 / scale`` per
coefficient, so an RMS of about ``1 / (scale * sqrt(12))`` per action number.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import NDArray

from wallbench.errors import ConfigError

CHAR_OFFSET = 0x4E00
"""Quantised values are written as characters from here (CJK ideographs: printable, one
character each, none of them whitespace), so the BPE sees one symbol per coefficient."""


def dct_matrix(n: int) -> NDArray[np.float64]:
    """The orthonormal DCT-II matrix ``C`` (``n x n``): coefficients ``C @ x``, inverse ``C.T @ c``."""
    k = np.arange(n)[:, None]
    t = np.arange(n)[None, :]
    c = np.sqrt(2.0 / n) * np.cos(np.pi * (t + 0.5) * k / n)
    c[0] /= np.sqrt(2.0)
    return c


class FastTokenizer:
    """DCT -> quantise -> BPE over action chunks of a fixed shape ``(horizon, dim)``."""

    def __init__(
        self, horizon: int, dim: int, scale: float = 10.0, low: int = 0, high: int = 0, bpe_json: str | None = None
    ) -> None:
        self.horizon, self.dim, self.scale = horizon, dim, float(scale)
        self.low, self.high = int(low), int(high)
        """The quantised values the alphabet covers; values outside are clipped."""
        self._dct = dct_matrix(horizon)
        self._bpe = None
        if bpe_json is not None:
            from tokenizers import Tokenizer

            self._bpe = Tokenizer.from_str(bpe_json)

    # -- the lossy part: DCT and rounding
    def quantise(self, chunk: NDArray[np.floating]) -> NDArray[np.int64]:
        """``(H, D)`` -> rounded DCT coefficients ``(H * D,)``, lowest frequency first."""
        chunk = np.asarray(chunk, np.float64)
        if chunk.shape != (self.horizon, self.dim):
            raise ConfigError(
                f"FAST: a chunk of shape {chunk.shape}; this tokenizer takes ({self.horizon}, {self.dim})"
            )
        return np.rint(self._dct @ chunk * self.scale).astype(np.int64).reshape(-1)

    def dequantise(self, values: Sequence[int]) -> NDArray[np.float64]:
        """Coefficients (padded with zeros or cut to ``H * D``) -> the chunk ``(H, D)``."""
        flat = np.zeros(self.horizon * self.dim)
        values = np.asarray(values, np.float64)[: flat.size]
        flat[: values.size] = values
        return self._dct.T @ (flat.reshape(self.horizon, self.dim) / self.scale)

    # -- the lossless part: characters and BPE
    def _text(self, values: NDArray[np.int64]) -> str:
        return "".join(chr(CHAR_OFFSET + int(v) - self.low) for v in values)

    def fit(self, chunks: Iterable[NDArray[np.floating]], vocab_size: int = 1024) -> FastTokenizer:
        """Train the BPE on ``chunks`` (the demonstrations' normalised action chunks)."""
        from tokenizers import Tokenizer, models, trainers

        values = [self.quantise(c) for c in chunks]
        if not values:
            raise ConfigError("FAST: no action chunks to fit the tokenizer on")
        self.low = int(min(v.min() for v in values)) - 8  # a margin for coefficients a little out of range
        self.high = int(max(v.max() for v in values)) + 8
        alphabet = [chr(CHAR_OFFSET + i) for i in range(self.high - self.low + 1)]
        if len(alphabet) > vocab_size:
            raise ConfigError(
                f"FAST: {len(alphabet)} quantised values need a vocabulary at least that large; "
                f"vocab_size is {vocab_size}"
            )
        bpe = Tokenizer(models.BPE())
        trainer = trainers.BpeTrainer(
            vocab_size=vocab_size, initial_alphabet=alphabet, show_progress=False, max_token_length=10000
        )
        bpe.train_from_iterator((self._text(v) for v in values), trainer=trainer)
        self._bpe = bpe
        return self

    @property
    def vocab_size(self) -> int:
        if self._bpe is None:
            raise ConfigError("FAST: the tokenizer is not fitted (fit it on the demonstrations' action chunks)")
        return int(self._bpe.get_vocab_size())

    def encode(self, chunk: NDArray[np.floating]) -> list[int]:
        if self._bpe is None:
            raise ConfigError("FAST: the tokenizer is not fitted (fit it on the demonstrations' action chunks)")
        values = np.clip(self.quantise(chunk), self.low, self.high)
        return list(self._bpe.encode(self._text(values)).ids)

    def decode(self, tokens: Sequence[int]) -> NDArray[np.float64]:
        """Tokens -> the chunk ``(H, D)``; a sequence too short or too long for ``H x D``
        coefficients is padded with zeros (the highest frequencies) or cut."""
        if self._bpe is None:
            raise ConfigError("FAST: the tokenizer is not fitted (fit it on the demonstrations' action chunks)")
        text = "".join(self._bpe.id_to_token(int(t)) or "" for t in tokens)
        values = [ord(ch) - CHAR_OFFSET + self.low for ch in text]
        return self.dequantise(values)

    def to_json(self) -> dict[str, object]:
        if self._bpe is None:
            raise ConfigError("FAST: the tokenizer is not fitted")
        return {
            "horizon": self.horizon,
            "dim": self.dim,
            "scale": self.scale,
            "low": self.low,
            "high": self.high,
            "bpe": self._bpe.to_str(),
        }

    @classmethod
    def from_json(cls, data: dict[str, object]) -> FastTokenizer:
        return cls(
            int(data["horizon"]),  # type: ignore[call-overload]
            int(data["dim"]),  # type: ignore[call-overload]
            float(data["scale"]),  # type: ignore[arg-type]
            int(data["low"]),  # type: ignore[call-overload]
            int(data["high"]),  # type: ignore[call-overload]
            str(data["bpe"]),
        )
