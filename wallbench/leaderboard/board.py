"""The leaderboard's folder: one JSON file per entry and a ``SHA256SUMS`` that vouches for them.

::

    ROOT/entries/<round>--<code>.json   one entry, canonical JSON (sorted keys, indent 1, UTF-8)
    ROOT/SHA256SUMS                     "<sha256 hex>  entries/<file>.json" per entry, sorted by path

Entries are added by :func:`add_entry` (the scoring rounds call it; ``wallbench leaderboard add``
too), never edited by hand: :func:`load_board` refuses a board whose files and ``SHA256SUMS``
disagree, and :func:`add_entry` checks the board before it writes, so a hand edit is never
blessed by the next addition. ``sha256sum -c SHA256SUMS`` in ROOT checks the same thing.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wallbench.errors import ConfigError
from wallbench.leaderboard.entry import Entry

SUMS = "SHA256SUMS"
ENTRIES = "entries"
_SUM_LINE = re.compile(r"([0-9a-f]{64})  (entries/[^/\s]+\.json)")


def default_root() -> Path:
    """``leaderboard/`` of the source checkout wallbench runs from, else ``./leaderboard``."""
    checkout = Path(__file__).resolve().parents[2] / "leaderboard"
    return checkout if checkout.is_dir() else Path("leaderboard")


def canonical_json(data: Mapping[str, Any]) -> bytes:
    """The bytes an entry file holds: sorted keys, indent 1, UTF-8 text as is, a final newline."""
    return (json.dumps(data, sort_keys=True, indent=1, ensure_ascii=False) + "\n").encode("utf-8")


@dataclass(frozen=True)
class Board:
    """The leaderboard folder at ``root``."""

    root: Path

    @property
    def sums_path(self) -> Path:
        return self.root / SUMS

    def relative(self, round_: str, code: str) -> str:
        """An entry's path as ``SHA256SUMS`` lists it: ``entries/<round>--<code>.json``."""
        return f"{ENTRIES}/{round_}--{code}.json"

    def sums(self) -> dict[str, str]:
        """``SHA256SUMS`` as {relative path: hex}; empty when there is none yet."""
        if not self.sums_path.exists():
            return {}
        out: dict[str, str] = {}
        for number, line in enumerate(self.sums_path.read_text(encoding="utf-8").splitlines(), 1):
            match = _SUM_LINE.fullmatch(line)
            if match is None:
                raise ConfigError(
                    f"{self.sums_path}:{number}: {line!r} is not a sha256sum line "
                    "('<64 hex>  entries/<round>--<code>.json')"
                )
            if match[2] in out:
                raise ConfigError(f"{self.sums_path}:{number}: {match[2]} is listed twice")
            out[match[2]] = match[1]
        return out

    def check(self) -> dict[str, str]:
        """The verified ``SHA256SUMS``: every listed file exists and has its hash, and every file
        under ``entries/`` is listed; a :class:`ConfigError` naming the first file that is not."""
        if not self.root.is_dir():
            raise ConfigError(f"no leaderboard folder at {self.root} (--root names it)")
        sums = self.sums()
        for rel, digest in sorted(sums.items()):
            path = self.root / rel
            if not path.is_file():
                raise ConfigError(f"{path}: listed in {self.sums_path} but missing")
            if _sha256(path.read_bytes()) != digest:
                raise ConfigError(
                    f"{path}: its SHA-256 differs from {self.sums_path}: the file was edited by hand "
                    "(entries are added with add_entry / 'wallbench leaderboard add', never edited)"
                )
        folder = self.root / ENTRIES
        present = sorted(p for p in folder.iterdir()) if folder.is_dir() else []
        for path in present:
            if f"{ENTRIES}/{path.name}" not in sums:
                raise ConfigError(
                    f"{path}: not listed in {self.sums_path} (entries are added with add_entry / "
                    "'wallbench leaderboard add', never copied in by hand)"
                )
        return sums

    def load(self) -> list[Entry]:
        """Every entry, checked against ``SHA256SUMS`` first, then read and validated (in file order)."""
        entries = []
        for rel in sorted(self.check()):
            path = self.root / rel
            try:
                data = json.loads(path.read_text(encoding="utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError) as exc:
                raise ConfigError(f"{path}: not JSON: {exc}") from None
            entry = Entry.from_json(data, str(path))
            if rel != self.relative(entry.round, entry.code):
                raise ConfigError(
                    f"{path}: holds entry {entry.key}, whose file is {self.relative(entry.round, entry.code)}"
                )
            entries.append(entry)
        same_round(entries)
        return entries

    def add(self, data: Mapping[str, Any], source: str = "entry to add") -> Path:
        """Validate ``data`` as an entry (errors name ``source``) and write it, replacing the entry
        of the same round and code (as a round's close does when it reveals names); then rewrite
        ``SHA256SUMS``."""
        entry = Entry.from_json(dict(data), source)
        existing = self.load()
        rel = self.relative(entry.round, entry.code)
        old = next((e for e in existing if e.key == entry.key), None)
        if old is not None:
            _check_replacement(old, entry)
        same_round([e for e in existing if e.key != entry.key] + [entry])
        body = canonical_json(entry.to_json())
        sums = self.sums()
        sums[rel] = _sha256(body)
        path = self.root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        _write_atomic(path, body, self.root)
        _write_atomic(self.sums_path, "".join(f"{h}  {r}\n" for r, h in sorted(sums.items())).encode(), self.root)
        return path


def add_entry(root: Path, entry: Mapping[str, Any], source: str = "entry to add") -> Path:
    """Add (or replace) one entry, parsed JSON, on the board at ``root`` (created if need be);
    the path of its file. Errors name ``source``: the entry's file, say."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    return Board(root).add(entry, source)


def load_board(root: Path) -> list[Entry]:
    """Every entry on the board at ``root``, after ``SHA256SUMS`` checked out."""
    return Board(Path(root)).load()


def rank(entries: Iterable[Entry]) -> list[Entry]:
    """Best first: overall progress descending; ties by label (name or code), then round and code."""
    return sorted(entries, key=lambda e: (-e.overall, e.label.casefold(), e.round, e.code))


def same_round(entries: Iterable[Entry]) -> None:
    """The entries of one round share its manifest (and so its sealed seeds), or a ConfigError."""
    first: dict[str, Entry] = {}
    for entry in entries:
        other = first.setdefault(entry.round, entry)
        if other.manifest != entry.manifest:
            raise ConfigError(
                f"entry {entry.key}: its manifest differs from entry {other.key}'s, of the same round "
                f"{entry.round!r}: a round's entries share one manifest"
            )


def _check_replacement(old: Entry, new: Entry) -> None:
    if new.policy_hash != old.policy_hash:
        raise ConfigError(
            f"entry {new.key}: policy_hash {new.policy_hash[:12]}... is not that of the entry it would replace "
            f"({old.policy_hash[:12]}...): one code is one submission"
        )
    if old.revealed and not new.revealed:
        raise ConfigError(f"entry {new.key}: already revealed; a replacement cannot hide its name again")


def _sha256(body: bytes) -> str:
    return hashlib.sha256(body).hexdigest()


def _write_atomic(path: Path, body: bytes, scratch: Path) -> None:
    """Write ``path`` whole or not at all (through a temporary file in ``scratch``, outside ``entries/``)."""
    tmp = scratch / f".{path.name}.tmp"
    tmp.write_bytes(body)
    os.replace(tmp, path)
