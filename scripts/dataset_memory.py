"""How much private memory a training dataset holds: a baseline card's :class:`DemoDataset` is built
from an exported dataset's cache, a number of random batches is drawn, and the process's anonymous
(private, in RAM) and file-backed (page cache, evictable) resident memory is printed after each
phase. ``--copy`` reads every cached camera (or feature) array into RAM first, as one concatenated
array per camera, which is what the dataset did before its episodes stayed memory-mapped.

    python scripts/dataset_memory.py --data data/demos-cpu-puw --tasks PickUpWaste
    python scripts/dataset_memory.py --data data/demos-cpu-puw --tasks PickUpWaste --copy   # the old way

The cache must exist (``wallbench train`` writes it on its first run); figures are in MiB, read
from ``/proc/self/status`` (Linux).
"""

from __future__ import annotations

import argparse
from pathlib import Path


def resident_mib() -> dict[str, float]:
    """This process's resident memory by kind, MiB: ``RssAnon`` (private), ``RssFile`` and
    ``RssShmem`` (mapped files; a cache on tmpfs counts as shmem) and ``VmHWM`` (the peak of
    their sum so far)."""
    out: dict[str, float] = {}
    for line in Path("/proc/self/status").read_text().splitlines():
        key, _, value = line.partition(":")
        if key in ("RssAnon", "RssFile", "RssShmem", "VmHWM"):
            out[key] = int(value.split()[0]) / 1024
    return out


def main() -> None:
    import numpy as np

    from wallbench.baselines.card import load_card
    from wallbench.baselines.data import DemoDataset

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", default="dp", help="baseline card name in policies/ (default dp)")
    parser.add_argument("--preset", default="cpu-images")
    parser.add_argument("--data", required=True, help="dataset folder written by 'wallbench demos export'")
    parser.add_argument("--tasks", required=True, help="comma-separated task names")
    parser.add_argument("--batches", type=int, default=200, help="random batches to draw (default 200)")
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--copy", action="store_true", help="read the cached arrays into RAM first (the old way)")
    args = parser.parse_args()

    card = load_card(args.policy, args.preset)
    print("start", _fmt(resident_mib()))
    dataset = DemoDataset.for_card(card, args.data, args.tasks.split(","))
    print(f"dataset ({len(dataset)} windows)", _fmt(resident_mib()))
    if args.copy:
        for arrays in (dataset._frames, dataset._features):
            for camera in list(arrays):
                arrays[camera] = np.asarray(arrays[camera])
        print("copied into RAM", _fmt(resident_mib()))
    rng = np.random.default_rng(0)
    for _ in range(args.batches):
        dataset.batch(rng, args.batch_size)
    print(f"after {args.batches} batches of {args.batch_size}", _fmt(resident_mib()))


def _fmt(mib: dict[str, float]) -> str:
    return "  ".join(f"{k} {v:,.0f} MiB" for k, v in mib.items())


if __name__ == "__main__":
    main()
