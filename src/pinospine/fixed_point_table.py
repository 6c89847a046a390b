"""The fixed-point table: accepted fixed points per (model, phase), nearest-first lookup,
persisted in SQLite (§3.2.1's "table of previously acceptable fixed points"), and the memos a
gait evaluation keeps beside it (:class:`EvaluationMemo`).

A solve (:mod:`pinospine.fixed_points`) looks its problem's features up here for warm starts
and stores what it accepts; the lookup ranks by squared feature distance in one
matrix-vector product (compiled when the extension is built, numpy otherwise).
"""

from __future__ import annotations

import math
import os
import sqlite3
import threading
import time
from pathlib import Path

import numpy as np

from .kernel import default_nearest_rows, nearest_rows_numpy


def default_table_path() -> Path:
    """``$PINOSPINE_CACHE/fixed-points.sqlite`` or ``~/.cache/pinospine/fixed-points.sqlite``."""
    base = os.environ.get("PINOSPINE_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "pinospine")
    return Path(base) / "fixed-points.sqlite"


class _Bank:
    """One (model, phase)'s entries in memory: preallocated arrays grown by doubling, a ring of
    ``cap`` entries once full (the oldest is overwritten), and the squared norms of the
    features so that a lookup is one matrix-vector product (then exact distances for the few
    candidates it ranks first)."""

    def __init__(self, nfeat: int, n: int, cap: int):
        self.cap = max(1, int(cap))
        size0 = min(self.cap, 256)
        self.F = np.empty((size0, nfeat))
        self.V = np.empty((size0, n))
        self.norms = np.empty(size0)
        self.size = 0
        self.next = 0  # slot the next entry goes to once the ring is full
        self.J: np.ndarray | None = None  # optional per-entry matrix (memory only; NaN: none)
        self.jshape: tuple[int, int] | None = None

    def append(self, f: np.ndarray, v: np.ndarray, j: np.ndarray | None = None) -> None:
        if self.size < self.cap:
            if self.size == len(self.F):
                grow = min(self.cap, 2 * len(self.F))
                self.F = np.resize(self.F, (grow, self.F.shape[1]))
                self.V = np.resize(self.V, (grow, self.V.shape[1]))
                self.norms = np.resize(self.norms, grow)
                if self.J is not None:
                    old = self.J
                    self.J = np.full((grow, old.shape[1]), np.nan)
                    self.J[: len(old)] = old
            i = self.size
            self.size += 1
        else:
            i = self.next
            self.next = (self.next + 1) % self.cap
        self.F[i] = f
        self.V[i] = v
        self.norms[i] = float(f @ f)
        if j is not None and (self.jshape is None or j.shape == self.jshape):
            if self.J is None:
                self.jshape = j.shape
                self.J = np.full((len(self.F), j.size), np.nan)
            self.J[i] = j.ravel()
        elif self.J is not None:
            self.J[i] = np.nan

    def matrix(self, i: int) -> np.ndarray | None:
        """A copy of entry ``i``'s matrix (a copy: the ring may overwrite the slot, from another
        thread sharing the table too)."""
        if self.J is None or not math.isfinite(self.J[i, 0]):
            return None
        return self.J[i].reshape(self.jshape).copy()

    def nearest(self, x: np.ndarray, k: int, ranker=None) -> list[tuple[float, np.ndarray, int]]:
        """Up to ``k`` entries ``(squared distance, a copy of the value, index)``, nearest first,
        ranked by ``ranker`` (a kernel's ``nearest_rows``; default:
        :func:`pinospine.kernel.default_nearest_rows`)."""
        m = self.size
        if m == 0:
            return []
        rank = ranker if ranker is not None else default_nearest_rows()
        idx, d2 = rank(self.F[:m], self.norms[:m], np.ascontiguousarray(x, dtype=float), k)
        return [(float(d2[j]), self.V[idx[j]].copy(), int(idx[j])) for j in range(len(idx))]

    def nearest_numpy(self, x: np.ndarray, k: int) -> list[tuple[float, np.ndarray, int]]:
        """:meth:`nearest` ranked in numpy (the reference)."""
        return self.nearest(x, k, ranker=nearest_rows_numpy)


# squared feature distance below which a new entry duplicates a stored one (not stored twice);
# looser than fixed_points.EXACT_TABLE_HIT, the distance at which a stored entry is reused as exact
DUPLICATE = 1e-20
ACCURACY_MEMO_CAPACITY = 50000  # accuracy checks remembered before the memo is cleared


class EvaluationMemo:
    """What gait evaluations remember beside the fixed points (memory only): the outcome of
    each phase's integration-accuracy check (a deterministic function of the phase's start
    state, duration, torques and step) and, per model, a stride hint (the solved apex pitch
    and each phase's step) keyed by the stride's closure features."""

    def __init__(self, max_entries: int = 5000):
        self.max_entries = max_entries
        self.accuracy_checks: dict = {}
        self._strides: dict[str, _Bank] = {}
        self._lock = threading.Lock()

    def accuracy(self, key):
        """The remembered accuracy-check error of ``key`` (None when not checked yet)."""
        return self.accuracy_checks.get(key)

    def remember_accuracy(self, key, err: float) -> None:
        if len(self.accuracy_checks) > ACCURACY_MEMO_CAPACITY:
            self.accuracy_checks.clear()
        self.accuracy_checks[key] = err

    def stride_hint(self, model: str, features: np.ndarray) -> tuple[float, np.ndarray] | None:
        """``(squared distance, [solved apex pitch (rad), step per phase (s) x 5])`` of the
        remembered stride nearest to ``features``, or None."""
        with self._lock:
            bank = self._strides.get(model)
            near = bank.nearest(np.asarray(features, dtype=float), 1) if bank is not None else []
        return (near[0][0], near[0][1]) if near else None

    def add_stride_hint(self, model: str, features: np.ndarray, hint: np.ndarray) -> None:
        """Remember a stride's hint (see :meth:`stride_hint`)."""
        features = np.ascontiguousarray(features, dtype=float)
        hint = np.ascontiguousarray(hint, dtype=float)
        with self._lock:
            bank = self._strides.get(model)
            if bank is None:
                bank = self._strides[model] = _Bank(len(features), len(hint), self.max_entries)
            bank.append(features, hint)


class FixedPointTable:
    """Accepted fixed points per (model, phase), nearest-first lookup, persisted in SQLite.

    Each entry is keyed by its features — start and end angles, the base displacement
    (flight only), the duration, and the constant torques — and holds the initial velocity
    ``qd0``. Writes are single SQLite transactions (atomic; WAL journal; safe when several
    processes share the file). ``path=None`` keeps the table in memory only.
    """

    def __init__(self, path: str | Path | None = None, max_entries: int = 5000):
        self.path = Path(path) if path is not None else None
        self.max_entries = max_entries
        self._mem: dict[tuple[str, str], _Bank] = {}
        self._lock = threading.Lock()
        self.memo = EvaluationMemo(max_entries)  # gait evaluations' accuracy checks and stride hints
        self._conn: sqlite3.Connection | None = None
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._conn = sqlite3.connect(str(self.path), timeout=30.0, isolation_level=None,
                                         check_same_thread=False)
            self._conn.execute("PRAGMA journal_mode=WAL")
            self._conn.execute("PRAGMA busy_timeout=30000")
            self._conn.execute("CREATE TABLE IF NOT EXISTS fixed_points (model TEXT, phase TEXT, "
                               "features BLOB, qd0 BLOB, created REAL)")
            self._conn.execute("CREATE INDEX IF NOT EXISTS fp_key ON fixed_points (model, phase)")

    def _load(self, key: tuple[str, str], nfeat: int, n: int) -> _Bank:
        bank = self._mem.get(key)
        if bank is not None:
            return bank
        bank = _Bank(nfeat, n, self.max_entries)
        if self._conn is not None:
            rows = self._conn.execute("SELECT features, qd0 FROM fixed_points WHERE model=? AND phase=? "
                                      "ORDER BY created DESC LIMIT ?", (*key, self.max_entries)).fetchall()
            for f, v in reversed(rows):  # oldest first, so the ring overwrites the oldest
                if len(f) == 8 * nfeat and len(v) == 8 * n:
                    bank.append(np.frombuffer(f), np.frombuffer(v))
        self._mem[key] = bank
        return bank

    def nearest_with_jacobians(self, model: str, phase: str, features: np.ndarray, n: int, k: int = 3
                               ) -> list[tuple[float, np.ndarray, np.ndarray | None]]:
        """Up to ``k`` stored ``(squared distance, qd0, working Jacobian)`` nearest to
        ``features``; the Jacobian (system coordinates) is the one its solve ended with when this
        process solved it (None otherwise: not persisted)."""
        return [(d2, v, self._matrix(*where)) for d2, v, where in self._nearest_entries(model, phase, features, n, k)]

    def _nearest_entries(self, model: str, phase: str, features: np.ndarray, n: int, k: int = 3, ranker=None
                         ) -> list[tuple[float, np.ndarray, tuple[_Bank, int]]]:
        """Like :meth:`nearest_with_jacobians`, with where each Jacobian is (for :meth:`_matrix`)
        instead of a copy of it: a solve reads at most the ones it tries."""
        with self._lock:
            bank = self._load((model, phase), len(features), n)
            return [(d2, v, (bank, i)) for d2, v, i in bank.nearest(np.asarray(features, dtype=float), k, ranker)]

    def _matrix(self, bank: _Bank, i: int) -> np.ndarray | None:
        """A copy of entry ``i``'s working Jacobian (None if it has none; another thread's
        write since the lookup may have replaced it: it is only a Newton warm start)."""
        with self._lock:
            return bank.matrix(i)

    def add(self, model: str, phase: str, features: np.ndarray, qd0: np.ndarray, check: bool = True,
            jacobian: np.ndarray | None = None) -> None:
        """Store an accepted fixed point (skipped if an identical key is already stored;
        ``check=False`` when the caller knows it is not, e.g. no exact hit was found for it),
        with the working Jacobian of its solve (memory only) when given."""
        features = np.ascontiguousarray(features, dtype=float)
        qd0 = np.ascontiguousarray(qd0, dtype=float)
        with self._lock:
            bank = self._load((model, phase), len(features), len(qd0))
            near = bank.nearest(features, 1) if check else None
            if near and near[0][0] < DUPLICATE:
                return
            bank.append(features, qd0, None if jacobian is None else np.asarray(jacobian, dtype=float))
            if self._conn is not None:
                with self._conn:  # one transaction
                    self._conn.execute("INSERT INTO fixed_points VALUES (?, ?, ?, ?, ?)",
                                       (model, phase, features.tobytes(), qd0.tobytes(), time.time()))

    @property
    def accuracy_checks(self) -> dict:
        """The accuracy-check memo (:class:`EvaluationMemo`)."""
        return self.memo.accuracy_checks

    def stride_hint(self, model: str, features: np.ndarray) -> tuple[float, np.ndarray] | None:
        """:meth:`EvaluationMemo.stride_hint` of this table's memo."""
        return self.memo.stride_hint(model, features)

    def add_stride_hint(self, model: str, features: np.ndarray, hint: np.ndarray) -> None:
        """:meth:`EvaluationMemo.add_stride_hint` of this table's memo."""
        self.memo.add_stride_hint(model, features, hint)

    def __len__(self) -> int:
        if self._conn is not None:
            return int(self._conn.execute("SELECT COUNT(*) FROM fixed_points").fetchone()[0])
        return sum(b.size for b in self._mem.values())

    def close(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None


_DEFAULT_TABLE: FixedPointTable | None = None


def default_table() -> FixedPointTable:
    """The process-wide table at :func:`default_table_path` (created on first use)."""
    global _DEFAULT_TABLE
    if _DEFAULT_TABLE is None:
        try:
            _DEFAULT_TABLE = FixedPointTable(default_table_path())
        except (OSError, sqlite3.Error):  # read-only home: fall back to memory
            _DEFAULT_TABLE = FixedPointTable(None)
    return _DEFAULT_TABLE


__all__ = ["DUPLICATE", "EvaluationMemo", "FixedPointTable", "default_table", "default_table_path"]
