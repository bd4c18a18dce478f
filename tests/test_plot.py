"""Result plots (the paper's Figure 7 layout) from summary rows of made-up episode records."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("matplotlib", reason="plots need matplotlib (pip install matplotlib)")

from conftest import made_up_record  # noqa: E402
from PIL import Image  # noqa: E402

from wallbench.errors import ConfigError  # noqa: E402
from wallbench.evaluation.stats import summarize  # noqa: E402
from wallbench.tools.plot import DPI, figure_size, panels, plot_runs  # noqa: E402

TASKS = ("PickPlaceCup", "SetTable", "TidyBedroom")


def _record(task: str, split: str, index: int, progress: float):
    return made_up_record(task, split, index, progress, success=progress == 1.0)


def _run(level: float, tasks=TASKS) -> list[dict]:
    """Summary rows of a made-up run: ID progress around ``level``, OOD lower."""
    records = [
        _record(task, split, i, min(1.0, max(0.0, level - (0.2 if split == "ood" else 0.0) + 0.1 * (i % 3 - 1))))
        for task in tasks
        for split in ("id", "ood")
        for i in range(6)
    ]
    return summarize(records)


@pytest.fixture(scope="module")
def runs():
    return [("wall-oss", _run(0.8)), ("pi0", _run(0.5, TASKS[:2]))]


def test_two_runs_plot_to_a_png_of_the_expected_size(runs, tmp_path):
    out = plot_runs(runs, tmp_path / "figure7.png", title="ID and OOD progress")
    assert out == tmp_path / "figure7.png"
    layout = panels(runs)
    assert list(layout) == ["id", "ood"] and layout["id"] == list(TASKS)
    width, height = figure_size([len(t) for t in layout.values()], len(runs))
    with Image.open(out) as image:
        image.verify()
    with Image.open(out) as image:
        assert image.format == "PNG"
        assert image.size == (round(width * DPI), round(height * DPI))
        pixels = np.asarray(image.convert("RGB")).reshape(-1, 3)
        assert len(np.unique(pixels, axis=0)) > 10  # bars, text and legend, not a blank canvas


def test_svg_output(runs, tmp_path):
    out = plot_runs(runs, tmp_path / "figure7.svg")
    text = out.read_text(encoding="utf-8")
    assert text.lstrip().startswith("<?xml") and "<svg" in text
    assert "wall-oss" in text and "pi0" in text  # the legend's labels (matplotlib notes each text drawn)
    assert "In-distribution (ID)" in text and "Out-of-distribution (OOD)" in text


def test_a_single_run_and_a_single_split(tmp_path):
    rows = [r for r in _run(0.6) if r["split"] == "id"]
    out = plot_runs([("only", rows)], tmp_path / "id.png", dpi=50)
    with Image.open(out) as image:
        assert image.size == tuple(round(v * 50) for v in figure_size([len(TASKS)], 1))


def test_bad_requests_are_refused(runs, tmp_path):
    with pytest.raises(ConfigError, match="must end in"):
        plot_runs(runs, tmp_path / "figure7.jpg")
    with pytest.raises(ConfigError, match="no runs"):
        plot_runs([], tmp_path / "figure7.png")
    with pytest.raises(ConfigError, match="two summary rows"):
        plot_runs([("twice", runs[0][1] + runs[0][1][:1])], tmp_path / "figure7.png")
