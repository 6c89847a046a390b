"""Simulating one phase of the gait: ballistic flight or a pinned-foot stance.

A phase is one of ``"flight"``, ``"front_stance"``, ``"rear_stance"``. Flight integrates the
flight model (Pinocchio ABA, zero joint torque unless given). A stance integrates the stance
tree rooted at the pinned foot (:mod:`pinospine.stance_models`): n - 2 independent
coordinates, so the foot cannot drift — the base follows from the foot by forward
kinematics — and optional constant active torques (e.g. ``{"hip_rear": 60}``, §3.1.9).

Integration is a fixed-step 8th-order Runge–Kutta (DOP853's propagating formula) with at
most 20 ms per step in flight and 2.5 ms in stance (at least 4 steps; stances are short and
their light legs whip): the end configuration agrees with an adaptive DOP853 at rtol 1e-12
to better than 1e-9 (``tests/test_phases.py``, ``docs/numerics.md``), and
:func:`pinospine.evaluate_gait` halves a phase's step until its end state is within 1e-9.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from . import _checks
from ._records import quick_init
from .coordinates import FEET
from .errors import PinospineError
from .kernel import make_kernel, tableau
from .models import GRAVITY
from .stance_models import StanceModel, build_stance_model

PHASES = ("flight", "front_stance", "rear_stance")
_XZ = [0, 2]
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
MAX_STEP = {"flight": 0.02, "front_stance": 0.0025, "rear_stance": 0.0025}  # s, default largest step
MIN_STEPS = 4
FOOT_OF = {"front_stance": "front", "rear_stance": "rear", "flight": None}
STANCE_FOOT_TOLERANCE = 1e-6  # m/s (velocity) and m (position) for "the foot is pinned"


MAX_STEPS = 200_000  # a phase needing more integration steps is refused (minutes of work, not a gait)


def n_steps_for(duration: float, max_step: float | None = None, phase: str = "flight") -> int:
    """Number of equal Runge–Kutta steps for a phase of ``duration`` s (default step per kind).

    Raises :class:`PinospineError` when that exceeds :data:`MAX_STEPS` (a duration or step
    that would run for minutes instead of being a phase of a stride)."""
    h = MAX_STEP[phase] if max_step is None else max_step
    n = max(MIN_STEPS, math.ceil(duration / h - 1e-9))
    if n > MAX_STEPS:
        raise PinospineError(f"duration: {duration:g} s at a {h:g} s step is {n} integration steps, more than the "
                             f"{MAX_STEPS} a phase may take")
    return n


class FlightSystem:
    """The flight phase's system: the flight model (planar root), all ``n`` thesis coordinates
    mapped linearly to Pinocchio's (``q_pin = P q``); its fixed point's conditions are every
    end coordinate (base included)."""

    kind = "flight"
    foot = None

    def __init__(self, model):
        self.cmap = model.cmap

    def torque(self, model, torques: dict[str, float]) -> np.ndarray:
        return model.cmap.pin_torque(torques)

    def state(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Thesis state -> system state."""
        return self.cmap.to_pin(q), self.cmap.to_pin(qd)

    def conditions(self, q_start: np.ndarray, q_end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The system's start configuration and the end conditions of a fixed point."""
        return self.cmap.to_pin(q_start), self.cmap.to_pin(q_end)

    def velocity(self, qd: np.ndarray) -> np.ndarray:
        return self.cmap.to_pin(qd)

    def thesis_ends(self, eng, tau, ground, q0s, v0, q1, v1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(qd0, q1, qd1)`` in thesis coordinates of a solved shot's system ends (``q0s``: its
        start configuration in system coordinates)."""
        cm = self.cmap
        return cm.from_pin(v0), cm.from_pin(q1), cm.from_pin(v1)

    def thesis_jacobian(self, j: np.ndarray) -> np.ndarray:
        """The conditions' Jacobian in thesis coordinates (flight: ``dq1/dqd0``, n x n)."""
        return self.cmap.P_inv @ j @ self.cmap.P

    def straight_line(self, q_start: np.ndarray, q_end: np.ndarray, duration: float) -> np.ndarray:
        """The straight-line guess of the start velocity: constant rates, ballistic vertical."""
        v = (q_end - q_start) / duration
        v[1] += 0.5 * GRAVITY * duration  # ballistic vertical start velocity
        return v

    def thesis_end(self, shot, ground) -> tuple[np.ndarray, np.ndarray]:
        return self.cmap.from_pin(shot.q1), self.cmap.from_pin(shot.v1)

    def trajectory(self, eng, tq: dict, tau, t, Q, V, ground, steps: int) -> Trajectory:
        cm = self.cmap
        P, _, _ = eng.kernel.samples(self.kind, Q, V, tau, eng.sample_points[self.kind])
        feet = {"rear": P[:, 0:3:2], "front": P[:, 3:6:2]}  # (x, z) columns (views)
        return Trajectory(self.kind, t, Q @ cm.P_inv.T, V @ cm.P_inv.T, None, None, tq, steps, feet)


class StanceSystem:
    """A stance phase's system: the tree re-rooted at the pinned ``foot`` (n - 2 independent
    coordinates, the base follows by forward kinematics); its fixed point's conditions are the
    n - 2 end angles."""

    foot: str

    def __init__(self, stance: StanceModel, kind: str):
        self.st, self.kind, self.foot = stance, kind, FOOT_OF[kind]

    def torque(self, model, torques: dict[str, float]) -> np.ndarray:
        return self.st.torque(model.torque_vector(torques))

    def state(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.st.to_tree(q, qd)

    def conditions(self, q_start: np.ndarray, q_end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.st.S @ q_start[2:], self.st.S @ q_end[2:]

    def velocity(self, qd: np.ndarray) -> np.ndarray:
        return self.st.S @ qd[2:]

    def thesis_ends(self, eng, tau, ground, q0s, v0, q1, v1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # both ends' thesis states from one kernel call (the base frame on the tree)
        q, qd, _, _ = stance_thesis_states(eng, self.kind, np.array([q0s, q1]), np.array([v0, v1]), tau, ground,
                                           eng.sample_points[self.kind][:1])
        return qd[0], q[1], qd[1]

    def thesis_jacobian(self, j: np.ndarray) -> np.ndarray:
        """Stance: ``d(angles1)/d(angle rates0)`` ((n-2) x (n-2))."""
        return self.st.S_inv @ j @ self.st.S

    def straight_line(self, q_start: np.ndarray, q_end: np.ndarray, duration: float) -> np.ndarray:
        return np.concatenate([[0.0, 0.0], (q_end[2:] - q_start[2:]) / duration])

    def thesis_end(self, shot, ground) -> tuple[np.ndarray, np.ndarray]:
        return self.st.to_thesis(shot.q1, shot.v1, ground)

    def trajectory(self, eng, tq: dict, tau, t, Q, V, ground, steps: int) -> Trajectory:
        q_out, qd_out, P, F = stance_thesis_states(eng, self.kind, Q, V, tau, ground, eng.sample_points[self.kind], 1)
        feet = {"rear": P[:, 3:6:2] + ground, "front": P[:, 6:9:2] + ground}
        return Trajectory(self.kind, t, q_out, qd_out, F[:, 0:3:2], ground, tq, steps, feet)


class PhaseEngine:
    """Per-model workspace: the stance trees and the integration kernel, built once.

    Obtain with :func:`engine`; all phase functions share it.
    """

    def __init__(self, model, kernel: str | None = None):
        self.model = model
        self.stance: dict[str, StanceModel] = {f: build_stance_model(model, f) for f in FEET}
        systems = {"flight": model.pin_model, "front_stance": self.stance["front"].model,
                   "rear_stance": self.stance["rear"].model}
        self.method = tableau("dop853")
        # one object per kind of phase: its coordinate maps, straight-line guess, torque, ends
        self.systems = {"flight": FlightSystem(model),
                        "front_stance": StanceSystem(self.stance["front"], "front_stance"),
                        "rear_stance": StanceSystem(self.stance["rear"], "rear_stance")}
        self._torques: dict = {}
        self.kernel = make_kernel(systems, self.method, kernel)
        # points read along every trajectory (kernel.samples): per system, rows (joint, x, y, z)
        # of the frames "base" (stance only: the thesis (x, z) point), "foot_rear", "foot_front"
        self.sample_points = {"flight": _frame_points(model.pin_model, [model.foot_frame[f] for f in FEET])}
        for phase in ("front_stance", "rear_stance"):
            st = self.stance[FOOT_OF[phase]]
            self.sample_points[phase] = _frame_points(st.model, [st.frames["base"]]
                                                      + [st.frames[f"foot_{f}"] for f in FEET])

    def system_torque(self, phase: str, torques: dict[str, float]) -> np.ndarray:
        """Constant generalized torque vector of ``phase``'s system for public joint torques
        (memoised: a gait uses a handful of torque sets; the array returned is read-only)."""
        key = (phase, tuple(sorted(torques.items())))
        tau = self._torques.get(key)
        if tau is None:
            tau = self.systems[phase].torque(self.model, torques)
            tau.flags.writeable = False
            if len(self._torques) > 4096:
                self._torques.clear()
            self._torques[key] = tau
        return tau


def _frame_points(model: pin.Model, frame_ids: list[int]) -> np.ndarray:
    """Rows ``(parent joint, x, y, z)`` of frames: where they sit on their joints' bodies."""
    return np.array([[model.frames[f].parentJoint, *model.frames[f].placement.translation] for f in frame_ids],
                    dtype=float)


_ENGINES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def engine(model) -> PhaseEngine:
    """The (cached) :class:`PhaseEngine` of a model."""
    eng = _ENGINES.get(model)
    if eng is None:
        eng = _ENGINES[model] = PhaseEngine(model)
    return eng


@quick_init
@dataclass(frozen=True, eq=False)
class Trajectory:
    """A simulated phase, in thesis coordinates.

    Attributes
    ----------
    phase : str
    t : (k,) ndarray
        Time from the start of the phase (s).
    q, qd : (k, n) ndarray
        Configuration and velocity at each time; ``q[-1], qd[-1]`` is the state at the end.
    ground_force : (k, 2) ndarray or None
        Stance only: ``[Fx, Fz]`` (N) the ground exerts on the stance foot (Fz > 0 compressive).
    foot_point : (2,) ndarray or None
        Stance only: the pinned foot's ground point (m).
    torques : dict
        The constant joint torques applied (N*m).
    steps : int
        Runge–Kutta steps taken.
    feet : dict
        ``{"rear": (k, 2), "front": (k, 2)}``: the foot points (m, world) at each time.
    """

    phase: str
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    ground_force: np.ndarray | None
    foot_point: np.ndarray | None
    torques: dict
    steps: int
    feet: dict[str, np.ndarray] | None = None

    @property
    def duration(self) -> float:
        return float(self.t[-1])


def check_phase(phase) -> str:
    return _checks.choice("phase", phase, PHASES)


def stance_ground_point(model, phase: str, q: np.ndarray, qd: np.ndarray | None = None) -> np.ndarray:
    """The stance foot's point at ``q``; checks that ``qd`` (if given) leaves it at rest."""
    foot = FOOT_OF[phase]
    point = model.feet(q)[foot]
    if qd is not None:
        vf = model.foot_velocity(q, qd, foot)
        if np.max(np.abs(vf)) > STANCE_FOOT_TOLERANCE:
            raise PinospineError(f"qd0 moves the pinned {foot} foot at {vf.round(9).tolist()} m/s; a "
                                 f"{phase} starts with the stance foot at rest")
    return point


def simulate_phase(model, phase: str, q0, qd0, duration: float, torques=None, *, max_step: float | None = None,
                   samples_per_step: int = 4) -> Trajectory:
    """Simulate one phase from ``(q0, qd0)`` for ``duration`` seconds.

    Parameters
    ----------
    model : QuadrupedModel
    phase : {"flight", "front_stance", "rear_stance"}
    q0, qd0 : array_like (n,)
        Thesis configuration (m, rad) and velocity (m/s, rad/s). In stance ``qd0`` must leave
        the stance foot at rest.
    duration : float
        s, > 0.
    torques : dict, optional
        Constant joint torques ``{joint: N*m}`` (thesis sign, CONVENTIONS §2).
    max_step : float, optional
        Largest Runge–Kutta step (s); default 20 ms in flight, 2.5 ms in stance.
    samples_per_step : int
        Output density: the trajectory is integrated on a grid ``samples_per_step`` times
        finer than the shooting grid, for plotting and playback.

    Returns
    -------
    Trajectory
    """
    phase = check_phase(phase)
    q0 = _checks.vector("q0", q0, model.n)
    qd0 = _checks.vector("qd0", qd0, model.n)
    duration = _checks.positive("duration", duration)
    tq = _checks.torques("torques", torques, model.joints)
    eng = engine(model)
    steps = n_steps_for(duration, max_step, phase) * max(1, int(samples_per_step))
    tau = eng.system_torque(phase, tq)
    ground = stance_ground_point(model, phase, q0, qd0) if FOOT_OF[phase] else None
    qs, vs = eng.systems[phase].state(q0, qd0)
    t, Q, V = eng.kernel.trajectory(phase, qs, vs, tau, duration, steps)
    return _trajectory(model, phase, tq, t, Q, V, ground)


def trajectory_on_grid(model, phase: str, q0: np.ndarray, duration: float, torques: dict | None, Q: np.ndarray,
                       V: np.ndarray, ground: np.ndarray | None = None) -> Trajectory:
    """The :class:`Trajectory` of states already integrated on a phase's grid — the converged
    shot of a fixed point (``FixedPoint.grid_states``: the phase system's coordinates, one row
    per grid point) — as :func:`simulate_phase` with ``samples_per_step=1`` would re-integrate
    them, without the re-integration. ``ground``: a stance's foot point ``[x, z]`` (m) when the
    caller knows it (default: where ``q0`` puts the stance foot)."""
    steps = len(Q) - 1
    t = duration * np.arange(steps + 1) / steps  # the kernel's grid times, as it records them
    if phase != "flight" and ground is None:
        ground = model._foot_point(np.asarray(q0, dtype=float), FOOT_OF[phase])
    return _trajectory(model, phase, dict(torques or {}), t, Q, V, ground)


def _trajectory(model, phase: str, tq: dict, t: np.ndarray, Q: np.ndarray, V: np.ndarray,
                ground: np.ndarray | None) -> Trajectory:
    """The :class:`Trajectory` of states ``Q, V`` at times ``t`` in the phase system's own
    coordinates (stance: the foot pinned at ``ground``).

    The base state and ground force of a stance, and the feet of every phase, come from one
    ``kernel.samples`` call per phase (compiled: one C++ loop; per state ABA for the
    accelerations, RNEA for the force through the ankle, forward kinematics for the points).
    """
    eng = engine(model)
    return eng.systems[phase].trajectory(eng, tq, eng.system_torque(phase, tq), t, Q, V, ground, len(t) - 1)


def stance_thesis_states(eng: PhaseEngine, phase: str, Q: np.ndarray, V: np.ndarray, tau: np.ndarray,
                         ground: np.ndarray, points: np.ndarray, force_joint: int = -1):
    """Thesis ``(q, qd)`` (k, n) of stance-tree states ``Q, V`` (k, n-2) with the foot at world
    point ``ground``, from one ``kernel.samples`` call whose first point must be the tree's
    ``base`` frame (``eng.sample_points[phase]`` or its first row); also returns that call's
    points ``P`` (relative to the foot) and force ``F`` (see ``kernel.samples``)."""
    st = eng.stance[FOOT_OF[phase]]
    # the tree's origin is the stance foot's ground point; joint 1 is the ankle
    P, Pd, F = eng.kernel.samples(phase, Q, V, tau, points, force_joint)
    k, n = len(Q), st.nv + 2
    q, qd = np.empty((k, n)), np.empty((k, n))
    q[:, :2] = P[:, 0:3:2] + ground
    qd[:, :2] = Pd[:, 0:3:2]
    q[:, 2:] = Q @ st.S_inv.T
    qd[:, 2:] = V @ st.S_inv.T
    return q, qd, P, F


EVENTS = ("rear_touchdown", "front_touchdown", "liftoff")


@dataclass(frozen=True, eq=False)
class Event:
    """The first time an event happens in a phase, and the state then (thesis coordinates)."""

    name: str
    time: float
    q: np.ndarray
    qd: np.ndarray
    ground_force: np.ndarray | None


def find_event(model, phase: str, q0, qd0, t_max: float, event: str, torques=None, *,
               max_step: float | None = None, xtol: float = 1e-12) -> Event | None:
    """Simulate ``phase`` from ``(q0, qd0)`` until ``event`` or ``t_max`` (s).

    Events: ``"rear_touchdown"`` / ``"front_touchdown"`` (flight: that foot's height reaches
    zero while moving down) and ``"liftoff"`` (stance: the vertical ground force reaches zero
    while falling). The crossing is bracketed on the integration grid and refined by Brent's
    method on re-integrations from the last grid point (to ``xtol`` s). Returns None when the
    event does not happen before ``t_max``.
    """
    from scipy.optimize import brentq

    phase = check_phase(phase)
    event = _checks.choice("event", event, EVENTS)
    if (event == "liftoff") == (phase == "flight"):
        raise PinospineError(f"event {event!r} cannot happen in phase {phase!r}")
    tr = simulate_phase(model, phase, q0, qd0, t_max, torques, max_step=max_step, samples_per_step=1)
    eng = engine(model)
    tq = _checks.torques("torques", torques, model.joints)
    tau = eng.system_torque(phase, tq)

    def value(q, force):
        if event == "liftoff":
            return float(force[1])
        return float(model.feet(q)[event.split("_")[0]][1])

    vals = [value(q, None if tr.ground_force is None else tr.ground_force[i]) for i, q in enumerate(tr.q)]
    for i in range(1, len(vals)):
        if vals[i - 1] > 0.0 >= vals[i]:
            break
    else:
        return None
    h = tr.t[i] - tr.t[i - 1]

    def state_at(dt):
        if phase == "flight":
            cm = model.cmap
            s = eng.kernel.shoot("flight", cm.to_pin(tr.q[i - 1]), cm.to_pin(tr.qd[i - 1]), tau, dt, 1, False)
            return cm.from_pin(s.q1), cm.from_pin(s.v1), None
        st = eng.stance[FOOT_OF[phase]]
        qt, vt = st.to_tree(tr.q[i - 1], tr.qd[i - 1])
        s = eng.kernel.shoot(phase, qt, vt, tau, dt, 1, False)
        q, qd = st.to_thesis(s.q1, s.v1, tr.foot_point)
        a = pin.aba(st.model, st.data, s.q1, s.v1, tau)
        return q, qd, st.ground_force(s.q1, s.v1, a)

    def f(dt):
        if dt <= 0.0:
            return vals[i - 1]
        q, _, force = state_at(dt)
        return value(q, force)

    dt = brentq(f, 0.0, h, xtol=xtol)
    q, qd, force = state_at(dt) if dt > 0 else (tr.q[i - 1], tr.qd[i - 1], None)
    return Event(event, float(tr.t[i - 1] + dt), q, qd, force)
