"""``wallbench round``: blind scoring rounds (open, submit, score, close, verify, review)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import typer
from rich.table import Table

from wallbench.cli.common import (
    DEFAULT_CAMERAS,
    app,
    console,
    names,
    policy_help,
    setup_rendering,
    task_list,
    workers_option,
)

round_app = typer.Typer(
    help="Blind scoring rounds: sealed seeds, anonymous submissions, sandboxed policies, verifiable results "
    "(see scoring/README.md).",
    no_args_is_help=True,
)
app.add_typer(round_app, name="round")

DEFAULT_LEADERBOARD = Path("leaderboard")


def root_option() -> typer.models.OptionInfo:
    return typer.Option(Path("scoring") / "rounds", "--root", help="The folder that holds the rounds.")


def leaderboard_option() -> typer.models.OptionInfo:
    return typer.Option(
        DEFAULT_LEADERBOARD, "--leaderboard", help="The leaderboard folder entries go to (its SHA256SUMS is kept)."
    )


@contextmanager
def refusals() -> Iterator[None]:
    """A ConfigError (bad input, a refused step) is a one-line red message and exit code 2."""
    from wallbench.errors import ConfigError

    try:
        yield
    except ConfigError as exc:
        console.print(str(exc), style="bold red", markup=False, soft_wrap=True)
        raise typer.Exit(2) from None


def _round(root: Path, name: str):
    from wallbench.scoring.rounds import Round

    return Round(root / name)


@round_app.command("open")
def round_open_cmd(
    name: str = typer.Argument(..., help="The round's name: lower-case letters, digits, '-'."),
    tasks: str = typer.Option(..., help="Comma-separated task ids, or 'all'."),
    splits: str = typer.Option("id,ood", help="Comma-separated: id, ood, ood:AXIS (one OOD axis varied)."),
    episodes: int = typer.Option(..., help="Episodes per task and split."),
    image_size: int = typer.Option(128, help="Camera image size every submission sees (px)."),
    cameras: str = typer.Option(DEFAULT_CAMERAS, help="Comma-separated cameras every submission sees."),
    deadline: float = typer.Option(30.0, help="Longest one reset() or act() call may take (s)."),
    max_submissions: int = typer.Option(50, help="Submissions the round takes."),
    max_per_name: int = typer.Option(3, help="Submissions one name may make."),
    root: Path = root_option(),
) -> None:
    """Open a round: draw and seal its salt, publish its manifest with the salt's commitment."""
    from wallbench.scoring.rounds import open_round

    with refusals():
        rnd = open_round(
            root, name, task_list(tasks), names(splits), episodes, image_size, names(cameras), deadline,
            max_submissions, max_per_name,
        )  # fmt: skip
    m = rnd.manifest
    console.print(f"opened round {m.name}: {', '.join(m.tasks)} x {', '.join(m.splits)} x {m.episodes} episodes")
    console.print(f"manifest: {rnd.folder / 'manifest.json'} (publish it)", markup=False)
    console.print(f"salt commitment: {m.salt_commitment}")


@round_app.command("submit")
def round_submit_cmd(
    name_of_round: str = typer.Argument(..., metavar="ROUND"),
    spec: str = typer.Argument(..., metavar="SPEC", help=policy_help()),
    name: str = typer.Option(..., "--name", help="Who submits: shown on the leaderboard once the round closes."),
    contact: str = typer.Option("", "--contact", help="How to reach the submitter (sealed, never revealed)."),
    trust_pickles: bool = typer.Option(False, "--trust-pickles", help="Allow a policy whose files hold pickles (sb3)."),
    root: Path = root_option(),
) -> None:
    """Submit a policy: frozen by content hash, given an anonymous code, its identity sealed."""
    from wallbench.scoring.submit import submit

    with refusals():
        submission = submit(_round(root, name_of_round), spec, name, contact, trust_pickles)
    console.print(
        f"submitted as {submission.code} ({submission.kind}, content {submission.policy_hash[:16]}); "
        f"identity commitment {submission.identity_commitment[:16]}"
    )


@round_app.command("status")
def round_status_cmd(
    name_of_round: str = typer.Argument(..., metavar="ROUND"),
    root: Path = root_option(),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """The round's manifest and its submissions, as everyone may see them (codes, no names)."""
    from dataclasses import asdict

    with refusals():
        rnd = _round(root, name_of_round)
        subs = rnd.submissions()
    scored = {s.code: rnd.entry_path(s.code).is_file() for s in subs}
    if as_json:
        rows = [{**asdict(s), "scored": scored[s.code]} for s in subs]
        print(json.dumps({"manifest": rnd.manifest.to_json(), "closed": rnd.closed, "submissions": rows}, indent=1))
        return
    m = rnd.manifest
    console.print(
        f"round {m.name} ({'closed' if rnd.closed else 'open'}): {', '.join(m.tasks)} x {', '.join(m.splits)} x "
        f"{m.episodes}; salt commitment {m.salt_commitment[:16]}"
    )
    table = Table()
    for col in ("code", "kind", "content hash", "submitted", "scored"):
        table.add_column(col)
    for s in subs:
        table.add_row(s.code, s.kind, s.policy_hash[:16], s.submitted_at, "yes" if scored[s.code] else "no")
    console.print(table)


@round_app.command("score")
def round_score_cmd(
    name_of_round: str = typer.Argument(..., metavar="ROUND"),
    code: list[str] = typer.Option([], "--code", help="Score only this submission (repeatable)."),
    workers: int = workers_option(),
    videos: int = typer.Option(0, help="Record the first N episodes of each task and split as mp4 (for review)."),
    unsandboxed: bool = typer.Option(
        False, "--unsandboxed", help="Where namespaces are unavailable: run submitted policies unisolated."
    ),
    root: Path = root_option(),
    leaderboard: Path = leaderboard_option(),
) -> None:
    """Run every submission on the sealed seeds (each in its sandbox) and write its leaderboard entry."""
    from wallbench.scoring.score import score_round

    setup_rendering()
    done = [0]

    def on_record(record) -> None:
        done[0] += 1
        console.print(
            f"  {record.task}/{record.split}#{record.episode_index}: progress {record.progress:.2f}"
            + (" success" if record.success else "")
            + (f" ({record.failure_kind})" if record.failure_kind else ""),
            markup=False,
        )

    with refusals():
        paths, refused = score_round(
            _round(root, name_of_round), leaderboard, code, workers, videos, unsandboxed, on_record
        )
    for path in paths:
        entry = json.loads(path.read_text())
        rows = ", ".join(f"{s['task']}/{s['split']} {100 * s['progress']:.0f} %" for s in entry["scores"])
        console.print(f"{entry['code']}: {rows}", markup=False)
    for refused_code, reason in refused.items():
        console.print(f"{refused_code}: not scored: {reason}", style="bold red", markup=False, soft_wrap=True)
    if refused:
        raise typer.Exit(1)


@round_app.command("close")
def round_close_cmd(
    name_of_round: str = typer.Argument(..., metavar="ROUND"),
    root: Path = root_option(),
    leaderboard: Path = leaderboard_option(),
) -> None:
    """Reveal the salt and the names: the entries get their names, anyone can verify the round."""
    from wallbench.scoring.submit import close_round

    with refusals():
        rnd = _round(root, name_of_round)
        paths = close_round(rnd, leaderboard)
    console.print(f"closed round {rnd.name}: salt revealed in {rnd.folder / 'revealed.json'}", markup=False)
    for identity in rnd.identities():
        console.print(f"  {identity.code}: {identity.name}", markup=False)
    console.print(f"{len(paths)} entries now carry their names")


@round_app.command("publish")
def round_publish_cmd(
    name_of_round: str = typer.Argument(..., metavar="ROUND"),
    out: Path = typer.Option(Path("scoring") / "published", "--out", help="Where the public copy goes (OUT/ROUND)."),
    videos: bool = typer.Option(False, "--videos", help="Also copy the episode videos."),
    root: Path = root_option(),
) -> None:
    """Copy a closed round's public files (manifest, submissions, revealed salt and names, records,
    entries) for anyone to verify with 'round verify --root OUT'."""
    from wallbench.scoring.submit import publish_round

    with refusals():
        dest = publish_round(_round(root, name_of_round), out, videos)
    console.print(f"published round {name_of_round} to {dest}", markup=False)


@round_app.command("verify")
def round_verify_cmd(
    name_of_round: str = typer.Argument(..., metavar="ROUND"),
    rerun: list[str] = typer.Option([], "--rerun", help="Re-run this submission's episodes and compare (repeatable)."),
    episodes: int = typer.Option(0, help="With --rerun: the first N episodes of each task and split (0: all)."),
    workers: int = workers_option(),
    unsandboxed: bool = typer.Option(
        False, "--unsandboxed", help="Re-run unisolated where namespaces are unavailable."
    ),
    root: Path = root_option(),
    leaderboard: Path = leaderboard_option(),
) -> None:
    """Recompute the seeds from the revealed salt, check every commitment, hash and score; optionally re-run."""
    from wallbench.scoring.verify import verify_round

    setup_rendering()

    def show(check) -> None:
        mark = "[green]ok[/green]  " if check.ok else "[bold red]FAIL[/bold red]"
        console.print(f"{mark} ", end="")
        console.print(check.what + (f" ({check.detail})" if check.detail else ""), markup=False, soft_wrap=True)

    with refusals():
        checks = verify_round(
            _round(root, name_of_round), leaderboard if leaderboard.exists() else None, rerun, episodes or None,
            workers, unsandboxed, on_check=show,
        )  # fmt: skip
    failed = [c for c in checks if not c.ok]
    console.print(f"{len(checks) - len(failed)} of {len(checks)} checks passed")
    if failed:
        raise typer.Exit(1)


@round_app.command("review")
def round_review_cmd(
    name_of_round: str = typer.Argument(..., metavar="ROUND"),
    host: str = typer.Option("127.0.0.1", help="The address the review page listens on."),
    port: int = typer.Option(8765, help="The port the review page listens on."),
    seed: int | None = typer.Option(None, help="Seed of the A/B order (default: drawn; stored with each answer)."),
    report: bool = typer.Option(False, "--report", help="Print the reviewers' agreement instead of serving the page."),
    as_json: bool = typer.Option(False, "--json", help="With --report: print JSON."),
    root: Path = root_option(),
) -> None:
    """Blind pairwise review: a page shows two submissions' videos of one episode as A and B, unnamed.

    Reviewers tick the stages each reached and say which did better (answers in ROUND/reviews.db).

    --report: Cohen's kappa between the reviewers and with the automatic rubric."""
    from wallbench.errors import ConfigError
    from wallbench.scoring import review

    with refusals():
        rnd = _round(root, name_of_round)
        if not report:
            if as_json:
                raise ConfigError("--json goes with --report")

            def ready(server) -> None:
                where_host, where_port = server.server_address[:2]
                console.print(
                    f"reviewing round {rnd.name}: {len(server.review.pairs)} pairs; open http://{where_host}:{where_port}/"
                    " (Ctrl-C stops)",
                    markup=False,
                )

            review.serve(rnd, host, port, seed, on_ready=ready)
            return
        result = review.report(rnd)
    if as_json:
        print(json.dumps(result, indent=1))
        return
    _print_review_report(result)


def _kappa_cells(k: dict) -> tuple[str, str, str]:
    if k["kappa"] is None:
        return str(k["n"]), "-", "-"
    return str(k["n"]), f"{100 * k['observed']:.0f} %", f"{k['kappa']:.2f}"


def _print_review_report(result: dict) -> None:
    console.print(
        f"round {result['round']}: {result['answers']} answers by {len(result['reviewers'])} reviewers on "
        f"{result['pairs_answered']} of {result['pairs']} pairs"
        + (f" ({result['unmatched']} answers name episodes the round no longer has)" if result["unmatched"] else ""),
        markup=False,
    )
    if not result["answers"]:
        return
    between = Table(title="Between reviewers: preferences (Cohen's kappa, 3 categories)")
    for col in ("reviewer", "reviewer", "pairs", "agreement", "kappa"):
        between.add_column(col)
    for row in result["between_reviewers"]:
        between.add_row(*row["reviewers"], *_kappa_cells(row))
    if result["between_reviewers"]:
        console.print(between)
    rubric = Table(title="With the rubric (Cohen's kappa): stage checkboxes vs reached, preference vs progress")
    for col in ("judgements", "of", "n", "agreement", "kappa"):
        rubric.add_column(col)
    stages, preference = result["rubric"]["stages"], result["rubric"]["preference"]
    rubric.add_row("stages", "everyone", *_kappa_cells(stages["all"]))
    for who, k in stages["by_reviewer"].items():
        rubric.add_row("stages", who, *_kappa_cells(k))
    for stage, k in stages["by_stage"].items():
        rubric.add_row("stages", stage, *_kappa_cells(k))
    rubric.add_row("preference", "everyone", *_kappa_cells(preference["all"]))
    for who, k in preference["by_reviewer"].items():
        rubric.add_row("preference", who, *_kappa_cells(k))
    console.print(rubric)
