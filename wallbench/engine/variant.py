"""Variants are values: a split plus the set of OOD axes in force."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from wallbench.errors import VariantError

if TYPE_CHECKING:
    from wallbench.engine.spec import TaskSpec


def axis_names(ood_axes: Iterable[str] | str | None) -> tuple[str, ...] | None:
    """``ood_axes`` as a tuple of names: one name (a string) is one axis, not its letters."""
    if ood_axes is None:
        return None
    if isinstance(ood_axes, str):
        return (ood_axes,)
    try:
        names = tuple(ood_axes)
    except TypeError:
        raise VariantError(f"ood_axes must be an axis name or a list of them, got {ood_axes!r}") from None
    bad = [n for n in names if not isinstance(n, str)]
    if bad:
        raise VariantError(f"ood_axes must be axis names (strings), got {bad[0]!r} in {ood_axes!r}")
    return names


@dataclass(frozen=True)
class Variant:
    split: str
    ood_axes: frozenset[str]

    @classmethod
    def make(cls, spec: TaskSpec, split: str = "id", ood_axes: Iterable[str] | None = None) -> Variant:
        """Validate ``split`` and ``ood_axes`` against the task.

        ``split="id"``: every axis takes its ID value. ``split="ood"``: the axes in ``ood_axes``
        (default: every axis the task defines an OOD value for) take their OOD value. One axis may
        be given as a plain name (``ood_axes="lighting"``).
        """
        from wallbench.engine.spec import SPLITS

        if not isinstance(split, str) or split not in SPLITS:
            raise VariantError(f"{spec.id}: unknown split {split!r}; splits are {', '.join(SPLITS)}")
        ood_axes = axis_names(ood_axes)
        available = spec.ood_axes
        if split == "id":
            if ood_axes:
                raise VariantError(f"{spec.id}: ood_axes={tuple(ood_axes)} needs split='ood'")
            return cls("id", frozenset())
        axes = frozenset(available if ood_axes is None else ood_axes)
        unknown = sorted(axes - set(available))
        if unknown:
            raise VariantError(
                f"{spec.id}: OOD axis {unknown[0]!r} is not defined for this task; "
                f"its OOD axes are: {', '.join(available)}"
            )
        if not axes:
            raise VariantError(
                f"{spec.id}: split='ood' needs at least one OOD axis; choose from {', '.join(available)}"
            )
        return cls("ood", axes)

    def is_ood(self, axis: str) -> bool:
        return axis in self.ood_axes

    def value(self, spec: TaskSpec, axis: str) -> Any:
        return spec.axes[axis].value(self.is_ood(axis))
