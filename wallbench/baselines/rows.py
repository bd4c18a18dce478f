"""Several per-episode arrays read as one, without copying them into memory.

The training caches (decoded frames, frozen image features) are one memory-mapped ``.npy`` per
episode. Concatenating them with ``np.concatenate`` reads every file into RAM (4.6 GB of
features for SetTable's 100 demonstrations); :class:`ConcatenatedRows` keeps them mapped and
gathers only the rows a batch asks for.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray


class ConcatenatedRows:
    """``parts`` (arrays with equal trailing shape and dtype) indexed as if concatenated along axis 0.

    Only integer indexing is supported: ``rows[i]`` for an int, or ``rows[idx]`` for an integer
    array of any shape, which returns a new in-memory array of shape ``idx.shape + row_shape``
    (as ``np.concatenate(parts)[idx]`` would).
    """

    def __init__(self, parts: Sequence[NDArray[Any]]) -> None:
        if not parts:
            raise ValueError("ConcatenatedRows needs at least one array")
        row_shape, dtype = parts[0].shape[1:], parts[0].dtype
        for k, part in enumerate(parts):
            if part.shape[1:] != row_shape or part.dtype != dtype:
                raise ValueError(f"part {k} has rows {part.shape[1:]} {part.dtype}; part 0 has {row_shape} {dtype}")
        self._parts = list(parts)
        self._starts = np.concatenate([[0], np.cumsum([len(p) for p in parts])]).astype(np.int64)
        self.dtype = dtype
        self.shape: tuple[int, ...] = (int(self._starts[-1]), *row_shape)

    def __len__(self) -> int:
        return self.shape[0]

    def __getitem__(self, index: Any) -> NDArray[Any]:
        idx = np.asarray(index)
        if not np.issubdtype(idx.dtype, np.integer):
            raise TypeError(f"ConcatenatedRows takes integer indices, not {idx.dtype}")
        flat = idx.reshape(-1).astype(np.int64)
        total = self.shape[0]
        if flat.size and (flat.min() < -total or flat.max() >= total):
            raise IndexError(f"row index out of range for {total} rows")
        flat = np.where(flat < 0, flat + total, flat)
        part_of = np.searchsorted(self._starts, flat, side="right") - 1
        out = np.empty((flat.size, *self.shape[1:]), self.dtype)
        for part in np.unique(part_of):
            where = np.flatnonzero(part_of == part)
            out[where] = self._parts[part][flat[where] - self._starts[part]]
        return out.reshape(*idx.shape, *self.shape[1:])

    def __array__(self, dtype: Any = None, copy: Any = None) -> NDArray[Any]:
        """The whole array in memory (what the indexing avoids; for small arrays and tests)."""
        if copy is False:
            raise ValueError("ConcatenatedRows cannot be read as one array without copying its parts")
        whole = np.concatenate(self._parts)
        return whole if dtype is None else whole.astype(dtype)


def rows_of(parts: Sequence[NDArray[Any] | ConcatenatedRows]) -> NDArray[Any] | ConcatenatedRows:
    """One array as is; several as one flat :class:`ConcatenatedRows` (still memory-mapped): a part
    that is itself one (a dataset's episodes, pooled with another dataset's) gives its own parts."""
    if len(parts) == 1:
        return parts[0]
    return ConcatenatedRows([a for p in parts for a in (p._parts if isinstance(p, ConcatenatedRows) else [p])])
