"""The results store: an embedded DuckDB file, with each run's trace as Parquet beside it.

Tables::

    runs    (run_id, scenario, controller, seed, config, config_hash, version, git_revision,
             status, diverged_at, wall_time, created_at)
    metrics (run_id, key, channel, value)

``config`` is the full resolved scenario (after ``--set`` overrides) as JSON and
``config_hash`` its SHA-256, so runs of the same setup group together. ``metrics`` holds the
composite value of each index with ``channel = 'all'`` and the per-channel values under the
channel's name (``q1``, ``tau2``). A run is recorded in one transaction: fully or not at all.

    >>> store = trackctl.store.open("out/results.duckdb")
    >>> store.runs()          # pandas DataFrame
    >>> store.metrics()       # long format: run_id, key, channel, value
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import subprocess
import uuid
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import duckdb
import pandas as pd

import trackctl
from trackctl.core.result import RunResult
from trackctl.scenarios.schema import Scenario

SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    run_id VARCHAR PRIMARY KEY,
    scenario VARCHAR NOT NULL,
    controller VARCHAR NOT NULL,
    seed BIGINT NOT NULL,
    config JSON NOT NULL,
    config_hash VARCHAR NOT NULL,
    version VARCHAR NOT NULL,
    git_revision VARCHAR NOT NULL,
    status VARCHAR NOT NULL,
    diverged_at DOUBLE,
    wall_time DOUBLE NOT NULL,
    created_at TIMESTAMP NOT NULL
);
CREATE TABLE IF NOT EXISTS metrics (
    run_id VARCHAR NOT NULL,
    key VARCHAR NOT NULL,
    channel VARCHAR NOT NULL,
    value DOUBLE,
    PRIMARY KEY (run_id, key, channel)
);
CREATE TABLE IF NOT EXISTS study_runs (
    study VARCHAR NOT NULL,
    kind VARCHAR NOT NULL,
    key VARCHAR NOT NULL,
    value JSON NOT NULL,
    seed BIGINT NOT NULL,
    run_id VARCHAR NOT NULL
);
"""
SCHEMA_TABLES = ("runs", "metrics", "study_runs")
"""The tables ``SCHEMA`` creates in every store."""


def config_json(config: dict[str, Any]) -> str:
    """Canonical JSON of a resolved scenario (sorted keys), what is stored and hashed."""
    return json.dumps(config, sort_keys=True, separators=(",", ":"), allow_nan=True)


def config_hash(config: dict[str, Any]) -> str:
    """SHA-256 of ``config_json(config)``."""
    return hashlib.sha256(config_json(config).encode()).hexdigest()


@functools.cache
def git_revision() -> str:
    """The git revision of the trackctl source tree, or ``"unknown"`` outside a checkout."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(trackctl.__file__).parent,
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 else "unknown"


def index_rows(
    composite: dict[str, float],
    per_channel: dict[str, dict[str, list[float]]],
    channel_names: dict[str, list[str]],
) -> list[tuple[str, str, float]]:
    """``(key, channel, value)`` rows: composite values under ``"all"``, then each channel's
    value under its name (``q1``, ``tau2``; its index where no name is given).
    """
    rows = [(key, "all", value) for key, value in composite.items()]
    for signal, per_key in per_channel.items():
        labels = channel_names.get(signal, [])
        for key, values in per_key.items():
            rows += [
                (key, labels[i] if i < len(labels) else str(i), v) for i, v in enumerate(values)
            ]
    return rows


def metric_rows(result: RunResult, i: int = 0) -> list[tuple[str, str, float]]:
    """``(key, channel, value)`` rows of run ``i``'s indices; none for an unstable run."""
    metrics = result.metrics_of(i)
    if metrics is None:
        return []
    rows = index_rows(metrics, result.per_channel_of(i), result.channel_names)
    for key, values in result.lists_of(i).items():
        rows += [(key, f"{k}", v) for k, v in enumerate(values)]
    return rows


@dataclass
class Store:
    """An open results store. Use as a context manager or call ``close()``.

    Attributes
    ----------
    path : Path
        The DuckDB file; traces go to ``path.parent / "traces"``.
    """

    path: Path
    connection: duckdb.DuckDBPyConnection

    @property
    def traces_dir(self) -> Path:
        """Folder of the runs' Parquet traces."""
        return self.path.parent / "traces"

    def record(self, scenario: Scenario, result: RunResult, i: int = 0) -> str:
        """Record run ``i`` of ``result`` (row, metrics and, for a recorded run, its Parquet
        trace); return its run id.

        The trace file is written first and the rows inserted in one transaction; if the
        insert fails nothing is left in the tables and the trace file is removed.
        """
        run_id = uuid.uuid4().hex
        trace_path = self.traces_dir / f"{run_id}.parquet"
        if result.traces is not None:
            write_atomically(trace_path, lambda tmp: result.trace(i).to_pandas().to_parquet(tmp))
        config = scenario.resolved
        con = self.connection
        try:
            con.execute("BEGIN TRANSACTION")
            con.execute(
                "INSERT INTO runs VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                [
                    run_id,
                    scenario.name,
                    result.controller,
                    result.seeds[i],
                    config_json(config),
                    config_hash(config),
                    trackctl.__version__,
                    git_revision(),
                    result.status(i),
                    result.diverged(i),
                    result.wall_time,
                    datetime.now(UTC).replace(tzinfo=None),
                ],
            )
            rows = metric_rows(result, i)
            if rows:
                con.executemany(
                    "INSERT INTO metrics VALUES (?, ?, ?, ?)", [(run_id, *row) for row in rows]
                )
            con.execute("COMMIT")
        except BaseException:
            rollback(con)
            trace_path.unlink(missing_ok=True)
            raise
        return run_id

    def link(self, study: str, kind: str, key: str, value: Any, seed: int, run_id: str) -> None:
        """Say which study run ``run_id`` belongs to: a ``seed`` run or a ``sensitivity``
        run with ``key`` set to ``value``.
        """
        self.connection.execute(
            "INSERT INTO study_runs VALUES (?, ?, ?, ?, ?, ?)",
            [study, kind, key, json.dumps(value), seed, run_id],
        )

    def absorb(self, part: Path) -> None:
        """Move every row of the store file ``part`` (written beside this one, so its traces
        are already in ``traces_dir``) into this store, in one transaction; then delete
        ``part``. A failed insert leaves this store as it was and ``part`` in place.
        """
        con = self.connection
        con.execute(f"ATTACH '{part}' AS part (READ_ONLY)")
        try:
            con.execute("BEGIN TRANSACTION")
            for table in SCHEMA_TABLES:
                con.execute(f"INSERT INTO {table} SELECT * FROM part.{table}")
            con.execute("COMMIT")
        except BaseException:
            rollback(con)
            raise
        finally:
            con.execute("DETACH part")
        part.unlink()
        part.with_name(part.name + ".wal").unlink(missing_ok=True)

    def runs(self) -> pd.DataFrame:
        """All runs, oldest first."""
        return self.connection.execute("SELECT * FROM runs ORDER BY created_at").df()

    def metrics(self, run_id: str | None = None) -> pd.DataFrame:
        """Metrics in long format, for one run or all."""
        if run_id is None:
            return self.connection.execute(
                "SELECT * FROM metrics ORDER BY run_id, key, channel"
            ).df()
        return self.connection.execute(
            "SELECT * FROM metrics WHERE run_id = ? ORDER BY key, channel", [run_id]
        ).df()

    def trace(self, run_id: str) -> pd.DataFrame:
        """The recorded trace of a run (the ``Trace.to_pandas()`` frame)."""
        return pd.read_parquet(self.traces_dir / f"{run_id}.parquet")

    def config(self, run_id: str) -> dict[str, Any]:
        """The resolved scenario a run was made with."""
        row = self.connection.execute(
            "SELECT config FROM runs WHERE run_id = ?", [run_id]
        ).fetchone()
        if row is None:
            raise KeyError(f"no run {run_id!r} in {self.path}")
        return json.loads(row[0])

    def close(self) -> None:
        """Close the database."""
        self.connection.close()

    def __enter__(self) -> Store:
        """The open store."""
        return self

    def __exit__(self, *exc) -> None:
        """Close the store."""
        self.close()


OWN_TABLES = {"runs", "metrics", "study_runs", "campaigns", "campaign_runs"}
"""The tables a trackctl store holds (campaign tables are added by ``campaign.record``)."""


class StoreError(ValueError):
    """A results store that cannot be used: one line naming the file and why."""


def rollback(connection: duckdb.DuckDBPyConnection) -> None:
    """Roll back the open transaction; a failing rollback (a full disk) never hides the error
    that made it necessary.
    """
    try:
        connection.execute("ROLLBACK")
    except duckdb.Error:
        pass


def write_atomically(path: Path, write) -> None:
    """Write ``path`` through ``write(tmp)`` to a temporary file beside it, renamed into
    place only when complete: a failed write (a full disk) leaves no partial file.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def prepare_folder(folder: Path) -> None:
    """Create ``folder`` (an ``--out`` target) or check the existing one is a writable folder.

    Raises
    ------
    StoreError
        If it is a file, cannot be created, or cannot be written.
    """
    if folder.exists() and not folder.is_dir():
        raise StoreError(f"{folder}: --out must be a folder, and this is a file")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise StoreError(f"{folder}: cannot create the output folder ({exc.strerror})") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise StoreError(f"{folder}: the output folder is not writable")


def _connect(path: Path, read_only: bool = False) -> duckdb.DuckDBPyConnection:
    try:
        return duckdb.connect(str(path), read_only=read_only)
    except duckdb.IOException as exc:
        text = str(exc)
        if "lock" in text.lower():
            holder = text.split("Conflicting lock is held in", 1)[-1].strip().rstrip(".")
            raise StoreError(
                f"{path}: another process is writing this store ({holder}); wait for it to "
                f"finish or use another --out folder"
            ) from None
        raise StoreError(f"{path}: cannot be opened as a results store ({text})") from None
    except duckdb.Error as exc:
        raise StoreError(f"{path}: not a readable results store ({exc})") from None


def _check_foreign(path: Path) -> None:
    """Refuse, without writing to it, a DuckDB file that holds tables of someone else."""
    connection = _connect(path, read_only=True)
    try:
        tables = {row[0] for row in connection.execute("SHOW TABLES").fetchall()}
    except duckdb.Error as exc:
        raise StoreError(f"{path}: not a readable results store ({exc})") from None
    finally:
        connection.close()
    foreign = sorted(tables - OWN_TABLES)
    if foreign:
        raise StoreError(
            f"{path}: holds tables that are not a trackctl store's ({', '.join(foreign)}); "
            f"refusing to add to it: use another --out folder"
        )


def open_store_checked(path: Path) -> None:
    """Check, before any work, that a store can be opened at ``path`` (its folder writable,
    the file absent or a trackctl store not in use), leaving everything as it was.

    Raises
    ------
    StoreError
    """
    prepare_folder(path.parent)
    if path.exists():
        if path.is_dir():
            raise StoreError(f"{path}: is a folder, not a results store")
        _check_foreign(path)
        _connect(path).close()  # the writer's lock is free


def open(path: str | Path) -> Store:  # noqa: A001 - the natural name: trackctl.store.open(path)
    """Open (creating if needed) the results store at ``path``.

    An existing file is checked first, read-only: a foreign DuckDB file, a corrupt one, or
    one that another process is writing is refused and left as it was.

    Raises
    ------
    StoreError
        With one line naming the file and the reason.
    """
    path = Path(path)
    prepare_folder(path.parent)
    if path.exists():
        if path.is_dir():
            raise StoreError(f"{path}: is a folder, not a results store")
        _check_foreign(path)
    connection = _connect(path)
    connection.execute(SCHEMA)
    return Store(path=path, connection=connection)
