"""A store's runs as a table: a pandas DataFrame, a CSV file or a Parquet file; or the store itself,
compressed, as an archive to keep.

One row per run, one column per identity field, per override of the sweep (``param.<dotted key>``), per
metric of :class:`netswarm.metrics.RunMetrics` and per bookkeeping field (wall time, events, version,
code fingerprint). All three forms share that layout, so a figure script can move between them freely.

Typing follows the metric's meaning: a float metric is float64 with NaN where the run left it undefined
(nobody arrived, nothing sent) or the run did not finish; an integer or boolean metric uses pandas'
nullable ``Int64`` / ``boolean`` so a failed run's missing value stays missing instead of becoming 0 or
False. An override column holds the value itself when every run's value is a number, string or boolean,
and its canonical JSON otherwise (a loss chain, a vector), so that equal values compare equal.

An archive (``FILE.sqlite.gz``) is not a table but the store: a vacuumed copy of the SQLite file, gzipped
(level 9, no timestamp), 270-290 bytes a run for a paper sweep. It is what ``results/`` commits beside
the pages its numbers are quoted in, so that the numbers survive the machine that made them: ``gunzip -c
results/fig9.sqlite.gz > out/figs/fig9.sqlite`` gives back a store that the figure scripts read and that a
sweep resumes, skipping every run it holds.
"""

from __future__ import annotations

import csv
import gzip
import json
import math
import shutil
import tempfile
import typing
from pathlib import Path
from typing import TYPE_CHECKING, Any

from netswarm.experiments.store import Store, open_existing
from netswarm.metrics import RunMetrics
from netswarm.outputs import replace_atomic, write_atomic

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["EXPORT_FORMATS", "dataframe", "export", "export_archive", "export_csv", "export_format",
           "export_parquet"]

_HEAD = ["run_key", "sweep", "point_index", "point_id", "seed"]
_MIDDLE = ["status", "error"]
_TAIL = ["wall_time_s", "events", "version", "code", "attempts", "finished_at"]

EXPORT_FORMATS = {".csv": "CSV", ".parquet": "Parquet", ".sqlite.gz": "archive"}


def export_format(target: str | Path) -> str | None:
    """The :data:`EXPORT_FORMATS` suffix ``target`` ends in (case-insensitive), or None."""
    name = Path(target).name.lower()
    return next((suffix for suffix in EXPORT_FORMATS if name.endswith(suffix)), None)


def _table(store: str | Path | Store, sweep: str | None,
           status: str | None) -> tuple[list[str], list[str], list[dict[str, Any]]]:
    """(param keys, metric names, rows with ``param.<key>`` entries) of the store's runs. The metric
    names end with the extra ones the rows hold (``run.metrics`` plug-ins' values, provenance such as
    ``reused_from``), from the store's ``extra`` column."""
    st, owned = open_existing(store)
    try:
        rows = st.rows(sweep=sweep, status=status)
        metric_names = list(st.metrics)
    finally:
        if owned:
            st.close()
    params = sorted({k for r in rows for k in r["params"]})
    taken = set(metric_names) | set(_HEAD) | set(_MIDDLE) | set(_TAIL)
    extras = sorted({k for r in rows for k in r["extra"]} - taken)
    for r in rows:
        r.update({f"param.{k}": v for k, v in r["params"].items()})
        r.update({k: v for k, v in r["extra"].items() if k not in taken})
    return params, metric_names + extras, rows


def _header(params: list[str], metric_names: list[str]) -> list[str]:
    return _HEAD + [f"param.{k}" for k in params] + _MIDDLE + metric_names + _TAIL


def dataframe(store: str | Path | Store, *, sweep: str | None = None,
              status: str | None = "finished") -> pd.DataFrame:
    """The store's runs (finished ones by default; ``status=None`` for all) as a pandas DataFrame."""
    import pandas as pd

    params, metric_names, rows = _table(store, sweep, status)
    columns = _header(params, metric_names)
    frame = pd.DataFrame.from_records([{c: r.get(c) for c in columns} for r in rows], columns=columns)
    hints = typing.get_type_hints(RunMetrics)
    for name in metric_names:
        py = hints.get(name)
        if py is None:  # an extra metric: numbers as float (None -> NaN), anything else as it is
            numeric = (v is None or (isinstance(v, int | float) and not isinstance(v, bool))
                       for v in frame[name])
            if all(numeric):
                frame[name] = pd.to_numeric(frame[name], errors="coerce").astype("float64")
            continue
        if py is bool:
            frame[name] = frame[name].astype("boolean")
        elif py is int:
            frame[name] = frame[name].astype("Int64")
        elif py is float:
            frame[name] = pd.to_numeric(frame[name], errors="coerce").astype("float64")
        else:
            frame[name] = frame[name].astype("string")
    for key in params:
        col = f"param.{key}"
        values = [v for v in frame[col] if v is not None]
        if not all(isinstance(v, int | float | str | bool) for v in values) or len(
                {type(v) for v in values} - {int, float}) > 1:
            frame[col] = [None if v is None else json.dumps(v, sort_keys=True) for v in frame[col]]
    for name, dtype in (("point_index", "Int64"), ("seed", "Int64"), ("events", "Int64"),
                        ("attempts", "Int64"), ("wall_time_s", "float64")):
        frame[name] = frame[name].astype(dtype)
    return frame


def _csv_cell(value: Any) -> Any:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, dict | list):
        return json.dumps(value, sort_keys=True)
    return value


def export_csv(store: str | Path | Store, target: str | Path, *, sweep: str | None = None) -> int:
    """Write every run (any status) as one CSV line, overrides flattened into ``param.<key>`` columns.

    Returns the number of runs written. The file is replaced atomically (its directory created as needed;
    ``--export`` is checked first against the output rule of :mod:`netswarm.outputs`).
    """
    params, metric_names, rows = _table(store, sweep, None)
    header = _header(params, metric_names)

    def write(fh: typing.IO[str]) -> None:
        w = csv.writer(fh)
        w.writerow(header)
        for r in rows:
            w.writerow([_csv_cell(r.get(c)) for c in header])

    path = Path(target)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, write, newline="")
    return len(rows)


def export_parquet(store: str | Path | Store, target: str | Path, *, sweep: str | None = None) -> int:
    """Write every run (any status) as a Parquet file with :func:`dataframe`'s columns and types;
    atomically, like :func:`export_csv`. Returns the number of runs written."""
    frame = dataframe(store, sweep=sweep, status=None)
    path = Path(target)
    path.parent.mkdir(parents=True, exist_ok=True)
    replace_atomic(path, lambda tmp: frame.to_parquet(tmp, engine="pyarrow", index=False))
    return len(frame)


def export_archive(store: str | Path | Store, target: str | Path, *, sweep: str | None = None) -> int:
    """Write the store (that sweep's rows, or all) as a gzipped SQLite file (:meth:`Store.snapshot`),
    atomically. Returns the number of runs written."""
    st, owned = open_existing(store)
    path = Path(target)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with tempfile.TemporaryDirectory(dir=path.parent) as tmp:
            plain = Path(tmp) / "store.sqlite"
            n = st.snapshot(plain, sweep=sweep)

            def produce(out: Path) -> None:
                # No name and no time in the header: the same store gives the same bytes.
                with plain.open("rb") as src, out.open("wb") as raw, \
                        gzip.GzipFile(filename="", mode="wb", compresslevel=9, fileobj=raw, mtime=0) as dst:
                    shutil.copyfileobj(src, dst)

            replace_atomic(path, produce)
    finally:
        if owned:
            st.close()
    return n


def export(store: str | Path | Store, target: str | Path, *, sweep: str | None = None) -> int:
    """Write the store as CSV, Parquet or an archive, chosen by ``target``'s suffix
    (:data:`EXPORT_FORMATS`)."""
    suffix = export_format(target)
    if suffix == ".parquet":
        return export_parquet(store, target, sweep=sweep)
    if suffix == ".csv":
        return export_csv(store, target, sweep=sweep)
    if suffix == ".sqlite.gz":
        return export_archive(store, target, sweep=sweep)
    raise ValueError(f"--export: the file name must end in {', '.join(EXPORT_FORMATS)}, not {target}")
