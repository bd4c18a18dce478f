"""The ``wallbench`` command line: one module per group of commands, registered on one app."""

from __future__ import annotations

from wallbench.cli import assets, demos, evaluate, pictures, runs, serve, tools, train  # noqa: F401  (registers the commands)
from wallbench.cli.common import app


def main() -> None:
    app()
