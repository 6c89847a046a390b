"""One stride as a problem object: from its geometry to its phases, closure and result
(docs/formulation.md).

:class:`StrideProblem` holds what an evaluation of one decision vector needs — the model, the
speed and stride frequency, the stance torques, the options, the stride's geometry
(:mod:`pinospine.geometry`) and the per-phase integration steps — and its methods are the
steps of :func:`pinospine.evaluate_gait`: solve the phases independent of the apex pitch,
close the mid-flight angular momentum on the extended flight (:mod:`pinospine.closure`),
check each phase's accuracy, and assemble the phases, transitions
(:mod:`pinospine.transitions`), constraints (:mod:`pinospine.constraints`) and energetics
(:mod:`pinospine.energetics`) into a :class:`~pinospine.records.GaitResult`.

The problem formulation (what a stride is) is here; the fixed-point solver
(:mod:`pinospine.fixed_points`) and the phase integrator (:mod:`pinospine.phases`) resolve it.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .closure import closure_features, closure_tangents, rotate_apex
from .constraints import CONSTRAINTS, Check, joint_range_checks, joint_range_violations, physical_limits
from .cycle import LIFTED_OFF, PHASE_KIND, PHASE_LABELS, STANCE_FOOT, TOUCHDOWNS, TOUCHING_DOWN, TRANSITION_FOOT
from .energetics import absolute_power, absolute_power_ankle, actuator_work, selection_objective, stride_metrics
from .fixed_point_table import FixedPointTable
from .fixed_points import EXACT_TABLE_HIT, TOLERANCE, FixedPoint, _solve, end_state_error, refresh_jacobian
from .formulation import Formulation
from .geometry import StrideGeometry, body_offsets
from .models import GRAVITY, QuadrupedModel
from .phases import MAX_STEP, n_steps_for, simulate_phase, trajectory_on_grid
from .records import GaitResult, PhaseResult, TransitionResult, Violation, _EnergyChangeByBody
from .transitions import stride_jumps

# largest integration error accepted on a phase's end state (m, rad); a velocity error counts as
# the position error it makes over the phase's duration, |dqd| * T (as in the
# integration_error_estimate metric): 1e-9 m/s over a 0.05 s phase is 5e-11 m
ACCURACY = 1e-9
MAX_REFINEMENTS = 4
# The largest RK step a gait's phases start at (s), twice simulate_phase's defaults: every
# phase's end state is checked to ACCURACY and its step halved when needed. Measured, most
# gathered flights meet it at 40 ms (their tucked legs are slow, ~7 rad/s) while the extended
# flights, whose legs whip at 20-70 rad/s, are refined to 5-10 ms either way; stances started at
# 5 ms instead of 2.5 ms made a replayed quick search 5-9 % faster with the same complete and
# feasible gaits and minimum CoT to 2e-11 (at 7.5-10 ms: one gait fewer complete, CoT moved 5e-10).
GAIT_FLIGHT_STEP = 0.04
GAIT_STANCE_STEP = 0.005
JACOBIAN_FRESH = 1e-3  # m, rad: a flight Jacobian taken where the residual was larger is refreshed for the closure
CLOSURE_SOLVED = 1e-9  # |dL| / max(m v a, 1): the solved closure's stopping test
CLOSURE_ITERATIONS = 10
MOMENT_ARM = 0.3  # m, the momentum scale m v a uses a = 0.3 m, the hip-to-centre distance


class StrideProblem:
    """The evaluation of one decision vector (checked inputs; :func:`pinospine.evaluate_gait`
    checks them).

    Parameters
    ----------
    model : QuadrupedModel
    speed, stride_frequency : float
        m/s and 1/s.
    decision : (N,) ndarray
        The decision vector as given (its apex pitch is the closure's starting guess).
    angles : dict
        Waypoint label -> the waypoint's angles (thesis, rad), split from ``decision``.
    torques : dict
        ``{"hip_rear": G4, "hip_front": G2}`` constant stance torques (N*m).
    geometry : StrideGeometry
        The stride's waypoints and durations (:func:`pinospine.geometry.stride_geometry`).
    closure : {"solve", "constraint"}
    table : FixedPointTable or None
        Warm starts and the evaluation memos (accuracy checks, stride hints); None: none.
    samples_per_step : int
    formulation : Formulation
        The modelling choices (:mod:`pinospine.formulation`).
    timing : (T2, T4, v_extended) or None
        The free-timing values of the decision (None with mean-speed timing).
    """

    def __init__(self, model: QuadrupedModel, speed: float, stride_frequency: float, decision: np.ndarray,
                 angles: dict[str, np.ndarray], torques: dict[str, float], geometry: StrideGeometry, *,
                 closure: str, table: FixedPointTable | None, samples_per_step: int, formulation: Formulation,
                 timing: tuple[float, float, float] | None = None):
        self.m, self.speed, self.sf = model, speed, stride_frequency
        self.sl = speed / stride_frequency
        self.decision, self.angles, self.torques, self.geo = decision, angles, torques, geometry
        self.closure, self.table, self.samples_per_step = closure, table, samples_per_step
        self.formulation, self.timing = formulation, timing
        self.force_limit = formulation.force_limit
        self.limits = physical_limits(model)  # the dissertation's bounds, or a derived robot's at dynamic similarity
        self.stance_torque = {"2": {"hip_front": torques["hip_front"]}, "4": {"hip_rear": torques["hip_rear"]}}
        # largest RK step per phase (None: the phase kind's default)
        self.steps: dict[str, float | None] = {
            lab: (GAIT_FLIGHT_STEP if PHASE_KIND[lab] == "flight" else GAIT_STANCE_STEP) for lab in PHASE_LABELS}
        self.accepted: set[str] = set()  # phases whose end state passed the accuracy check
        self.shift = np.zeros(model.n)
        self.shift[0] = self.sl
        self.mom_scale = model.total_mass * speed * MOMENT_ARM  # m * v * a (kg*m^2/s)
        self.metrics = {"durations": geometry.durations, "apex_height": geometry.apex_height,
                        "foot_front": geometry.foot_front, "foot_rear": geometry.foot_rear}
        self.common = dict(model=model.name, kind=model.kind, coordinates=model.coordinates, joints=model.joints,
                           speed=speed, stride_frequency=stride_frequency, active_torques=torques,
                           formulation=formulation)
        if timing is not None:
            self.metrics["phase_speeds"] = geometry.phase_speeds
        self.closure_key = self.hint = None
        self.checks: list[Check] = list(geometry.checks)  # every constraint check, satisfied or not
        # the formulation's shortest stance: checked here (the geometry knows no formulation),
        # reported whether or not the stride completes
        self.stance_violations: list[Violation] = []
        if formulation.min_stance is not None:
            shortest = CONSTRAINTS["stance_duration"]
            for lab in ("2", "4"):
                t = float(geometry.durations[lab])
                self.checks.append(Check("stance_duration", lab, "lower", t, formulation.min_stance))
                if shortest.violated(t, formulation.min_stance):
                    self.stance_violations.append(Violation("stance_duration", lab, t, formulation.min_stance))

    # ------------------------------------------------------------------ results without dynamics
    def incomplete(self, violations: list[Violation], decision: np.ndarray | None = None,
                   phases: dict | None = None) -> GaitResult:
        """The result of a stride that did not complete, with its reasons (and, with joint
        ranges, the waypoints' range excess, so that incomplete strides rank by it too)."""
        violations = list(violations) + [v for v in self.stance_violations if v not in violations]
        if self.formulation.joint_limits:
            for label, q in self.geo.configs.items():
                for where, value, bound in joint_range_violations(self.m.coordinates, label, q[None, :]):
                    violations.append(Violation("joint_range", where, value, bound))
        return GaitResult(decision=self.decision if decision is None else decision, complete=False,
                          violations=violations, phases=phases or {}, transitions={}, total_work=math.nan,
                          cost_of_transport=math.nan, selection_objective=math.nan, metrics=self.metrics,
                          constraint_values=tuple(self.checks), **self.common)

    # ------------------------------------------------------------------ phase solves
    def recall(self) -> None:
        """Read the table's memory of the nearest stride evaluated with it: its solved apex pitch
        (the closure's start) and, for the same stride re-evaluated, each phase's step, which
        the phase then starts at, so that refinements are not re-discovered at every evaluation
        (the accuracy check still decides). Steps of merely neighbouring strides are not
        taken, nor coarsened from the error estimates: measured, the estimates do not follow
        h^8 closely enough between 20 and 2.5 ms, and finer steps than needed then spread
        through a search."""
        if self.closure != "solve" or self.table is None:
            return
        self.closure_key = closure_features(self.m, self.decision, self.speed, self.sf, self.torques, self.timing)
        found = self.table.memo.stride_hint(f"{self.m.name}|{self.m.torque_mapping}", self.closure_key)
        if found is None:
            return
        self.hint = found[1]
        if found[0] < EXACT_TABLE_HIT:  # the same stride re-evaluated
            for i, label in enumerate(PHASE_LABELS):
                h = float(self.hint[1 + i])
                self.steps[label] = None if h == MAX_STEP[PHASE_KIND[label]] else h

    def solve(self, label: str, q_start: np.ndarray, q_end: np.ndarray, guess: np.ndarray | None = None
              ) -> FixedPoint:
        """The fixed point of phase ``label`` from ``q_start`` to ``q_end`` at its current step.

        The inputs are the stride's own (finite waypoints, checked torques, each stance's ends on
        its foothold): the checked entry point's argument checks and foot-placement test are
        skipped, the footholds come from the geometry."""
        if guess is not None and not np.isfinite(guess).all():
            guess = None
        return _solve(self.m, PHASE_KIND[label], q_start, q_end, self.geo.durations[label], guess,
                      self.stance_torque.get(label) or {}, self.table, max_step=self.steps[label],
                      ground=self.geo.footholds.get(label))

    def accurate(self, label: str, fp: FixedPoint, q_start: np.ndarray, q_end: np.ndarray) -> FixedPoint:
        """Halve the phase's step until the fixed point's end state changes by <= ACCURACY on a
        grid 1.5 times as fine (at most MAX_REFINEMENTS times); the step then stays for the phase."""
        m, geo, steps = self.m, self.geo, self.steps
        memo = self.table.memo if self.table is not None else None
        kind = PHASE_KIND[label]
        for _ in range(MAX_REFINEMENTS + 1):
            if not fp.converged:
                return fp
            # the check is a deterministic function of the phase's start state, duration, torques
            # and step: a shared table memoises it (a re-evaluated gait is not re-checked)
            key = (m.name, m.torque_mapping, kind, q_start.tobytes(), fp.qd0.tobytes(), geo.durations[label],
                   tuple(sorted((self.stance_torque.get(label) or {}).items())), steps[label])
            err = memo.accuracy(key) if memo is not None else None
            if err is None:
                err = end_state_error(m, kind, q_start, fp.qd0, geo.durations[label],
                                      self.stance_torque.get(label), steps[label], reference=(fp.q1, fp.qd1),
                                      velocity_time=geo.durations[label])
                if memo is not None:
                    memo.remember_accuracy(key, err)
            if err <= ACCURACY:
                self.accepted.add(label)
                return fp
            h = steps[label] or MAX_STEP[kind]
            h_new = 0.5 * h
            if h_new < MAX_STEP[kind] * 0.5 ** MAX_REFINEMENTS - 1e-15:
                return fp
            steps[label] = h_new
            fp = self.solve(label, q_start, q_end, fp.qd0)
        return fp

    # ------------------------------------------------------------------ the extended flight and its closure
    def mismatch(self, q1b: np.ndarray, f1b: FixedPoint, f1a: FixedPoint) -> float:
        """Angular momentum at the apex minus that at rear lift-off (NaN unless both converged)."""
        if not (f1b.converged and f1a.converged):
            return math.nan
        m = self.m
        return float(m._momentum(q1b, f1b.qd0)[2] - m._momentum(self.geo.configs["1a"], f1a.qd0)[2])

    def extended(self, delta: float, guesses=(None, None)):
        """Both halves of the extended flight with the apex pitched by ``delta`` (rad):
        ``(q_apex, fixed point of 1b, fixed point of 1a, closure mismatch)``."""
        m, cfg = self.m, self.geo.configs
        a1b = rotate_apex(m, self.angles["1b"], delta)
        q1b = np.concatenate([np.array([0.0, self.geo.apex_height]) - body_offsets(m, a1b)[0], a1b])
        f1b = self.solve("1b", q1b, cfg["2"], guesses[0])
        f1a = self.solve("1a", cfg["1a"], q1b + self.shift, guesses[1])
        return q1b, f1b, f1a, self.mismatch(q1b, f1b, f1a)

    def closed(self, dl: float) -> bool:
        return abs(dl) <= CLOSURE_SOLVED * max(self.mom_scale, 1.0)

    def close_midflight(self):
        """Solve the extended flight and, with ``closure="solve"``, the apex pitch that closes the
        mid-flight angular momentum: ``(delta, q_apex, f1b, f1a, mismatch)``.

        The closure starts from the solved apex pitch of the nearest stride the table
        remembers (the solved pitch is a smooth function of the rest of the decision; the
        decision's own pitch is only a starting guess), else from the decision's. Newton on
        the apex pitch: its slope is exact, from the two flights' Jacobians and the flights'
        invariance under a whole-body pitch about the centre of mass (closure_tangents), and so
        are the first-order predictions of both flights' fixed points at the new pitch, which
        start their Newton solves one step from convergence. (The rigid-body estimate
        -I (1/T1a + 1/T1b) and secants remain for a Jacobian that cannot be had: a singular one.)
        """
        m, cfg, steps, hint = self.m, self.geo.configs, self.steps, self.hint
        delta = 0.0
        if hint is not None and math.isfinite(hint[0]) and abs(hint[0] - self.angles["1b"][0]) < 1.0:
            delta = float(hint[0]) - float(self.angles["1b"][0])
        q1b, f1b, f1a, dl = self.extended(delta)
        if not math.isfinite(dl) and delta != 0.0:  # the remembered pitch did not work here: the decision's
            delta = 0.0
            q1b, f1b, f1a, dl = self.extended(delta)
        if math.isfinite(dl):  # fix the flights' steps before the closure iterates on them
            f1b = self.accurate("1b", f1b, q1b, cfg["2"])
            f1a = self.accurate("1a", f1a, cfg["1a"], q1b + self.shift)
            dl = self.mismatch(q1b, f1b, f1a)  # NaN when a refined re-solve failed: no closure on it
        if not (self.closure == "solve" and math.isfinite(dl) and not self.closed(dl)):
            return delta, q1b, f1b, f1a, dl
        d_prev = dl_prev = None
        for _ in range(CLOSURE_ITERATIONS):
            # the slope is only as exact as the Jacobians: a missing one (the solve needed none)
            # or one taken far from the solution is computed at the solution first
            if f1b.jacobian is None or f1b.jacobian_residual > JACOBIAN_FRESH:
                f1b = refresh_jacobian(m, f1b, q1b, max_step=steps["1b"])
            if f1a.jacobian is None or f1a.jacobian_residual > JACOBIAN_FRESH:
                f1a = refresh_jacobian(m, f1a, cfg["1a"], max_step=steps["1a"])
            tangents = closure_tangents(m, q1b, cfg["2"], cfg["1a"], f1b, f1a)
            if tangents is not None:
                slope, t1b, t1a = tangents
            else:
                t1b = t1a = None
                if d_prev is not None and dl != dl_prev:
                    slope = (dl - dl_prev) / (delta - d_prev)
                else:
                    pin.ccrba(m.pin_model, m.pin_data, m.cmap.to_pin(q1b), np.zeros(m.n))
                    slope = -m.pin_data.Ig.inertia[1, 1] * (1.0 / self.geo.durations["1a"]
                                                            + 1.0 / self.geo.durations["1b"])
            if not (math.isfinite(slope) and slope != 0.0):
                break
            d_new = delta - dl / slope
            step = d_new - delta
            guesses = ((f1b.qd0 + step * t1b, f1a.qd0 + step * t1a) if t1b is not None
                       else (f1b.qd0, f1a.qd0))
            q_n, f1b_n, f1a_n, dl_n = self.extended(d_new, guesses)
            if not math.isfinite(dl_n):
                break
            d_prev, dl_prev = delta, dl
            q1b, f1b, f1a, dl, delta = q_n, f1b_n, f1a_n, dl_n, d_new
            if self.closed(dl):
                break
        return delta, q1b, f1b, f1a, dl

    # ------------------------------------------------------------------ the whole evaluation
    def evaluate(self) -> GaitResult:
        """Solve every phase, close the stride and assemble its result."""
        m, cfg = self.m, self.geo.configs
        self.recall()
        fps: dict[str, FixedPoint] = {}
        # phases independent of the apex pitch
        for label, a, b in (("2", cfg["2"], cfg["3"]), ("3", cfg["3"], cfg["4"]), ("4", cfg["4"], cfg["1a"])):
            fps[label] = self.accurate(label, self.solve(label, a, b), a, b)
        delta, q1b, f1b, f1a, dl = self.close_midflight()
        fps["1b"], fps["1a"] = f1b, f1a
        if (self.closure_key is not None and math.isfinite(dl) and self.closed(dl)
                and len(self.accepted) == len(PHASE_LABELS)):
            self.table.memo.add_stride_hint(f"{m.name}|{m.torque_mapping}", self.closure_key, np.array(
                [float(q1b[2])] + [self.steps[lab] or MAX_STEP[PHASE_KIND[lab]] for lab in PHASE_LABELS]))
        cfg = dict(cfg)
        cfg["1b"] = q1b
        decision = self.decision.copy()
        decision[: 1 if m.kind == "rigid" else 2] = q1b[2: 3 if m.kind == "rigid" else 4]
        self.metrics["apex_pitch_correction"] = delta
        viol = [Violation("fixed_point", lab, fps[lab].residual, TOLERANCE)
                for lab in PHASE_LABELS if not fps[lab].converged]
        if viol:
            phases = {lab: PhaseResult(lab, PHASE_KIND[lab], self.geo.durations[lab],
                                       self.stance_torque.get(lab, {}), cfg[lab], fps[lab].qd0, fps[lab].q1,
                                       fps[lab].qd1, fps[lab]) for lab in PHASE_LABELS}
            self.metrics["fixed_point_reasons"] = {lab: fps[lab].reason for lab in PHASE_LABELS
                                                   if not fps[lab].converged}
            return self.incomplete(viol, decision, phases)
        return self.assemble(cfg, fps, decision, dl)

    # ------------------------------------------------------------------ assembly
    def trajectories(self, cfg: dict, fps: dict[str, FixedPoint]) -> dict[str, PhaseResult]:
        """Each phase with its trajectory (the path constraints are checked on its samples)."""
        geo, steps, m = self.geo, self.steps, self.m
        phases: dict[str, PhaseResult] = {}
        for label in PHASE_LABELS:
            fp = fps[label]
            kind = PHASE_KIND[label]
            grid = fp.grid_states
            if (self.samples_per_step == 1 and grid is not None
                    and len(grid[0]) == n_steps_for(geo.durations[label], steps[label], kind) + 1):
                # the converged shot already holds the phase on its grid: no re-integration
                tr = trajectory_on_grid(m, kind, cfg[label], geo.durations[label], self.stance_torque.get(label),
                                        grid[0], grid[1], geo.footholds.get(label))
            else:
                tr = simulate_phase(m, kind, cfg[label], fp.qd0, geo.durations[label], self.stance_torque.get(label),
                                    max_step=steps[label], samples_per_step=self.samples_per_step)
            phases[label] = PhaseResult(label, kind, geo.durations[label], self.stance_torque.get(label, {}),
                                        cfg[label], fp.qd0, tr.q[-1], tr.qd[-1], fp, tr)
        return phases

    def path_constraints(self, phases: dict[str, PhaseResult], viol: list[Violation]):
        """Swing-foot clearance and the stance ground force, on the trajectory samples:
        ``(least vertical force per stance, largest friction ratio per stance)``."""
        stance_min_force: dict[str, float] = {}  # per stance: the least vertical ground force (N)
        stance_friction: dict[str, float] = {}  # and the largest |Fx| / Fz where compressive
        clearance = CONSTRAINTS["swing_foot_clearance"]
        compressive, friction = CONSTRAINTS["stance_force_compressive"], CONSTRAINTS["stance_friction"]
        for label, p in phases.items():
            tr = p.trajectory
            stance_foot = STANCE_FOOT.get(label)
            along = tr.feet if tr.feet is not None else self.m.feet_along(tr.q)
            for f in ("rear", "front"):
                if f == stance_foot:
                    continue
                z = along[f][:, 1]
                # the touching-down foot before its touchdown instant, the foot that just lifted
                # off after its lift-off (both on the ground there by construction: a check at
                # those samples is 0 whatever the stride, and a refinement could not keep it
                # inside its bound)
                zz = z[1 if LIFTED_OFF.get(label) == f else 0: -1 if TOUCHING_DOWN.get(label) == f else None]
                zmin = float(zz.min()) if len(zz) else 0.0
                self.checks.append(Check("swing_foot_clearance", f"{label}:{f}", "lower", zmin, clearance.bound))
                if clearance.violated(zmin):
                    viol.append(Violation("swing_foot_clearance", f"{label}:{f}", zmin, clearance.bound))
            if stance_foot:
                fx, fz = tr.ground_force[:, 0], tr.ground_force[:, 1]
                fz_min = stance_min_force[label] = float(fz.min())
                self.checks.append(Check("stance_force_compressive", label, "lower", fz_min, compressive.bound))
                if compressive.violated(fz_min):
                    viol.append(Violation("stance_force_compressive", label, fz_min, compressive.bound))
                ratio = stance_friction[label] = friction_ratio(fx, fz)
                self.checks.append(Check("stance_friction", label, "upper", ratio, friction.bound))
                if friction.violated(ratio):
                    viol.append(Violation("stance_friction", label, ratio, friction.bound))
            if self.formulation.joint_limits:
                ranges = joint_range_checks(self.m.coordinates, label, tr.q)
                self.checks += ranges
                for where, value, bound in joint_range_violations(self.m.coordinates, label, tr.q, ranges):
                    viol.append(Violation("joint_range", where, value, bound))
        return stance_min_force, stance_friction

    def transitions(self, cfg: dict, phases: dict[str, PhaseResult], viol: list[Violation]):
        """The five velocity jumps with their impulse constraints: ``(transitions, front foot
        horizontal velocity before touchdown)``."""
        m = self.m
        links = {"1b2": ("1b", "2", cfg["2"]), "23": ("2", "3", cfg["3"]), "34": ("3", "4", cfg["4"]),
                 "41a": ("4", "1a", cfg["1a"]), "1a1b": ("1a", "1b", cfg["1b"] + self.shift)}
        c = CONSTRAINTS
        force_limit = self.force_limit
        ankle_limit = self.limits.ankle_impulse
        transitions: dict[str, TransitionResult] = {}
        jumps = stride_jumps(m, [(q, phases[before].qd1, phases[after].qd0, TRANSITION_FOOT[label])
                                 for label, (before, after, q) in links.items()])
        vx_td = math.nan
        for (label, (before, after, q)), (imp, dke, work, vf_b, vf_a) in zip(links.items(), jumps, strict=True):
            foot = TRANSITION_FOOT[label]
            qd_b, qd_a = phases[before].qd1, phases[after].qd0
            # a mid-flight jump's momentum residual is a reported metric and the closure's violation
            transitions[label] = TransitionResult(label, foot, q, qd_b, qd_a, imp, dke,
                                                  _EnergyChangeByBody(m, q, qd_b, qd_a), work)
            if foot is None:
                continue
            ix, iz = float(imp.force[0]), float(imp.force[1])
            mag = math.hypot(ix, iz)
            # (the cone's check value: the friction ratio, 1e3 for a nearly vanishing compressive
            # impulse; a tensile one is the compressive check's alone, as in the violations)
            cone = abs(ix) / iz if iz > 1e-3 else (1e3 if iz >= 0.0 else 0.0)
            ck = self.checks
            ck += [Check("impulse_compressive", label, "lower", iz, c["impulse_compressive"].bound),
                   Check("impulse_friction", label, "upper", min(cone, 1e3), c["impulse_friction"].bound),
                   Check("ankle_impulse", label, "upper", abs(float(imp.ankle)), ankle_limit)]
            if force_limit is not None:
                ck.append(Check("impulse_magnitude", label, "upper", mag, force_limit))
            if label in TOUCHDOWNS:
                ck.append(Check("touchdown_direction", label, "upper", float(vf_b[1]), c["touchdown_direction"].bound))
            else:
                ck.append(Check("liftoff_direction", label, "lower", float(vf_a[1]), c["liftoff_direction"].bound))
            if c["impulse_compressive"].violated(iz):
                viol.append(Violation("impulse_compressive", label, iz, c["impulse_compressive"].bound))
            # (the friction cone of a compressive impulse, tested without dividing by I_z)
            if abs(ix) > c["impulse_friction"].bound * max(iz, 0.0) and iz >= 0.0:
                viol.append(Violation("impulse_friction", label, abs(ix) / max(iz, 1e-12),
                                      c["impulse_friction"].bound))
            if c["ankle_impulse"].violated(abs(imp.ankle), ankle_limit):
                viol.append(Violation("ankle_impulse", label, abs(imp.ankle), ankle_limit))
            if force_limit is not None and c["impulse_magnitude"].violated(mag, force_limit):
                viol.append(Violation("impulse_magnitude", label, mag, force_limit))
            if label in TOUCHDOWNS:
                if c["touchdown_direction"].violated(float(vf_b[1])):
                    viol.append(Violation("touchdown_direction", label, float(vf_b[1]),
                                          c["touchdown_direction"].bound))
            elif c["liftoff_direction"].violated(float(vf_a[1])):
                viol.append(Violation("liftoff_direction", label, float(vf_a[1]), c["liftoff_direction"].bound))
            if label == "1b2":
                vx_td = float(vf_b[0])
        td_limit = self.limits.touchdown_foot_speed
        self.checks.append(Check("touchdown_foot_velocity", "1b2", "upper", abs(vx_td), td_limit))
        if c["touchdown_foot_velocity"].violated(abs(vx_td), td_limit):
            viol.append(Violation("touchdown_foot_velocity", "1b2", abs(vx_td), td_limit))
        return transitions, vx_td

    def assemble(self, cfg: dict, fps: dict[str, FixedPoint], decision: np.ndarray, dl: float) -> GaitResult:
        """A complete stride's result: trajectories, constraints, energetics (eqs. 3.11-3.12)."""
        m, geo = self.m, self.geo
        viol: list[Violation] = list(self.stance_violations)
        phases = self.trajectories(cfg, fps)
        metrics = self.metrics
        metrics["refined_max_step"] = {lab: h for lab, h in self.steps.items() if h is not None}
        stance_min_force, stance_friction = self.path_constraints(phases, viol)
        transitions, vx_td = self.transitions(cfg, phases, viol)
        closure_rel = abs(dl) / self.mom_scale
        self.checks.append(Check("midflight_closure", "1a1b", "upper", closure_rel,
                                 CONSTRAINTS["midflight_closure"].bound))
        if CONSTRAINTS["midflight_closure"].violated(closure_rel):
            viol.append(Violation("midflight_closure", "1a1b", closure_rel, CONSTRAINTS["midflight_closure"].bound))
        # ------------------------------------------------ energetics (eqs. 3.11-3.12)
        stance_dke = {lab: m._kinetic_energy(phases[lab].q1, phases[lab].qd1)
                      - m._kinetic_energy(phases[lab].q0, phases[lab].qd0) for lab in ("2", "4")}
        parts = {lab: abs(t.kinetic_energy_change) for lab, t in transitions.items()}
        parts.update({lab: abs(v) for lab, v in stance_dke.items()})
        ke_work = float(sum(parts.values()))
        act_work, act_parts, ground_charged = actuator_work(m, phases, transitions, self.stance_torque)
        joint_work = act_work - ground_charged
        abs_work, abs_parts, abs_by = absolute_power(m, phases, transitions, self.stance_torque, act_parts)
        ank_work, ank_parts, ank_by = absolute_power_ankle(m, phases, transitions, self.stance_torque, act_parts,
                                                     (abs_work, abs_parts, abs_by))
        # the CoT's measure (formulation.cost): every actuator's absolute work (the ground's
        # positive work charged to them) with each joint impulse booked at its net work or
        # through it (absolute power; with the ankle as an actuator of its own), eq. 3.11's
        # kinetic-energy changes, or the joints' and stance torques' work alone; all are reported
        total_work = {"actuator_work": act_work, "kinetic_energy": ke_work, "joint_work": joint_work,
                      "absolute_power": abs_work, "absolute_power_ankle": ank_work}[self.formulation.cost]
        weight = m.total_mass * GRAVITY
        cot = total_work / (weight * self.sl)
        sm = selection_objective(transitions, self.stance_torque, geo.durations)
        metrics["min_stance_vertical_force"] = stance_min_force
        metrics["max_stance_friction_ratio"] = stance_friction
        metrics.update(stride_metrics(m, geo, phases, transitions, stance_dke, parts, ke_work, vx_td, dl,
                                      closure_rel, self.stance_torque))
        metrics["kinetic_energy_work"] = ke_work
        metrics["actuator_work"] = act_work
        metrics["actuator_work_parts"] = act_parts
        metrics["joint_work"] = joint_work
        metrics["absolute_power_work"] = abs_work
        metrics["absolute_power_parts"] = abs_parts
        metrics["absolute_power_by_actuator"] = abs_by
        metrics["absolute_power_ankle_work"] = ank_work
        metrics["absolute_power_ankle_parts"] = ank_parts
        metrics["absolute_power_ankle_by_actuator"] = ank_by
        return GaitResult(decision=decision, complete=True, violations=viol, phases=phases, transitions=transitions,
                          total_work=total_work, cost_of_transport=cot, selection_objective=sm, metrics=metrics,
                          constraint_values=tuple(self.checks), **self.common)


def friction_ratio(fx: np.ndarray, fz: np.ndarray) -> float:
    """Largest |Fx| / Fz where the force is compressive (capped at 1e3; 0 if never compressive)."""
    ok = fz > 1e-6
    if not ok.any():
        return 0.0
    return float(min((np.abs(fx[ok]) / fz[ok]).max(), 1e3))


__all__ = ["ACCURACY", "StrideProblem", "friction_ratio"]
