"""Submitting to a round, closing it, publishing it."""

from __future__ import annotations

import json
import secrets
import shutil
from pathlib import Path

from wallbench.errors import ConfigError
from wallbench.scoring.freeze import freeze
from wallbench.scoring.rounds import Identity, Round, Submission, check_name, new_code, now


def submit(rnd: Round, spec: str, name: str, contact: str = "", trust_pickles: bool = False) -> Submission:
    """Freeze ``spec`` into the round under a new anonymous code; seal who sent it."""
    if rnd.closed:
        raise ConfigError(f"round {rnd.name} is closed; it takes no more submissions")
    name = check_name(name)
    manifest, submissions, identities = rnd.manifest, rnd.submissions(), rnd.identities()
    if len(submissions) >= manifest.max_submissions:
        raise ConfigError(f"round {rnd.name} is full: it takes at most {manifest.max_submissions} submissions")
    mine = [i for i in identities if i.name.casefold() == name.casefold()]
    if len(mine) >= manifest.max_per_name:
        raise ConfigError(
            f"{name!r} has submitted {len(mine)} times to round {rnd.name}, "
            f"its limit per name ({manifest.max_per_name})"
        )
    if spec == "random_choice":
        from wallbench.engine.spec import load_task
        from wallbench.tasks import hooks_for

        plain = [t for t in manifest.tasks if not hooks_for(load_task(t)).chooses_from_instruction]
        if plain:
            raise ConfigError(
                f"random_choice randomises the instructed choices, and {', '.join(plain)} makes none: "
                f"round {rnd.name} cannot score it"
            )
    code = new_code([s.code for s in submissions])
    dest = rnd.frozen(code)
    try:
        frozen = freeze(spec, trust_pickles, dest)
    except BaseException:
        shutil.rmtree(dest, ignore_errors=True)
        raise
    identity = Identity(code, name, spec, frozen.run_spec, trust_pickles, secrets.token_hex(16), contact)
    submission = Submission(code, frozen.kind, frozen.policy_hash, now(), identity.commitment())
    rnd.add_submission(identity, submission)
    return submission


def close_round(rnd: Round, leaderboard: Path | None) -> list[Path]:
    """Reveal the salt and the identities; the round's entries get their names (and go to the
    ``leaderboard`` folder again). Returns the entries rewritten."""
    from wallbench.scoring.score import write_entry

    if rnd.closed:
        raise ConfigError(f"round {rnd.name} is closed already")
    rnd.reveal()
    written = []
    for submission in rnd.submissions():
        path = rnd.entry_path(submission.code)
        if not path.is_file():
            continue  # never scored: it has no entry
        identity = rnd.identity(submission.code)
        entry = json.loads(path.read_text())
        entry.update(revealed=True, name=identity.name, spec=identity.spec)
        written.append(write_entry(rnd, entry, leaderboard))
    return written


PUBLISHED = ("manifest.json", "submissions.json", "revealed.json", "results.db", "entries", "reviews.db")
"""What a closed round's published copy holds: everything ``round verify`` reads but the frozen
submissions (the submitters' files, re-run only where they are at hand) and the sealed folder."""


def publish_round(rnd: Round, out: Path, videos: bool = False) -> Path:
    """Copy a closed round's public files to ``out/NAME`` (with its videos if ``videos``)."""
    import sqlite3

    if not rnd.closed:
        raise ConfigError(f"round {rnd.name} is open: publishing it would reveal its sealed episodes; close it first")
    dest = Path(out) / rnd.name
    if dest.exists():
        raise ConfigError(f"{dest} exists already; publish into another folder or remove it")
    dest.mkdir(parents=True)
    for name in PUBLISHED + (("videos",) if videos else ()):
        source = rnd.folder / name
        if not source.exists():
            continue
        if name.endswith(".db"):  # a consistent copy of a live SQLite file (its WAL folded in)
            with sqlite3.connect(source) as src, sqlite3.connect(dest / name) as copy:
                src.backup(copy)
        elif source.is_dir():
            shutil.copytree(source, dest / name, ignore=shutil.ignore_patterns("*.host.log"))
        else:
            shutil.copyfile(source, dest / name)
    return dest
