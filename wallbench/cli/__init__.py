"""The ``wallbench`` command line: one module per group of commands, registered on one app."""

from __future__ import annotations

from wallbench.cli import (  # noqa: F401  (registers the commands)
    assets,
    demos,
    docs,
    evaluate,
    leaderboard,
    pictures,
    rounds,
    runs,
    serve,
    tools,
    train,
    vqa,
)
from wallbench.cli.common import app


def main() -> None:
    app()
