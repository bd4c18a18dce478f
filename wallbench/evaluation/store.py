"""The results store: one row per finished episode, written as it finishes (SQLAlchemy Core).

SQLite by default (``sqlite:///wallbench_results.db``); any SQLAlchemy URL (e.g.
``postgresql+psycopg://user@host/db``) for a shared service. A *run* is one evaluation
configuration (policy, its hash, control and observation settings); its episodes are keyed by
(task, split, episode index), so running the same command again skips what is already there.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from typing import Any

import sqlalchemy as sa

from wallbench.errors import ConfigError

METADATA = sa.MetaData()

RUNS = sa.Table(
    "runs",
    METADATA,
    sa.Column("run_id", sa.String(64), primary_key=True),
    sa.Column("created", sa.String(32), nullable=False),
    sa.Column("config", sa.Text, nullable=False),
)

EPISODES = sa.Table(
    "episodes",
    METADATA,
    sa.Column("run_id", sa.String(64), sa.ForeignKey("runs.run_id"), primary_key=True),
    sa.Column("task", sa.String(64), primary_key=True),
    sa.Column("split", sa.String(8), primary_key=True),
    sa.Column("episode_index", sa.Integer, primary_key=True),
    sa.Column("seed", sa.BigInteger, nullable=False),
    sa.Column("policy", sa.Text, nullable=False),
    sa.Column("policy_hash", sa.String(64), nullable=False),
    sa.Column("asset_hash", sa.String(64), nullable=False),
    sa.Column("progress", sa.Float, nullable=False),
    sa.Column("success", sa.Boolean, nullable=False),
    sa.Column("steps", sa.Integer, nullable=False),
    sa.Column("wall_s", sa.Float, nullable=False),
    sa.Column("failure", sa.Text, nullable=True),
    sa.Column("record", sa.Text, nullable=False),
)
"""``record``: the whole episode record as JSON (stages with reached steps, latency statistics,
instruction, subtasks, first touch, software versions); the other columns are for queries."""

COLUMNS = (
    "task",
    "split",
    "episode_index",
    "seed",
    "policy",
    "policy_hash",
    "asset_hash",
    "progress",
    "success",
    "steps",
    "wall_s",
    "failure",
)


class ResultsStore:
    def __init__(self, url: str) -> None:
        try:
            self.engine = sa.create_engine(url, future=True)
            METADATA.create_all(self.engine)
        except (sa.exc.ArgumentError, sa.exc.OperationalError, ModuleNotFoundError) as exc:
            raise ConfigError(f"results store {url!r} cannot be opened: {exc}") from None
        self.url = url

    def open_run(self, run_id: str, config: Mapping[str, Any], created: str) -> None:
        """Create the run, or check that an existing one has the same configuration (a resume)."""
        text = json.dumps(config, sort_keys=True)
        with self.engine.begin() as conn:
            row = conn.execute(sa.select(RUNS.c.config).where(RUNS.c.run_id == run_id)).first()
            if row is None:
                conn.execute(RUNS.insert().values(run_id=run_id, created=created, config=text))
            elif json.loads(row[0]) != json.loads(text):
                raise ConfigError(
                    f"run {run_id!r} exists in {self.url} with another configuration ({row[0]}); "
                    "use another store, or repeat the original command to resume it"
                )

    def finished(self, run_id: str) -> set[tuple[str, str, int]]:
        with self.engine.connect() as conn:
            rows = conn.execute(
                sa.select(EPISODES.c.task, EPISODES.c.split, EPISODES.c.episode_index).where(
                    EPISODES.c.run_id == run_id
                )
            )
            return {(t, s, int(i)) for t, s, i in rows}

    def write(self, run_id: str, record: Mapping[str, Any]) -> None:
        """Insert one episode (its own transaction: a crash after it loses nothing)."""
        values = {c: record[c] for c in COLUMNS}
        with self.engine.begin() as conn:
            conn.execute(EPISODES.insert().values(run_id=run_id, record=json.dumps(record, sort_keys=True), **values))

    def records(self, run_id: str) -> list[dict[str, Any]]:
        with self.engine.connect() as conn:
            rows = conn.execute(
                sa.select(EPISODES.c.record)
                .where(EPISODES.c.run_id == run_id)
                .order_by(EPISODES.c.task, EPISODES.c.split, EPISODES.c.episode_index)
            )
            return [json.loads(r[0]) for r in rows]

    def runs(self) -> Iterable[tuple[str, dict[str, Any]]]:
        with self.engine.connect() as conn:
            for run_id, config in conn.execute(sa.select(RUNS.c.run_id, RUNS.c.config).order_by(RUNS.c.created)):
                yield run_id, json.loads(config)
