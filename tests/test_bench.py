"""The speed benchmark runs end to end and reports consistent figures (speeds are not asserted:
targets are checked by running ``wallbench bench``, never by timed tests)."""

from __future__ import annotations

import math

from wallbench.tools.bench import bench_task


def test_bench_reports_every_figure_consistently():
    row = bench_task("PickPlaceCup", steps=20, reps=2, render_steps=3, image_size=64)
    rates = ("env_steps_per_s", "raw_steps_per_s", "ee_pose_steps_per_s", "manipulation_steps_per_s")
    assert all(
        math.isfinite(row[k]) and row[k] > 0 for k in (*rates, "rendered_steps_per_s", "reset_ms", "first_make_s")
    )
    assert row["raw_mj_steps_per_s"] == row["raw_steps_per_s"] * row["substeps"]
    assert row["overhead_ratio"] > 0 and row["render_preset"] == "fast" and row["cameras"] == 3
