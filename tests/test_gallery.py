"""The task gallery: per-episode frames, the contact sheet and the Markdown snippet."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from wallbench.tools.gallery import CAMERAS, SPLITS, make_gallery

TASKS = ["PickPlaceCup", "InstructionPickPlace"]
SIZE = 64


@pytest.fixture(scope="module")
def gallery(tmp_path_factory):
    out = tmp_path_factory.mktemp("gallery")
    return out, make_gallery(out, tasks=TASKS, size=SIZE)


def _pixels(path) -> np.ndarray:
    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"))


def test_every_file_is_written(gallery):
    out, files = gallery
    frames = [out / f"{t}_{s}_{c}.png" for t in TASKS for s in SPLITS for c in CAMERAS]
    assert files == [*frames, out / "gallery.png", out / "gallery.md"]
    assert all(f.is_file() for f in files)


def test_frames_are_non_trivial_images_of_the_size(gallery):
    out, _ = gallery
    for task in TASKS:
        for split in SPLITS:
            for camera in CAMERAS:
                pixels = _pixels(out / f"{task}_{split}_{camera}.png")
                assert pixels.shape == (SIZE, SIZE, 3) and pixels.std() > 5


def test_id_and_ood_frames_differ(gallery):
    out, _ = gallery
    for task in TASKS:
        for camera in CAMERAS:
            id_frame = _pixels(out / f"{task}_id_{camera}.png").astype(int)
            ood_frame = _pixels(out / f"{task}_ood_{camera}.png").astype(int)
            assert np.abs(id_frame - ood_frame).mean() > 5


def test_the_contact_sheet_holds_a_row_per_task(gallery):
    out, _ = gallery
    sheet = _pixels(out / "gallery.png")
    assert sheet.shape[1] >= 4 * SIZE and sheet.shape[0] >= len(TASKS) * SIZE and sheet.std() > 5
    # the first frame is pasted whole somewhere in the sheet's first row of cells
    face = _pixels(out / f"{TASKS[0]}_id_face.png")
    rows = [y for y in range(sheet.shape[0] - SIZE) if np.array_equal(sheet[y, 4 : 4 + SIZE], face[0])]
    assert any(np.array_equal(sheet[y : y + SIZE, 4 : 4 + SIZE], face) for y in rows)


def test_markdown_references_every_file_and_instruction(gallery):
    out, files = gallery
    text = (out / "gallery.md").read_text(encoding="utf-8")
    for f in files[:-1]:
        assert f"({f.name})" in text
    for task in TASKS:
        assert f"| {task} |" in text
    rows = [line for line in text.splitlines() if line.startswith(f"| {TASKS[0]} |")]
    assert len(rows) == 1 and rows[0].count("<br>") == 2  # an instruction caption per episode
    assert "OOD axes:" in rows[0]


def test_link_prefix_points_the_snippet_elsewhere(tmp_path):
    files = make_gallery(tmp_path, tasks=TASKS[:1], size=32, link_prefix="docs/gallery/")
    text = files[-1].read_text(encoding="utf-8")
    assert f"(docs/gallery/{files[0].name})" in text and "(docs/gallery/gallery.png)" in text
