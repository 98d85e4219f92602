"""The sweep store: an SQLite index, one folder per run and a Parquet summary table.

Layout of a sweep folder::

    sweep.sqlite           index (WAL): meta, plan (one row per planned run), runs (one per key)
    runs/<key>/            run.json, results.parquet (recorded signals), summary.json, ...
    table.parquet          summary table: one row per planned run (axes, metrics, status, ...)
    maps/                  heatmaps and the prediction comparison (see cosim.sweep.maps)

Commit protocol: a run's files are written into a temporary sibling folder, renamed to
``runs/<key>``, and only then is its row inserted, in one transaction. A row therefore always
names a complete folder; a folder without a row (the driver was killed in between) is
rewritten on resume. The driver is the only writer.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import sqlite3
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .task import RunOutcome

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS plan (
    run_index INTEGER PRIMARY KEY, key TEXT NOT NULL, replicate INTEGER NOT NULL,
    seed INTEGER NOT NULL, point TEXT NOT NULL, scenario TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    key TEXT PRIMARY KEY, status TEXT NOT NULL, error TEXT NOT NULL, metrics TEXT NOT NULL,
    success INTEGER, started REAL NOT NULL, wall_s REAL NOT NULL, host TEXT NOT NULL,
    committed REAL NOT NULL);
"""

DATABASE = "sweep.sqlite"


def is_store(folder: Path) -> bool:
    """True if ``folder`` holds a sweep store."""
    return (Path(folder) / DATABASE).is_file()


class Store:
    """A sweep folder; open it with ``Store(folder)`` (created if missing)."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.runs_dir = self.folder / "runs"
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        for leftover in self.runs_dir.glob(".*"):  # half-written by a driver that was killed
            shutil.rmtree(leftover, ignore_errors=True)
        self._db = sqlite3.connect(self.folder / DATABASE, timeout=30)
        self._db.execute("PRAGMA journal_mode=WAL")
        # NORMAL is durable across process kills in WAL mode (only power loss may drop commits)
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.executescript(_SCHEMA)
        self._db.commit()

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- meta and plan ------------------------------------------------------------------------

    def set_meta(self, **values: Any) -> None:
        """Store JSON-compatible values under their names."""
        with self._db:
            self._db.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)",
                                 [(k, json.dumps(v)) for k, v in values.items()])

    def meta(self) -> dict[str, Any]:
        return {name: json.loads(value) for name, value in self._db.execute("SELECT name, value FROM meta")}

    def write_plan(self, rows: Iterable[tuple[int, str, int, int, dict, dict]]) -> None:
        """Replace the plan: ``(run_index, key, replicate, seed, point, scenario)`` per run."""
        with self._db:
            self._db.execute("DELETE FROM plan")
            self._db.executemany("INSERT INTO plan VALUES (?, ?, ?, ?, ?, ?)",
                                 [(i, k, r, s, json.dumps(p), json.dumps(sc)) for i, k, r, s, p, sc in rows])

    def plan(self) -> pd.DataFrame:
        """The planned runs: run_index, key, replicate, seed, point (dict), scenario (dict)."""
        frame = pd.read_sql_query("SELECT * FROM plan ORDER BY run_index", self._db)
        for column in ("point", "scenario"):
            frame[column] = frame[column].map(json.loads)
        return frame

    # -- runs ---------------------------------------------------------------------------------

    def commit(self, outcome: RunOutcome) -> Path:
        """Write the run's files and its row, atomically; returns its folder."""
        final = self.runs_dir / outcome.key
        tmp = Path(tempfile.mkdtemp(prefix=f".{outcome.key[:16]}.", dir=self.runs_dir))
        try:
            for name, content in outcome.files.items():
                (tmp / name).write_bytes(content)
            if final.exists():  # left by a driver killed between rename and row
                shutil.rmtree(final)
            os.replace(tmp, final)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        with self._db:
            self._db.execute(
                "INSERT OR REPLACE INTO runs VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (outcome.key, outcome.status, outcome.error, json.dumps(outcome.metrics),
                 None if outcome.success is None else int(outcome.success),
                 outcome.started, outcome.wall_s, outcome.host, time.time()),
            )
        return final

    def runs(self) -> pd.DataFrame:
        """One row per committed key (metrics as a dict)."""
        frame = pd.read_sql_query("SELECT * FROM runs", self._db)
        frame["metrics"] = frame["metrics"].map(json.loads)
        return frame

    def frame(self, key: str) -> pd.DataFrame:
        """Recorded signals of run ``key`` (time and one column per signal)."""
        return pd.read_parquet(self.runs_dir / key / "results.parquet")

    # -- the summary table --------------------------------------------------------------------

    def table(self) -> pd.DataFrame:
        """One row per planned run: run_index, axes, replicate, seed, metrics, success,
        status ("complete", "failed" or "pending"), error, wall_s, started, key."""
        plan = self.plan()
        runs = self.runs().set_index("key")
        meta = self.meta()
        axes = meta.get("axes", [])
        metric_names = meta.get("metrics", [])
        rows = []
        for item in plan.itertuples(index=False):
            row: dict[str, Any] = {"run_index": item.run_index}
            row.update({name: item.point.get(name) for name in axes})
            row.update(replicate=item.replicate, seed=item.seed)
            done = runs.loc[item.key] if item.key in runs.index else None
            metrics = done["metrics"] if done is not None else {}
            row.update({name: metrics.get(name, float("nan")) for name in metric_names})
            success = done["success"] if done is not None else None
            row["success"] = None if success is None or pd.isna(success) else bool(success)
            row.update(status=done["status"] if done is not None else "pending",
                       error=done["error"] if done is not None else "",
                       wall_s=float(done["wall_s"]) if done is not None else float("nan"),
                       started=float(done["started"]) if done is not None else float("nan"),
                       key=item.key)
            rows.append(row)
        return pd.DataFrame(rows)

    def write_table(self) -> Path:
        """Write ``table.parquet`` (atomically) and return its path."""
        path = self.folder / "table.parquet"
        table = self.table()
        # mixed-type columns (labels, strings) would not convert to Arrow: keep them as text
        for column in table.columns:
            if table[column].dtype == object and column not in ("success",):
                present = [v for v in table[column] if v is not None and not (isinstance(v, float) and math.isnan(v))]
                if present and all(isinstance(v, bool | np.bool_) for v in present):
                    # a boolean metric with failed runs (NaN): nullable booleans, not text
                    table[column] = table[column].map(lambda v: bool(v) if isinstance(v, bool | np.bool_) else None)
                    table[column] = table[column].astype("boolean")
                    continue
                kinds = {type(v) for v in table[column] if v is not None}
                if len(kinds) > 1 or (kinds and not kinds <= {str, bool, float, int}):
                    table[column] = table[column].map(lambda v: None if v is None else str(v))
        tmp = path.with_suffix(".parquet.tmp")
        table.to_parquet(tmp, index=False)
        os.replace(tmp, path)
        return path
