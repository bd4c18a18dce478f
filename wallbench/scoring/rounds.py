"""The round folder: its manifest, its submissions, its sealed secrets.

::

    ROOT/NAME/                   mode 0700: no other user (and no sandboxed policy) may read it
      manifest.json              public: what the round scores, the salt's commitment
      submissions.json           public: anonymous code, kind, content hash, identity commitment
      sealed/salt                the secret (hex); sealed/identities.json: who submitted what
      frozen/CODE/               each submission's files as they were when submitted
      results.db                 the round's results store (the runner's hash-chained records)
      entries/CODE.json          the leaderboard entry of each scored submission
      videos/CODE/               episode videos (``round score --videos``)
      revealed.json              after ``round close``: the salt and the identities, for everyone

An identity's commitment, ``sha256(canonical({"code", "name", "spec", "nonce"}))``, is public from
submission on, so the names revealed at close are provably the names submitted. A contact
address, if given, stays sealed.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import re
import secrets
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from wallbench.errors import ConfigError
from wallbench.evaluation.store import canonical_json
from wallbench.leaderboard.entry import Manifest  # what a round publishes is what its entries carry
from wallbench.scoring.seeds import commitment, new_salt

DEFAULT_ROOT = Path("scoring") / "rounds"
ROUND_NAME = re.compile(r"[a-z0-9][a-z0-9-]{0,39}\Z")
CODE_ALPHABET = "ABCDEFGHJKLMNPQRSTUVWXYZ23456789"
"""Anonymous codes: 6 of these (no 0/O, 1/I)."""
CODE_LENGTH = 6
MAX_NAME_CHARS = 80


def now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


@dataclass(frozen=True)
class Submission:
    """A submission as everyone sees it."""

    code: str
    kind: str
    """``sandboxed`` (its files frozen, run in a sandbox), ``remote`` (a ws:// server the submitter
    runs: not frozen by content) or ``harness`` (a built-in reference policy, wallbench's own code)."""
    policy_hash: str
    submitted_at: str
    identity_commitment: str


@dataclass(frozen=True)
class Identity:
    """Who sent a submission: sealed until the round closes."""

    code: str
    name: str
    spec: str
    """The spec as submitted."""
    run_spec: str
    """The frozen copy's spec, ``{frozen}`` standing for the folder its files are in."""
    trust_pickles: bool
    nonce: str
    contact: str = ""
    """Never revealed."""

    def commitment(self) -> str:
        public = {"code": self.code, "name": self.name, "spec": self.spec, "nonce": self.nonce}
        return hashlib.sha256(canonical_json(public).encode()).hexdigest()


def split_axes(split: str) -> tuple[str, tuple[str, ...]]:
    """A split label -> (the env's split, the OOD axes it varies; empty: all of them)."""
    if split in ("id", "ood"):
        return split, ()
    base, sep, axis = split.partition(":")
    if base != "ood" or not sep or not axis:
        raise ConfigError(f"split {split!r}: write id, ood, or ood:AXIS (one OOD axis, the others at their ID value)")
    return "ood", (axis,)


def _write_json(path: Path, value: Any, mode: int = 0o600) -> None:
    tmp = path.with_name(path.name + ".tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, mode)
    with os.fdopen(fd, "w") as fh:
        json.dump(value, fh, indent=1, sort_keys=True)
        fh.write("\n")
    os.replace(tmp, path)


class Round:
    """One round's folder (:func:`open_round` makes it)."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder).resolve()
        if not (self.folder / "manifest.json").is_file():
            raise ConfigError(f"{self.folder} is no round (no manifest.json); open one with 'wallbench round open'")

    @property
    def manifest(self) -> Manifest:
        path = self.folder / "manifest.json"
        return Manifest.from_json(json.loads(path.read_text()), str(path))

    @property
    def name(self) -> str:
        return self.folder.name

    @property
    def closed(self) -> bool:
        return (self.folder / "revealed.json").is_file()

    @property
    def store_url(self) -> str:
        return f"sqlite:///{(self.folder / 'results.db').resolve()}"

    def submissions(self) -> list[Submission]:
        path = self.folder / "submissions.json"
        return [Submission(**s) for s in json.loads(path.read_text())] if path.is_file() else []

    def submission(self, code: str) -> Submission:
        for s in self.submissions():
            if s.code == code:
                return s
        known = ", ".join(s.code for s in self.submissions()) or "none yet"
        raise ConfigError(f"round {self.name} has no submission {code!r}; its submissions: {known}")

    def salt(self) -> bytes:
        """The secret: sealed (the scorer's) while open, revealed once closed."""
        if self.closed:
            return bytes.fromhex(json.loads((self.folder / "revealed.json").read_text())["salt"])
        path = self.folder / "sealed" / "salt"
        if not path.is_file():
            raise ConfigError(f"round {self.name}: its sealed salt is not here ({path}); only the scorer's copy scores")
        return bytes.fromhex(path.read_text().strip())

    def identities(self) -> list[Identity]:
        if self.closed:
            return [Identity(**i) for i in json.loads((self.folder / "revealed.json").read_text())["identities"]]
        path = self.folder / "sealed" / "identities.json"
        return [Identity(**i) for i in json.loads(path.read_text())] if path.is_file() else []

    def identity(self, code: str) -> Identity:
        for i in self.identities():
            if i.code == code:
                return i
        raise ConfigError(f"round {self.name}: no sealed identity for {code}")

    def frozen(self, code: str) -> Path:
        return self.folder / "frozen" / code

    def entry_path(self, code: str) -> Path:
        return self.folder / "entries" / f"{code}.json"

    def add_submission(self, identity: Identity, submission: Submission) -> None:
        identities = [asdict(i) for i in self.identities()] + [asdict(identity)]
        _write_json(self.folder / "sealed" / "identities.json", identities)
        _write_json(self.folder / "submissions.json", [asdict(s) for s in self.submissions()] + [asdict(submission)])

    def reveal(self) -> None:
        """Publish the salt and the identities (not the contacts): the round is closed."""
        identities = []
        for i in self.identities():
            public = asdict(i)
            public["contact"] = ""
            identities.append(public)
        _write_json(self.folder / "revealed.json", {"salt": self.salt().hex(), "identities": identities}, 0o644)


def open_round(
    root: str | Path,
    name: str,
    tasks: Sequence[str],
    splits: Sequence[str],
    episodes: int,
    image_size: int = 128,
    cameras: Sequence[str] | None = None,
    deadline_s: float = 30.0,
    max_submissions: int = 50,
    max_per_name: int = 3,
) -> Round:
    """Create round ``name`` under ``root``: draw its salt, seal it, write its manifest."""
    import mujoco

    import wallbench
    from wallbench.engine.spec import load_task
    from wallbench.engine.variant import Variant
    from wallbench.evaluation.jobs import DEFAULT_CAMERAS

    if not ROUND_NAME.match(name):
        raise ConfigError(f"round name {name!r}: lower-case letters, digits and '-', starting with a letter or digit")
    if episodes < 1:
        raise ConfigError(f"a round needs at least one episode per task and split, got {episodes}")
    if not tasks or not splits:
        raise ConfigError("a round needs at least one task (--tasks) and one split (--splits)")
    if max_submissions < 1 or max_per_name < 1:
        raise ConfigError("the submission limits must be at least 1")
    folder = Path(root) / name
    if folder.exists():
        raise ConfigError(f"round {name} exists already ({folder}); pick another name")
    specs = {t: load_task(t) for t in tasks}
    for spec in specs.values():
        for split in splits:
            base, axes = split_axes(split)
            Variant.make(spec, base, axes or None)  # a task without this axis is refused by name
    canonical = {t: s.id for t, s in specs.items()}
    salt = new_salt()
    manifest = Manifest(
        name=name,
        tasks=tuple(canonical[t] for t in tasks),
        splits=tuple(dict.fromkeys(splits)),
        episodes=episodes,
        task_versions={s.id: int(s.version) for s in specs.values()},
        card_hashes={s.id: s.fingerprint for s in specs.values()},
        wallbench=wallbench.__version__,
        mujoco=mujoco.__version__,
        salt_commitment=commitment(salt),
        opened_at=now(),
        image_size=image_size,
        cameras=tuple(cameras or DEFAULT_CAMERAS),
        deadline_s=deadline_s,
        max_submissions=max_submissions,
        max_per_name=max_per_name,
    )
    Path(root).mkdir(parents=True, exist_ok=True)
    folder.mkdir(mode=0o700)
    os.chmod(folder, 0o700)  # whatever the umask
    (folder / "sealed").mkdir(mode=0o700)
    fd = os.open(folder / "sealed" / "salt", os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as fh:
        fh.write(salt.hex() + "\n")
    _write_json(folder / "manifest.json", manifest.to_json(), 0o644)
    return Round(folder)


def new_code(taken: Sequence[str]) -> str:
    while True:
        code = "".join(secrets.choice(CODE_ALPHABET) for _ in range(CODE_LENGTH))
        if code not in taken:
            return code


def check_name(name: str) -> str:
    name = name.strip()
    if not name or len(name) > MAX_NAME_CHARS or not name.isprintable():
        raise ConfigError(f"a submission's name must be 1 to {MAX_NAME_CHARS} printable characters, got {name!r}")
    return name
