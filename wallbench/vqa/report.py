"""A scored VQA run for people: a terminal table (:func:`print_table`), the JSON of the report
(:func:`write_json`) and a self-contained HTML page (:func:`write_html`): the tables and, per
question type, example frames with the model's answer drawn in red and the truth in green.
"""

from __future__ import annotations

import base64
import html
import io
import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw
from rich.console import Console
from rich.table import Table

from wallbench.vqa.answers import parse_box, parse_point
from wallbench.vqa.dataset import Question
from wallbench.vqa.score import (
    LOWER_IS_BETTER,
    METRICS,
    GroupScore,
    MetricSummary,
    QuestionScore,
    ScoreReport,
    image_path,
    load_mask,
)

ANSWER_RGB = (230, 30, 30)
TRUTH_RGB = (40, 220, 60)
SHORT_NAMES = {"grounding_point": "point", "grounding_box": "box", "planning": "plan", "counting": "count"}
"""Column headers of the per-task table (the terminal is narrow)."""
ALL = "all"
"""What the tables print for the task and split of a per-type row (every task and split)."""


def _fmt(m: MetricSummary, ci: bool = True) -> str:
    if m.mean is None:
        return "—"
    if not ci or m.ci95 is None:
        return f"{m.mean:.3f}"
    return f"{m.mean:.3f} [{m.ci95[0]:.3f}, {m.ci95[1]:.3f}]"


def _rows(report: ScoreReport) -> list[GroupScore]:  # the HTML page's table
    """Per type: its (task, split) groups, then the type over everything."""
    out: list[GroupScore] = []
    for t in report.types:
        out.extend(g for g in report.groups if g.type == t.type)
        out.append(t)
    return out


def print_table(report: ScoreReport, console: Console) -> None:
    """Two tables: per question type over everything (its main metric with the 95 % bootstrap
    interval, unreadable and missing answers), then per task and split (each type's main metric)."""
    overall = Table(title="VQA scores per question type", show_lines=False)
    for col, justify in (
        ("type", "left"),
        ("n", "right"),
        ("metric", "left"),
        ("score [95% CI]", "right"),
        ("invalid", "right"),
        ("missing", "right"),
    ):
        overall.add_column(col, justify=justify, no_wrap=True)  # type: ignore[arg-type]
    for t in report.types:
        overall.add_row(t.type, str(t.n), t.main_metric, _fmt(t.main), str(t.invalid), str(t.missing))
    console.print(overall)
    types = [t.type for t in report.types]
    per_task = Table(title="main metric per task and split", show_lines=False)
    per_task.add_column("task", no_wrap=True)
    per_task.add_column("split", no_wrap=True)
    for t in types:
        per_task.add_column(SHORT_NAMES.get(t, t), justify="right", no_wrap=True)
    cells: dict[tuple[str, str], dict[str, str]] = {}
    for g in report.groups:
        mean = g.main.mean
        cells.setdefault((g.task or ALL, g.split or ALL), {})[g.type] = "—" if mean is None else f"{mean:.2f}"
    for (task, split), row in sorted(cells.items()):
        per_task.add_row(task, split, *(row.get(t, "") for t in types))
    console.print(per_task)


def write_json(report: ScoreReport, path: Path) -> Path:
    """The report's JSON (:meth:`ScoreReport.to_json`) at ``path`` (folders made)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report.to_json(), indent=2, sort_keys=True) + "\n")
    return path


# ---------------------------------------------------------------- HTML

_CSS = """
body { font-family: system-ui, sans-serif; margin: 1.5em; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th:first-child, td:first-child, th:nth-child(2), td:nth-child(2) { text-align: left; }
tr.overall td { font-weight: bold; background: #f4f4f4; }
.examples { display: flex; flex-wrap: wrap; gap: 1em; }
figure { margin: 0; border: 1px solid #ddd; padding: 0.5em; max-width: 420px; }
figure img { width: 400px; image-rendering: pixelated; }
dt { font-weight: bold; margin-top: 0.3em; }
dd { margin: 0 0 0 0.8em; white-space: pre-wrap; word-break: break-word; }
.legend { font-size: 0.9em; }
.answer { color: rgb(230, 30, 30); } .truth { color: rgb(30, 160, 50); }
"""


def _png_data_url(img: Image.Image) -> str:
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _outline(mask: np.ndarray) -> np.ndarray:
    """The mask's boundary pixels (on the mask, with a 4-neighbour off it or off the image)."""
    padded = np.pad(mask, 1, constant_values=False)
    interior = padded[:-2, 1:-1] & padded[2:, 1:-1] & padded[1:-1, :-2] & padded[1:-1, 2:]
    return mask & ~interior


def draw_example(q: Question, answer: str | None, root: Path) -> Image.Image | None:
    """The question's image with, for grounding questions, the truth (its mask outline and box)
    in green and the answer (its point or box) in red; None when the image is not there."""
    path = image_path(root, q)
    if not path.is_file():
        return None
    with Image.open(path) as src:
        img = src.convert("RGB")
    if q.type not in ("grounding_point", "grounding_box"):
        return img
    if "mask" in q.truth and (Path(root) / str(q.truth["mask"])).is_file():
        mask = load_mask(root, q)
        if mask.shape == (img.height, img.width):
            arr = np.asarray(img).copy()
            arr[_outline(mask)] = TRUTH_RGB
            img = Image.fromarray(arr)
    draw = ImageDraw.Draw(img)
    if "box" in q.truth:
        draw.rectangle([float(v) for v in q.truth["box"]], outline=TRUTH_RGB, width=1)
    if answer is not None:
        box = parse_box(answer)
        point = parse_point(answer)
        if q.type == "grounding_box" and box is not None:
            draw.rectangle(list(box), outline=ANSWER_RGB, width=1)
        elif point is not None:
            x, y = point
            r = max(2, min(img.size) // 60)
            draw.ellipse([x - r, y - r, x + r, y + r], outline=ANSWER_RGB, width=1)
            draw.line([x - 2 * r, y, x + 2 * r, y], fill=ANSWER_RGB)
            draw.line([x, y - 2 * r, x, y + 2 * r], fill=ANSWER_RGB)
    return img


def _truth_text(q: Question) -> str:
    t = q.truth
    if q.type in ("grounding_point", "grounding_box"):
        vf = t.get("visible_fraction")
        return f"{t.get('object')}: box {list(t.get('box', []))}" + (
            f", {float(vf):.2f} visible" if vf is not None else ""
        )
    if q.type == "caption":
        lines = []
        for o in t.get("objects", []):
            state = o.get("state") or []
            state = state if isinstance(state, str) else ", ".join(map(str, state))
            vf = o.get("visible_fraction")
            lines.append(
                f"{o.get('color') or ''} {o.get('name') or o.get('category')} ({o.get('category')}"
                + (f"; {state}" if state else "")
                + (f"; {float(vf):.2f} visible" if vf is not None else "")
                + ")"
            )
        if t.get("scene"):
            lines.append("in play: " + ", ".join(map(str, t["scene"])))
        held = {k: v for k, v in (t.get("held") or {}).items() if v}
        if held:
            lines.append("held: " + ", ".join(f"{k}: {v}" for k, v in held.items()))
        return "\n".join(s.strip() for s in lines)
    if q.type == "planning":
        alts = [str(a.get("subtask")) for a in t.get("acceptable", []) if a.get("subtask") != t.get("subtask")]
        return str(t.get("subtask")) + ("".join(f"\nor: {a}" for a in alts) if alts else "")
    text = str(t.get("answer"))
    if t.get("choices"):
        text += "\nchoices: " + " | ".join(map(str, t["choices"]))
    return text


def _score_text(s: QuestionScore) -> str:
    parts = [f"{k} = {v:.3f}" if v is not None else f"{k} = —" for k, v in s.metrics.items()]
    flags = [f for f, on in (("invalid", s.invalid), ("missing", s.missing)) if on]
    extra = []
    for key in ("reason", "hallucinated", "missed", "closest"):
        if s.detail.get(key):
            value = s.detail[key]
            extra.append(f"{key}: {', '.join(map(str, value)) if isinstance(value, list) else value}")
    return "\n".join([", ".join(parts)] + ([" ".join(flags)] if flags else []) + extra)


def _metric_table(groups: Sequence[GroupScore], type: str) -> str:
    names = METRICS[type]
    head = "".join(f"<th>{html.escape(n)}{' (lower is better)' if n in LOWER_IS_BETTER else ''}</th>" for n in names)
    rows = []
    for g in groups:
        cells = "".join(
            f"<td>{html.escape(_fmt(g.metrics[n]))}<br><small>n={g.metrics[n].n}</small></td>" for n in names
        )
        cls = ' class="overall"' if g.task is None else ""
        rows.append(
            f"<tr{cls}><td>{html.escape(g.task or ALL)}</td><td>{html.escape(g.split or ALL)}</td>"
            f"<td>{g.n}</td><td>{g.invalid}</td><td>{g.missing}</td>{cells}</tr>"
        )
    return (
        "<table><thead><tr><th>task</th><th>split</th><th>n</th><th>invalid</th><th>missing</th>"
        f"{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"
    )


def write_html(
    report: ScoreReport,
    questions: Iterable[Question],
    answers: Mapping[str, str],
    root: Path,
    path: Path,
    examples_per_type: int = 4,
) -> Path:
    """A self-contained HTML page at ``path``: per question type the metric table (95 % bootstrap
    intervals) and the first ``examples_per_type`` questions of that type, each with its frame
    (answer drawn in red, truth in green), prompt, answer, truth and score. Images are inlined as
    base64 PNGs, every text is escaped, nothing is loaded from elsewhere."""
    path = Path(path)
    root = Path(root)
    scores = {s.id: s for s in report.questions}
    by_type: dict[str, list[Question]] = {}
    for q in questions:
        by_type.setdefault(q.type, []).append(q)

    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        "<title>wallbench VQA scores</title>",
        f"<style>{_CSS}</style></head><body>",
        "<h1>wallbench VQA scores</h1>",
        f"<p>{len(report.questions)} questions; 95 % percentile-bootstrap intervals of the mean "
        f"({report.resamples} resamples, seed {report.seed}); {report.extra_answers} answers to no question.</p>",
        "<p class='legend'>Frames: <span class='answer'>the answer in red</span>, "
        "<span class='truth'>the truth (box and mask outline) in green</span>.</p>",
    ]
    for overall in report.types:
        t = overall.type
        parts.append(f"<h2>{html.escape(t)}</h2>")
        parts.append(_metric_table([*(g for g in report.groups if g.type == t), overall], t))
        examples = [q for q in by_type.get(t, []) if q.id in scores][: max(0, examples_per_type)]
        if not examples:
            continue
        parts.append("<div class='examples'>")
        for q in examples:
            answer = answers.get(q.id)
            img = draw_example(q, answer, root)
            picture = (
                f"<img alt='{html.escape(q.id, quote=True)}' src='{_png_data_url(img)}'>"
                if img is not None
                else f"<p><em>image not found: {html.escape(str(image_path(root, q)))}</em></p>"
            )
            fields = (
                ("question", f"{q.id} ({q.task}, {q.split}, step {q.step}, {q.camera})"),
                ("prompt", q.prompt),
                ("answer", answer if answer is not None else "(no answer)"),
                ("truth", _truth_text(q)),
                ("score", _score_text(scores[q.id])),
            )
            dl = "".join(f"<dt>{html.escape(k)}</dt><dd>{html.escape(str(v))}</dd>" for k, v in fields)
            parts.append(f"<figure>{picture}<figcaption><dl>{dl}</dl></figcaption></figure>")
        parts.append("</div>")
    parts.append("</body></html>")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
