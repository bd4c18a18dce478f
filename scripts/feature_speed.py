"""How long a VLA card's frozen image features take to compute, with one or more feature workers
(``wallbench train --feature-workers``): for each worker count, the first ``--episodes``
demonstrations of ``--tasks`` are encoded from scratch into a scratch copy of the dataset (links to
its files and its decoded frame cache, no features), so the dataset's own cache is left alone.

    python scripts/feature_speed.py --data data/demos-cpu-bs --tasks BlockSpell --episodes 10 --workers 1 2

The frame cache at the card's image size must exist (``wallbench train`` writes it on its first
run), so decoding is not timed; run it with nothing else on the machine. Times are wall seconds
around the dataset's construction, as ``wallbench train`` builds it before training.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path


def scratch_copy(root: Path, image_size: int, into: Path) -> Path:
    """A dataset folder in ``into`` that links to ``root``'s files and its frame cache at
    ``image_size`` px, without ``root``'s image features."""
    frames = root / ".wallbench" / "cache" / f"{image_size}px"
    if not frames.is_dir():
        raise SystemExit(f"{root} has no {image_size} px frame cache; run wallbench train on it once first")
    copy = into / root.name
    (copy / ".wallbench" / "cache").mkdir(parents=True)
    for name in ("meta", "data", "videos"):
        (copy / name).symlink_to((root / name).resolve())
    (copy / ".wallbench" / "cache" / frames.name).symlink_to(frames.resolve())
    return copy


def main() -> None:
    from wallbench.baselines.card import load_card
    from wallbench.baselines.data import DemoDataset

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", default="pi0", help="a VLA baseline card (default pi0; wallx encodes the same)")
    parser.add_argument("--preset", default="cpu")
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--tasks", required=True, help="comma-separated task ids")
    parser.add_argument("--episodes", type=int, default=10, help="demonstrations per task to encode")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="feature worker counts to time")
    args = parser.parse_args()

    card = load_card(args.policy, args.preset)
    obs = card.observation
    if not obs.image_encoder:
        raise SystemExit(f"the {card.id} card ({args.preset}) has no frozen image encoder")
    tasks = [t for t in args.tasks.split(",") if t]
    for workers in args.workers:
        with tempfile.TemporaryDirectory() as tmp:
            copy = scratch_copy(args.data, obs.image_size, Path(tmp))
            start = time.perf_counter()
            data = DemoDataset(
                copy,
                tasks,
                obs.cameras,
                obs.state,
                obs.image_size,
                obs.horizon,
                card.action.horizon,
                episodes_per_task={t: args.episodes for t in tasks},
                image_encoder=obs.image_encoder,
                feature_workers=workers,
            )
            seconds = time.perf_counter() - start
        print(
            f"feature workers {workers}: {len(data.episodes)} episodes, {len(data)} frames x {len(obs.cameras)} "
            f"cameras in {seconds:.1f} s"
        )


if __name__ == "__main__":  # the feature workers are spawned: they import this file again
    main()
