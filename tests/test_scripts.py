"""The analysis scripts' pure parts (the scripts read a results store; their arithmetic is here)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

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
    import numpy as np

    resident_mib = _script("dataset_memory").resident_mib
    before = resident_mib()
    assert set(before) == {"RssAnon", "RssFile", "RssShmem", "VmHWM"}
    path = tmp_path / "rows.npy"
    np.save(path, np.ones((64, 1024, 1024), np.uint8))  # 64 MiB on disk
    mapped = np.load(path, mmap_mode="r")
    assert int(mapped.sum(dtype=np.int64)) == 64 * 1024 * 1024  # touches every page
    after = resident_mib()
    mapped_mib = after["RssFile"] + after["RssShmem"] - before["RssFile"] - before["RssShmem"]
    assert mapped_mib > 32  # read through the map: file pages (shmem where tmp is a tmpfs)...
    assert after["RssAnon"] - before["RssAnon"] < 32  # ...not private memory
    del mapped
