"""What stored runs' episodes reached and what their policies wrote: per run, task and split, the
number of episodes that reached each rubric stage, and, where the policy wrote subtasks (the
*self* paradigm), how often each was written and on what share of the steps the written subtask
was the rubric's current one (the subtask of the first stage not yet reached).

    python scripts/run_stages.py --store sqlite:///results/baselines.db bdd903f2 b2f0e962

Run ids may be prefixes; ``--episodes N`` keeps each split's episodes 0 to N - 1 (to compare a
run with a shorter one on the same seeds).
"""

from __future__ import annotations

import argparse
import collections
from collections.abc import Sequence


def steps_agreeing(written: Sequence[tuple[int, str]], truth: Sequence[tuple[int, str]], steps: int) -> tuple[int, int]:
    """(steps whose written subtask equals the true one, steps with a written subtask) over an
    episode of ``steps`` control steps; both inputs are (step, text) changes in step order."""
    changes = sorted({s for s, _ in written} | {s for s, _ in truth} | {steps})
    now_written = dict(written)
    now_true = dict(truth)
    current_written: str | None = None
    current_true: str | None = None
    agree = total = 0
    for start, end in zip(changes, changes[1:]):
        if start >= steps:
            break
        current_written = now_written.get(start, current_written)
        current_true = now_true.get(start, current_true)
        if current_written is not None:
            total += end - start
            agree += (end - start) * (current_written == current_true)
    return agree, total


def main() -> None:
    from wallbench.evaluation.records import load_records
    from wallbench.evaluation.store import ResultsStore

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--store", required=True, help="the results store URL (sqlite:///PATH)")
    parser.add_argument("runs", nargs="+", help="run ids or unique prefixes")
    parser.add_argument("--episodes", type=int, default=None, help="only episode indices below this")
    args = parser.parse_args()

    store = ResultsStore(args.store, readonly=True)
    known = [run.run_id for run in store.runs()]
    for prefix in args.runs:
        matches = [r for r in known if r.startswith(prefix)]
        if len(matches) != 1:
            raise SystemExit(f"run {prefix!r}: {len(matches)} runs in {args.store} start with it")
        groups = collections.defaultdict(list)
        for record in load_records(store, matches[0]):
            if args.episodes is not None and record.episode_index >= args.episodes:
                continue
            groups[(record.task, record.split)].append(record)
        for (task, split), records in sorted(groups.items()):
            reached = collections.Counter(s["name"] for r in records for s in r.stages if s["reached"])
            with_any = sum(any(s["reached"] for s in r.stages) for r in records)
            stages = ", ".join(f"{name} {n}" for name, n in reached.most_common()) or "none"
            print(f"{matches[0][:8]} {task}/{split}: {len(records)} episodes, {with_any} reached a stage: {stages}")
            written = collections.Counter(text for r in records for _, text in r.policy_subtasks)
            if not written:
                continue
            agree = total = 0
            for r in records:
                a, t = steps_agreeing(r.policy_subtasks, r.rubric_subtasks, r.steps)
                agree, total = agree + a, total + t
            print(f"  written subtasks ({sum(written.values())} changes):")
            for text, n in written.most_common():
                print(f"    {n:6d}  {text}")
            share = f"{agree} of {total} steps ({agree / total:.0%})"
            print(f"  the written subtask is the rubric's current one on {share}")


if __name__ == "__main__":
    main()
