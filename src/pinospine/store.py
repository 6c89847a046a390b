"""The results store: one SQLite file, one row per (model, speed, stride frequency, stage).

Each finished sweep point is written in one transaction (both of its stages at once), so a
run killed at any moment — Ctrl-C or ``kill -9`` — loses only the points in progress, and a
rerun skips what is stored. The file uses SQLite's WAL journal with a busy timeout, so two
sweeps may write to one file; the UNIQUE key and ``INSERT OR IGNORE`` keep a point that two
writers finish from being stored twice.
"""

from __future__ import annotations

import json
import math
import platform
import sqlite3
import time
from collections.abc import Iterable
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from .errors import PinospineError

SCHEMA_VERSION = 1
STAGES = ("selection", "optimisation")

_COLUMNS = (
    ("model", "TEXT NOT NULL"), ("speed", "REAL NOT NULL"), ("stride_frequency", "REAL NOT NULL"),
    ("stage", "TEXT NOT NULL"), ("feasible", "INTEGER NOT NULL"), ("complete", "INTEGER NOT NULL"),
    ("cost_of_transport", "REAL"), ("selection_objective", "REAL"), ("total_work", "REAL"),
    ("violation_measure", "REAL"), ("n_violations", "INTEGER"), ("max_impulse_force", "REAL"),
    ("max_vertical_impulse", "REAL"), ("max_impulsive_torque", "REAL"), ("max_impulsive_torque_joint", "TEXT"),
    ("max_impulsive_torque_where", "TEXT"), ("budget", "TEXT"), ("rng", "INTEGER"), ("seed_origin", "TEXT"),
    ("evaluations", "INTEGER"), ("wall_time", "REAL"), ("versions", "TEXT"), ("created", "REAL"),
    ("gait", "TEXT NOT NULL"),
)
COLUMNS = tuple(c for c, _ in _COLUMNS)
SUMMARY_COLUMNS = tuple(c for c in COLUMNS if c not in ("gait", "versions"))


def key(value: float) -> float:
    """Grid values are stored rounded to 1e-6 so that 7.5 and 7.5000000001 are one point."""
    return round(float(value), 6)


def versions() -> dict[str, str]:
    """Package and dependency versions recorded with every row."""
    out = {"python": platform.python_version(), "machine": platform.machine()}
    for dist in ("pinospine", "pin", "numpy", "scipy"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "unknown"
    return out


@dataclass(frozen=True)
class StoredPoint:
    """A row of the store (``gait`` is the gait JSON text, CONVENTIONS §4)."""

    row: dict

    def __getattr__(self, name):
        try:
            return self.row[name]
        except KeyError as exc:
            raise AttributeError(name) from exc

    @property
    def gait_document(self) -> dict:
        return json.loads(self.row["gait"])


class ResultStore:
    """Open (creating if needed) a results database.

    Parameters
    ----------
    path : str or Path
        The SQLite file.
    readonly : bool
        Open an existing file without creating or migrating anything.
    """

    def __init__(self, path: str | Path, readonly: bool = False):
        self.path = Path(path)
        if readonly and not self.path.is_file():
            raise PinospineError(f"db: no results database at {str(self.path)!r}")
        try:
            if readonly:
                self.conn = sqlite3.connect(f"file:{self.path}?mode=ro", uri=True, timeout=30.0, isolation_level=None)
            else:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                self.conn = sqlite3.connect(str(self.path), timeout=60.0, isolation_level=None)
                self.conn.execute("PRAGMA journal_mode=WAL")
            self.conn.execute("PRAGMA busy_timeout=60000")
            self.conn.row_factory = sqlite3.Row
            if not readonly:
                self._init()
            self._check()
        except sqlite3.DatabaseError as exc:
            raise PinospineError(f"db: {str(self.path)!r} is not a readable pinospine results database ({exc})"
                                 ) from exc

    def _init(self) -> None:
        with self.conn:
            self.conn.execute("BEGIN IMMEDIATE")
            self.conn.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            self.conn.execute("INSERT OR IGNORE INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
            self.conn.execute("INSERT OR IGNORE INTO meta VALUES ('application', 'pinospine')")
            cols = ", ".join(f"{c} {t}" for c, t in _COLUMNS)
            self.conn.execute(f"CREATE TABLE IF NOT EXISTS points (id INTEGER PRIMARY KEY, {cols}, "
                              "UNIQUE (model, speed, stride_frequency, stage))")

    def _check(self) -> None:
        try:
            row = self.conn.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()
        except sqlite3.OperationalError as exc:
            raise PinospineError(f"db: {str(self.path)!r} is not a pinospine results database") from exc
        if row is None or int(row[0]) != SCHEMA_VERSION:
            raise PinospineError(f"db: {str(self.path)!r} has schema version {row and row[0]}, expected "
                                 f"{SCHEMA_VERSION}")

    # ------------------------------------------------------------------ writing
    def put_point(self, rows: Iterable[dict]) -> int:
        """Store the rows of one finished point in one transaction; returns how many were new."""
        rows = list(rows)
        added = 0
        placeholders = ", ".join("?" for _ in COLUMNS)
        with self.conn:
            self.conn.execute("BEGIN IMMEDIATE")
            for r in rows:
                r = dict(r)
                r["speed"], r["stride_frequency"] = key(r["speed"]), key(r["stride_frequency"])
                r.setdefault("created", time.time())
                r.setdefault("versions", json.dumps(versions()))
                values = [_sql(r.get(c)) for c in COLUMNS]
                cur = self.conn.execute(f"INSERT OR IGNORE INTO points ({', '.join(COLUMNS)}) VALUES ({placeholders})",
                                        values)
                added += cur.rowcount
        return added

    # ------------------------------------------------------------------ reading
    def has(self, model: str, speed: float, stride_frequency: float, stage: str = STAGES[-1]) -> bool:
        row = self.conn.execute("SELECT 1 FROM points WHERE model=? AND speed=? AND stride_frequency=? AND stage=?",
                                (model, key(speed), key(stride_frequency), stage)).fetchone()
        return row is not None

    def finished(self, model: str) -> list[tuple[float, float]]:
        """(speed, stride frequency) of every finished point of ``model``."""
        rows = self.conn.execute("SELECT speed, stride_frequency FROM points WHERE model=? AND stage=?",
                                 (model, STAGES[-1])).fetchall()
        return [(r[0], r[1]) for r in rows]

    def get(self, model: str, speed: float, stride_frequency: float, stage: str = STAGES[-1]) -> StoredPoint | None:
        row = self.conn.execute("SELECT * FROM points WHERE model=? AND speed=? AND stride_frequency=? AND stage=?",
                                (model, key(speed), key(stride_frequency), stage)).fetchone()
        return None if row is None else StoredPoint(dict(row))

    def points(self, model: str | None = None, with_gait: bool = False) -> list[dict]:
        cols = "*" if with_gait else ", ".join(SUMMARY_COLUMNS)
        sql = f"SELECT {cols} FROM points"
        args: tuple = ()
        if model is not None:
            sql += " WHERE model=?"
            args = (model,)
        sql += " ORDER BY model, speed, stride_frequency, stage"
        return [dict(r) for r in self.conn.execute(sql, args).fetchall()]

    def close(self) -> None:
        self.conn.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _sql(v):
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict | list):
        return json.dumps(v)
    return v


def point_row(gait, stage: str, *, budget, rng, seed_origin: str, evaluations: int, wall_time: float) -> dict:
    """The store row of one stage's best gait."""
    m = gait.metrics or {}
    torque = m.get("max_impulsive_torque") or {}
    return {
        "model": gait.model, "speed": gait.speed, "stride_frequency": gait.stride_frequency, "stage": stage,
        "feasible": bool(gait.feasible), "complete": bool(gait.complete),
        "cost_of_transport": gait.cost_of_transport, "selection_objective": gait.selection_objective,
        "total_work": gait.total_work, "violation_measure": gait.violation_measure,
        "n_violations": len(gait.violations), "max_impulse_force": m.get("max_impulse_force_magnitude"),
        "max_vertical_impulse": (m.get("max_vertical_impulse") or {}).get("value"),
        "max_impulsive_torque": torque.get("value"), "max_impulsive_torque_joint": torque.get("joint"),
        "max_impulsive_torque_where": torque.get("where"), "budget": str(budget), "rng": rng,
        "seed_origin": seed_origin, "evaluations": evaluations, "wall_time": wall_time,
        "gait": gait.to_json(trajectories=False),
    }
