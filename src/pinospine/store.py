"""The results store: one SQLite file, one row per (model, speed, stride frequency, stage,
formulation).

The formulation (:mod:`pinospine.formulation`) is part of the key, so variants of one point
live side by side; the ``formulation`` column holds its canonical text
(:meth:`Formulation.key`) and ``physical`` is 0 for a non-physical one. A database written
before formulations existed (schema 1) opens as well: written to, it is migrated in one
transaction (its rows were computed under :data:`pinospine.formulation.LEGACY`); opened
read-only, it is read as if migrated.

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
from .formulation import LEGACY, Formulation
from .formulation import formulation as make_formulation

SCHEMA_VERSION = 2
CLAIM_LEASE = 120.0  # s: a claim not renewed for this long is free again (its sweep died); renewed every 30 s
STAGES = ("selection", "optimisation")

_COLUMNS = (
    ("model", "TEXT NOT NULL"), ("speed", "REAL NOT NULL"), ("stride_frequency", "REAL NOT NULL"),
    ("stage", "TEXT NOT NULL"), ("feasible", "INTEGER NOT NULL"), ("complete", "INTEGER NOT NULL"),
    ("cost_of_transport", "REAL"), ("selection_objective", "REAL"), ("total_work", "REAL"),
    ("violation_measure", "REAL"), ("n_violations", "INTEGER"), ("max_impulse_force", "REAL"),
    ("max_vertical_impulse", "REAL"), ("max_impulsive_torque", "REAL"), ("max_impulsive_torque_joint", "TEXT"),
    ("max_impulsive_torque_where", "TEXT"), ("budget", "TEXT"), ("rng", "INTEGER"), ("seed_origin", "TEXT"),
    ("evaluations", "INTEGER"), ("wall_time", "REAL"), ("versions", "TEXT"), ("created", "REAL"),
    ("gait", "TEXT NOT NULL"), ("formulation", "TEXT NOT NULL"), ("physical", "INTEGER"),
    ("restarts", "INTEGER"), ("seed_point", "TEXT"), ("attempts", "TEXT"),
)
KEY_COLUMNS = ("model", "speed", "stride_frequency", "stage", "formulation")
COLUMNS = tuple(c for c, _ in _COLUMNS)
SUMMARY_COLUMNS = tuple(c for c in COLUMNS if c not in ("gait", "versions"))


def key(value: float) -> float:
    """Grid values are stored rounded to 1e-6 so that 7.5 and 7.5000000001 are one point."""
    return round(float(value), 6)


def formulation_key(formulation) -> str:
    """The ``formulation`` column's text for a Formulation, its dict or text, or None (the default)."""
    return make_formulation(formulation).key()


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
        if self.path.is_dir():
            raise PinospineError(f"db: {str(self.path)!r} is a directory, not a results database file")
        if readonly and not self.path.is_file():
            raise PinospineError(f"db: no results database at {str(self.path)!r}")
        try:
            if readonly:
                self.conn = _connect_readonly(self.path)
            else:
                try:
                    self.path.parent.mkdir(parents=True, exist_ok=True)
                except OSError as exc:
                    raise PinospineError(f"db: cannot create the folder of {str(self.path)!r}: "
                                         f"{exc.strerror or exc}") from exc
                self.conn = sqlite3.connect(str(self.path), timeout=60.0, isolation_level=None)
                self._refuse_foreign()  # before anything changes the file (even its journal mode)
                self.conn.execute("PRAGMA journal_mode=WAL")
            self.conn.execute("PRAGMA busy_timeout=60000")
            self.conn.row_factory = sqlite3.Row
            self.table = "points"
            if not readonly:
                self._init()
            self._check(readonly)
        except sqlite3.DatabaseError as exc:
            raise PinospineError(f"db: {str(self.path)!r} is not a readable pinospine results database ({exc})"
                                 ) from exc

    def _refuse_foreign(self) -> None:
        """Refuse an existing SQLite database that is not a pinospine store (never add tables to
        someone else's database)."""
        tables = {r[0] for r in self.conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if not tables:
            return
        app = None
        if "meta" in tables:
            try:
                app = self.conn.execute("SELECT value FROM meta WHERE key='application'").fetchone()
            except sqlite3.OperationalError:
                app = None
        if app is None or app[0] != "pinospine":
            self.conn.close()
            raise PinospineError(f"db: {str(self.path)!r} is an SQLite database but not a pinospine results store "
                                 f"(tables {sorted(tables)}); refusing to add tables to it")
        version = self.conn.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()
        if version is not None and version[0] not in ("1", str(SCHEMA_VERSION)):  # a newer store: left as it is
            self.conn.close()
            raise PinospineError(f"db: {str(self.path)!r} has schema version {version[0]}, expected {SCHEMA_VERSION}")

    def _init(self) -> None:
        with self.conn:
            self.conn.execute("BEGIN IMMEDIATE")
            self.conn.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            self.conn.execute("INSERT OR IGNORE INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
            self.conn.execute("INSERT OR IGNORE INTO meta VALUES ('application', 'pinospine')")
            cols = ", ".join(f"{c} {t}" for c, t in _COLUMNS)
            version = self.conn.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()
            exists = self.conn.execute("SELECT 1 FROM sqlite_master WHERE type='table' AND name='points'").fetchone()
            if exists and version is not None and version[0] == "1":
                self._migrate_v1(cols)
            self.conn.execute(f"CREATE TABLE IF NOT EXISTS points (id INTEGER PRIMARY KEY, {cols}, "
                              f"UNIQUE ({', '.join(KEY_COLUMNS)}))")
            self.conn.execute("CREATE TABLE IF NOT EXISTS claims (model TEXT NOT NULL, speed REAL NOT NULL, "
                              "stride_frequency REAL NOT NULL, formulation TEXT NOT NULL, owner TEXT NOT NULL, "
                              "expires REAL NOT NULL, PRIMARY KEY (model, speed, stride_frequency, formulation))")

    def _migrate_v1(self, cols: str) -> None:
        """Schema 1 -> 2 inside the caller's transaction: the rows get LEGACY's formulation."""
        old = [r[1] for r in self.conn.execute("PRAGMA table_info(points)").fetchall()]
        common = [c for c in COLUMNS if c in old]
        self.conn.execute(f"CREATE TABLE points_v2 (id INTEGER PRIMARY KEY, {cols}, UNIQUE ({', '.join(KEY_COLUMNS)}))")
        self.conn.execute(f"INSERT INTO points_v2 ({', '.join(common)}, formulation, physical) "
                          f"SELECT {', '.join(common)}, ?, 1 FROM points", (LEGACY.key(),))
        self.conn.execute("DROP TABLE points")
        self.conn.execute("ALTER TABLE points_v2 RENAME TO points")
        self.conn.execute("UPDATE meta SET value=? WHERE key='schema_version'", (str(SCHEMA_VERSION),))

    def _check(self, readonly: bool = False) -> None:
        try:
            row = self.conn.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()
        except sqlite3.OperationalError as exc:
            raise PinospineError(f"db: {str(self.path)!r} is not a pinospine results database") from exc
        if readonly and row is not None and row[0] == "1":
            # a schema-1 file read without migrating it: its rows through a temporary view
            old = {r[1] for r in self.conn.execute("PRAGMA table_info(points)").fetchall()}
            sel = ", ".join(c if c in old else ("? AS formulation" if c == "formulation" else
                                                ("1 AS physical" if c == "physical" else f"NULL AS {c}"))
                            for c in COLUMNS)
            literal = "'" + LEGACY.key().replace("'", "''") + "'"  # an SQL string literal (views take no parameters)
            self.conn.execute(f"CREATE TEMP VIEW points_v2 AS SELECT id, {sel.replace('?', literal)} FROM points")
            self.table = "temp.points_v2"
            return
        if row is None or int(row[0]) != SCHEMA_VERSION:
            raise PinospineError(f"db: {str(self.path)!r} has schema version {row and row[0]}, expected "
                                 f"{SCHEMA_VERSION}")

    # ------------------------------------------------------------------ writing
    def put_point(self, rows: Iterable[dict], replace: str = "never") -> int:
        """Store the rows of one finished point in one transaction; returns how many were written.

        ``replace="never"``: a point already stored is kept (its rows are not duplicated).
        ``replace="better"``: the stored rows of the point are replaced when the new final row
        is a better outcome (feasible where the stored one is not, or feasible with a lower
        cost of transport), so a point re-searched after a neighbour became feasible keeps its
        best result. ``replace="always"``: the stored rows of the point are replaced (in the
        same transaction: a killed process leaves the old rows or the new ones)."""
        rows = list(rows)
        added = 0
        placeholders = ", ".join("?" for _ in COLUMNS)
        replace = replace if replace in ("never", "better", "always") else _bad_replace(replace)
        with self.conn:
            self.conn.execute("BEGIN IMMEDIATE")
            if replace == "always" and rows:
                final = dict(rows[-1])
                self.conn.execute(f"DELETE FROM {self.table} WHERE model=? AND speed=? AND stride_frequency=? "
                                  "AND formulation=?", (final["model"], key(final["speed"]),
                                                        key(final["stride_frequency"]),
                                                        formulation_key(final.get("formulation"))))
            if replace == "better" and rows:
                final = dict(rows[-1])
                fkey = formulation_key(final.get("formulation"))
                old = self.conn.execute(
                    f"SELECT feasible, cost_of_transport, violation_measure FROM {self.table} WHERE model=? "
                    "AND speed=? AND stride_frequency=? AND stage=? AND formulation=?",
                    (final["model"], key(final["speed"]), key(final["stride_frequency"]), STAGES[-1], fkey)).fetchone()
                if old is not None and _outcome(final) < _outcome({"feasible": old[0], "cost_of_transport": old[1],
                                                                   "violation_measure": old[2]}):
                    self.conn.execute(f"DELETE FROM {self.table} WHERE model=? AND speed=? AND stride_frequency=? "
                                      "AND formulation=?",
                                      (final["model"], key(final["speed"]), key(final["stride_frequency"]), fkey))
            for r in rows:
                r = dict(r)
                r["speed"], r["stride_frequency"] = key(r["speed"]), key(r["stride_frequency"])
                r.setdefault("created", time.time())
                r.setdefault("versions", json.dumps(versions()))
                r["formulation"] = formulation_key(r.get("formulation"))
                r.setdefault("physical", json.loads(r["formulation"])["torque_mapping"] == "physical")
                values = [_sql(r.get(c)) for c in COLUMNS]
                cur = self.conn.execute(f"INSERT OR IGNORE INTO points ({', '.join(COLUMNS)}) VALUES ({placeholders})",
                                        values)
                added += cur.rowcount
        return added

    # ------------------------------------------------------------------ claims
    def claim(self, model: str, speed: float, stride_frequency: float, formulation, owner: str,
              lease: float = CLAIM_LEASE) -> bool:
        """Claim a point for computing (so that two sweeps on one database share the work):
        True when nobody else holds a live claim on it (the claim then lasts ``lease`` s unless
        renewed), False when another owner does. A claim whose owner died expires."""
        fkey = formulation_key(formulation)
        now = time.time()
        with self.conn:
            self.conn.execute("BEGIN IMMEDIATE")
            row = self.conn.execute("SELECT owner, expires FROM claims WHERE model=? AND speed=? AND "
                                    "stride_frequency=? AND formulation=?",
                                    (model, key(speed), key(stride_frequency), fkey)).fetchone()
            if row is not None and row[0] != owner and row[1] > now and _owner_alive(row[0]):
                return False
            self.conn.execute("INSERT OR REPLACE INTO claims VALUES (?, ?, ?, ?, ?, ?)",
                              (model, key(speed), key(stride_frequency), fkey, owner, now + lease))
        return True

    def renew(self, owner: str, lease: float = CLAIM_LEASE) -> None:
        """Extend every claim of ``owner`` by ``lease`` s from now."""
        with self.conn:
            self.conn.execute("UPDATE claims SET expires=? WHERE owner=?", (time.time() + lease, owner))

    def release(self, model: str, speed: float, stride_frequency: float, formulation, owner: str) -> None:
        with self.conn:
            self.conn.execute("DELETE FROM claims WHERE model=? AND speed=? AND stride_frequency=? AND formulation=? "
                              "AND owner=?", (model, key(speed), key(stride_frequency), formulation_key(formulation),
                                              owner))

    # ------------------------------------------------------------------ reading
    def has(self, model: str, speed: float, stride_frequency: float, stage: str = STAGES[-1],
            formulation=None) -> bool:
        """Whether the point is stored (``formulation``: a Formulation, its dict or text; None:
        the default formulation)."""
        row = self.conn.execute(f"SELECT 1 FROM {self.table} WHERE model=? AND speed=? AND stride_frequency=? "
                                "AND stage=? AND formulation=?",
                                (model, key(speed), key(stride_frequency), stage, formulation_key(formulation))
                                ).fetchone()
        return row is not None

    def finished(self, model: str, formulation=None) -> list[tuple[float, float]]:
        """(speed, stride frequency) of every finished point of ``model`` under ``formulation``
        (None: the default formulation)."""
        rows = self.conn.execute(f"SELECT speed, stride_frequency FROM {self.table} WHERE model=? AND stage=? "
                                 "AND formulation=?", (model, STAGES[-1], formulation_key(formulation))).fetchall()
        return [(r[0], r[1]) for r in rows]

    def get(self, model: str, speed: float, stride_frequency: float, stage: str = STAGES[-1],
            formulation=None) -> StoredPoint | None:
        row = self.conn.execute(f"SELECT * FROM {self.table} WHERE model=? AND speed=? AND stride_frequency=? "
                                "AND stage=? AND formulation=?",
                                (model, key(speed), key(stride_frequency), stage, formulation_key(formulation))
                                ).fetchone()
        return None if row is None else StoredPoint(dict(row))

    def formulations(self) -> list[Formulation]:
        """Every formulation the store holds points of."""
        rows = self.conn.execute(f"SELECT DISTINCT formulation FROM {self.table} ORDER BY formulation").fetchall()
        return [make_formulation(r[0]) for r in rows]

    def points(self, model: str | None = None, with_gait: bool = False, formulation=...) -> list[dict]:
        """Stored rows (dicts), ordered by formulation, model, speed, stride frequency, stage;
        ``formulation`` (a Formulation, dict, text or None for the default) selects one."""
        cols = "*" if with_gait else ", ".join(SUMMARY_COLUMNS)
        sql = f"SELECT {cols} FROM {self.table}"
        where, args = [], []
        if model is not None:
            where.append("model=?")
            args.append(model)
        if formulation is not ...:
            where.append("formulation=?")
            args.append(formulation_key(formulation))
        if where:
            sql += " WHERE " + " AND ".join(where)
        sql += " ORDER BY formulation, model, speed, stride_frequency, stage"
        try:
            return [dict(r) for r in self.conn.execute(sql, tuple(args)).fetchall()]
        except sqlite3.DatabaseError as exc:  # a missing column, a damaged table
            raise PinospineError(f"db: {str(self.path)!r} cannot be read as a pinospine results store ({exc})") from exc

    def export_rows(self, path: str | Path, formulation=...) -> int:
        """Write every stored row (gaits included) as gzip-compressed JSON lines to ``path``
        (what :meth:`import_rows` reads; the form a finished study chunk is committed in).
        Returns the number of rows written."""
        import gzip

        rows = self.points(with_gait=True, formulation=formulation)
        p = Path(path)
        tmp = p.with_name(p.name + ".tmp")
        with gzip.open(tmp, "wt", encoding="utf-8") as f:
            for r in rows:
                r = dict(r)
                r.pop("id", None)
                f.write(json.dumps(r, sort_keys=True, allow_nan=True) + "\n")
        tmp.replace(p)
        return len(rows)

    def import_rows(self, path: str | Path) -> int:
        """Store the rows of an :meth:`export_rows` file, point by point (both stages in one
        transaction, better outcomes replacing worse ones); returns the rows written. The whole
        file is read and checked (:func:`read_export`) before anything is written."""
        return self.import_points(read_export(path))

    def import_points(self, points: Iterable[list[dict]]) -> int:
        """Store the points of :func:`read_export` (each point's rows in one transaction, better
        outcomes replacing worse ones); returns the rows written."""
        return sum(self.put_point(rows, replace="better") for rows in points)

    def close(self) -> None:
        self.conn.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_export(path: str | Path, name: str = "path") -> list[list[dict]]:
    """The rows of an :meth:`ResultStore.export_rows` file grouped by point, each point's rows
    in stage order. Every row is checked (a JSON object with the key columns, a stage, a
    formulation and a valid gait document): a file that is not a pinospine export is refused
    whole, naming ``name``, the line and the problem, before anything is written."""
    import gzip
    import zlib

    from . import _checks
    from .documents import validate_document

    def bad(what):
        return PinospineError(f"{name}: {str(path)!r} is not a pinospine export ({what})")

    if not Path(path).exists():
        raise PinospineError(f"{name}: no export file at {str(path)!r}; expected a .jsonl.gz export")
    if Path(path).is_dir():
        raise bad("it is a directory; expected a .jsonl.gz file")
    points: dict[tuple, list[dict]] = {}
    try:
        with gzip.open(path, "rt", encoding="utf-8") as f:
            for n, line in enumerate(f, 1):
                if not line.strip():
                    continue
                try:
                    r = json.loads(line)
                    if not isinstance(r, dict):
                        raise PinospineError(f"expected a JSON object, got {type(r).__name__}")
                    missing = [c for c in ("model", "speed", "stride_frequency", "stage", "feasible", "complete",
                                           "gait") if r.get(c) is None]
                    if missing:
                        raise PinospineError(f"missing {', '.join(missing)}")
                    if r["stage"] not in STAGES:
                        raise PinospineError(f"stage must be one of {', '.join(STAGES)}, got {r['stage']!r}")
                    for c in ("speed", "stride_frequency"):
                        _checks.positive(c, r[c])
                    k = (r["model"], key(r["speed"]), key(r["stride_frequency"]), formulation_key(r.get("formulation")))
                    gait = r["gait"]
                    if isinstance(gait, str):
                        try:
                            gait = json.loads(gait)
                        except json.JSONDecodeError as exc:
                            raise PinospineError(f"gait: not a JSON gait document ({exc})") from exc
                    validate_document(gait)
                except (PinospineError, json.JSONDecodeError, TypeError, ValueError) as exc:
                    raise bad(f"line {n}: {exc}") from exc
                points.setdefault(k, []).append(r)
    except (OSError, EOFError, UnicodeDecodeError, zlib.error) as exc:
        raise bad(exc.strerror or exc if isinstance(exc, OSError) else exc) from exc
    return [sorted(rows, key=lambda r: STAGES.index(r["stage"])) for rows in points.values()]


def claim_owner() -> str:
    """A claim owner's name: ``host:pid:random`` (a claim of a process that no longer runs on
    this host is free at once, without waiting for its lease)."""
    import os
    import socket
    import uuid

    return f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:12]}"


def _owner_alive(owner: str) -> bool:
    """False when ``owner`` is a process of this host that has ended; True otherwise (another
    host's claims end with their lease)."""
    import os
    import socket

    parts = owner.split(":")
    if len(parts) != 3 or parts[0] != socket.gethostname() or not parts[1].isdigit():
        return True
    try:
        os.kill(int(parts[1]), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _connect_readonly(path: Path) -> sqlite3.Connection:
    """A read-only connection: ``mode=ro``, or, where SQLite cannot even create its shared-memory
    file beside a WAL database (a read-only folder or mount), ``immutable=1`` (the file is
    read as it is, no other writer expected)."""
    conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=30.0, isolation_level=None)
    try:
        conn.execute("SELECT count(*) FROM sqlite_master").fetchone()
        return conn
    except sqlite3.OperationalError:
        conn.close()
    wal = Path(f"{path}-wal")
    if wal.exists() and wal.stat().st_size > 0:
        # immutable=1 reads the main file only: the rows still in the WAL would be silently missing
        raise PinospineError(f"db: {str(path)!r} has changes in {wal.name} that SQLite cannot read here (a "
                             f"read-only folder or mount without its -shm file); copy the database with its "
                             f"-wal file to a writable place, or open it once where it is writable, to read them")
    return sqlite3.connect(f"file:{path}?mode=ro&immutable=1", uri=True, timeout=30.0, isolation_level=None)


def _outcome(row: dict) -> tuple:
    """Sort key of a point's final row: feasible first, then the lower cost of transport (the
    lower violation measure among infeasible ones)."""
    value = row.get("cost_of_transport") if row.get("feasible") else row.get("violation_measure")
    value = math.inf if value is None or not math.isfinite(value) else float(value)
    return (0 if row.get("feasible") else 1, value)


def _bad_replace(value) -> str:
    raise PinospineError(f"replace must be 'never', 'better' or 'always', got {value!r}")


def _sql(v):
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict | list):
        return json.dumps(v)
    return v


def search_rows(result, *, budget, rng, wall_time: float | None = None, restarts: int = 0,
                seed_point: str | None = None, attempts: list | None = None,
                evaluations: int | None = None) -> list[dict]:
    """The two store rows (selection, optimisation) of one :class:`~pinospine.SearchResult`
    (``evaluations``: the point's total when several searches were made, default the
    result's own)."""
    common = dict(budget=budget, rng=rng, seed_origin=result.seed_origin,
                  wall_time=result.wall_time if wall_time is None else wall_time, restarts=restarts,
                  seed_point=seed_point, attempts=attempts)
    return [point_row(result.stages["selection"], "selection", evaluations=result.stage_evaluations["selection"],
                      **common),
            point_row(result.best, "optimisation",
                      evaluations=result.evaluations if evaluations is None else evaluations, **common)]


def point_row(gait, stage: str, *, budget, rng, seed_origin: str, evaluations: int, wall_time: float,
              restarts: int = 0, seed_point: str | None = None, attempts: list | None = None) -> dict:
    """The store row of one stage's best gait (``attempts``: the searches made for the point,
    each ``{"budget", "rng", "seed_origin", "feasible", "cost_of_transport", "evaluations"}``)."""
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
        "gait": gait.to_json(trajectories=False), "formulation": gait.formulation.key(),
        "physical": gait.formulation.physical, "restarts": restarts, "seed_point": seed_point,
        "attempts": attempts,
    }
