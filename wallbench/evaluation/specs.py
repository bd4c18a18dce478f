"""Small parsers shared by the policy adapters' specs (a leaf module: it imports no adapter)."""

from __future__ import annotations

from wallbench.errors import ConfigError


def map_entries(spec: str, values: list[str], form: str) -> list[tuple[str, str]]:
    """The ``A:B`` pairs of a spec's ``map=`` values (comma-separated, possibly repeated);
    ``form`` names the two sides for the error, e.g. ``CAMERA:FEATURE_KEY``."""
    pairs = []
    for item in ",".join(values).split(","):
        if not item:
            continue
        left, sep, right = item.partition(":")
        if not sep or not left or not right:
            raise ConfigError(f"policy {spec!r}: map entries are {form}, got {item!r}")
        pairs.append((left, right))
    return pairs
