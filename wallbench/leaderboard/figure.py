"""The WALL-OSS paper's Figure 7 layout as inline SVG: mean progress per task, one bar per entry,
the ID split in the left panel and the OOD split in the right one, each bar with its 95 %
interval as a whisker, the axis 0-100 %, and a legend by entry. Privileged entries' bars are
hatched. Drawn here, in Python, as text: the page needs no plotting library and no script.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from html import escape

from wallbench.leaderboard.entry import Entry, Score
from wallbench.leaderboard.table import columns, fmt_interval, pct

PALETTE = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
    "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf",
)  # fmt: skip
"""One colour per entry, in rank order (cycled past ten)."""


@dataclass(frozen=True)
class Geometry:
    """Sizes in SVG user units (px at 100 % zoom)."""

    bar: float = 14.0
    group_gap: float = 18.0
    char: float = 6.6
    plot_height: float = 220.0
    top: float = 34.0
    left: float = 44.0
    panel_gap: float = 36.0
    label_band: float = 34.0
    legend_row: float = 18.0
    legend_item: float = 230.0


def colour(index: int) -> str:
    return PALETTE[index % len(PALETTE)]


def figure7_svg(entries: Sequence[Entry], geometry: Geometry = Geometry()) -> str:
    """The figure for ``entries`` (in legend order: pass them ranked) as an ``<svg>`` element."""
    g = geometry
    tasks = list(dict.fromkeys(c.task for c in columns(entries)))
    widths = [max(len(entries) * g.bar + g.group_gap, len(t) * g.char + 8) for t in tasks]
    panel_width = sum(widths) + g.group_gap
    width = g.left + 2 * panel_width + g.panel_gap + 10
    per_row = max(1, int((width - g.left) // g.legend_item))
    legend_rows = -(-len(entries) // per_row)
    height = g.top + g.plot_height + g.label_band + legend_rows * g.legend_row + 10
    out = [
        f'<svg class="figure7" viewBox="0 0 {width:.0f} {height:.0f}" width="{width:.0f}" height="{height:.0f}" '
        'role="img" aria-labelledby="figure7-title" font-family="sans-serif" font-size="11">',
        '<title id="figure7-title">Mean progress per task, ID and OOD, with 95 % intervals</title>',
        _hatches(len(entries)),
        f'<rect x="0" y="0" width="{width:.0f}" height="{height:.0f}" fill="#ffffff"/>',
    ]
    for p, split in enumerate(("id", "ood")):
        x0 = g.left + p * (panel_width + g.panel_gap)
        out.append(_panel(entries, tasks, widths, split, x0, panel_width, g))
    y = g.top + g.plot_height + g.label_band
    for i, entry in enumerate(entries):
        lx = g.left + (i % per_row) * g.legend_item
        ly = y + (i // per_row) * g.legend_row
        label = entry.label + (" (privileged)" if entry.privileged else "")
        out.append(
            f'<g class="legend-item"><rect x="{lx:.1f}" y="{ly:.1f}" width="12" height="12" fill="{_fill(i, entry)}" '
            f'stroke="{colour(i)}"/><text x="{lx + 17:.1f}" y="{ly + 10:.1f}">{escape(_clip(label, 32))}'
            f"<title>{escape(label)} ({escape(entry.round)})</title></text></g>"
        )
    out.append("</svg>")
    return "\n".join(out)


def _panel(
    entries: Sequence[Entry], tasks: list[str], widths: list[float], split: str, x0: float, w: float, g: Geometry
) -> str:
    bottom = g.top + g.plot_height
    parts = [f'<g class="panel" data-split="{split}">']
    parts.append(
        f'<text x="{x0 + w / 2:.1f}" y="{g.top - 14:.1f}" text-anchor="middle" font-size="13" '
        f'font-weight="bold">{split.upper()}</text>'
    )

    for tick in range(0, 101, 20):
        y = bottom - tick / 100 * g.plot_height
        parts.append(f'<line x1="{x0:.1f}" x2="{x0 + w:.1f}" y1="{y:.1f}" y2="{y:.1f}" stroke="#dddddd"/>')
        parts.append(f'<text x="{x0 - 4:.1f}" y="{y + 4:.1f}" text-anchor="end" fill="#555555">{tick}</text>')
    parts.append(f'<line x1="{x0:.1f}" x2="{x0:.1f}" y1="{g.top:.1f}" y2="{bottom:.1f}" stroke="#333333"/>')
    parts.append(f'<line x1="{x0:.1f}" x2="{x0 + w:.1f}" y1="{bottom:.1f}" y2="{bottom:.1f}" stroke="#333333"/>')
    x = x0 + g.group_gap / 2
    for task, group_width in zip(tasks, widths):
        bars_width = len(entries) * g.bar
        bx = x + (group_width - bars_width) / 2
        for i, entry in enumerate(entries):
            score = entry.score(task, split)
            if score is not None:
                parts.append(_bar(entry, i, score, bx + i * g.bar, bottom, g))
        parts.append(
            f'<text x="{x + group_width / 2:.1f}" y="{bottom + 15:.1f}" text-anchor="middle">{escape(task)}</text>'
        )
        x += group_width
    parts.append("</g>")
    return "\n".join(parts)


def _bar(entry: Entry, index: int, score: Score, x: float, bottom: float, g: Geometry) -> str:
    h = score.progress * g.plot_height
    lo, hi = (bottom - v * g.plot_height for v in score.progress_ci)
    cx = x + g.bar / 2
    tip = f"{entry.label} — {score.task} {score.split.upper()}: {pct(score.progress)} % {fmt_interval(score)}"
    return (
        f'<g class="bar"><title>{escape(tip)}</title>'
        f'<rect x="{x + 1:.1f}" y="{bottom - h:.1f}" width="{g.bar - 2:.1f}" height="{max(h, 0.5):.1f}" '
        f'fill="{_fill(index, entry)}" stroke="{colour(index)}"/>'
        f'<line x1="{cx:.1f}" x2="{cx:.1f}" y1="{lo:.1f}" y2="{hi:.1f}" stroke="#000000"/>'
        f'<line x1="{cx - 3:.1f}" x2="{cx + 3:.1f}" y1="{lo:.1f}" y2="{lo:.1f}" stroke="#000000"/>'
        f'<line x1="{cx - 3:.1f}" x2="{cx + 3:.1f}" y1="{hi:.1f}" y2="{hi:.1f}" stroke="#000000"/></g>'
    )


def _fill(index: int, entry: Entry) -> str:
    return f"url(#hatch-{index})" if entry.privileged else colour(index)


def _hatches(n: int) -> str:
    """One diagonal hatch per entry colour, for privileged entries' bars."""
    defs = "".join(
        f'<pattern id="hatch-{i}" width="6" height="6" patternUnits="userSpaceOnUse" patternTransform="rotate(45)">'
        f'<rect width="6" height="6" fill="#ffffff"/><rect width="3" height="6" fill="{colour(i)}"/></pattern>'
        for i in range(n)
    )
    return f"<defs>{defs}</defs>"


def _clip(text: str, n: int) -> str:
    return text if len(text) <= n else text[: n - 1] + "…"
