"""``wallbench vqa generate|answer|score|run`` and ``wallbench serve-vqa``: the embodied VQA benchmark."""

from __future__ import annotations

import time
from pathlib import Path

import typer

from wallbench.cli.common import app, console, names, setup_rendering, task_list

vqa_app = typer.Typer(
    help="The embodied VQA benchmark: questions from the task scenes (object grounding, scene captioning, "
    "action planning, progress, spatial relations, counting), answers scored against the simulator's truth.",
    no_args_is_help=True,
)
app.add_typer(vqa_app, name="vqa")

MODEL_HELP = (
    "oracle (the simulator's truth: checks the scorer), blind (the most common answer per question type, "
    "without the image: the floor), package.module:Class (in-process; answer(request) -> str), "
    "openai:URL#MODEL (any OpenAI-compatible chat endpoint with image input; key from OPENAI_API_KEY), or "
    "baseline:RUN (a wallx checkpoint trained with embodied VQA: its curriculum presets)."
)


def _questions(data: Path):
    from wallbench.errors import ConfigError
    from wallbench.vqa.dataset import read_questions

    try:
        return read_questions(data)
    except ConfigError as exc:
        raise typer.BadParameter(str(exc), param_hint="--data") from None


def _model(spec: str, data: Path):
    from wallbench.errors import ConfigError
    from wallbench.vqa.models import load_model

    try:
        return load_model(spec, data)
    except ConfigError as exc:
        raise typer.BadParameter(str(exc), param_hint="MODEL") from None


@vqa_app.command("generate")
def generate_cmd(
    out: Path = typer.Option(..., "--out", help="Dataset folder (resumable: episodes already written are kept)."),
    tasks: str = typer.Option("all", help="Comma-separated task ids, or 'all'."),
    splits: str = typer.Option("id,ood", help="Comma-separated splits: id, ood."),
    frames: int = typer.Option(40, help="Frames per task and split (4 per expert episode)."),
    seed: int = typer.Option(0, help="Dataset seed: which times and questions are drawn."),
    image_size: int = typer.Option(224, help="Camera image side (px); coordinates are pixels of it."),
    seed_stream: str = typer.Option(
        "vqa", help="Initial states: vqa (the benchmark's) or train (the demonstrations': for training on VQA)."
    ),
    workers: int = typer.Option(1, help="Worker processes (one expert episode each at a time)."),
) -> None:
    """Sample frames from expert episodes of each task and split and write the questions with their
    truth (JSONL + PNG; loadable with Hugging Face datasets: load_dataset("json", data_files=DIR/questions.jsonl))."""
    setup_rendering()
    from wallbench.vqa.generate import GenerateConfig, generate

    if frames < 1:
        raise typer.BadParameter("at least 1 frame per task and split", param_hint="--frames")
    if seed_stream not in ("vqa", "train"):
        raise typer.BadParameter(f"{seed_stream!r}: vqa or train", param_hint="--seed-stream")
    chosen_splits = tuple(names(splits))
    bad = [s for s in chosen_splits if s not in ("id", "ood")]
    if bad or not chosen_splits:
        raise typer.BadParameter(f"splits are id and ood, got {splits!r}", param_hint="--splits")
    config = GenerateConfig(tuple(task_list(tasks)), chosen_splits, frames, seed, image_size, seed_stream)
    start = time.monotonic()

    def progress(task: str, split: str, index: int, n: int) -> None:
        console.print(f"{task} {split} episode {index}: {n} questions ({time.monotonic() - start:.0f} s)")

    from wallbench.errors import ConfigError

    try:
        manifest = generate(config, out, workers=workers, progress=progress)
    except ConfigError as exc:
        raise typer.BadParameter(str(exc), param_hint="--out") from None
    counts = manifest["counts"]
    console.print(
        f"wrote {counts['questions']} questions on {counts['frames']} frames to {out} "
        f"({', '.join(f'{k} {v}' for k, v in counts.items() if k not in ('questions', 'frames'))}) "
        f"in {time.monotonic() - start:.0f} s"
    )


@vqa_app.command("answer")
def answer_cmd(
    model: str = typer.Argument(..., metavar="MODEL", help=MODEL_HELP),
    data: Path = typer.Option(..., "--data", help="The dataset folder (wallbench vqa generate)."),
    out: Path = typer.Option(..., "--out", help="Answers JSONL (resumable: questions answered there are skipped)."),
    workers: int = typer.Option(1, help="Questions asked at once (threads)."),
) -> None:
    """Ask a model every question of the dataset; one JSONL row per answer."""
    _answer_into(model, data, out, workers)


def _answer_into(model: str, data: Path, out: Path, workers: int) -> None:
    """Ask ``model`` the dataset's questions not yet answered in ``out`` (a bad answers file is a
    usage error on ``--out``)."""
    from wallbench.errors import ConfigError
    from wallbench.vqa.models import answer_all

    questions = _questions(data)
    chosen = _model(model, data)
    try:
        n = answer_all(chosen, questions, data, out, workers=workers)
    except ConfigError as exc:
        raise typer.BadParameter(str(exc), param_hint="--out") from None
    console.print(f"{n} answers from {chosen.name} appended to {out} ({len(questions)} questions)")


def _score_and_report(data: Path, answers_path: Path, json_out: Path | None, html_out: Path | None) -> None:
    from wallbench.errors import ConfigError
    from wallbench.vqa.dataset import iter_answers
    from wallbench.vqa.report import print_table, write_html, write_json
    from wallbench.vqa.score import score_answers

    questions = _questions(data)
    try:
        answers = dict(iter_answers(answers_path))
    except (ConfigError, OSError, ValueError) as exc:
        raise typer.BadParameter(str(exc), param_hint="--answers") from None
    report = score_answers(questions, answers, data)
    print_table(report, console)
    if json_out:
        console.print(f"JSON: {write_json(report, json_out)}")
    if html_out:
        console.print(f"HTML: {write_html(report, questions, answers, data, html_out)}")


@vqa_app.command("score")
def score_cmd(
    data: Path = typer.Option(..., "--data", help="The dataset folder."),
    answers: Path = typer.Option(..., "--answers", help="Answers JSONL (wallbench vqa answer)."),
    json_out: Path = typer.Option(None, "--json", help="Write the report's JSON here."),
    html_out: Path = typer.Option(
        None, "--html", help="Write the HTML report (example frames with answers drawn) here."
    ),
) -> None:
    """Score answers against the truth (no language-model judge): per task, split and question
    type, with 95 % bootstrap intervals."""
    _score_and_report(data, answers, json_out, html_out)


@vqa_app.command("report")
def report_cmd(
    data: Path = typer.Option(..., "--data", help="The dataset folder."),
    answers: Path = typer.Option(..., "--answers", help="Answers JSONL (wallbench vqa answer)."),
    out: Path = typer.Option(..., "--out", help="Folder for report.json and report.html."),
) -> None:
    """Score answers and write the report: the terminal table, report.json and report.html (per task,
    split and type with intervals; example frames with the answer's point or box drawn in red and the
    truth in green)."""
    out.mkdir(parents=True, exist_ok=True)
    _score_and_report(data, answers, out / "report.json", out / "report.html")


@vqa_app.command("run")
def run_cmd(
    model: str = typer.Argument(..., metavar="MODEL", help=MODEL_HELP),
    data: Path = typer.Option(..., "--data", help="The dataset folder."),
    out: Path = typer.Option(..., "--out", help="Folder for answers.jsonl, report.json and report.html (resumable)."),
    workers: int = typer.Option(1, help="Questions asked at once (threads)."),
) -> None:
    """answer + score: ask the model, then write the report next to its answers."""
    out.mkdir(parents=True, exist_ok=True)
    _answer_into(model, data, out / "answers.jsonl", workers)
    _score_and_report(data, out / "answers.jsonl", out / "report.json", out / "report.html")


@app.command("serve-vqa")
def serve_vqa_cmd(
    model: str = typer.Argument(..., metavar="MODEL", help=MODEL_HELP),
    data: Path = typer.Option(None, "--data", help="The dataset folder (oracle and blind answer from it)."),
    host: str = typer.Option("127.0.0.1", help="Interface to listen on (no authentication: keep it on loopback)."),
    port: int = typer.Option(8000, help="TCP port (0: any free port, printed at start)."),
) -> None:
    """Serve a VQA model as an OpenAI-compatible chat-completions endpoint (POST /v1/chat/completions,
    GET /v1/models, GET /healthz); images as data: URLs."""
    from wallbench.vqa.server import serve_vqa

    chosen = _model(model, data)
    server = serve_vqa(chosen, host, port)
    console.print(f"serving {chosen.name} at {server.url} (Ctrl-C stops)")
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
