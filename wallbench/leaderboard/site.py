"""The leaderboard as a static site: ``index.html`` (the ranked table, Figure 7, the first-touch
table), one page per entry (``entries/<round>--<code>.html``) and ``board.js``, which sorts and
filters the table. No server and nothing fetched: the CSS is inline, the script is ours, there
are no fonts or CDNs, and the page's Content-Security-Policy forbids loading anything else.

Every piece of user text (names, specs, rounds, task names) is HTML-escaped here; the table's
data is embedded as JSON in a ``<script type="application/json">`` with ``<``, ``>`` and ``&``
written as ``\\u003c``, ``\\u003e``, ``\\u0026`` (so no ``</script>`` in a name ends the tag), and
the script inserts text with ``textContent`` only.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Sequence
from html import escape
from pathlib import Path
from typing import Any
from urllib.parse import quote

from wallbench.errors import ConfigError
from wallbench.leaderboard.entry import Entry, Score
from wallbench.leaderboard.figure import figure7_svg
from wallbench.leaderboard.table import (
    FIRST,
    Column,
    Row,
    board_rows,
    columns,
    fmt_interval,
    fmt_paired,
    pct,
    row_json,
    split_order,
)

STATIC = Path(__file__).parent / "static"
CSP = "default-src 'none'; script-src 'self'; style-src 'unsafe-inline'; img-src 'self' data:; media-src 'self'"
"""What the pages may load: their own script and videos, inline styles; nothing from elsewhere."""


def build_site(entries: Sequence[Entry], out: Path, videos: Path | None = None) -> Path:
    """Write the site for ``entries`` into ``out`` (created; files of the same names are
    overwritten) and return its ``index.html``. With ``videos`` (the rounds folder), each episode
    video of a revealed entry, ``videos/<round>/videos/<code>/<video>``, is copied into the site
    and linked from its entry's page; a listed video that is not there is a :class:`ConfigError`.
    An open round's videos are never published: they show its sealed test episodes."""
    out = Path(out)
    (out / "entries").mkdir(parents=True, exist_ok=True)
    rows = board_rows(entries)
    ranked = [r.entry for r in rows]
    for entry in ranked:
        links = _copy_videos(entry, videos, out) if videos is not None and entry.revealed else {}
        (out / "entries" / f"{entry.key}.html").write_text(entry_page(entry, links), encoding="utf-8")
    shutil.copyfile(STATIC / "board.js", out / "board.js")
    index = out / "index.html"
    index.write_text(index_page(rows), encoding="utf-8")
    return index


# ----------------------------------------------------------------------------- pieces
def script_json(data: Any) -> str:
    """``data`` as JSON safe inside ``<script type="application/json">``: no ``<``, ``>`` or ``&``."""
    text = json.dumps(data, ensure_ascii=False, separators=(",", ":"))
    return text.replace("&", "\\u0026").replace("<", "\\u003c").replace(">", "\\u003e")


def _page(title: str, body: str, script: str = "") -> str:
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f'<meta http-equiv="Content-Security-Policy" content="{CSP}">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        '<link rel="icon" href="data:,">\n'
        f"<title>{escape(title)}</title>\n<style>\n{(STATIC / 'site.css').read_text(encoding='utf-8')}</style>\n"
        f"</head>\n<body>\n{body}\n{script}</body>\n</html>\n"
    )


def _table(headers: Sequence[str], rows: Sequence[Sequence[str]], cls: str = "") -> str:
    """A table of already-escaped header and cell HTML."""
    head = "".join(f"<th>{h}</th>" for h in headers)
    body = "\n".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    return f'<table class="{cls}">\n<thead><tr>{head}</tr></thead>\n<tbody>\n{body}\n</tbody>\n</table>'


def _progress_cell(score: Score | None) -> str:
    if score is None:
        return f'<span class="none">{FIRST}</span>'
    lo, hi = score.progress_ci
    return (
        f'<span title="95 % interval {fmt_interval(score)}, {score.episodes} episodes">{pct(score.progress)} %'
        f' <span class="ci">±{pct((hi - lo) / 2)}</span></span>'
    )


def _label_html(entry: Entry) -> str:
    label = f'<span class="{"name" if entry.revealed else "code"}">{escape(entry.label)}</span>'
    if entry.privileged:
        label += ' <span class="privileged" title="read the simulator: an upper bound">privileged</span>'
    return label


# ----------------------------------------------------------------------------- index.html
def index_page(rows: Sequence[Row]) -> str:
    """The front page: the sortable, filterable table, Figure 7 and the first-touch table."""
    entries = [r.entry for r in rows]
    cols = columns(entries, splits=None)
    meta: list[dict[str, Any]] = [
        {"label": "#", "type": "num"},
        {"label": "Entry", "type": "text"},
        {"label": "Round", "type": "text"},
        *({"label": c.label, "type": "num", "task": c.task, "split": c.split} for c in cols),
        {"label": "Overall", "type": "num"},
        {"label": "vs. above", "type": "num"},
    ]
    head = "".join(
        f'<th data-col="{i}" data-type="{m["type"]}" tabindex="0" scope="col">{escape(m["label"])}</th>'
        for i, m in enumerate(meta)
    )
    body, data_rows = [], []
    for i, row in enumerate(rows):
        e = row.entry
        cells = [
            str(row.rank),
            f'<a href="entries/{quote(e.key)}.html">{_label_html(e)}</a>',
            escape(e.round),
            *(_progress_cell(e.score(c.task, c.split)) for c in cols),
            f"{pct(e.overall)} %",
            escape(fmt_paired(row)),
        ]
        body.append(f'<tr data-row="{i}">' + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
        values = [
            row.rank,
            e.label,
            e.round,
            *(_value(e.score(c.task, c.split)) for c in cols),
            e.overall,
            None if row.vs_above is None else row.vs_above.mean,
        ]
        data_rows.append({"round": e.round, "values": values, "entry": row_json(row)})
    data = {
        "columns": meta,
        "rows": data_rows,
        "tasks": list(dict.fromkeys(c.task for c in cols)),
        "splits": sorted({c.split for c in cols}, key=split_order),
        "rounds": sorted({e.round for e in entries}),
    }
    parts = [
        "<header><h1>wallbench leaderboard</h1>",
        "<p>Blind rounds of the WALL-OSS tasks in MuJoCo. Progress is the mean stage-wise progress, "
        "in per cent, ± the half-width of its 95 % bootstrap interval; overall is the mean over each "
        "task's ID and OOD rows. <em>vs. above</em> is the paired difference with the row ranked above, "
        "in points, on the episodes both ran (same round: same sealed seeds), with its 95 % paired "
        'bootstrap interval and an exact sign test\'s p. <span class="privileged">privileged</span> '
        "entries read the simulator: an upper bound, not a competitor.</p></header>",
        '<section id="table"><h2>Ranking</h2>',
        '<div class="filters">'
        '<label>Task <select id="filter-task"><option value="">all tasks</option></select></label> '
        '<label>Split <select id="filter-split"><option value="">all splits</option></select></label> '
        '<label>Round <select id="filter-round"><option value="">all rounds</option></select></label></div>',
        f'<table id="board" class="board">\n<thead><tr>{head}</tr></thead>\n<tbody>\n'
        + "\n".join(body)
        + "\n</tbody>\n</table>",
        '<p class="hint">Click a column header to sort by it (again: the other way).</p></section>',
        '<section id="figure"><h2>Progress per task (Figure 7 layout)</h2>',
        f'<figure id="figure7">{figure7_svg(entries)}<figcaption>Mean progress per task and entry, ID (left) and '
        "OOD (right), with 95 % intervals as whiskers; hatched bars: privileged entries.</figcaption>"
        "</figure></section>",
    ]
    first_touch = first_touch_table(entries)
    if first_touch:
        parts.append(
            '<section id="first-touch"><h2>First touch (Table 3 layout)</h2>'
            "<p>Reasoning tasks: the share of episodes whose first object touched was the right one.</p>"
            f"{first_touch}</section>"
        )
    script = (
        f'<script type="application/json" id="board-data">{script_json(data)}</script>\n'
        '<script src="board.js"></script>\n'
    )
    return _page("wallbench leaderboard", "\n".join(parts), script)


def _value(score: Score | None) -> float | None:
    return None if score is None else score.progress


def first_touch_table(entries: Sequence[Entry]) -> str:
    """Per reasoning task and split, each entry's first-touch accuracy; "" when no entry has any."""
    keys: dict[tuple[str, str], None] = {}
    for e in entries:
        order = {t: i for i, t in enumerate(e.manifest.tasks)}
        for f in sorted(e.first_touch, key=lambda f: (order[f.task], split_order(f.split))):
            keys[(f.task, f.split)] = None
    if not keys:
        return ""
    cols = [Column(task, split) for task, split in keys]
    rows = []
    for e in entries:
        scores = {(f.task, f.split): f for f in e.first_touch}
        if not scores:
            continue
        cells = [_label_html(e), escape(e.round)]
        for c in cols:
            f = scores.get((c.task, c.split))
            cells.append(
                f'<span title="touched an object in {f.touched} of {f.episodes} episodes">{pct(f.accuracy)} %</span>'
                if f
                else f'<span class="none">{FIRST}</span>'
            )
        rows.append(cells)
    return _table(["Entry", "Round", *(escape(c.label) for c in cols)], rows, "first-touch")


# ----------------------------------------------------------------------------- entry pages
def entry_page(entry: Entry, videos: dict[int, str]) -> str:
    """An entry's page: who (once revealed), the manifest, the runs with their hash-chain heads,
    the score rows, first touch, and every episode with its record hash (and video, by episode
    position in ``entry.episodes``, when ``videos`` has a link for it)."""
    m = entry.manifest
    who = (
        escape(entry.name or "")
        if entry.revealed
        else f"anonymous until the round closes: code <code>{escape(entry.code)}</code>"
    )
    facts = [
        ("Submitter", who),
        ("Code", f"<code>{escape(entry.code)}</code>"),
        ("Round", escape(entry.round)),
        ("Policy", escape(entry.spec) if entry.spec else '<span class="none">not disclosed</span>'),
        ("Privileged", "yes: read the simulator (an upper bound)" if entry.privileged else "no"),
        ("Policy hash", f"<code>{entry.policy_hash}</code>"),
        ("Scored at", escape(entry.scored_at)),
        ("Overall", f"{pct(entry.overall)} %"),
    ]
    manifest = [
        ("Tasks", ", ".join(f"{escape(t)} v{m.task_versions[t]}" for t in m.tasks)),
        ("Splits", escape(", ".join(m.splits))),
        ("Episodes per task and split", str(m.episodes)),
        ("Card hashes", "<br>".join(f"{escape(t)}: <code>{m.card_hashes[t]}</code>" for t in m.tasks)),
        ("wallbench / MuJoCo", f"{escape(m.wallbench)} / {escape(m.mujoco)}"),
        ("Salt commitment", f"<code>{m.salt_commitment}</code>"),
        ("Opened at", escape(m.opened_at)),
        *((key.replace("_", " ").capitalize(), escape(_text(value))) for key, value in m.conditions().items()),
    ]
    runs = [
        [
            f"<code>{r.run_id}</code>",
            escape(", ".join(r.ood_axes)) or "—",
            f"<code>{r.head_chain}</code>",
            str(r.records),
        ]
        for r in entry.runs
    ]
    scores = [
        [
            escape(s.task),
            escape(s.split),
            str(s.episodes),
            f"{pct(s.progress)} % {fmt_interval(s)}",
            f"{pct(s.success)} % [{pct(s.success_ci[0])}, {pct(s.success_ci[1])}]",
        ]
        for s in entry.scores
    ]
    episodes = [
        [
            escape(e.task),
            escape(e.split),
            str(e.index),
            f"{pct(e.progress)} %",
            "yes" if e.success else "no",
            str(e.steps),
            escape(e.failure_kind or "") or "—",
            f"<code>{e.record_sha256}</code>",
            f'<a href="{escape(videos[i])}">video</a>' if i in videos else "—",
        ]
        for i, e in enumerate(entry.episodes)
    ]
    parts = [
        '<p><a href="../index.html">← leaderboard</a></p>',
        f"<h1>{_label_html(entry)} <small>{escape(entry.round)}</small></h1>",
        _facts(facts),
        "<h2>Manifest</h2>",
        _facts(manifest),
        "<h2>Runs</h2>",
        _table(["Run", "OOD axes", "Head of hash chain", "Records"], runs),
        "<h2>Scores</h2>",
        _table(["Task", "Split", "Episodes", "Progress [95 %]", "Success [95 %]"], scores),
    ]
    if entry.first_touch:
        rows = [
            [escape(f.task), escape(f.split), str(f.episodes), str(f.touched), f"{pct(f.accuracy)} %"]
            for f in entry.first_touch
        ]
        parts += ["<h2>First touch</h2>", _table(["Task", "Split", "Episodes", "Touched", "Accuracy"], rows)]
    parts += [
        "<h2>Episodes</h2>",
        _table(
            ["Task", "Split", "#", "Progress", "Success", "Steps", "Failure", "Record SHA-256", "Video"],
            episodes,
            "episodes",
        ),
    ]
    return _page(f"{entry.label} — {entry.round}", "\n".join(parts))


def _text(value: Any) -> str:
    return ", ".join(map(str, value)) if isinstance(value, list) else str(value)


def _facts(pairs: Sequence[tuple[str, str]]) -> str:
    return '<dl class="facts">' + "".join(f"<dt>{escape(k)}</dt><dd>{v}</dd>" for k, v in pairs) + "</dl>"


def _copy_videos(entry: Entry, videos: Path, out: Path) -> dict[int, str]:
    """Copy the entry's videos from ``videos/<round>/videos/<code>/`` (the round folder's own
    layout) into the site; {episode position: link relative to the entry's page}."""
    source = (videos / entry.round / "videos" / entry.code).resolve()
    target = out / "videos" / entry.round / entry.code
    links = {}
    for i, e in enumerate(entry.episodes):
        if e.video is None:
            continue
        src = (source / e.video).resolve()
        if not src.is_relative_to(source):
            raise ConfigError(
                f"entry {entry.key}: episode {e.task} {e.split} #{e.index}: video {e.video!r} leaves {source}"
            )
        if not src.is_file():
            raise ConfigError(
                f"entry {entry.key}: episode {e.task} {e.split} #{e.index}: no video at {src} "
                f"(--videos DIR is the rounds folder: DIR/<round>/videos/<code>/<video>)"
            )
        dst = target / e.video
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src, dst)
        links[i] = "../videos/" + quote(f"{entry.round}/{entry.code}/{e.video}")
    return links
