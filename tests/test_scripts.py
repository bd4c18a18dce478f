"""The analysis scripts' pure parts (the scripts read a results store; their arithmetic is here)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

SCRIPTS = Path(__file__).parent.parent / "scripts"


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_written_subtask_agreement_counts_the_steps_each_text_holds():
    steps_agreeing = _script("run_stages").steps_agreeing
    truth = [(0, "plate"), (50, "cutlery")]
    # written from step 10: "plate" 10-29 (agrees), "cutlery" 30-49 (does not), "cutlery" 50-99 (agrees)
    assert steps_agreeing([(10, "plate"), (30, "cutlery")], truth, 100) == (20 + 50, 90)
    assert steps_agreeing([], truth, 100) == (0, 0)
    # changes at or after the episode's end count for nothing
    assert steps_agreeing([(0, "plate"), (100, "cutlery")], truth, 100) == (50, 100)


def test_resident_memory_separates_private_from_mapped_file_pages(tmp_path):
    # Measured in a fresh interpreter: in the suite's own process, threads left by earlier tests
    # (Ray's, torch's) allocate private memory at any time, which a 64 MiB margin cannot tell apart.
    import json
    import subprocess
    import sys

    probe = f"""
import importlib.util, json, numpy as np
spec = importlib.util.spec_from_file_location("dataset_memory", {str(SCRIPTS / "dataset_memory.py")!r})
module = importlib.util.module_from_spec(spec); spec.loader.exec_module(module)
path = {str(tmp_path / "rows.npy")!r}
written = np.lib.format.open_memmap(path, mode="w+", dtype=np.uint8, shape=(64, 1024, 1024))
for i in range(64):  # 64 MiB on disk, written through a map (no private copy of the whole array)
    written[i] = 1
written.flush(); del written
before = module.resident_mib()
mapped = np.load(path, mmap_mode="r")
total = int(mapped.sum(dtype=np.int64))  # touches every page
print(json.dumps({{"before": before, "after": module.resident_mib(), "total": total}}))
"""
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    measured = json.loads(result.stdout)
    before, after = measured["before"], measured["after"]
    assert set(before) == {"RssAnon", "RssFile", "RssShmem", "VmHWM"}
    assert measured["total"] == 64 * 1024 * 1024
    mapped_mib = after["RssFile"] + after["RssShmem"] - before["RssFile"] - before["RssShmem"]
    assert mapped_mib > 32  # read through the map: file pages (shmem where tmp is a tmpfs)...
    assert after["RssAnon"] - before["RssAnon"] < 32  # ...not private memory


def test_the_feature_timing_copy_links_the_dataset_and_its_frames_but_not_its_features(tmp_path):
    scratch_copy = _script("feature_speed").scratch_copy
    root = tmp_path / "demos"
    for folder in ("meta", "data", "videos", ".wallbench/cache/84px/face_view", ".wallbench/cache/features/x"):
        (root / folder).mkdir(parents=True)
    (root / "meta" / "info.json").write_text("{}")
    (root / ".wallbench" / "cache" / "84px" / "face_view" / "episode-000000.npy").write_bytes(b"frames")
    (tmp_path / "scratch").mkdir()
    copy = scratch_copy(root, 84, tmp_path / "scratch")
    assert (copy / "meta" / "info.json").read_text() == "{}"
    assert (copy / ".wallbench" / "cache" / "84px" / "face_view" / "episode-000000.npy").read_bytes() == b"frames"
    assert not (copy / ".wallbench" / "cache" / "features").exists()  # encoded from scratch
    with pytest.raises(SystemExit, match="no 48 px frame cache"):
        scratch_copy(root, 48, tmp_path / "other")
