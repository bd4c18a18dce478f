"""Result plots in the layout of the WALL-OSS paper's Figure 7: mean task progress per task, ID on
the left and OOD on the right, one bar per run (policy) in each task's group, with the 95 %
bootstrap interval of the mean as error bars.

    from wallbench.evaluation.stats import summarize
    from wallbench.tools.plot import plot_runs
    plot_runs([("wall-oss", summarize(a)), ("pi0", summarize(b))], Path("figure7.png"))

Needs matplotlib (``pip install matplotlib``); it draws with the Agg canvas of a ``Figure`` of
its own, so it neither needs a display nor changes pyplot's backend.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from wallbench.errors import ConfigError

FORMATS: tuple[str, ...] = ("png", "svg")
SPLIT_TITLES: dict[str, str] = {"id": "In-distribution (ID)", "ood": "Out-of-distribution (OOD)"}
DPI = 150
"""Pixels per inch of a PNG."""
PANEL_HEIGHT = 4.5
"""Inches."""


def _matplotlib() -> Any:
    """matplotlib's ``Figure`` class, or an ImportError that says what to install."""
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise ImportError("plotting results needs matplotlib: pip install matplotlib") from exc
    return Figure


def split_rows(rows: Sequence[dict[str, Any]]) -> dict[tuple[str, str], dict[str, Any]]:
    """Summary rows (``summarize``'s) keyed by (task, split); a run with two rows for one key is refused."""
    out: dict[tuple[str, str], dict[str, Any]] = {}
    for row in rows:
        key = (str(row["task"]), str(row["split"]))
        if key in out:
            raise ConfigError(f"two summary rows for {key[0]}/{key[1]} in one run")
        out[key] = row
    return out


def panels(runs: Sequence[tuple[str, Sequence[dict[str, Any]]]]) -> dict[str, list[str]]:
    """The panels to draw: split -> its tasks (first seen first), ID then OOD then any other split."""
    found: dict[str, list[str]] = {}
    for _, rows in runs:
        for row in rows:
            tasks = found.setdefault(str(row["split"]), [])
            if row["task"] not in tasks:
                tasks.append(str(row["task"]))
    order = [s for s in SPLIT_TITLES if s in found] + sorted(s for s in found if s not in SPLIT_TITLES)
    return {split: found[split] for split in order}


def figure_size(tasks_per_panel: Sequence[int], n_runs: int) -> tuple[float, float]:
    """Figure width and height in inches: room for each panel's task groups of ``n_runs`` bars."""
    widths = [max(3.5, 1.0 + n * (0.22 * n_runs + 0.3)) for n in tasks_per_panel]
    return round(sum(widths), 2), PANEL_HEIGHT


def _bar(row: dict[str, Any] | None) -> tuple[float, float, float]:
    """(mean, minus, plus) progress in percent for a bar and its error bar; NaN without a row."""
    if row is None:
        return math.nan, 0.0, 0.0
    mean = 100.0 * float(row["mean_progress"])
    lo, hi = (100.0 * float(v) for v in row["progress_ci95"])
    return mean, max(0.0, mean - lo), max(0.0, hi - mean)


def plot_runs(
    runs: Sequence[tuple[str, Sequence[dict[str, Any]]]],
    out: Path,
    title: str | None = None,
    dpi: int = DPI,
) -> Path:
    """Draw the runs' mean progress per task and split, and save the figure to ``out``.

    ``runs`` are (label, summary rows), the rows as ``wallbench.evaluation.stats.summarize``
    returns them (``task``, ``split``, ``mean_progress`` 0..1, ``progress_ci95`` (lo, hi),
    ``episodes``...). One panel per split found (ID left, OOD right), one group of bars per task,
    one colour per run, labelled in the legend; the y axis is mean progress in percent with the
    95 % interval as error bars. A task a run has no row for gets no bar. ``out`` ends in .png
    (``dpi`` pixels per inch) or .svg. Returns ``out``."""
    out = Path(out)
    fmt = out.suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise ConfigError(f"plot file must end in {' or '.join('.' + f for f in FORMATS)}, got {out.name!r}")
    if not runs:
        raise ConfigError("nothing to plot: no runs given")
    layout = panels(runs)
    if not layout:
        raise ConfigError("nothing to plot: the runs have no summary rows")
    figure_cls = _matplotlib()
    keyed = [(label, split_rows(rows)) for label, rows in runs]
    n_runs = len(keyed)
    fig = figure_cls(figsize=figure_size([len(t) for t in layout.values()], n_runs), dpi=dpi, layout="constrained")
    axes = fig.subplots(1, len(layout), sharey=True, squeeze=False, width_ratios=[len(t) for t in layout.values()])[0]
    width = 0.8 / n_runs
    for ax, (split, tasks) in zip(axes, layout.items()):
        for i, (label, rows) in enumerate(keyed):
            bars = [_bar(rows.get((task, split))) for task in tasks]
            xs = [t - 0.4 + width * (i + 0.5) for t in range(len(tasks))]
            ax.bar(
                xs,
                [b[0] for b in bars],
                width=width * 0.95,
                yerr=[[b[1] for b in bars], [b[2] for b in bars]],
                capsize=max(1.0, 6.0 / n_runs),
                color=f"C{i % 10}",
                error_kw={"elinewidth": 1.0, "ecolor": "0.2"},
                label=label,
            )
            for x, b in zip(xs, bars):
                if math.isnan(b[0]):  # no row: say so rather than leave a gap that reads as zero
                    ax.text(x, 1.0, "n/a", ha="center", va="bottom", rotation=90, fontsize="x-small", color="0.4")
        ax.set_title(SPLIT_TITLES.get(split, split))
        ax.set_xticks(range(len(tasks)), tasks, rotation=30, ha="right")
        ax.set_xlim(-0.6, len(tasks) - 0.4)
        ax.set_ylim(0, 105)
        ax.grid(axis="y", alpha=0.3)
        ax.set_axisbelow(True)
    axes[0].set_ylabel("Mean task progress (%), 95 % interval")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(n_runs, 6), frameon=False)
    if title:
        fig.suptitle(title)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format=fmt, dpi=dpi, metadata={"Date": None} if fmt == "svg" else None)
    return out
