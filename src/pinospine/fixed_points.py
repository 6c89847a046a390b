"""Fixed points of a phase (§3.2.1): the initial velocity that takes a phase from one
configuration to another in a given time.

Conditions: in flight every coordinate of ``q_end``, base position included (n conditions
for the n velocities); in stance the n - 2 angles (the base follows from the pinned foot)
for the n - 2 independent velocities. Both are square and solved by Newton–Raphson on the
exact Jacobian of the discrete end configuration with respect to the initial velocity
(:mod:`pinospine.kernel`), with a backtracking line search and the dissertation's divergence
test (the velocity correction growing iteration after iteration ends the attempt).

The automated routine of §3.2.1 wraps it: the caller's guess, then the nearest accepted fixed
points of a persistent per-phase table (nearest by squared configuration difference), then
a straight-line guess, and finally continuation on the phase duration (solve a shorter phase,
then lengthen it back to the real one). Converged fixed points are added to the table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from . import _checks
from ._records import quick_init
from .errors import PinospineError
from .fixed_point_table import FixedPointTable, default_table, default_table_path  # noqa: F401 (re-exported)
from .kernel import reason
from .kernel.python import newton_loop
from .phases import FOOT_OF, STANCE_FOOT_TOLERANCE, check_phase, engine, n_steps_for

TOLERANCE = 1e-10  # largest end-configuration error accepted (m, rad)
# squared feature distance of a table entry that is this very problem (tried first, with a
# plain shot): features repeat to the last bit for the same stride re-evaluated
EXACT_TABLE_HIT = 1e-24
MAX_ITER = 25


@quick_init
@dataclass(frozen=True, eq=False)
class FixedPoint:
    """Result of :func:`solve_fixed_point` (thesis coordinates).

    Attributes
    ----------
    phase : str
    converged : bool
    qd0 : (n,) ndarray
        Initial velocity (m/s, rad/s). In stance it leaves the foot at rest. When not
        converged, the best iterate.
    q1, qd1 : (n,) ndarray
        State reached at ``duration`` from ``(q_start, qd0)``.
    residual : float
        Largest end-configuration error (m or rad) over the conditions.
    iterations : int
        Newton iterations, over every attempt.
    reason : str
        Why it failed ("" when converged).
    source : str
        Where the converging start came from: ``guess``, ``table``, ``straight-line`` or
        ``continuation``.
    jacobian : ndarray or None
        Derivative of the phase's end conditions with respect to the initial velocity, in
        thesis coordinates, at the last Newton iterate where it was computed: flight
        ``dq1/dqd0`` (n, n); stance ``d(angles1)/d(angle rates0)`` (n-2, n-2). None when the
        fixed point was an exact table hit (no Jacobian computed).
    jacobian_residual : float
        The end-configuration error at that iterate (m, rad): how far from ``qd0`` the
        Jacobian was taken (0 for :func:`refresh_jacobian`).
    grid_states : tuple of ndarray or None
        ``(Q, V)``: the converged shot's states at its grid points, in the phase system's own
        (Pinocchio) coordinates, when the compiled kernel solved it; see
        :func:`pinospine.phases.trajectory_on_grid`.
    """

    phase: str
    converged: bool
    qd0: np.ndarray
    q1: np.ndarray
    qd1: np.ndarray
    residual: float
    iterations: int
    reason: str
    source: str
    duration: float
    shots: int = 0
    attempts: list = field(default_factory=list)
    jacobian: np.ndarray | None = None
    jacobian_residual: float = math.inf
    grid_states: tuple[np.ndarray, np.ndarray] | None = None


@dataclass
class NewtonResult:
    v: np.ndarray
    converged: bool
    residual: float
    iterations: int
    reason: str
    q1: np.ndarray
    v1: np.ndarray
    shots: int
    jacobian: np.ndarray | None = None  # dq1/dv0 at the last Jacobian shot (system coordinates)
    jacobian_residual: float = math.inf  # the residual where it was computed
    grid: tuple[np.ndarray, np.ndarray] | None = None  # (Q, V) of the last shot on its grid (compiled kernel)
    work: np.ndarray | None = None  # the working (Broyden-updated) Jacobian at the end


CHORD_CONTRACTION = 0.25  # a chord step must shrink the residual at least this much to keep its Jacobian


def newton(kernel, system: str, q0: np.ndarray, target: np.ndarray, duration: float, n_steps: int,
           tau: np.ndarray, v: np.ndarray, tol: float = TOLERANCE, max_iter: int = MAX_ITER,
           max_backtracks: int = 8, probe: bool = False, jacobian0: np.ndarray | None = None) -> NewtonResult:
    """Damped Newton on ``q1(v0) = target`` in the system's own (Pinocchio) coordinates.

    A simplified ("chord") Newton, as in the Newton iterations of implicit Runge–Kutta codes
    (Hairer & Wanner, Solving ODEs II, §IV.8): the Jacobian ``dq1/dv0`` comes from a shot with
    sensitivities and is kept — with Broyden's rank-one update after every step — while the steps
    it gives contract the residual by at least ``CHORD_CONTRACTION``; those steps are checked with
    plain shots, which cost about 1/3 of a shot with sensitivities (no ``computeABADerivatives``).
    When a chord step contracts too little, the Jacobian is refreshed at the new iterate; when it does not decrease the
    residual, the step is retried with a fresh Jacobian and a backtracking line search. The
    fixed point is the same as full Newton's: both stop on the same residual test.

    ``probe``: first check ``v`` with a plain shot (no Jacobian) — for guesses that are
    probably exact already (a table hit).

    ``jacobian0``: an approximate Jacobian (a neighbouring fixed point's working one) to start
    with chord steps on plain shots instead of a first shot with sensitivities; the contraction
    test replaces it by an exact one when it is not good enough.

    Every kernel runs it in one call (``kernel.newton``: the compiled one in C++, the Python
    one :func:`pinospine.kernel.python.newton_loop`, the reference the compiled one is tested
    against in tests/test_closure.py).
    """
    v = np.array(v, dtype=float)
    return _result(kernel.newton(system, q0, target, duration, n_steps, tau, v, tol, max_iter, max_backtracks, probe,
                                 CHORD_CONTRACTION, jacobian0), max_iter)


def newton_reference(kernel, system: str, q0: np.ndarray, target: np.ndarray, duration: float, n_steps: int,
                     tau: np.ndarray, v: np.ndarray, tol: float = TOLERANCE, max_iter: int = MAX_ITER,
                     max_backtracks: int = 8, probe: bool = False, jacobian0: np.ndarray | None = None
                     ) -> NewtonResult:
    """The loop of :func:`newton` in Python, shot by shot through ``kernel.shoot``
    (:func:`pinospine.kernel.python.newton_loop`, with any kernel's shots)."""
    return _result(newton_loop(kernel, system, q0, target, duration, n_steps, tau, np.array(v, dtype=float), tol,
                               max_iter, max_backtracks, probe, CHORD_CONTRACTION, jacobian0), max_iter)


def _result(out: tuple, max_iter: int) -> NewtonResult:
    v1_, ok, norm, it, code, q1, vend, shots, jac, jac_norm, Q, V, work = out
    return NewtonResult(v1_, ok, norm, it, reason(code, norm, max_iter), q1, vend, shots, jac,
                        jac_norm if jac is not None else math.inf, None if Q is None else (Q, V), work)


# ---------------------------------------------------------------------------- solve
def table_features(phase: str, q_start: np.ndarray, q_end: np.ndarray, duration: float, tau: np.ndarray,
                   n_steps: int) -> np.ndarray:
    """The fixed-point table's key of a solve (:class:`FixedPointTable`): the start and end
    configurations (their x-z shift for a flight), the duration and step (s), the system torque
    ``tau`` (scaled 1e-3), for ``n_steps`` steps."""
    parts = [q_start[2:], q_end[2:]]
    if phase == "flight":
        parts.append(q_end[:2] - q_start[:2])
    # the step (s) is a feature: a fixed point of the discrete map at another step is a near
    # neighbour, never an exact hit (they differ by the integration error, ~1e-9)
    parts.append([duration, duration / n_steps])
    parts.append(tau * 1e-3)  # N*m scaled so 1 rad ~ 1000 N*m in the distance
    return np.concatenate(parts)


def solve_fixed_point(model, phase: str, q_start, q_end, duration: float, guess=None, torques=None, *,
                      table: FixedPointTable | None | bool = None, tol: float = TOLERANCE,
                      max_iter: int = MAX_ITER, max_step: float | None = None, continuation: bool = True,
                      check_ground: bool = True) -> FixedPoint:
    """Find the initial velocity that takes ``phase`` from ``q_start`` to ``q_end`` in ``duration``.

    With ``check_ground`` (default) a converged solution whose motion takes a joint of the body
    below the ground says so with a ``UserWarning`` (one re-simulation; searches that solve
    thousands of phases turn it off).

    Parameters
    ----------
    model : QuadrupedModel
    phase : {"flight", "front_stance", "rear_stance"}
    q_start, q_end : array_like (n,)
        Thesis configurations (m, rad). In stance both must put the stance foot on the same
        ground point (to 1e-6 m), else :class:`PinospineError`.
    duration : float
        s, > 0.
    guess : array_like (n,), optional
        Initial velocity guess (thesis); in stance only its angle rates are used.
    torques : dict, optional
        Constant joint torques ``{joint: N*m}``.
    table : FixedPointTable, None or False
        Table of accepted fixed points for warm starts; ``None`` uses the process-wide
        persistent table (:func:`default_table`), ``False`` none.
    tol : float
        Convergence: largest end-configuration error (m, rad); default 1e-10.

    Returns
    -------
    FixedPoint
        Never raises for a target that cannot be reached: ``converged`` is False and
        ``reason`` says why.
    """
    phase = check_phase(phase)
    q_start = _checks.vector("q_start", q_start, model.n)
    q_end = _checks.vector("q_end", q_end, model.n)
    duration = _checks.positive("duration", duration)
    tq = _checks.torques("torques", torques, model.joints)
    if guess is not None:
        guess = _checks.vector("guess", guess, model.n)
    if table is None:
        table = default_table()
    elif table is False:
        table = None
    ground = None
    if phase != "flight":
        foot = FOOT_OF[phase]
        ground = model._foot_point(q_start, foot)
        other = model._foot_point(q_end, foot)
        if np.max(np.abs(ground - other)) > STANCE_FOOT_TOLERANCE:
            raise PinospineError(f"q_start and q_end put the {foot} stance foot at different ground points "
                                 f"{ground.round(9).tolist()} and {other.round(9).tolist()} m; a stance "
                                 "keeps it pinned")
    fp = _solve(model, phase, q_start, q_end, duration, guess, tq, table, tol, max_iter, max_step, continuation,
                ground)
    if fp.converged and check_ground:
        _warn_below_ground(model, phase, q_start, fp, tq, max_step)
    return fp


def _warn_below_ground(model, phase: str, q_start, fp: FixedPoint, tq: dict, max_step) -> None:
    """A converged fixed point whose motion takes a joint of the body (hips, knees, spine, the
    base point) below the ground says so (a ``UserWarning`` with the lowest point): it solves
    the equations, but it is not a motion of a body standing on that ground."""
    import warnings

    from .phases import simulate_phase

    tr = simulate_phase(model, phase, q_start, fp.qd0, fp.duration, tq, max_step=max_step, samples_per_step=1)
    lowest = (math.inf, "")
    for q in tr.q:
        for name, (_, z) in model.points(q).items():
            if not name.startswith("foot") and z < lowest[0]:
                lowest = (float(z), name)
    if lowest[0] < -1e-6:
        warnings.warn(f"the {phase} fixed point takes the body below the ground: {lowest[1]} reaches z = "
                      f"{lowest[0]:.4g} m", UserWarning, stacklevel=3)


def _solve(model, phase: str, q_start: np.ndarray, q_end: np.ndarray, duration: float, guess: np.ndarray | None,
           tq: dict, table: FixedPointTable | None, tol: float = TOLERANCE, max_iter: int = MAX_ITER,
           max_step: float | None = None, continuation: bool = True, ground: np.ndarray | None = None
           ) -> FixedPoint:
    """:func:`solve_fixed_point` on checked inputs (a gait's own solves: its waypoints are
    finite (n,) thesis vectors, its torques checked, a stance's ends put the foot on the same
    ``ground`` point, which the caller gives as ``[x, 0]``; the table is a table or None)."""
    eng = engine(model)
    tau = eng.system_torque(phase, tq)
    n_steps = n_steps_for(duration, max_step, phase)
    system = eng.systems[phase]
    if system.foot is not None and ground is None:
        ground = model._foot_point(q_start, system.foot)
    q0s, target = system.conditions(q_start, q_end)
    to_sys = system.velocity
    jac_from_sys = system.thesis_jacobian

    def from_sys(v0, q1, v1):
        return system.thesis_ends(eng, tau, ground, q0s, v0, q1, v1)

    def straight_line():
        return system.straight_line(q_start, q_end, duration)

    feats = table_features(phase, q_start, q_end, duration, tau, n_steps)
    # (source, guess or None: the straight line, probably exact, where a neighbour's working
    # Jacobian is: (bank, entry) or None); guesses and Jacobians are made only when tried
    candidates: list[tuple[str, np.ndarray | None, bool, tuple | None]] = []
    near = (table._nearest_entries(model.name, phase, feats, model.n, ranker=eng.kernel.nearest_rows)
            if table is not None else [])
    # an exact table hit (the same problem solved before) goes first and is checked with a
    # plain shot before any Jacobian is computed; then the caller's guess, the rest of the
    # table (each starting its chord steps from the Jacobian its own solve ended with)
    for d2, g, _ in near:
        if d2 < EXACT_TABLE_HIT:
            candidates.append(("table", g, True, None))
    if guess is not None:
        candidates.append(("guess", guess, False, None))
    candidates += [("table", g, False, where) for d2, g, where in near if d2 >= EXACT_TABLE_HIT]
    candidates.append(("straight-line", None, False, None))
    known = any(c[2] for c in candidates)
    attempts = []
    total_it = 0
    shots = 0
    best = None
    for source, cand, exact, where in candidates:
        if cand is None:
            cand = straight_line()
        jac0 = table._matrix(*where) if where is not None else None
        res = newton(eng.kernel, phase, q0s, target, duration, n_steps, tau, to_sys(cand), tol, max_iter,
                     probe=exact, jacobian0=jac0)
        total_it += res.iterations
        shots += res.shots
        attempts.append((source, res.reason or "converged", res.residual))
        if best is None or (math.isfinite(res.residual) and res.residual < best[1].residual):
            best = (source, res)
        if res.converged:
            return _finish(model, phase, table, feats, res, source, total_it, shots, attempts, duration,
                           from_sys, jac_from_sys, known)
    if continuation:
        first = candidates[0][1]
        res, its, sh = _continuation(eng.kernel, phase, q0s, target, duration, tau,
                                     to_sys(first if first is not None else straight_line()), tol, max_iter, max_step)
        total_it += its
        shots += sh
        attempts.append(("continuation", res.reason or "converged", res.residual))
        if res.converged:
            return _finish(model, phase, table, feats, res, "continuation", total_it, shots, attempts, duration,
                           from_sys, jac_from_sys, known)
        if math.isfinite(res.residual) and res.residual < best[1].residual:
            best = ("continuation", res)
    source, res = best
    qd0, q1, qd1 = from_sys(res.v, res.q1, res.v1)
    reason = "; ".join(f"{s}: {r}" for s, r, _ in attempts)
    return FixedPoint(phase, False, qd0, q1, qd1, res.residual, total_it, reason, source, duration, shots,
                      attempts)


def _finish(model, phase, table, feats, res, source, total_it, shots, attempts, duration, from_sys, jac_from_sys,
            known: bool):
    qd0, q1, qd1 = from_sys(res.v, res.q1, res.v1)
    if table is not None and not known:  # known: the table already holds these features
        table.add(model.name, phase, feats, qd0, check=False, jacobian=res.work)
    jac = None if res.jacobian is None else jac_from_sys(res.jacobian)
    return FixedPoint(phase, True, qd0, q1, qd1, res.residual, total_it, "", source, duration, shots, attempts,
                      jac, res.jacobian_residual if jac is not None else math.inf, res.grid)


def refresh_jacobian(model, fp: FixedPoint, q_start, torques=None, max_step: float | None = None) -> FixedPoint:
    """``fp`` with its Jacobian recomputed at ``fp.qd0`` exactly (one shot with sensitivities).

    Only flights are supported (their Jacobian is in full thesis coordinates)."""
    if fp.phase != "flight":
        raise PinospineError(f"refresh_jacobian supports flight fixed points, got {fp.phase!r}")
    eng = engine(model)
    cm = model.cmap
    tau = eng.system_torque("flight", _checks.torques("torques", torques, model.joints))
    shot = eng.kernel.shoot("flight", cm.to_pin(np.asarray(q_start, dtype=float)), cm.to_pin(fp.qd0), tau,
                            fp.duration, n_steps_for(fp.duration, max_step, "flight"), True)
    return replace(fp, jacobian=cm.P_inv @ shot.dq1_dv0 @ cm.P, jacobian_residual=0.0, shots=fp.shots + 1)


def _continuation(kernel, phase, q0s, target, duration, tau, v_guess, tol, max_iter, max_step):
    """Continuation on the duration (§3.2.1): converge a shorter phase, then lengthen it."""
    its = shots = 0
    frac = 1.0
    found = None
    for f in (0.5, 0.25, 0.125):  # shorten until a fixed point is found
        d = duration * f
        res = newton(kernel, phase, q0s, target, d, n_steps_for(d, max_step, phase), tau, v_guess / f, tol, max_iter)
        its += res.iterations
        shots += res.shots
        if res.converged:
            found, frac = res, f
            break
    if found is None:
        res.reason = "continuation: no shortened phase converged either"
        return res, its, shots
    step = frac  # lengthen back, doubling the increment on success, halving it on failure
    v = found.v
    while frac < 1.0:
        nxt = min(1.0, frac + step)
        d = duration * nxt
        res = newton(kernel, phase, q0s, target, d, n_steps_for(d, max_step, phase), tau, v * frac / nxt, tol,
                     max_iter)
        its += res.iterations
        shots += res.shots
        if res.converged:
            frac, v, found = nxt, res.v, res
            step *= 2.0
        else:
            step *= 0.5
            if step < 1e-3:
                res.reason = f"continuation: stalled at {frac:.3f} of the duration"
                return res, its, shots
    return found, its, shots


def end_state_error(model, phase: str, q_start: np.ndarray, qd0: np.ndarray, duration: float, torques=None,
                    max_step: float | None = None, reference: tuple[np.ndarray, np.ndarray] | None = None,
                    velocity_time: float | None = None) -> float:
    """Largest change of the end state (thesis coordinates: m, rad, m/s, rad/s) when the phase
    is integrated on a grid 1.5 times as fine as its shooting grid (``n + ceil(n/2)`` steps for
    ``n``): an estimate of the shooting grid's integration error — for the 8th-order method
    ``e(h) - e(2h/3) = (1 - (2/3)^8) e(h) = 0.96 e(h)`` (a twice finer grid gives 0.996 e(h) for
    a third more integration). ``reference``: the shooting grid's end state ``(q1, qd1)`` when
    already known (a converged fixed point's), which saves one integration.
    ``velocity_time`` (s): weigh the velocity change by it, i.e. count a velocity error as the
    position error it makes over that time (the result is then in m, rad)."""
    eng = engine(model)
    tau = eng.system_torque(phase, _checks.torques("torques", torques, model.joints))
    n = n_steps_for(duration, max_step, phase)
    system = eng.systems[phase]
    q0s, v0s = system.state(q_start, qd0)
    ground = model.feet(q_start)[system.foot] if system.foot is not None else None

    def thesis(shot):
        return system.thesis_end(shot, ground)
    if reference is None:
        reference = thesis(eng.kernel.shoot(phase, q0s, v0s, tau, duration, n, False))
    fine = thesis(eng.kernel.shoot(phase, q0s, v0s, tau, duration, n + (n + 1) // 2, False))
    with np.errstate(invalid="ignore"):
        w = 1.0 if velocity_time is None else float(velocity_time)
        err = max(float(np.abs(reference[0] - fine[0]).max()), w * float(np.abs(reference[1] - fine[1]).max()))
    return err if math.isfinite(err) else math.inf
