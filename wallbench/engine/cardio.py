"""Strict reading of TOML tables: every error names the file, the key and what is allowed."""

from __future__ import annotations

import dataclasses
import math
import sys
import types
import typing
from collections.abc import Mapping
from typing import Any

from wallbench.errors import CardError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

_MISSING = object()


def load_toml(path: str) -> dict[str, Any]:
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise CardError(path, "<file>", f"is not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        line, byte = exc.object[: exc.start].count(b"\n") + 1, exc.object[exc.start]
        raise CardError(
            path, "<file>", f"is not UTF-8 text (cards are UTF-8): line {line} has the byte {byte:#04x}"
        ) from None
    except OSError as exc:
        raise CardError(path, "<file>", f"cannot be read: {exc.strerror}") from None


def freeze(value: Any) -> Any:
    """Recursively turn dicts into read-only mappings and lists into tuples."""
    if isinstance(value, Mapping):
        return types.MappingProxyType({k: freeze(v) for k, v in value.items()})
    if isinstance(value, (list, tuple)):
        return tuple(freeze(v) for v in value)
    return value


def thaw(value: Any) -> Any:
    """Inverse of :func:`freeze`, giving plain JSON-able dicts and lists."""
    if isinstance(value, Mapping):
        return {k: thaw(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return [thaw(v) for v in value]
    return value


def _type_name(t: Any) -> str:
    if isinstance(t, tuple):
        return " or ".join(_type_name(x) for x in t)
    return {
        str: "a string",
        int: "an integer",
        float: "a number",
        bool: "true/false",
        list: "a list",
        dict: "a table",
    }.get(t, getattr(t, "__name__", str(t)))


def _shown(value: Any) -> Any:
    """A value as the card wrote it (tuples back to lists), for error messages."""
    return thaw(value) if isinstance(value, (tuple, Mapping)) else value


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def check_finite(data: Any, path: str, where: str = "") -> None:
    """Every number of a card's table (any depth) is finite: TOML's ``nan`` and ``inf`` fit no key."""
    if isinstance(data, Mapping):
        for name, value in data.items():
            check_finite(value, path, f"{where}.{name}" if where else str(name))
    elif isinstance(data, (list, tuple)):
        if any(_is_number(v) and not math.isfinite(v) for v in data):
            raise CardError(path, where, f"must hold finite numbers (no nan or inf), got {_shown(data)!r}")
        for i, value in enumerate(data):
            if isinstance(value, (Mapping, list, tuple)):
                check_finite(value, path, f"{where}[{i}]")
    elif _is_number(data) and not math.isfinite(data):
        raise CardError(path, where, f"must be a finite number (no nan or inf), got {data!r}")


@dataclasses.dataclass(frozen=True)
class Bound:
    """What a card's number must be, besides finite: at least ``low`` (above it if ``open_low``),
    at most ``high``."""

    low: float | None = None
    high: float | None = None
    open_low: bool = False

    def holds(self, value: float) -> bool:
        if self.low is not None and (value <= self.low if self.open_low else value < self.low):
            return False
        return self.high is None or value <= self.high

    def __str__(self) -> str:
        if self.low is not None and self.high is not None:
            return f"within [{self.low:g}, {self.high:g}]"
        if self.low is not None:
            return f"{'>' if self.open_low else '>='} {self.low:g}"
        if self.high is not None:
            return f"<= {self.high:g}"
        return ""


FINITE = Bound()
POSITIVE = Bound(0.0, open_low=True)
NON_NEGATIVE = Bound(0.0)
UNIT = Bound(0.0, 1.0)
"""Probabilities and colour components."""


def _ok(value: Any, bound: Bound) -> bool:
    return _is_number(value) and math.isfinite(value) and bound.holds(value)


def check_number(path: str, key: str, value: Any, bound: Bound = FINITE, what: str = "a finite number") -> None:
    """``value`` is a finite number within ``bound``, or a :class:`CardError` saying what is allowed."""
    if not _ok(value, bound):
        raise CardError(path, key, f"must be {what} {bound}".rstrip() + f", got {_shown(value)!r}")


def check_numbers(path: str, key: str, values: Any, bound: Bound = FINITE, what: str = "finite numbers") -> None:
    """Every entry of a list of numbers is finite and within ``bound``."""
    if not isinstance(values, (list, tuple)) or not all(_ok(v, bound) for v in values):
        raise CardError(path, key, f"must be {what} {bound}".rstrip() + f", got {_shown(values)!r}")


def check_range(path: str, key: str, value: Any, bound: Bound = FINITE, what: str = "numbers") -> None:
    """``value`` is a range ``[lo, hi]``: two finite numbers within ``bound``, ``lo <= hi``."""
    ok = isinstance(value, (list, tuple)) and len(value) == 2 and all(_ok(v, bound) for v in value)
    if not ok or value[0] > value[1]:
        where = f" {bound}" if str(bound) else ""
        raise CardError(path, key, f"must be a range [lo, hi] of {what}{where} with lo <= hi, got {_shown(value)!r}")


class TableReader:
    """Reads one TOML table, remembering which keys were consumed so leftovers can be reported."""

    def __init__(self, data: Any, path: str, where: str) -> None:
        if not isinstance(data, dict):
            raise CardError(path, where, f"must be a table, got {type(data).__name__}")
        self.data = data
        self.path = path
        self.where = where
        self._seen: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.where}.{name}" if self.where else name

    def error(self, name: str, problem: str) -> CardError:
        return CardError(self.path, self.key(name), problem)

    def has(self, name: str) -> bool:
        return name in self.data

    def get(self, name: str, typ: Any, default: Any = _MISSING) -> Any:
        self._seen.add(name)
        if name not in self.data:
            if default is _MISSING:
                raise self.error(name, f"is required ({_type_name(typ)})")
            return default
        value = self.data[name]
        if typ is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        ok_types = typ if isinstance(typ, tuple) else (typ,)
        if bool not in ok_types and isinstance(value, bool):
            raise self.error(name, f"must be {_type_name(typ)}, got {value!r}")
        if not isinstance(value, ok_types):
            raise self.error(name, f"must be {_type_name(typ)}, got {type(value).__name__} {value!r}")
        return value

    def number_list(self, name: str, length: int | None = None, default: Any = _MISSING) -> tuple[float, ...]:
        value = self.get(name, list, default)
        if value is default and default is not _MISSING:
            return value
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            raise self.error(name, f"must be a list of numbers, got {value!r}")
        if length is not None and len(value) != length:
            raise self.error(name, f"must have {length} numbers, got {len(value)}")
        return tuple(float(v) for v in value)

    def string_list(self, name: str, default: Any = _MISSING) -> tuple[str, ...]:
        value = self.get(name, list, default)
        if value is default and default is not _MISSING:
            return value
        if not all(isinstance(v, str) for v in value):
            raise self.error(name, f"must be a list of strings, got {value!r}")
        return tuple(value)

    def choice(self, name: str, allowed: tuple[str, ...], default: Any = _MISSING) -> str:
        value = self.get(name, str, default)
        if value not in allowed:
            raise self.error(name, f"is {value!r}; allowed: {', '.join(allowed)}")
        return value

    def table(self, name: str, default: Any = _MISSING) -> TableReader:
        self._seen.add(name)
        if name not in self.data:
            if default is _MISSING:
                raise self.error(name, "is required (a table)")
            return TableReader(default, self.path, self.key(name))
        return TableReader(self.data[name], self.path, self.key(name))

    def mark_all(self) -> None:
        """Accept every key (for free-form tables read elsewhere)."""
        self._seen.update(self.data)

    def done(self) -> None:
        """Fail if the table holds keys nobody asked for."""
        unknown = sorted(set(self.data) - self._seen)
        if unknown:
            allowed = ", ".join(sorted(self._seen)) or "(none)"
            raise CardError(self.path, self.key(unknown[0]), f"is not a known key here; allowed: {allowed}")


def dataclass_from_table(cls: type, reader: TableReader) -> Any:
    """Build a frozen dataclass of simple fields (numbers, strings, bools, number/str tuples) from a table.

    Fields without defaults are required; unknown keys are errors (reported first: a misspelt key
    is what leaves a required one missing).
    """
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(reader.data) - set(names))
    if unknown:
        raise reader.error(unknown[0], f"is not a known key here; allowed: {', '.join(sorted(names))}")
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        hint = hints[f.name]
        has_default = f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
        default = (
            f.default
            if f.default is not dataclasses.MISSING
            else (f.default_factory() if f.default_factory is not dataclasses.MISSING else _MISSING)
        )
        if not reader.has(f.name):
            if not has_default:
                reader.get(f.name, hint)  # raises "is required"
            values[f.name] = default
            continue
        origin = typing.get_origin(hint)
        if origin is tuple:
            args = typing.get_args(hint)
            length = None if (len(args) == 2 and args[1] is Ellipsis) else len(args)
            if args and args[0] is str:
                values[f.name] = reader.string_list(f.name)
            else:
                values[f.name] = reader.number_list(f.name, length)
        elif hint in (int, float, str, bool):
            values[f.name] = reader.get(f.name, hint)
        else:
            values[f.name] = freeze(reader.get(f.name, (dict, list, str, int, float, bool)))
    reader.done()
    return cls(**values)
