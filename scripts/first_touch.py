"""First-touch accuracy by category (the paper's Table 3) of stored runs: per run, task and split,
the share of episodes whose first touched candidate was the instructed object, per category of
instruction (over all episodes: touching nothing is not following the instruction).

    python scripts/first_touch.py --store sqlite:///results/baselines.db 5aa6e294 f92737ae

Run ids may be prefixes. Only tasks that score first touch (InstructionPickPlace, BlockSpell,
...) have rows.
"""

from __future__ import annotations

import argparse
import collections


def main() -> None:
    from wallbench.engine.first_touch import first_touch_accuracy
    from wallbench.evaluation.records import load_records
    from wallbench.evaluation.store import ResultsStore

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--store", required=True, help="the results store URL (sqlite:///PATH)")
    parser.add_argument("runs", nargs="+", help="run ids or unique prefixes")
    args = parser.parse_args()

    store = ResultsStore(args.store, readonly=True)
    known = [run.run_id for run in store.runs()]
    for prefix in args.runs:
        matches = [r for r in known if r.startswith(prefix)]
        if len(matches) != 1:
            raise SystemExit(f"run {prefix!r}: {len(matches)} runs in {args.store} start with it")
        groups: dict[tuple[str, str, str], list[dict]] = collections.defaultdict(list)
        for record in load_records(store, matches[0]):
            if record.first_touch:
                groups[(record.task, record.split, record.policy)].append(record.first_touch)
        if not groups:
            print(f"{matches[0][:8]}: no first-touch scores")
        for (task, split, policy), touches in sorted(groups.items()):
            rows = first_touch_accuracy(touches)
            text = ", ".join(
                f"{c} {100 * v['accuracy']:.0f} % ({int(v['touched'])}/{int(v['episodes'])} touched)"
                for c, v in rows.items()
            )
            print(f"{matches[0][:8]} {task} {split} {policy}: {text}")


if __name__ == "__main__":
    main()
