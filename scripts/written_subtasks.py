"""How often a Uni-CoT checkpoint (``wallx``) writes a demonstration frame's subtask, split by
whether training could read that frame's label (``data.subtask_labels``: the paper's 1 %).

    python scripts/written_subtasks.py --policy runs/wallx-cpu-PickPlaceCup \
        --data data/demos-cpu --task PickPlaceCup --frames 200 --seed 123

``--frames`` frames are drawn at random from the labelled ones and as many from the others (the
dataset's demonstrations are the training ones, so this is not a held-out test: the unlabelled
frames' images were trained on, their subtask text never was).
Prints exact matches against the expert's subtask for labelled and unlabelled frames, and the
subtasks it wrote most often.
"""

from __future__ import annotations

import argparse
import collections

import numpy as np


def main() -> None:
    import torch

    from wallbench.baselines.checkpoint import resolve_checkpoint
    from wallbench.baselines.data import DemoDataset
    from wallbench.baselines.train import load_policy_model

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--policy", required=True, help="a wallx training folder or checkpoint")
    parser.add_argument("--data", required=True, help="the dataset it was trained on")
    parser.add_argument("--task", help="one of the checkpoint's tasks (default: all of them)")
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--seed", type=int, default=123)
    args = parser.parse_args()

    checkpoint = resolve_checkpoint(args.policy.removeprefix("baseline:"))
    model, card, config = load_policy_model(checkpoint)
    if not hasattr(model, "write_subtask"):
        raise SystemExit(f"{checkpoint} is a {card.id} checkpoint; this script reads Uni-CoT (wallx) ones")
    data = DemoDataset.for_card(card, args.data, [args.task] if args.task else list(config["tasks"]))
    labelled = data.labelled(card.subtask_labels, card.train.seed)  # the frames training could read labels of
    rng = np.random.default_rng(args.seed)
    rows = np.concatenate(
        [
            rng.choice(np.flatnonzero(labelled == kind), min(args.frames, int((labelled == kind).sum())), replace=False)
            for kind in (True, False)
        ]
    )
    batch = data.windows(rows)
    hits: dict[bool, list[bool]] = {True: [], False: []}
    written_counts: collections.Counter[str] = collections.Counter()
    with torch.no_grad():
        for i in range(len(rows)):
            features = [torch.from_numpy(batch["features"][c][i : i + 1, -1]) for c in card.observation.cameras]
            instruction = data.instructions[int(batch["task_index"][i])] if data.instructions else ""
            written, _ = model.write_subtask(features, instruction)
            truth = data.subtasks[int(batch["subtask_index"][i])]
            hits[bool(batch["subtask_labelled"][i])].append(written == truth)
            written_counts[written] += 1
    for labelled, name in ((True, "labelled"), (False, "unlabelled")):
        n = len(hits[labelled])
        if n:
            print(f"{name} frames: {sum(hits[labelled])}/{n} written exactly ({100 * np.mean(hits[labelled]):.1f} %)")
    print("written most often:", written_counts.most_common(6))


if __name__ == "__main__":
    main()
