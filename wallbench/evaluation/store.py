"""The results store: one row per finished episode, written as it finishes (SQLAlchemy Core).

SQLite by default (``sqlite:///wallbench_results.db``); any SQLAlchemy URL (e.g.
``postgresql+psycopg://user@host/db``) for a shared service. A *run* is one evaluation
configuration (policy, its hash, control and observation settings); its episodes are keyed by
(task, split, episode index), so running the same command again skips what is already there.

Opening a store checks it before anything runs: a file that is not an SQLite database, a file or
folder that cannot be written (tried with a real write, rolled back), a store made by an older or
newer wallbench (``wallbench_meta.schema_version``) or an unknown URL or driver raise
:class:`~wallbench.errors.ConfigError` naming the store and what is wrong.

Several evaluations may share one store. Writers serialize: on SQLite every write transaction is
``BEGIN IMMEDIATE`` (with a 30 s busy timeout, and WAL journal mode for files, so readers never
wait); on other databases a write first locks the run's row (``SELECT ... FOR UPDATE``). An
evaluation claims each episode before running it (:meth:`~ResultsStore.claim`; a claim lives while
its owner's :meth:`~ResultsStore.heartbeat` is fresher than ``stale_s``, a stale one is taken
over), so two evaluations never run the same episode; and :meth:`~ResultsStore.write` of an
episode that is already recorded writes nothing and returns False. Claim times are the writers'
own clocks (``time.time()``): machines sharing a database service need synchronized clocks. WAL
needs a local file system (not NFS). Claims and the plan (:meth:`~ResultsStore.plan`) are
bookkeeping, no part of the hash chain below.

Tamper evidence
---------------
Each run's episodes form a hash chain in the order they were written::

    canonical(x) = json.dumps(x, sort_keys=True, separators=(",", ":"), allow_nan=False)  # ASCII
    genesis      = sha256("wallbench-results-chain-1\\n" + run_id + "\\n" + canonical(config))
    record_n     = canonical(the episode record + {"seq": n})         # stored in episodes.record
    chain_n      = sha256(chain_{n-1} + record_n)   (chain_0 = genesis; hex digests, UTF-8)

The stored record JSON includes its ``seq`` (so a record moved to another position is named as
such) but not its chain (which hashes it); :meth:`~ResultsStore.records` returns the records
without ``seq``, exactly as they were written. ``runs.head_count``/``runs.head_chain`` hold the
number of records and the last chain, updated in the same transaction as each record.

:meth:`~ResultsStore.verify` recomputes the chain from the stored JSON in ``seq`` order and checks
the head and that the query columns agree with the JSON. It detects records edited, deleted
(the last one too, by the head), inserted or reordered, and edits of the query columns or of the
run's configuration, when whoever changed them did not recompute the chain. It is no signature:
someone with write access to the store who recomputes every hash (and the head) can forge a
consistent run. That is why the head hash is reported: once published (a leaderboard publishes
it with the scores), a run whose recomputed head differs from the published one was changed.
:meth:`~ResultsStore.records` returns only a run that verifies (:class:`TamperedRunError`
otherwise); :meth:`~ResultsStore.unverified_records` reads a broken run for inspection.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sqlite3
import time
import urllib.parse
import uuid
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import sqlalchemy as sa
from sqlalchemy import event

from wallbench.errors import ConfigError

SCHEMA_VERSION = 2
"""Version 1 (no ``wallbench_meta`` table) had no hash chain; stores of other versions are refused."""
BUSY_TIMEOUT_S = 30.0
"""SQLite: how long a writer waits for another one's transaction before failing."""
GENESIS_TAG = "wallbench-results-chain-1"
SQLITE_HEADER = b"SQLite format 3\x00"

Key = tuple[str, str, int]
"""(task, split, episode index)."""

METADATA = sa.MetaData()

META = sa.Table(
    "wallbench_meta",
    METADATA,
    sa.Column("key", sa.String(64), primary_key=True),
    sa.Column("value", sa.Text, nullable=False),
)
"""``schema_version``: :data:`SCHEMA_VERSION`."""

RUNS = sa.Table(
    "runs",
    METADATA,
    sa.Column("run_id", sa.String(64), primary_key=True),
    sa.Column("created", sa.String(40), nullable=False),
    sa.Column("config", sa.Text, nullable=False),
    sa.Column("head_count", sa.Integer, nullable=False),
    sa.Column("head_chain", sa.String(64), nullable=False),
)
"""``config``: canonical JSON; ``head_count``/``head_chain``: the number of records and the last chain
(the genesis while there are none)."""

EPISODES = sa.Table(
    "episodes",
    METADATA,
    sa.Column("run_id", sa.String(64), sa.ForeignKey("runs.run_id"), primary_key=True),
    sa.Column("task", sa.String(128), primary_key=True),
    sa.Column("split", sa.String(64), primary_key=True),
    sa.Column("episode_index", sa.Integer, primary_key=True),
    sa.Column("seq", sa.Integer, nullable=False),
    sa.Column("chain", sa.String(64), nullable=False),
    sa.Column("seed", sa.BigInteger, nullable=False),
    sa.Column("policy", sa.Text, nullable=False),
    sa.Column("policy_hash", sa.String(128), nullable=False),
    sa.Column("asset_hash", sa.String(128), nullable=False),
    sa.Column("progress", sa.Double, nullable=False),
    sa.Column("success", sa.Boolean, nullable=False),
    sa.Column("steps", sa.Integer, nullable=False),
    sa.Column("wall_s", sa.Double, nullable=False),
    sa.Column("failure", sa.Text, nullable=True),
    sa.Column("failure_kind", sa.String(64), nullable=True),
    sa.Column("record", sa.Text, nullable=False),
    sa.UniqueConstraint("run_id", "seq", name="episodes_run_seq"),
)
"""``record``: the whole episode record as canonical JSON with its ``seq`` (stages with reached steps,
latency statistics, instruction, subtasks, first touch, software versions); the other columns are
for queries, and must agree with it."""

CLAIMS = sa.Table(
    "claims",
    METADATA,
    sa.Column("run_id", sa.String(64), sa.ForeignKey("runs.run_id"), primary_key=True),
    sa.Column("task", sa.String(128), primary_key=True),
    sa.Column("split", sa.String(64), primary_key=True),
    sa.Column("episode_index", sa.Integer, primary_key=True),
    sa.Column("owner", sa.String(256), nullable=False),
    sa.Column("claimed", sa.Double, nullable=False),
    sa.Column("heartbeat", sa.Double, nullable=False),
    sa.Index("claims_run_owner", "run_id", "owner"),
)
"""Episodes an evaluation is running now; ``claimed``/``heartbeat``: Unix times. A claim is removed
when its episode is written or its owner releases it."""

PLANNED = sa.Table(
    "planned",
    METADATA,
    sa.Column("run_id", sa.String(64), sa.ForeignKey("runs.run_id"), primary_key=True),
    sa.Column("task", sa.String(128), primary_key=True),
    sa.Column("split", sa.String(64), primary_key=True),
    sa.Column("episode_index", sa.Integer, primary_key=True),
)
"""The episodes evaluations of the run asked for (:meth:`ResultsStore.plan`), for progress displays;
no part of the hash chain."""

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
    "failure_kind",
)
"""The query columns, each a record key of the same name."""
OPTIONAL = frozenset({"failure_kind"})
"""Query columns a record may leave out (stored as NULL)."""
REQUIRED = tuple(c for c in COLUMNS if c not in OPTIONAL)
"""Keys every record has."""

_KINDS = {
    "task": "str",
    "split": "str",
    "episode_index": "index",
    "seed": "int",
    "policy": "str",
    "policy_hash": "str",
    "asset_hash": "str",
    "progress": "number",
    "success": "bool",
    "steps": "int",
    "wall_s": "number",
    "failure": "str?",
    "failure_kind": "str?",
}


class TamperedRunError(ConfigError):
    """A run whose records fail :meth:`ResultsStore.verify`: edited, deleted, inserted or reordered."""

    def __init__(self, run_id: str, where: str, problems: Sequence[str]) -> None:
        self.run_id = run_id
        self.where = where
        self.problems = list(problems)
        shown = "; ".join(self.problems[:5])
        more = f"; and {len(self.problems) - 5} more" if len(self.problems) > 5 else ""
        super().__init__(
            f"run {run_id} in {where} fails verification, its results cannot be trusted "
            f"({len(self.problems)} problem(s)): {shown}{more}"
        )

    def __reduce__(self):  # picklable, so it crosses process boundaries intact
        return (type(self), (self.run_id, self.where, self.problems))


@dataclass(frozen=True)
class Verification:
    ok: bool
    episodes: int
    """Records stored for the run."""
    head: str
    """The chain recomputed over the stored records (equal to the stored head when ``ok``): compare it
    with a published head."""
    problems: list[str]
    """One line per problem, naming the record (``seq N task/split#index``)."""


@dataclass(frozen=True)
class RunInfo:
    run_id: str
    created: str
    config: dict[str, Any]
    episodes: int
    """Records stored for the run."""


def canonical_json(value: Any) -> str:
    """The JSON text that is hashed: sorted keys, no spaces, no NaN or infinity."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


def genesis(run_id: str, config: Mapping[str, Any]) -> str:
    """The chain before a run's first record: binds the chain to the run and its configuration."""
    return _sha256(f"{GENESIS_TAG}\n{run_id}\n{canonical_json(dict(config))}")


def link(previous: str, record_json: str) -> str:
    """The chain after a record: ``sha256(previous + record_json)``."""
    return _sha256(previous + record_json)


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _name(key: Sequence[Any]) -> str:
    task, split, index = key
    return f"{task}/{split}#{index}"


class ResultsStore:
    """The results store at ``url``; ``readonly`` opens an existing store to read it only (no write
    check, no schema creation; writing methods raise)."""

    def __init__(self, url: str, readonly: bool = False) -> None:
        self.url = url
        self.readonly = readonly
        try:
            parsed = sa.engine.make_url(url)
        except sa.exc.ArgumentError as exc:
            raise ConfigError(
                f"results store {url!r} is not an SQLAlchemy URL ({exc}); "
                "e.g. sqlite:///wallbench_results.db or postgresql+psycopg://user@host/db"
            ) from None
        self._sqlite = parsed.get_backend_name() == "sqlite"
        self.path = _sqlite_file(parsed) if self._sqlite else None
        """The SQLite file (None for other databases and in-memory SQLite)."""
        self.where = str(self.path) if self.path else parsed.render_as_string(hide_password=True)
        """The store for messages: the SQLite file, or the URL without its password."""
        try:
            self.engine = sa.create_engine(
                parsed, **({"connect_args": {"timeout": BUSY_TIMEOUT_S}} if self._sqlite else {})
            )
        except sa.exc.NoSuchModuleError as exc:
            raise ConfigError(
                f"results store {self.where}: unknown database or driver {parsed.drivername!r} ({exc})"
            ) from None
        except ImportError as exc:
            raise ConfigError(
                f"results store {self.where}: the driver for {parsed.drivername!r} is not installed ({exc})"
            ) from None
        except (sa.exc.ArgumentError, TypeError) as exc:
            raise ConfigError(f"results store {self.where} cannot be opened: {exc}") from None
        if self._sqlite:
            event.listen(self.engine, "connect", _sqlite_connect)
            event.listen(self.engine, "begin", _sqlite_begin)
        try:
            if self.path is not None:
                self._check_file(self.path)
            self._prepare()
        except (sa.exc.DBAPIError, sqlite3.Error) as exc:
            self.engine.dispose()
            raise self._unusable(exc) from None
        except BaseException:
            self.engine.dispose()
            raise

    def __reduce__(self):  # a store crosses process boundaries as its URL, opened (and checked) again
        return (type(self), (self.url, self.readonly))

    def __repr__(self) -> str:
        return f"ResultsStore({self.where!r}{', readonly=True' if self.readonly else ''})"

    def close(self) -> None:
        self.engine.dispose()

    def __enter__(self) -> ResultsStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- opening -----------------------------------------------------------------------------------

    def _check_file(self, path: Path) -> None:
        if path.is_dir():
            raise ConfigError(f"results store {path} is a folder, not an SQLite database file")
        if not path.parent.is_dir():
            raise ConfigError(f"results store {path}: the folder {path.parent} does not exist")
        if not path.exists():
            if self.readonly:
                raise ConfigError(f"results store {path} does not exist")
            return
        try:
            with open(path, "rb") as f:
                head = f.read(len(SQLITE_HEADER))
        except OSError as exc:
            raise ConfigError(f"results store {path} cannot be read: {exc.strerror or exc}") from None
        if head and head != SQLITE_HEADER:
            raise ConfigError(
                f"results store {path} is not an SQLite database (it starts with {head[:16]!r}); "
                "give another file, or move this one away"
            )

    def _prepare(self) -> None:
        if self.path is not None and not self.readonly:
            self._write_ahead_log()
        for attempt in range(3):
            try:
                self._schema()
                break
            except (sa.exc.IntegrityError, sa.exc.ProgrammingError):
                # another process created the tables at the same time (databases without SQLite's
                # whole-file write lock): look again
                if self._sqlite or attempt == 2:
                    raise
        if not self.readonly:
            with self.engine.connect() as conn:  # a real write, rolled back: fails here, not mid-run
                tx = conn.begin()
                conn.execute(META.insert().values(key=f"write-check-{uuid.uuid4().hex[:16]}", value=""))
                tx.rollback()

    def _write_ahead_log(self) -> None:
        """Put the SQLite file in WAL mode (readers never block the writer), waiting for others.

        Switching needs the file to itself, and SQLite answers "database is locked" at once,
        without its busy timeout, when another process holding a lock is also waiting (it would
        deadlock): two evaluations creating one store at the same moment. So try again until
        :data:`BUSY_TIMEOUT_S` has passed."""
        deadline = time.monotonic() + BUSY_TIMEOUT_S
        pause = 0.01
        while True:
            raw = self.engine.raw_connection()  # journal mode is set outside a transaction
            try:
                cursor = raw.cursor()
                cursor.execute("PRAGMA journal_mode")
                if str(cursor.fetchone()[0]).lower() != "wal":
                    cursor.execute("PRAGMA journal_mode=WAL")
                cursor.close()
                return
            except sqlite3.OperationalError as exc:
                if ("locked" not in str(exc) and "busy" not in str(exc)) or time.monotonic() > deadline:
                    raise
            finally:
                raw.close()
            time.sleep(pause)
            pause = min(2 * pause, 0.5)

    def _schema(self) -> None:
        with self._reading() if self.readonly else self._writing() as conn:
            inspector = sa.inspect(conn)
            tables = set(inspector.get_table_names())
            if META.name not in tables:
                if tables & {"runs", "episodes"}:
                    raise ConfigError(
                        f"results store {self.where} was made by an older wallbench (its runs and episodes "
                        "tables have no schema version and no hash chain: no seq/chain columns); "
                        "use a new store file (--store sqlite:///another.db) and re-run the evaluation there"
                    )
                if self.readonly:
                    raise ConfigError(f"results store {self.where} is not a wallbench results store (no tables)")
                METADATA.create_all(conn)
                conn.execute(META.insert().values(key="schema_version", value=str(SCHEMA_VERSION)))
                return
            version = conn.execute(sa.select(META.c.value).where(META.c.key == "schema_version")).scalar()
            try:
                number = int(version)
            except (TypeError, ValueError):
                raise ConfigError(
                    f"results store {self.where} has no readable schema version ({version!r}); use a new store file"
                ) from None
            if number < SCHEMA_VERSION:
                raise ConfigError(
                    f"results store {self.where} was made by an older wallbench (schema {number}, this "
                    f"wallbench reads {SCHEMA_VERSION}); use a new store file"
                )
            if number > SCHEMA_VERSION:
                raise ConfigError(
                    f"results store {self.where} was made by a newer wallbench (schema {number}, this "
                    f"wallbench reads {SCHEMA_VERSION}); upgrade wallbench"
                )
            for table in (RUNS, EPISODES, CLAIMS, PLANNED):
                if table.name not in tables:
                    raise ConfigError(f"results store {self.where} is damaged: its {table.name} table is missing")
                have = {c["name"] for c in inspector.get_columns(table.name)}
                lacking = sorted(set(table.c.keys()) - have)
                if lacking:
                    raise ConfigError(f"results store {self.where} is damaged: {table.name} lacks {', '.join(lacking)}")

    def _unusable(self, exc: BaseException) -> ConfigError:
        """A ConfigError for a database error met while opening the store: what is wrong, where."""
        message = str(getattr(exc, "orig", None) or exc).strip()
        lower = message.lower()
        path = self.path
        if path is None:
            return ConfigError(f"results store {self.where} cannot be used: {message}")
        if "not a database" in lower or "malformed" in lower or "encrypted" in lower:
            return ConfigError(
                f"results store {path} is not an SQLite database, or a damaged one ({message}); "
                "give another file, or move this one away"
            )
        if any(s in lower for s in ("readonly", "read-only", "unable to open", "permission", "access")):
            if path.exists() and not os.access(path, os.W_OK):
                why = "the file is read-only"
            elif not os.access(path.parent, os.W_OK):
                why = f"its folder {path.parent} is read-only (SQLite writes its journal next to the file)"
            else:
                why = "it cannot be written (opened read-only?)"
            hint = "give a writable file, or open it with readonly=True to read it only"
            return ConfigError(
                f"results store {path}: {why} ({message}); {hint if path.exists() else 'give another place'}"
            )
        return ConfigError(f"results store {path} cannot be used: {message}")

    # -- transactions ------------------------------------------------------------------------------

    @contextmanager
    def _writing(self) -> Iterator[sa.Connection]:
        if self.readonly:
            raise ConfigError(f"results store {self.where} was opened read-only")
        with self.engine.begin() as conn:  # SQLite: BEGIN IMMEDIATE (_sqlite_begin)
            yield conn

    @contextmanager
    def _reading(self) -> Iterator[sa.Connection]:
        """One consistent snapshot: SQLite's deferred transaction (WAL: readers do not block writers),
        REPEATABLE READ elsewhere (a verify never sees a record without its head)."""
        with self.engine.connect() as conn:
            if self._sqlite:
                conn.execution_options(wallbench_read=True)
            else:
                conn.execution_options(isolation_level="REPEATABLE READ")
            with conn.begin():
                yield conn

    def _run_row(self, conn: sa.Connection, run_id: str, lock: bool = False) -> sa.Row:
        query = sa.select(RUNS).where(RUNS.c.run_id == run_id)
        row = conn.execute(query.with_for_update() if lock else query).first()
        if row is None:
            raise ConfigError(f"no run {run_id!r} in {self.where}; {self._known(conn)}")
        return row

    def _known(self, conn: sa.Connection, limit: int = 5) -> str:
        ids = [r[0] for r in conn.execute(sa.select(RUNS.c.run_id).order_by(RUNS.c.created, RUNS.c.run_id))]
        if not ids:
            return "the store has no runs"
        shown = ", ".join(ids[:limit]) + (f" and {len(ids) - limit} more" if len(ids) > limit else "")
        return f"runs: {shown}"

    # -- runs --------------------------------------------------------------------------------------

    def open_run(self, run_id: str, config: Mapping[str, Any], created: str) -> None:
        """Create the run, or check that an existing one has the same configuration (a resume)."""
        if not isinstance(run_id, str) or not 1 <= len(run_id) <= 64:
            raise ConfigError(f"run id must be a string of 1 to 64 characters, got {run_id!r}")
        try:
            text = canonical_json(dict(config))
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"run {run_id}: the configuration is not plain JSON ({exc})") from None
        try:
            with self._writing() as conn:
                row = conn.execute(sa.select(RUNS.c.config).where(RUNS.c.run_id == run_id)).first()
                if row is None:
                    conn.execute(
                        RUNS.insert().values(
                            run_id=run_id,
                            created=created,
                            config=text,
                            head_count=0,
                            head_chain=genesis(run_id, json.loads(text)),
                        )
                    )
                    return
        except sa.exc.IntegrityError:
            # another process created it between our look and our insert: compare with theirs
            with self._reading() as conn:
                row = self._run_row(conn, run_id)
        stored, given = json.loads(row.config), json.loads(text)
        if stored != given:
            keys = sorted(k for k in set(stored) | set(given) if stored.get(k, None) != given.get(k, None))
            diff = ", ".join(f"{k}: {given.get(k)!r} here, {stored.get(k)!r} stored" for k in keys[:5])
            raise ConfigError(
                f"run {run_id!r} exists in {self.where} with another configuration ({diff}); "
                "use another store, or repeat the original command to resume it"
            )

    def runs(self) -> list[RunInfo]:
        """Every run, oldest first, with its number of recorded episodes."""
        count = sa.select(EPISODES.c.run_id, sa.func.count().label("n")).group_by(EPISODES.c.run_id).subquery("counts")
        query = (
            sa.select(RUNS.c.run_id, RUNS.c.created, RUNS.c.config, sa.func.coalesce(count.c.n, 0))
            .select_from(RUNS.outerjoin(count, count.c.run_id == RUNS.c.run_id))
            .order_by(RUNS.c.created, RUNS.c.run_id)
        )
        with self._reading() as conn:
            return [RunInfo(r, c, json.loads(cfg), int(n)) for r, c, cfg, n in conn.execute(query)]

    def resolve_run(self, prefix: str) -> str:
        """The run id that is ``prefix`` or, for a prefix of 4 characters or more, the one it begins."""
        with self._reading() as conn:
            ids = [r[0] for r in conn.execute(sa.select(RUNS.c.run_id).order_by(RUNS.c.created, RUNS.c.run_id))]
            known = self._known(conn)
        if prefix in ids:
            return prefix
        if len(prefix) < 4:
            raise ConfigError(
                f"no run {prefix!r} in {self.where} (a run id prefix needs 4 characters or more); {known}"
            )
        matches = [r for r in ids if r.startswith(prefix)]
        if len(matches) == 1:
            return matches[0]
        if matches:
            raise ConfigError(f"run prefix {prefix!r} is ambiguous in {self.where}: {', '.join(matches)}")
        raise ConfigError(f"no run {prefix!r} in {self.where}; {known}")

    # -- episodes ----------------------------------------------------------------------------------

    def finished(self, run_id: str) -> set[Key]:
        """The episodes recorded for the run (none for a run not in the store)."""
        with self._reading() as conn:
            return self._finished(conn, run_id)

    @staticmethod
    def _finished(conn: sa.Connection, run_id: str) -> set[Key]:
        rows = conn.execute(
            sa.select(EPISODES.c.task, EPISODES.c.split, EPISODES.c.episode_index).where(EPISODES.c.run_id == run_id)
        )
        return {(t, s, int(i)) for t, s, i in rows}

    def write(self, run_id: str, record: Mapping[str, Any]) -> bool:
        """Append one episode to the run's chain, in its own transaction (a crash after it loses
        nothing); False, writing nothing, when the episode is already recorded (another writer
        was first). The record must hold :data:`REQUIRED` (``seq`` is the store's)."""
        rec = dict(record)
        _check_record(rec)
        key = (rec["task"], rec["split"], rec["episode_index"])
        where_key = _key_clause(EPISODES, run_id, key)
        try:
            with self._writing() as conn:
                head = self._run_row(conn, run_id, lock=True)
                if conn.execute(sa.select(EPISODES.c.seq).where(where_key)).first() is not None:
                    return False
                seq = head.head_count + 1
                payload = canonical_json({**rec, "seq": seq})
                chain = link(head.head_chain, payload)
                conn.execute(
                    EPISODES.insert().values(
                        run_id=run_id, seq=seq, chain=chain, record=payload, **{c: rec.get(c) for c in COLUMNS}
                    )
                )
                conn.execute(RUNS.update().where(RUNS.c.run_id == run_id).values(head_count=seq, head_chain=chain))
                conn.execute(CLAIMS.delete().where(_key_clause(CLAIMS, run_id, key)))
                return True
        except sa.exc.IntegrityError:
            with self._reading() as conn:
                if conn.execute(sa.select(EPISODES.c.seq).where(where_key)).first() is not None:
                    return False
                check = self._verify(conn, run_id)
            if not check.ok:  # e.g. a forged record holds the next seq
                raise TamperedRunError(run_id, self.where, check.problems) from None
            raise

    def verify(self, run_id: str) -> Verification:
        """Recompute the run's chain from the stored records; see the module docstring."""
        with self._reading() as conn:
            return self._verify(conn, run_id)

    def records(self, run_id: str) -> list[dict[str, Any]]:
        """The run's records, ordered by (task, split, episode index), as written; only for a run that
        verifies (:class:`TamperedRunError` otherwise)."""
        with self._reading() as conn:
            check, rows = self._verify(conn, run_id, with_rows=True)
        if not check.ok:
            raise TamperedRunError(run_id, self.where, check.problems)
        out = [json.loads(r.record) for r in rows]
        for rec in out:
            rec.pop("seq", None)
        out.sort(key=lambda r: (r["task"], r["split"], r["episode_index"]))
        return out

    def unverified_records(self, run_id: str, provenance: bool = False) -> list[dict[str, Any]]:
        """The run's stored records, ordered by the (task, split, episode index) columns, without
        verifying them: for tools that inspect a broken run. ``provenance`` adds each row's ``seq``
        and ``chain`` columns; a record whose JSON is unreadable comes as its query columns with
        ``unreadable_record`` (the stored text)."""
        with self._reading() as conn:
            self._run_row(conn, run_id)
            rows = conn.execute(
                sa.select(EPISODES)
                .where(EPISODES.c.run_id == run_id)
                .order_by(EPISODES.c.task, EPISODES.c.split, EPISODES.c.episode_index)
            ).all()
        out = []
        for row in rows:
            try:
                rec = json.loads(row.record)
                if not isinstance(rec, dict):
                    raise ValueError("not an object")
                rec.pop("seq", None)
            except ValueError:
                rec = {c: getattr(row, c) for c in COLUMNS} | {"unreadable_record": row.record}
            if provenance:
                rec["seq"], rec["chain"] = row.seq, row.chain
            out.append(rec)
        return out

    def _verify(self, conn: sa.Connection, run_id: str, with_rows: bool = False):
        run = self._run_row(conn, run_id)
        rows = conn.execute(sa.select(EPISODES).where(EPISODES.c.run_id == run_id).order_by(EPISODES.c.seq)).all()
        problems: list[str] = []
        try:
            start = genesis(run_id, json.loads(run.config))
        except (TypeError, ValueError):
            problems.append("the run's configuration is not valid JSON (edited)")
            start = _sha256(f"{GENESIS_TAG}\n{run_id}\n{run.config}")
        recomputed = stored_prev = start
        last_seq = 0
        prev_broken = False  # the previous row's chain cannot be trusted as this one's predecessor
        for row in rows:
            name = f"seq {row.seq} {_name((row.task, row.split, row.episode_index))}"
            try:
                rec = json.loads(row.record)
                if not isinstance(rec, dict):
                    raise ValueError("not a JSON object")
                payload = canonical_json(rec)
            except (TypeError, ValueError) as exc:
                problems.append(f"{name}: its record is not valid JSON ({exc}): edited")
                recomputed = link(recomputed, row.record)
                stored_prev, last_seq, prev_broken = row.chain, row.seq, True
                continue
            name = f"seq {row.seq} {_name((rec.get('task'), rec.get('split'), rec.get('episode_index')))}"
            broken = False
            if row.seq > last_seq + 1:
                gap = f"seq {last_seq + 1}" if row.seq == last_seq + 2 else f"seq {last_seq + 1}..{row.seq - 1}"
                problems.append(f"{gap} missing before {name}: record(s) deleted")
                broken = True
            elif row.seq <= last_seq:
                problems.append(f"{name}: seq out of range (inserted)")
                broken = True
            if rec.get("seq") != row.seq:
                problems.append(f"{name}: the record was written as seq {rec.get('seq')!r} (reordered or moved)")
                broken = True
            if not broken and not prev_broken and link(stored_prev, payload) != row.chain:
                hint = ", or the run's configuration" if row.seq == 1 else ""
                problems.append(f"{name}: the record does not match its hash chain (edited or inserted{hint})")
                broken = True
            for column in COLUMNS:
                stored, written = getattr(row, column), rec.get(column)
                if not _same(stored, written):
                    problems.append(f"{name}: column {column} is {stored!r} but the record says {written!r} (edited)")
            recomputed = link(recomputed, payload)
            stored_prev, last_seq, prev_broken = row.chain, row.seq, broken
        if run.head_count > last_seq:
            gap = f"seq {last_seq + 1}" if run.head_count == last_seq + 1 else f"seq {last_seq + 1}..{run.head_count}"
            problems.append(
                f"the run's head counts {run.head_count} episode(s), the last record is seq {last_seq}: {gap} deleted"
            )
        elif run.head_count < last_seq:
            extra = [f"seq {r.seq} {_name((r.task, r.split, r.episode_index))}" for r in rows if r.seq > run.head_count]
            problems.append(
                f"the run's head counts {run.head_count} episode(s): {', '.join(extra[:5])} "
                f"{'lie' if len(extra) > 1 else 'lies'} beyond it (inserted)"
            )
        elif run.head_chain != stored_prev:
            what = "its last record's chain" if rows else "the run's configuration (edited?)"
            problems.append(f"the run's head hash does not match {what}")
        elif not problems and recomputed != run.head_chain:  # unreachable unless the chain logic is wrong
            problems.append("the chain recomputed from the records does not end at the run's head")
        check = Verification(ok=not problems, episodes=len(rows), head=recomputed, problems=problems)
        return (check, rows) if with_rows else check

    # -- plan --------------------------------------------------------------------------------------

    def plan(self, run_id: str, keys: Sequence[Key]) -> None:
        """Add ``keys`` to the episodes the run is to have (a later evaluation may ask for more)."""
        wanted = list(dict.fromkeys((str(t), str(s), int(i)) for t, s, i in keys))
        if not wanted:
            return
        with self._writing() as conn:
            self._run_row(conn, run_id, lock=True)
            have = {key for key, _ in _among(conn, PLANNED, run_id, wanted)}
            new = [k for k in wanted if k not in have]
            if new:
                conn.execute(
                    PLANNED.insert(), [dict(run_id=run_id, task=t, split=s, episode_index=i) for t, s, i in new]
                )

    def planned(self, run_id: str) -> set[Key]:
        """The episodes the run is to have: those planned, and those recorded or claimed anyway."""
        with self._reading() as conn:
            keys = self._finished(conn, run_id)
            for table in (PLANNED, CLAIMS):
                rows = conn.execute(
                    sa.select(table.c.task, table.c.split, table.c.episode_index).where(table.c.run_id == run_id)
                )
                keys |= {(t, s, int(i)) for t, s, i in rows}
            return keys

    # -- claims ------------------------------------------------------------------------------------

    def claim(self, run_id: str, keys: Sequence[Key], owner: str, stale_s: float = 60.0) -> list[Key]:
        """Claim, for ``owner``, those of ``keys`` that are not recorded and not claimed by another
        owner whose heartbeat is fresher than ``stale_s`` (stale claims are taken over); returns
        those now ours (already ours included, refreshed), in the order given."""
        wanted = list(dict.fromkeys((str(t), str(s), int(i)) for t, s, i in keys))
        if not wanted:
            return []
        now = time.time()
        with self._writing() as conn:
            self._run_row(conn, run_id, lock=True)
            done = {key for key, _ in _among(conn, EPISODES, run_id, wanted)}
            held = dict(_among(conn, CLAIMS, run_id, wanted, CLAIMS.c.owner, CLAIMS.c.heartbeat))
            new, refresh, taken, mine = [], [], [], []
            for key in wanted:
                if key in done:
                    continue
                claim = held.get(key)
                if claim is None:
                    new.append(key)
                elif claim[0] == owner:
                    refresh.append(key)
                elif now - claim[1] >= stale_s:
                    taken.append(key)
                else:
                    continue
                mine.append(key)
            if new:
                conn.execute(
                    CLAIMS.insert(),
                    [
                        dict(run_id=run_id, task=t, split=s, episode_index=i, owner=owner, claimed=now, heartbeat=now)
                        for t, s, i in new
                    ],
                )
            if refresh:
                conn.execute(_key_update(run_id).values(heartbeat=now), _key_params(refresh))
            if taken:
                conn.execute(_key_update(run_id).values(owner=owner, claimed=now, heartbeat=now), _key_params(taken))
        return mine

    def heartbeat(self, run_id: str, owner: str) -> int:
        """Refresh ``owner``'s claims; returns how many it holds (fewer than it claimed: taken over)."""
        with self._writing() as conn:
            result = conn.execute(
                CLAIMS.update().where(CLAIMS.c.run_id == run_id, CLAIMS.c.owner == owner).values(heartbeat=time.time())
            )
            return int(result.rowcount)

    def release(self, run_id: str, owner: str, keys: Sequence[Key] | None = None) -> None:
        """Drop ``owner``'s claims: all of them, or those of ``keys``."""
        with self._writing() as conn:
            mine = sa.and_(CLAIMS.c.run_id == run_id, CLAIMS.c.owner == owner)
            if keys is None:
                conn.execute(CLAIMS.delete().where(mine))
                return
            params = _key_params(list(dict.fromkeys((str(t), str(s), int(i)) for t, s, i in keys)))
            if params:
                conn.execute(CLAIMS.delete().where(mine, *_key_binds(CLAIMS)), params)

    def claim_owners(self, run_id: str) -> set[str]:
        """The owners holding claims in the run (fresh or not)."""
        with self._reading() as conn:
            rows = conn.execute(sa.select(CLAIMS.c.owner).where(CLAIMS.c.run_id == run_id).distinct())
            return {str(owner) for (owner,) in rows}

    def claimed_elsewhere(self, run_id: str, owner: str, stale_s: float = 60.0) -> set[Key]:
        """Episodes claimed by other owners whose heartbeat is fresher than ``stale_s``, not recorded yet."""
        since = time.time() - stale_s
        with self._reading() as conn:
            rows = conn.execute(
                sa.select(CLAIMS.c.task, CLAIMS.c.split, CLAIMS.c.episode_index).where(
                    CLAIMS.c.run_id == run_id, CLAIMS.c.owner != owner, CLAIMS.c.heartbeat > since
                )
            )
            live = {(t, s, int(i)) for t, s, i in rows}
            return live - {key for key, _ in _among(conn, EPISODES, run_id, sorted(live))}


# -- helpers ---------------------------------------------------------------------------------------


def _sqlite_file(url: sa.URL) -> Path | None:
    """The database file of an SQLite URL; None in memory."""
    database = url.database or ""
    if database in ("", ":memory:") or url.query.get("mode") == "memory":
        return None
    if database.startswith("file:"):  # sqlite:///file:path?mode=ro&uri=true
        parts = urllib.parse.urlsplit(database)
        if "memory" in urllib.parse.parse_qs(parts.query).get("mode", []) or parts.path in ("", ":memory:"):
            return None
        return Path(urllib.parse.unquote(parts.path))
    return Path(database)


def _sqlite_connect(dbapi_connection: Any, _record: Any) -> None:
    # SQLAlchemy's documented recipe: the driver emits no BEGIN of its own, _sqlite_begin does
    dbapi_connection.isolation_level = None
    cursor = dbapi_connection.cursor()
    cursor.execute(f"PRAGMA busy_timeout = {int(BUSY_TIMEOUT_S * 1000)}")
    cursor.execute("PRAGMA foreign_keys = ON")
    cursor.close()


def _sqlite_begin(conn: sa.Connection) -> None:
    # writers take the write lock up front, so two never deadlock upgrading a read lock
    conn.exec_driver_sql("BEGIN" if conn.get_execution_options().get("wallbench_read") else "BEGIN IMMEDIATE")


def _among(
    conn: sa.Connection, table: sa.Table, run_id: str, keys: Sequence[Key], *columns: sa.Column
) -> Iterator[tuple[Key, tuple[Any, ...]]]:
    """The rows of ``table`` for those of ``keys`` it has: (key, values of ``columns``), a few
    hundred keys a query (a claim of a few keys does not read the whole run)."""
    key_columns = sa.tuple_(table.c.task, table.c.split, table.c.episode_index)
    for start in range(0, len(keys), 200):
        rows = conn.execute(
            sa.select(table.c.task, table.c.split, table.c.episode_index, *columns).where(
                table.c.run_id == run_id, key_columns.in_(keys[start : start + 200])
            )
        )
        for t, s, i, *values in rows:
            yield (t, s, int(i)), tuple(values)


def _key_clause(table: sa.Table, run_id: str, key: Key) -> sa.ColumnElement[bool]:
    task, split, index = key
    return sa.and_(
        table.c.run_id == run_id, table.c.task == task, table.c.split == split, table.c.episode_index == index
    )


def _key_binds(table: sa.Table) -> tuple[sa.ColumnElement[bool], ...]:
    return (
        table.c.task == sa.bindparam("k_task"),
        table.c.split == sa.bindparam("k_split"),
        table.c.episode_index == sa.bindparam("k_index"),
    )


def _key_update(run_id: str) -> sa.Update:
    return CLAIMS.update().where(CLAIMS.c.run_id == run_id, *_key_binds(CLAIMS))


def _key_params(keys: Sequence[Key]) -> list[dict[str, Any]]:
    return [{"k_task": t, "k_split": s, "k_index": i} for t, s, i in keys]


def _check_record(rec: dict[str, Any]) -> None:
    where = _name((rec.get("task"), rec.get("split"), rec.get("episode_index")))
    missing = [k for k in REQUIRED if k not in rec]
    if missing:
        raise ConfigError(f"episode record {where} lacks {', '.join(missing)}")
    if "seq" in rec:
        raise ConfigError(f"episode record {where} has a seq key: the store assigns it")
    for key, kind in _KINDS.items():
        value = rec.get(key)
        ok = {
            "str": isinstance(value, str),
            "str?": value is None or isinstance(value, str),
            "int": isinstance(value, int) and not isinstance(value, bool),
            "index": isinstance(value, int) and not isinstance(value, bool) and value >= 0,
            "bool": isinstance(value, bool),
            "number": isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value),
        }[kind]
        if not ok:
            want = {
                "str": "a string",
                "str?": "a string or None",
                "int": "an integer",
                "index": "an integer >= 0",
                "bool": "a bool",
                "number": "a finite number",
            }[kind]
            raise ConfigError(f"episode record {where}: {key} must be {want}, got {value!r}")
    try:
        canonical_json(rec)
    except (TypeError, ValueError) as exc:
        raise ConfigError(
            f"episode record {where} is not plain JSON (no NaN, infinity or numpy values): {exc}"
        ) from None


def _same(stored: Any, written: Any) -> bool:
    """A query column's value equals the record's (SQL types: a bool may come back as 0/1)."""
    if stored is None or written is None:
        return stored is None and written is None
    if isinstance(written, bool):
        return isinstance(stored, (bool, int)) and bool(stored) is written and stored in (0, 1)
    if isinstance(written, (int, float)):
        return isinstance(stored, (int, float)) and not isinstance(stored, bool) and stored == written
    return type(stored) is type(written) and stored == written
