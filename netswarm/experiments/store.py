"""The results store: one SQLite file, one row per run of a sweep, written as each run finishes.

Table ``runs``, keyed by the run key (:class:`netswarm.experiments.sweep.RunSpec`): the sweep's name, the
point (``point_index``, ``point_id``, its overrides as JSON in ``params``, its whole scenario as JSON in
``scenario``), ``seed``, one column per :class:`netswarm.metrics.RunMetrics` field, ``status``
(``finished``; ``failed``: the run raised, ``error`` holds one line and ``traceback`` the rest; ``died``:
its worker died), ``wall_time_s``, ``events``, the package ``version`` and the ``code`` fingerprint
(:mod:`netswarm.fingerprint`; NULL in rows from before it existed) of what ran it, ``attempts`` and
``finished_at`` (UTC, ISO 8601). Table ``sweeps`` remembers each sweep's definition.

The file is in WAL mode with ``synchronous = FULL`` and every row is its own committed transaction, so a
sweep killed at any moment (even ``kill -9``) loses no finished run; re-running it skips them. A finished
row is never overwritten. Columns for metrics added to :class:`RunMetrics` later are added to old stores
when they are opened; a result key the schema does not know goes to the ``extra`` JSON column.

Figure scripts read it with :func:`results` (rows as dicts; NaN and booleans restored), as a pandas data
frame (:mod:`netswarm.experiments.export`), or plain SQL, e.g.
``SELECT json_extract(params, '$."radio.range_m"') AS rc, avg(travel_time_s) FROM runs
WHERE status = 'finished' GROUP BY rc``.
"""

from __future__ import annotations

import json
import math
import sqlite3
import typing
from collections.abc import Iterable, Mapping
from dataclasses import fields
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from netswarm.metrics import RunMetrics

if TYPE_CHECKING:
    from netswarm.experiments.sweep import RunSpec

__all__ = ["STATUSES", "Store", "StoreError", "metric_columns", "open_existing", "results"]

STATUSES = ("finished", "failed", "died")

# Identity and bookkeeping columns, in table order; the metric columns follow.
_ID_COLUMNS: list[tuple[str, str]] = [
    ("run_key", "TEXT PRIMARY KEY"),
    ("sweep", "TEXT NOT NULL"),
    ("point_index", "INTEGER NOT NULL"),
    ("point_id", "TEXT NOT NULL"),
    ("seed", "INTEGER NOT NULL"),
    ("params", "TEXT NOT NULL"),
    ("status", "TEXT NOT NULL CHECK (status IN ('finished', 'failed', 'died'))"),
    ("error", "TEXT"),
]
_TAIL_COLUMNS: list[tuple[str, str]] = [
    ("wall_time_s", "REAL"),
    ("events", "INTEGER"),
    ("version", "TEXT"),
    ("code", "TEXT"),
    ("attempts", "INTEGER NOT NULL DEFAULT 1"),
    ("finished_at", "TEXT"),
    ("extra", "TEXT"),
    ("traceback", "TEXT"),
    ("scenario", "TEXT NOT NULL"),
]


class StoreError(ValueError):
    """A store that cannot be opened or read; ``str()`` is one line."""


def _sql_type(py: Any) -> str:
    if py is bool or py is int:
        return "INTEGER"
    if py is float:
        return "REAL"
    if py is str:
        return "TEXT"
    args = [a for a in typing.get_args(py) if a is not type(None)]
    return _sql_type(args[0]) if len(args) == 1 else "TEXT"


def metric_columns() -> dict[str, str]:
    """RunMetrics field -> SQLite column type, in field order."""
    hints = typing.get_type_hints(RunMetrics)
    return {f.name: _sql_type(hints[f.name]) for f in fields(RunMetrics)}


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


def _db_value(value: Any) -> Any:
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, int | float | str) or value is None:
        return value
    return json.dumps(value, sort_keys=True)


class Store:
    """An open results store; creates the file, its directory and its schema as needed. (The command line
    checks ``--store`` first against the output rule of :mod:`netswarm.outputs`, which creates nothing.)"""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if self.path.exists() and not self.path.is_file():
            raise StoreError(f"{self.path}: not a file")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._db = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
            self._db.execute("PRAGMA busy_timeout = 30000")
            self._db.execute("PRAGMA journal_mode = WAL")
            self._db.execute("PRAGMA synchronous = FULL")
            self._create_schema()
        except sqlite3.DatabaseError as err:
            raise StoreError(f"{self.path}: not a results store ({err})") from None
        self.metrics = metric_columns()

    # ------------------------------------------------------------------------------- schema
    def _create_schema(self) -> None:
        metric_cols = metric_columns()
        clash = set(metric_cols) & {c for c, _ in _ID_COLUMNS + _TAIL_COLUMNS}
        if clash:
            raise StoreError(f"RunMetrics field {sorted(clash)[0]!r} clashes with a store column")
        cols = _ID_COLUMNS + list(metric_cols.items()) + _TAIL_COLUMNS
        with self._tx():
            self._db.execute(f"CREATE TABLE IF NOT EXISTS runs ({', '.join(f'{c} {t}' for c, t in cols)})")
            # Stores made before a metric existed gain its column (NULL for their rows).
            have = {row[1] for row in self._db.execute("PRAGMA table_info(runs)")}
            for c, t in cols:
                if c not in have:
                    self._db.execute(f"ALTER TABLE runs ADD COLUMN {c} {t.replace('NOT NULL', '')}")
            self._db.execute("CREATE INDEX IF NOT EXISTS runs_sweep_status ON runs (sweep, status)")
            self._db.execute("CREATE TABLE IF NOT EXISTS sweeps (name TEXT PRIMARY KEY, source TEXT, "
                             "definition TEXT NOT NULL, runs INTEGER NOT NULL, updated_at TEXT NOT NULL)")
        self.columns = [row[1] for row in self._db.execute("PRAGMA table_info(runs)")]

    def _tx(self) -> sqlite3.Connection:
        # isolation_level=None plus explicit BEGIN/COMMIT (via the connection's context manager after a
        # BEGIN) keeps each write one short transaction.
        self._db.execute("BEGIN IMMEDIATE")
        return self._db

    # ------------------------------------------------------------------------------- writing
    def put_sweep(self, name: str, definition: Mapping[str, Any], runs: int, source: str | None) -> None:
        """Remember a sweep's definition (re-recorded on every invocation)."""
        with self._tx():
            self._db.execute(
                "INSERT INTO sweeps (name, source, definition, runs, updated_at) VALUES (?, ?, ?, ?, ?) "
                "ON CONFLICT (name) DO UPDATE SET source = excluded.source, definition = "
                "excluded.definition, runs = excluded.runs, updated_at = excluded.updated_at",
                (name, source, json.dumps(definition, sort_keys=True), runs, _now()))

    def put_result(self, spec: RunSpec, result: Mapping[str, Any], *, replace: bool = False) -> None:
        """Commit a finished run's row. A run already stored as finished keeps its row, unless ``replace``
        (a run made again by other code: ``netswarm sweep --other-code rerun``)."""
        values: dict[str, Any] = {c: _db_value(result.get(c)) for c in self.metrics}
        known = set(self.metrics) | {"wall_time_s", "events", "version", "code"}
        extra = {k: v for k, v in result.items() if k not in known}
        values.update(wall_time_s=result.get("wall_time_s"), events=result.get("events"),
                      version=result.get("version"), code=result.get("code"), error=None, traceback=None,
                      extra=json.dumps(extra, sort_keys=True, default=str) if extra else None)
        self._upsert(spec, "finished", values, replace=replace)

    def put_failure(self, spec: RunSpec, status: str, error: str, traceback: str | None = None) -> None:
        """Commit a run that raised (``failed``) or whose worker died (``died``)."""
        if status not in ("failed", "died"):
            raise ValueError(f"status: must be 'failed' or 'died', got {status!r}")
        values: dict[str, Any] = dict.fromkeys(self.metrics)
        values.update(wall_time_s=None, events=None, version=None, code=None, extra=None,
                      error=" ".join(error.split()), traceback=traceback)
        self._upsert(spec, status, values)

    def _upsert(self, spec: RunSpec, status: str, values: dict[str, Any], *, replace: bool = False) -> None:
        row = {"run_key": spec.key, "sweep": spec.sweep, "point_index": spec.point_index,
               "point_id": spec.point_id, "seed": spec.seed,
               "params": json.dumps(spec.overrides, sort_keys=True), "status": status,
               "scenario": json.dumps(spec.scenario, sort_keys=True), "finished_at": _now(), **values}
        cols = list(row)
        update = ", ".join(f"{c} = excluded.{c}" for c in cols if c != "run_key")
        # A finished row is final: a late duplicate result, or a failure report, never replaces it.
        sql = (f"INSERT INTO runs ({', '.join(cols)}) VALUES ({', '.join('?' for _ in cols)}) "
               f"ON CONFLICT (run_key) DO UPDATE SET {update}, attempts = runs.attempts + 1"
               + ("" if replace else " WHERE runs.status != 'finished'"))
        with self._tx():
            self._db.execute(sql, [row[c] for c in cols])

    def prune(self, sweep: str, keep: Iterable[str]) -> int:
        """Delete the rows of ``sweep`` whose key is not in ``keep``; how many went.

        A sweep's run keys hash its resolved base scenario, so editing the sweep file or a scenario model
        that gained a field gives every run a new key, and the old rows would otherwise sit beside the
        new ones under the same sweep name.
        """
        wanted = set(keep)
        stale = [k for k in self.statuses(sweep) if k not in wanted]
        with self._tx():
            self._db.executemany("DELETE FROM runs WHERE run_key = ?", [(k,) for k in stale])
        return len(stale)

    # ------------------------------------------------------------------------------- reading
    def finished_keys(self) -> set[str]:
        return {r[0] for r in self._db.execute("SELECT run_key FROM runs WHERE status = 'finished'")}

    def finished_codes(self) -> dict[str, str | None]:
        """run key -> code fingerprint of every finished row (None: a row from before fingerprints)."""
        return dict(self._db.execute("SELECT run_key, code FROM runs WHERE status = 'finished'").fetchall())

    def finished_costs(self, sweep: str) -> dict[str, tuple[float, str | None]]:
        """run key -> (wall time in s, code fingerprint) of every finished row of ``sweep``."""
        rows = self._db.execute("SELECT run_key, wall_time_s, code FROM runs WHERE status = 'finished' "
                                "AND sweep = ?", (sweep,)).fetchall()
        return {key: (float(wall), code) for key, wall, code in rows}

    def statuses(self, sweep: str | None = None) -> dict[str, str]:
        """run key -> status, for one sweep or all."""
        q, args = "SELECT run_key, status FROM runs", tuple[str, ...]()
        if sweep is not None:
            q, args = q + " WHERE sweep = ?", (sweep,)
        return dict(self._db.execute(q, args).fetchall())

    def raw_rows(self, sweep: str | None = None) -> list[tuple[Any, ...]]:
        """Every row exactly as stored, ordered by run key (for comparing stores byte for byte)."""
        q, args = "SELECT * FROM runs", tuple[str, ...]()
        if sweep is not None:
            q, args = q + " WHERE sweep = ?", (sweep,)
        return self._db.execute(q + " ORDER BY run_key", args).fetchall()

    def rows(self, *, sweep: str | None = None, status: str | None = "finished",
             keys: Iterable[str] | None = None) -> list[dict[str, Any]]:
        """Rows as dicts, ordered by (point_index, seed): ``params`` and ``scenario`` decoded, NaN (stored
        as NULL by SQLite) and booleans restored in the metric columns of finished rows."""
        where, args = [], []
        if sweep is not None:
            where.append("sweep = ?")
            args.append(sweep)
        if status is not None:
            where.append("status = ?")
            args.append(status)
        q = "SELECT * FROM runs" + (f" WHERE {' AND '.join(where)}" if where else "")
        cur = self._db.execute(q + " ORDER BY sweep, point_index, seed", args)
        names = [d[0] for d in cur.description]
        wanted = set(keys) if keys is not None else None
        hints = typing.get_type_hints(RunMetrics)
        out = []
        for raw in cur:
            row = dict(zip(names, raw, strict=True))
            if wanted is not None and row["run_key"] not in wanted:
                continue
            row["params"] = json.loads(row["params"])
            row["scenario"] = json.loads(row["scenario"])
            row["extra"] = json.loads(row["extra"]) if row.get("extra") else {}
            if row["status"] == "finished":
                for name in self.metrics:
                    v, py = row.get(name), hints[name]
                    if py is bool and v is not None:
                        row[name] = bool(v)
                    elif py is float and v is None:
                        row[name] = math.nan
            out.append(row)
        return out

    # ------------------------------------------------------------------------------- lifetime
    def snapshot(self, target: str | Path, *, sweep: str | None = None) -> int:
        """Copy the store, every committed row (its WAL included), to the new file ``target`` as one
        self-contained, vacuumed SQLite file (journal mode DELETE: nothing beside it); with ``sweep``,
        that sweep's rows only. Returns the number of runs copied. SQLite's online backup reads a
        consistent state while a sweep goes on writing."""
        copy = sqlite3.connect(target, isolation_level=None)
        try:
            self._db.backup(copy)
            copy.execute("PRAGMA journal_mode = DELETE")
            if sweep is not None:
                copy.execute("DELETE FROM runs WHERE sweep != ?", (sweep,))
                copy.execute("DELETE FROM sweeps WHERE name != ?", (sweep,))
            copy.execute("VACUUM")
            return int(copy.execute("SELECT count(*) FROM runs").fetchone()[0])
        finally:
            copy.close()

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_existing(store: str | Path | Store) -> tuple[Store, bool]:
    """``store`` open (and whether the caller opened it, so must close it); a path must exist."""
    if isinstance(store, Store):
        return store, False
    if not Path(store).is_file():
        raise StoreError(f"{store}: no such store")
    return Store(store), True


def results(store: str | Path | Store, *, sweep: str | None = None,
            status: str | None = "finished") -> list[dict[str, Any]]:
    """The store's rows as dicts (finished runs by default; ``status=None`` for all), for figure scripts."""
    st, owned = open_existing(store)
    try:
        return st.rows(sweep=sweep, status=status)
    finally:
        if owned:
            st.close()
