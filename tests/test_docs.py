"""The testing documents (``wallbench docs``): generated from the real cards, every section, stage,
weight, OOD axis, step limit and card hash in place; the HTML escaped; the example frames rendered;
the command, for a task and for an unknown one."""

from __future__ import annotations

import hashlib
import html
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import TASKS
from PIL import Image
from typer.testing import CliRunner

import wallbench.cli  # noqa: F401  (registers the commands)
from wallbench.cli.common import app
from wallbench.engine.cardio import load_toml
from wallbench.engine.predicates import PREDICATES
from wallbench.engine.spec import load_task
from wallbench.seeding import episode_seed
from wallbench.tools.testing_docs import (
    EXAMPLE_EPISODES,
    PHRASES,
    card_notes,
    inline_html,
    markdown_to_html,
    md,
    num,
    write_docs,
)

SECTIONS = (
    "1. The task",
    "2. Environment set-up",
    "3. Initial-state distribution",
    "4. Instructions",
    "5. Rubric",
    "6. Example head-camera frames",
    "7. Scoring and records",
)
IMAGE_TASK = "PickPlaceCup"
SIZE = 256


@pytest.fixture(scope="module")
def documents(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("docs")
    write_docs(TASKS, out, images=False)
    return out


@pytest.mark.parametrize("task", TASKS)
def test_document_holds_what_the_card_says(documents, task):
    spec = load_task(task)
    raw = load_toml(spec.path)
    text = (documents / f"{task}.md").read_text(encoding="utf-8")
    for section in SECTIONS:
        assert f"\n## {section}\n" in text, section
    assert hashlib.sha256(Path(spec.path).read_bytes()).hexdigest() == spec.fingerprint
    assert f"SHA-256 `{spec.fingerprint}`" in text
    assert f"`{spec.gym_id}`" in text and f"task version **{raw['task']['version']}**" in text
    assert f"**Step limit**: {raw['task']['max_episode_steps']} control steps" in text
    weights = [float(stage.get("weight", 1.0)) for stage in raw["rubric"]]
    for i, (stage, weight) in enumerate(zip(raw["rubric"], weights)):
        assert f"### Stage {i}: `{stage['name']}` (weight {num(weight)})" in text
        assert f"| {i} | `{stage['name']}` | {num(weight)} |" in text
    total = re.search(r"Total weight \(every stage applicable\): \*\*([0-9.]+)\*\*", text)
    assert total and float(total.group(1)) == pytest.approx(sum(weights))
    shares = [float(s) for s in re.findall(r"^\| \d+ \| `[^`]+` \| [0-9.]+ \| ([0-9.]+) % \|", text, re.M)]
    assert len(shares) == len(weights) and sum(shares) == pytest.approx(100.0, abs=0.2)
    ood_axes = [name for name, axis in raw["axes"].items() if "ood" in axis]
    assert ood_axes and set(ood_axes) == set(spec.ood_axes)
    for axis in ood_axes:
        assert f"### Axis `{axis}` (an OOD axis)" in text
    for axis in raw["axes"]:
        assert f"### Axis `{axis}`" in text
    for template in raw["axes"]["instruction"]["id"] + raw["axes"]["instruction"].get("ood", []):
        assert f"- {md(template)}\n" in text
    assert f"| 0 | {episode_seed(task, 'id', 0)} | {episode_seed(task, 'ood', 0)} |" in text
    assert "Not rendered (made with `--no-images`)" in text
    page = (documents / f"{task}.html").read_text(encoding="utf-8")
    assert spec.fingerprint in page and page.startswith("<!DOCTYPE html>")
    assert not any(tag in page for tag in ("<script", "<link", 'src="http'))  # self-contained
    index = (documents / "index.md").read_text(encoding="utf-8")
    assert f"[{task}]({task}.md)" in index


def test_every_predicate_is_put_in_words():
    assert set(PHRASES) == set(PREDICATES)


def test_html_escapes_card_text():
    value = 'a <b>cup</b> & "plate" | 5 * 2 _x_ `q` [l](u) \\ #'
    page = markdown_to_html(
        f"# T\n\n| key | value |\n|---|---|\n| k | {md(value)} |\n\n{md(value)}\n\n- {md(value)}\n", "<t>"
    )
    assert page.count(html.escape(value)) == 3
    assert "<b>" not in page and "&lt;b&gt;cup&lt;/b&gt;" in page
    assert "<title>&lt;t&gt;</title>" in page
    assert inline_html("`x<y` **b&c** *e* [d](Doc.md)") == (
        '<code>x&lt;y</code> <strong>b&amp;c</strong> <em>e</em> <a href="Doc.html">d</a>'
    )


def test_card_notes_read_the_comments():
    notes = card_notes(
        '# Title\n#\n# more\n\n[task]\nid = "A#B"  # the id\ntext = """\n# not a comment\n"""\n'
        '# --- props\n[objects.cup]   # a cup\nkind = "mesh"\n\n[[rubric]]\n# first\nname = "a"\n'
        'list = [\n  1, # inside\n]\n[[rubric]]\nname = "b"  # second\n'
    )
    assert notes.preamble == "Title more"
    assert notes.key("task.id") == "the id" and notes.table("objects.cup") == "props a cup"
    assert notes.table("rubric[0]") == "first" and notes.key("rubric[1].name") == "second"
    assert "not a comment" not in str(notes) and "inside" not in str(notes)


def test_a_changed_card_changes_its_document(tmp_path):
    card = Path(load_task(IMAGE_TASK).path).read_text(encoding="utf-8")
    changed = card.replace("weight = 2.0", "weight = 3.0").replace(
        '"Place the plate at the center', '"Plate <here> & cup, then: place the plate at the center'
    )
    assert changed.count("weight = 3.0") == 1 and "<here>" in changed
    path = tmp_path / "pick_place_cup.toml"
    path.write_text(changed, encoding="utf-8")
    spec = load_task(path)
    write_docs([spec], tmp_path / "out", images=False)
    text = (tmp_path / "out" / f"{IMAGE_TASK}.md").read_text(encoding="utf-8")
    assert spec.fingerprint in text and load_task(IMAGE_TASK).fingerprint not in text
    assert "Total weight (every stage applicable): **6**" in text and "(weight 3)" in text
    page = (tmp_path / "out" / f"{IMAGE_TASK}.html").read_text(encoding="utf-8")
    assert "Plate &lt;here&gt; &amp; cup" in page and "<here>" not in page


def _pixels(path: Path) -> np.ndarray:
    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"))


def test_frames_are_rendered_and_linked(tmp_path):
    files = write_docs([IMAGE_TASK], tmp_path, image_size=SIZE)
    names = [f"{IMAGE_TASK}_{split}_{i}.png" for split in ("id", "ood") for i in EXAMPLE_EPISODES]
    assert [f.name for f in files[: len(names)]] == names
    frames = {name: _pixels(tmp_path / name) for name in names}
    for name, pixels in frames.items():
        assert pixels.shape == (SIZE, SIZE, 3) and pixels.std() > 5, name
    for i in EXAMPLE_EPISODES:
        id_frame, ood_frame = frames[f"{IMAGE_TASK}_id_{i}.png"], frames[f"{IMAGE_TASK}_ood_{i}.png"]
        assert np.abs(id_frame.astype(int) - ood_frame.astype(int)).mean() > 3
    text = (tmp_path / f"{IMAGE_TASK}.md").read_text(encoding="utf-8")
    for name in names:
        assert f"]({name})" in text
    page = (tmp_path / f"{IMAGE_TASK}.html").read_text(encoding="utf-8")
    assert page.count('<img src="data:image/png;base64,') == len(names)


def _plain(output: str) -> str:
    return " ".join(re.sub(r"[│╭╮╰╯─]", " ", output).split())


def test_command_writes_one_task_and_refuses_an_unknown_one(tmp_path):
    runner = CliRunner()
    result = runner.invoke(app, ["docs", "SetTable", "--out", str(tmp_path), "--no-images"])
    assert result.exit_code == 0, result.output
    assert {p.name for p in tmp_path.iterdir()} == {"SetTable.md", "SetTable.html", "index.md", "index.html"}
    result = runner.invoke(app, ["docs", "NoSuchTask", "--out", str(tmp_path / "x"), "--no-images"])
    assert result.exit_code == 2
    message = _plain(result.output)
    assert "unknown task 'NoSuchTask'" in message
    assert all(task in message for task in TASKS)
    assert not (tmp_path / "x").exists()
