"""What the ``pinospine`` commands share: the checks of their arguments, made before any work
and writing nothing; the formulation their flags give; the read-only store; the tables they print."""

from __future__ import annotations

import math
from pathlib import Path

from .errors import PinospineError

DEFAULT_DB = "results.sqlite"


def _finite(text: str, name: str, positive: bool = True) -> float:
    try:
        v = float(text)
    except ValueError as exc:
        raise PinospineError(f"--{name} must be a number, got {text!r}") from exc
    if not math.isfinite(v) or (positive and v <= 0):
        raise PinospineError(f"--{name} must be a positive finite number, got {text!r}")
    return v


def _writable_folder(folder: Path, path: str, flag: str) -> None:
    """Check, writing nothing, that ``folder`` exists or can be created: its nearest existing
    ancestor is a writable folder (the missing ones are created when the output is written)."""
    import os

    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise PinospineError(f"{flag}: cannot create the folder of {path!r}: {str(existing)!r} is a file, "
                             "expected a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise PinospineError(f"{flag}: {path!r} is not writable")


def _output_file(path: str | None, flag: str) -> Path | None:
    """Check an output file's path before any work, writing nothing: not a directory, in a
    folder that exists or can be created (it is created when the file is written), writable.
    Returns the path (None when not given)."""
    import os

    if path is None:
        return None
    p = Path(path)
    if p.is_dir():
        raise PinospineError(f"{flag}: {path!r} is a directory; expected a file path")
    _writable_folder(p.parent, path, flag)
    if p.exists() and not os.access(p, os.W_OK):
        raise PinospineError(f"{flag}: {path!r} is not writable")
    return p


def _output_dir(path: str, flag: str) -> Path:
    """Check an output folder's path before any work, writing nothing: a folder, or one that
    can be created."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise PinospineError(f"{flag}: {path!r} is a file; expected a folder")
    _writable_folder(p, path, flag)
    return p


def _budget(text, flag: str = "--budget"):
    """A budget name or evaluation count, checked before any work (None stays None)."""
    from pinospine.search import BUDGETS, budget_split

    if text is None:
        return None
    value = int(text) if text.strip().isdigit() else text.strip()
    try:
        budget_split(value)
    except PinospineError as exc:
        raise PinospineError(f"{flag} must be one of {', '.join(BUDGETS)} or an integer >= 4 (evaluations), "
                             f"got {text!r}") from exc
    return value


def _seed(value: int, flag: str = "--rng") -> int:
    if value < 0:
        raise PinospineError(f"{flag} must be a non-negative integer seed, got {value!r}")
    return value


def _workers(value: int | None, flag: str = "--workers") -> int | None:
    if value is not None and value < 1:
        raise PinospineError(f"{flag} must be a positive integer (worker processes), got {value!r}")
    return value


def _scheduler(text: str | None) -> str | None:
    """A Dask scheduler's address, ``[PROTOCOL://]HOST:PORT`` (checked before the store is opened)."""
    import re

    if text is not None and not re.fullmatch(r"(?:[a-z][a-z0-9+.-]*://)?(?:\[[0-9a-fA-F:.]+\]|[^:/\s]+):\d{1,5}",
                                             text.strip()):
        raise PinospineError(f"--scheduler must be a Dask scheduler address tcp://HOST:PORT, got {text!r}")
    return text


def _formulation(args):
    from pinospine.formulation import formulation

    fl = _finite(args.force_limit, "force-limit") if args.force_limit is not None else ...
    ms = _finite(args.min_stance, "min-stance") if getattr(args, "min_stance", None) is not None else ...
    try:
        return formulation(None, timing=args.timing, torque_mapping=args.torque_mapping,
                           joint_limits=False if args.no_joint_limits else None, force_limit=fl, cost=args.cost,
                           min_stance=ms)
    except PinospineError as exc:
        if "min_stance" in str(exc):
            raise PinospineError(f"--min-stance: {exc}") from exc
        raise


def _open_store(path):
    from pinospine.store import ResultStore

    return ResultStore(path, readonly=True)


def _fmt(v, spec=".3f"):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, spec) if isinstance(v, float) else str(v)


def _table(rows: list[list[str]], header: list[str]) -> str:
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows, strict=True)]
    lines = ["  ".join(str(h).rjust(w) for h, w in zip(header, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(str(c).rjust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join(lines)


def _summary_rows(results):
    rows = []
    for name, speed, sf, g in results:
        tq = g.metrics.get("max_impulsive_torque") or {}
        rows.append([name, _fmt(speed, "g"), _fmt(sf, "g"), _fmt(g.cost_of_transport, ".4f"),
                     _fmt(g.metrics.get("max_impulse_force_magnitude"), ".2f"),
                     f"{_fmt(tq.get('value'), '.2f')} ({tq.get('joint', '-')}@{tq.get('where', '-')})",
                     "yes" if g.feasible else f"no ({len(g.violations)})"])
    return _table(rows, ["model", "speed", "SF", "CoT", "max |I_F| N*s", "max impulsive torque N*m*s", "feasible"])
