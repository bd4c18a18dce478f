"""``wallbench round verify``: what anyone can check once a round is closed.

1. The revealed salt matches the commitment published when the round opened.
2. Each revealed identity matches the commitment published when it was submitted.
3. Each scored submission: its runs' hash chains verify and their heads are the entry's; every
   record's seed is the one the salt gives its task, split and index; the entry lists exactly
   the stored records (by hash) and its scores are theirs.
4. The leaderboard's copy of each entry is the round's, and its ``SHA256SUMS`` holds.
5. Optionally, a submission's episodes run again (``--rerun CODE``) and are compared record by
   record with the stored ones: progress, success, steps, the initial state, every stage.
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wallbench.evaluation.store import ResultsStore
from wallbench.scoring.rounds import Round
from wallbench.scoring.seeds import commitment, round_seed

COMPARED = ("progress", "success", "steps", "initial_state", "failure_kind", "seed", "task_version", "asset_hash")
"""The fields a re-run must reproduce (times and latencies may differ)."""


@dataclass(frozen=True)
class Check:
    what: str
    ok: bool
    detail: str = ""


def verify_round(
    rnd: Round,
    leaderboard: Path | None = None,
    rerun: Sequence[str] = (),
    rerun_episodes: int | None = None,
    workers: int = 1,
    allow_unsandboxed: bool = False,
    on_check: Callable[[Check], None] | None = None,
) -> list[Check]:
    checks: list[Check] = []

    def add(what: str, ok: bool, detail: str = "") -> None:
        checks.append(Check(what, ok, detail))
        if on_check:
            on_check(checks[-1])

    manifest = rnd.manifest
    if not rnd.closed:
        add(
            "round closed (salt revealed)",
            False,
            f"round {rnd.name} is open: its seeds cannot be checked until it closes",
        )
        return checks
    salt = rnd.salt()
    add("salt matches its commitment", commitment(salt) == manifest.salt_commitment, manifest.salt_commitment[:16])
    submissions = {s.code: s for s in rnd.submissions()}
    identities = {i.code: i for i in rnd.identities()}
    for code, submission in submissions.items():
        identity = identities.get(code)
        ok = identity is not None and identity.commitment() == submission.identity_commitment
        add(f"{code}: identity matches its commitment", ok, identity.name if identity else "no identity revealed")
    board = _board(leaderboard, add)
    with ResultsStore(rnd.store_url, readonly=True) as store:
        for code in submissions:
            path = rnd.entry_path(code)
            if not path.is_file():
                continue
            entry = json.loads(path.read_text())
            _check_entry(entry, store, salt, add)
            if board is not None:
                theirs = board.get((rnd.name, code))
                add(f"{code}: the leaderboard's entry is the round's", theirs == entry,
                    "" if theirs == entry else "missing" if theirs is None else "differs")  # fmt: skip
        for code in rerun:
            _rerun(rnd, code, store, rerun_episodes, workers, allow_unsandboxed, add)
    return checks


def _board(leaderboard: Path | None, add: Callable[..., None]) -> dict[tuple[str, str], dict[str, Any]] | None:
    if leaderboard is None:
        return None
    from wallbench.errors import ConfigError
    from wallbench.leaderboard.board import load_board

    try:
        entries = load_board(leaderboard)
    except ConfigError as exc:
        add("leaderboard SHA256SUMS", False, str(exc))
        return None
    add("leaderboard SHA256SUMS", True, f"{len(entries)} entries")
    return {(e.round, e.code): e.to_json() for e in entries}


def _check_entry(entry: dict[str, Any], store: ResultsStore, salt: bytes, add: Callable[..., None]) -> None:
    from wallbench.scoring.score import record_digest

    code = entry["code"]
    stored: dict[tuple[str, str, int], dict[str, Any]] = {}
    for run in entry["runs"]:
        check = store.verify(run["run_id"])
        same_head = check.head == run["head_chain"]
        detail = "; ".join(check.problems[:3]) or ("" if same_head else "head differs from the entry's")
        add(f"{code}: run {run['run_id']} hash chain", check.ok and same_head, detail)
        if not check.ok:
            continue
        axes = tuple(run["ood_axes"])
        for rec in store.records(run["run_id"]):
            split = rec["split"] if not axes else f"ood:{axes[0]}"
            stored[(rec["task"], split, rec["episode_index"])] = rec
    wrong_seeds = [f"{t}/{s}#{i}" for (t, s, i), rec in stored.items() if rec["seed"] != round_seed(salt, t, s, i)]
    add(f"{code}: seeds are the salt's", not wrong_seeds, ", ".join(wrong_seeds[:5]))
    listed = {(e["task"], e["split"], e["index"]): e["record_sha256"] for e in entry["episodes"]}
    mismatched = sorted(
        f"{k[0]}/{k[1]}#{k[2]}" for k in set(listed) | set(stored)
        if k not in stored or k not in listed or record_digest(stored[k]) != listed[k]
    )  # fmt: skip
    add(f"{code}: the entry's record hashes are the stored records'", not mismatched, ", ".join(mismatched[:5]))
    wrong_scores = []
    for row in entry["scores"]:
        recs = [r for (t, s, _), r in stored.items() if t == row["task"] and s == row["split"]]
        if (
            not recs
            or abs(float(np.mean([r["progress"] for r in recs])) - row["progress"]) > 1e-9
            or abs(sum(bool(r["success"]) for r in recs) / len(recs) - row["success"]) > 1e-9
            or len(recs) != row["episodes"]
        ):
            wrong_scores.append(f"{row['task']}/{row['split']}")
    add(f"{code}: the entry's scores are its records'", not wrong_scores, ", ".join(wrong_scores))


def _rerun(
    rnd: Round,
    code: str,
    store: ResultsStore,
    episodes: int | None,
    workers: int,
    allow_unsandboxed: bool,
    add: Callable[..., None],
) -> None:
    from wallbench.evaluation.runner import run_jobs
    from wallbench.scoring.sandbox import probe
    from wallbench.scoring.score import check_harness, plan, submission_config

    submission, identity = rnd.submission(code), rnd.identity(code)
    check_harness(rnd.manifest)
    entry_path = rnd.entry_path(code)
    if not entry_path.is_file():
        add(f"{code}: re-run", False, "it was never scored: nothing to compare with")
        return
    scored = {tuple(r["ood_axes"]): r["run_id"] for r in json.loads(entry_path.read_text())["runs"]}
    isolation = probe(rnd.folder.parent, allow_unsandboxed) if submission.kind == "sandboxed" else None
    differences, compared = [], 0
    with tempfile.TemporaryDirectory(prefix="wallbench-verify-") as tmp:
        with ResultsStore(f"sqlite:///{Path(tmp) / 'rerun.db'}") as fresh:
            with submission_config(rnd, submission, identity, isolation, workers) as config_for:
                for run_plan in plan(rnd.manifest, rnd.salt(), episodes):
                    config = config_for(run_plan.ood_axes)
                    run_jobs(config, run_plan.jobs, fresh, workers=workers)
                    # the scored run, by its OOD axes: its id also hashes wallbench's code, which
                    # may have moved on since (the records must match all the same)
                    old_run = scored.get(run_plan.ood_axes)
                    old = (
                        {(r["task"], r["split"], r["episode_index"]): r for r in store.records(old_run)}
                        if old_run
                        else {}
                    )
                    for new in fresh.records(config.run_id()):
                        key = (new["task"], new["split"], new["episode_index"])
                        was = old.get(key)
                        compared += 1
                        if was is None:
                            differences.append(f"{key}: not in the round's records")
                            continue
                        fields = [f for f in COMPARED if new[f] != was[f]]
                        stages = [(s["name"], s["reached"], s["reached_step"]) for s in new["stages"]]
                        if stages != [(s["name"], s["reached"], s["reached_step"]) for s in was["stages"]]:
                            fields.append("stages")
                        if fields:
                            label = run_plan.labels.get(key[1], key[1])
                            differences.append(f"{key[0]}/{label}#{key[2]}: {', '.join(fields)}")
    add(f"{code}: {compared} episodes re-run match record by record", not differences and compared > 0,
        "; ".join(differences[:5]))  # fmt: skip
