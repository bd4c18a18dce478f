"""A picture of every task: the head camera and the overview camera of one ID and one OOD episode.

    from wallbench.tools.gallery import make_gallery
    make_gallery(Path("docs/gallery"), size=256)

For each task and split, ``WallbenchEnv(task, split=split, obs_mode="rgb", cameras=("face_view",
"overview"))`` is reset at the episode seed of ``wallbench.seeding.episode_seed(task, split,
seed)`` (the same initial state an evaluation's episode ``seed`` starts from) and its two frames
are saved as ``<task>_<split>_face.png`` and ``<task>_<split>_overview.png``. ``gallery.png`` is a
contact sheet of them all (a row per task; columns ID head, ID overview, OOD head, OOD overview)
and ``gallery.md`` a Markdown table of the same images, each episode captioned with its
instruction, for a README to include.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

SPLITS: tuple[str, ...] = ("id", "ood")
CAMERAS: dict[str, str] = {"face": "face_view", "overview": "overview"}
"""File suffix -> camera name (``face_view`` is the head camera; ``overview`` is an extra camera)."""
COLUMN_TITLES: tuple[str, ...] = ("ID head", "ID overview", "OOD head", "OOD overview")
PAD = 4
"""Pixels between and around the contact sheet's cells."""


@dataclass(frozen=True)
class Shot:
    """One task's episode in one split: its frames (camera suffix -> file) and what it was told."""

    task: str
    split: str
    seed: int
    instruction: str
    ood_axes: tuple[str, ...]
    files: dict[str, Path]


def capture(task: str, split: str, out: Path, size: int = 256, seed: int = 0, preset: str = "fast") -> Shot:
    """Reset ``task`` in ``split`` at episode index ``seed`` and save its head and overview frames
    (``size`` x ``size`` pixels) as PNGs in ``out``."""
    from wallbench.env import WallbenchEnv
    from wallbench.seeding import episode_seed

    env = WallbenchEnv(
        task, split=split, obs_mode="rgb", cameras=tuple(CAMERAS.values()), image_size=size, render_preset=preset
    )
    try:
        episode = episode_seed(task, split, seed)
        obs, info = env.reset(seed=episode)
    finally:
        env.close()
    files = {}
    for suffix, camera in CAMERAS.items():
        path = out / f"{task}_{split}_{suffix}.png"
        Image.fromarray(np.asarray(obs["images"][camera], dtype=np.uint8)).save(path)
        files[suffix] = path
    return Shot(task, split, episode, str(obs["instruction"]), tuple(info["ood_axes"]), files)


def _font(px: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    """Pillow's built-in font at about ``px`` pixels (its bitmap font where FreeType is missing)."""
    try:
        return ImageFont.load_default(px)
    except (TypeError, OSError):
        return ImageFont.load_default()


def _clip(draw: ImageDraw.ImageDraw, text: str, font, width: int) -> str:
    """``text`` cut (with an ellipsis) to fit ``width`` pixels."""
    if draw.textlength(text, font=font) <= width:
        return text
    while text and draw.textlength(text + "...", font=font) > width:
        text = text[:-1]
    return text + "..."


def contact_sheet(shots: dict[tuple[str, str], Shot], tasks: Sequence[str], size: int, path: Path) -> Path:
    """Save the grid of :func:`capture`'s frames: a titled row per task, four columns (ID head, ID
    overview, OOD head, OOD overview), cells of ``size`` pixels, labels scaled with ``size``."""
    font_px = max(8, min(16, size // 8))
    font = _font(font_px)
    line = font_px * 5 // 4 + PAD  # a line of text with its descenders
    width = len(COLUMN_TITLES) * (size + PAD) + PAD
    height = line + PAD + len(tasks) * (line + size + PAD)
    sheet = Image.new("RGB", (width, height), "white")
    draw = ImageDraw.Draw(sheet)
    for col, title in enumerate(COLUMN_TITLES):
        draw.text((PAD + col * (size + PAD), PAD), _clip(draw, title, font, size), fill="black", font=font)
    y = line + PAD
    for task in tasks:
        draw.text((PAD, y), _clip(draw, task, font, width - 2 * PAD), fill=(60, 60, 60), font=font)
        y += line
        cells = [shots[task, split].files[suffix] for split in SPLITS for suffix in CAMERAS]
        for col, file in enumerate(cells):
            with Image.open(file) as frame:
                sheet.paste(frame.convert("RGB"), (PAD + col * (size + PAD), y))
        y += size + PAD
    sheet.save(path)
    return path


def _md_text(text: str) -> str:
    """Plain text safe inside a Markdown table cell."""
    text = " ".join(text.split())
    for ch in "\\`*_[]<>|":
        text = text.replace(ch, "\\" + ch)
    return text


def _md_cell(shot: Shot, prefix: str) -> str:
    label = shot.split.upper()
    images = " ".join(f"![{shot.task} {label} {suffix}]({prefix}{file.name})" for suffix, file in shot.files.items())
    axes = f" (OOD axes: {', '.join(shot.ood_axes)})" if shot.ood_axes else ""
    return f'{images}<br>"{_md_text(shot.instruction)}"{axes}'


def markdown(shots: dict[tuple[str, str], Shot], tasks: Sequence[str], sheet: Path, prefix: str = "") -> str:
    """The gallery as a Markdown snippet: the contact sheet, then a table (a row per task; ID and
    OOD columns, each with the head and overview images and the episode's instruction). Images
    are linked as ``prefix`` + file name: relative to the snippet's folder when ``prefix`` is ""."""
    lines = [
        f"![Every task's head and overview cameras, ID and OOD]({prefix}{sheet.name})",
        "",
        "| Task | ID (head, overview) | OOD (head, overview) |",
        "| --- | --- | --- |",
    ]
    for task in tasks:
        cells = " | ".join(_md_cell(shots[task, split], prefix) for split in SPLITS)
        lines.append(f"| {task} | {cells} |")
    return "\n".join(lines) + "\n"


def make_gallery(
    out: Path,
    tasks: Sequence[str] | None = None,
    size: int = 256,
    seed: int = 0,
    preset: str = "fast",
    link_prefix: str = "",
) -> list[Path]:
    """Render every task's ID and OOD episode ``seed`` and write the gallery into ``out``.

    ``tasks`` defaults to every task of ``wallbench.registry.task_table()``; ``size`` is the side
    of each frame in pixels; ``preset`` the render preset (``fast`` or ``quality``);
    ``link_prefix`` is put before each file name in ``gallery.md`` (e.g. ``"docs/gallery/"`` for a
    README one folder up). Returns the files written: two PNGs per task and split, then
    ``gallery.png`` and ``gallery.md``."""
    if tasks is None:
        from wallbench.registry import task_table

        tasks = [row["task"] for row in task_table()]
    tasks = list(tasks)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    shots = {(task, split): capture(task, split, out, size, seed, preset) for task in tasks for split in SPLITS}
    sheet = contact_sheet(shots, tasks, size, out / "gallery.png")
    md = out / "gallery.md"
    md.write_text(markdown(shots, tasks, sheet, link_prefix), encoding="utf-8")
    frames = [file for task in tasks for split in SPLITS for file in shots[task, split].files.values()]
    return [*frames, sheet, md]
