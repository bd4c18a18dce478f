"""Protocol self-checks of an evaluation (``wallbench eval --check``): did the instruction reach
the policy, were the initial states diverse, and do the references score as they must on the
same seeds (the expert near 100 %, holding still near 0 %)? A failed check is a warning that the
numbers may not mean what they seem."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from wallbench.evaluation.jobs import EvalConfig, Job, make_config
from wallbench.evaluation.records import EpisodeRecord, load_records
from wallbench.evaluation.runner import run_jobs
from wallbench.evaluation.store import ResultsStore

EXPERT_MIN_SUCCESS = 0.9
ZERO_MAX_PROGRESS = 0.05


@dataclass(frozen=True)
class Check:
    name: str
    ok: bool
    detail: str


def instruction_check(config: EvalConfig) -> Check:
    if config.policy.startswith(("ws://", "wss://")):
        from wallbench.evaluation.websocket import parse_spec

        _, mapping, _ = parse_spec(config.policy)
        if mapping and "instruction" not in mapping and not (config.instructions == "oracle" and "subtask" in mapping):
            return Check("instruction", False, f"the map sends {sorted(mapping)}: no instruction reaches the server")
    return Check(
        "instruction",
        True,
        "every observation carries the instruction"
        + (" and the oracle subtask" if config.instructions == "oracle" else ""),
    )


def diversity_check(records: Sequence[EpisodeRecord]) -> Check:
    groups: dict[tuple[str, str], list[str]] = {}
    for r in records:
        if r.initial_state:  # a worker that died has none
            groups.setdefault((r.task, r.split), []).append(r.initial_state)
    repeated = {f"{t}/{s}": len(v) - len(set(v)) for (t, s), v in groups.items() if len(set(v)) < len(v)}
    if repeated:
        return Check("initial states", False, f"repeated initial states: {repeated}")
    return Check("initial states", True, f"all distinct ({sum(len(v) for v in groups.values())} episodes)")


def reference_checks(jobs: Sequence[Job], store: ResultsStore, workers: int, per_split: int = 3) -> list[Check]:
    """Run the expert and the zero policy on the first ``per_split`` seeds of each task and split."""
    from wallbench.evaluation.stats import summarize

    firsts = [Job(j.task, j.split, j.index) for j in jobs if j.index < per_split]
    out = []
    for policy, test in (
        ("expert", lambda r: r["success_rate"] >= EXPERT_MIN_SUCCESS),
        ("zero", lambda r: r["mean_progress"] <= ZERO_MAX_PROGRESS),
    ):
        config = make_config(policy)
        run_jobs(config, firsts, store, workers=workers)
        wanted = {(j.task, j.split, j.index) for j in firsts}
        records = [r for r in load_records(store, config.run_id()) if r.key in wanted]
        bad = [f"{r['task']}/{r['split']}" for r in summarize(records) if not test(r)]
        what = f"success >= {EXPERT_MIN_SUCCESS:.0%}" if policy == "expert" else f"progress <= {ZERO_MAX_PROGRESS:.0%}"
        out.append(
            Check(f"{policy} reference", not bad, f"{what} on the same seeds" + (f"; not on {bad}" if bad else ""))
        )
    return out
