"""Exact gradients of a whole stride (issue 17; docs/numerics.md, "Gradients of the stride").

:func:`stride_gradients` differentiates a complete :class:`~pinospine.GaitResult` by its
decision vector ``x`` along the chain the evaluation follows (:class:`pinospine.stride.StrideProblem`):

1. the geometry (:mod:`pinospine.geometry_derivatives`): waypoints, durations, apex height;
2. the apex, pitched by the closure's ``delta``: carried as one extra column, eliminated once the
   closure's derivative is known (``closure="solve"``: the mid-flight angular-momentum mismatch
   stays zero, so ``d delta = -dDL/dx / dDL/d delta``);
3. each phase's fixed point by implicit differentiation, along the ``N + 1`` columns in one
   kernel call (``kernel.fixed_point_directions``; :mod:`pinospine.phase_derivatives` holds the
   same theorem by every input);
4. each trajectory sample (from the same call: every grid point's derivative along the
   columns): the swing feet (frame Jacobians), the stance ground force ``m (a_com - g)``
   (``kernel.momentum_rate_directions``: Pinocchio's centroidal-dynamics and ABA derivatives),
   the joint-range angles;
5. the transitions (:mod:`pinospine.transition_derivatives`): impulses, foot velocities (frame
   Jacobians and their time variation), each impulse's work and the kinetic energy;
6. the energetics: the cost of transport under each measure and SM (eq. 3.10).

Exact where the stride's functions are smooth. They are not smooth at: a path check's least or
largest sample (the derivative is that sample's; it jumps where another sample takes over), the
absolute values in the work sums (each term's derivative carries its sign; a term at zero has a
kink), the stance torques' total variation (kinked where an angle's rate changes sign between
samples), ``max(ground work, 0)``, SM's piecewise weights and caps, and wherever the evaluation
changes a whole number (a phase's step count, an accuracy refinement).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from . import _checks
from . import stride as _stride
from .constraints import FRICTION, IMPULSE_LIMIT, joint_quantities
from .coordinates import FEET
from .cycle import LIFTED_OFF, PHASE_KIND, PHASE_LABELS, STANCE_FOOT, TOUCHDOWNS, TOUCHING_DOWN, TRANSITION_FOOT
from .decision import decision_size, split
from .derivative_workspace import mass_matrix_products, workspace
from .energetics import ankle_column, joint_columns, through_impulse
from .geometry_derivatives import body_offset_jacobians, geometry_derivatives
from .models import _FOOT_INDEX, GRAVITY, load_model
from .phase_derivatives import torque_matrix
from .phases import FOOT_OF, engine, n_steps_for
from .stride import MOMENT_ARM
from .torque_mapping import model_for
from .transition_derivatives import transition_derivatives

_LWA = pin.LOCAL_WORLD_ALIGNED
_XZ = [0, 2]
_LINKS = {"1b2": ("1b", "2", "2"), "23": ("2", "3", "3"), "34": ("3", "4", "4"), "41a": ("4", "1a", "1a"),
          "1a1b": ("1a", "1b", "1b")}  # transition -> (phase before, phase after, configuration)


def _ke(ws, P, q, qd, calls=None):
    """Kinetic energy of thesis ``(q, qd)`` and its gradients ``(ke, d/dq (n,), d/dqd (n,))``:
    ``M v`` and ``d(M v)/dq`` from one gravity-free inverse-dynamics derivative (in one C++ call
    with the model's compiled calls, ``ModelCalls.kinetic_energy_gradient``; this is its reference)."""
    if calls is not None:
        try:
            return calls.kinetic_energy_gradient(q, qd)
        except (TypeError, ValueError):  # a non-finite state: the Python path propagates it
            pass
    vp = P @ qd
    Mv, dMv, _ = mass_matrix_products(ws, P @ q, vp, matrix=False)
    return 0.5 * float(vp @ Mv), 0.5 * (vp @ dMv) @ P, Mv @ P


_JOINT_MATRICES: dict[tuple, tuple] = {}


def _joint_matrix(coordinates: tuple[str, ...]) -> tuple[tuple[str, ...], np.ndarray]:
    """The quantities of :func:`pinospine.constraints.joint_quantities` as rows of a matrix ``L``
    (they are linear in the thesis configuration): ``(names, L)``, built once per coordinate set."""
    out = _JOINT_MATRICES.get(coordinates)
    if out is None:
        rows = joint_quantities(coordinates, np.eye(len(coordinates)))
        out = _JOINT_MATRICES[coordinates] = (tuple(rows), np.array([rows[k] for k in rows], dtype=float))
    return out


def _stance_velocity(eng, kind, q_tree, v_tree, dq, dv):
    """The derivative of a stance state's thesis velocity ``[base point's world (x, z) velocity;
    S^-1 v]`` along the tree state's directions ``dq, dv`` ((n-2, W) each): the base rows from
    the kernel (``Kernel.point_velocity_directions``, one call; the base point is the engine's
    first sample point), the angles' rates linear."""
    st = eng.stance[FOOT_OF[kind]]
    base = eng.kernel.point_velocity_directions(kind, q_tree, v_tree, eng.sample_points[kind][0], dq, dv)
    return np.vstack([base, st.S_inv @ dv])


def _transition_terms(m, ws, q, qd_b, qd_a, foot, dq, dqb, dqa):
    """What the gradients read at a transition along the ``W`` columns ``dq, dqb, dqa`` (n, W) of
    its configuration and velocities before and after: ``(X, dX, works, dworks, dke, ddke,
    dvf_before, dvf_after, vf_before)`` — the impulses, each impulse's work (times the mean rate it
    acts on), the kinetic energy's change, and at a stance transition the foot's world velocity
    ``[vx, vz]`` before and after (None at mid-flight). One C++ call with the model's compiled
    calls (``ModelCalls.transition_chain``); this is its reference."""
    P, nj = m.cmap.P, len(m.joints)
    if m._calls is not None:
        try:
            return m._calls.transition_chain(q, qd_b, qd_a, _FOOT_INDEX.get(foot, -1), dq, dqb, dqa)
        except (TypeError, ValueError):  # a non-finite entry: the Python path propagates it
            pass
    td = transition_derivatives(m, q, qd_b, qd_a, foot)
    X = td.impulses
    dX = td.d_q @ dq + td.d_qd_before @ dqb + td.d_qd_after @ dqa
    vbar, dvbar = 0.5 * (qd_b + qd_a), 0.5 * (dqb + dqa)
    C = td.columns
    rates = C.T @ vbar
    drates = C.T @ dvbar
    dvf_b = dvf_a = vf_b = None
    if foot is not None:
        Jf, dJ = td.foot_jacobian, td.foot_jacobian_derivatives

        def dvel_dq(v):  # d(J_foot(q) v)/dq in thesis coordinates (x, z rows)
            return (np.einsum("kij,j->ik", dJ, P @ v) @ P)[_XZ]

        dvf_b = Jf @ dqb + dvel_dq(qd_b) @ dq
        dvf_a = Jf @ dqa + dvel_dq(qd_a) @ dq
        drates[nj:nj + 2] += dvel_dq(vbar) @ dq
        vf_b = Jf @ qd_b
    works, dworks = X * rates, dX * rates[:, None] + X[:, None] * drates
    ke_b = _ke(ws, P, q, qd_b, m._calls)
    ke_a = _ke(ws, P, q, qd_a, m._calls)
    ddke = (ke_a[1] - ke_b[1]) @ dq + ke_a[2] @ dqa - ke_b[2] @ dqb
    return X, dX, works, dworks, ke_a[0] - ke_b[0], ddke, dvf_b, dvf_a, vf_b


class _Layout:
    """What the gradients of every stride of one model and decision length share, built once
    (:func:`_layout`): the waypoint angles' selection columns, each phase's active stance torque
    and its system-torque column, the joint-range rows on each phase system's coordinates, the
    stance angles' rows, and the keys of the checks' entries."""

    def __init__(self, m, eng, N: int):
        na, W = m.n - 2, N + 1
        self.sel = {}
        for i, w in enumerate(PHASE_LABELS):
            s = np.zeros((na, W))
            s[:, i * na:(i + 1) * na] = np.eye(na)
            self.sel[w] = s
        self.r = np.zeros(na)  # the apex pitch correction's direction on the angles
        self.r[: 1 if m.kind == "rigid" else 2] = 1.0
        self.B = {}  # the phase's active torque's system torque per N·m (none in flight)
        for lab in PHASE_LABELS:
            active = [m.joints.index(_STANCE_TORQUE[lab])] if lab in _STANCE_TORQUE else []
            self.B[lab] = np.ascontiguousarray(torque_matrix(m, PHASE_KIND[lab])[:, active])
        self.joint_names, L = _joint_matrix(m.coordinates)
        self.joint_L = L
        self.joint_idents = {lab: tuple([("joint_range", f"{lab}:{name}", side) for name in self.joint_names]
                                        for side in ("lower", "upper")) for lab in PHASE_LABELS}
        self.swing = {}  # phase -> (foot, its frame on the phase system's model, the check) per swing foot
        for lab in PHASE_LABELS:
            kind = PHASE_KIND[lab]
            frames = (m.foot_frame if kind == "flight"
                      else {f: eng.stance[FOOT_OF[kind]].frames[f"foot_{f}"] for f in FEET})
            self.swing[lab] = [(f, frames[f], ("swing_foot_clearance", f"{lab}:{f}", "lower"))
                               for f in FEET if f != STANCE_FOOT.get(lab)]
        self.joint_rows = {}  # the joint-range quantities per system coordinate
        self.stance_column = {}  # the stance torque's angle on the stance tree's coordinates
        for lab in PHASE_LABELS:
            kind = PHASE_KIND[lab]
            if kind == "flight":
                self.joint_rows[lab] = L @ m.cmap.P_inv
            else:
                st = eng.stance[FOOT_OF[kind]]
                self.joint_rows[lab] = L[:, 2:] @ st.S_inv
        for lab, j in _STANCE_TORQUE.items():
            st = eng.stance[FOOT_OF[PHASE_KIND[lab]]]
            self.stance_column[lab] = m.torque_vector({j: 1.0})[2:] @ st.S_inv
        self.work_keys = {label: [f"kinetic_energy_change:{label}"] + [f"work:{label}:{j}" for j in m.joints]
                          + ([f"contact_work:{label}"] if TRANSITION_FOOT[label] is not None else [])
                          for label in _LINKS}
        # the absolute-power measure's terms (energetics.impulse_powers) and the joint impulses'
        # columns, in _LINKS order
        self.power_keys = {label: [f"power:{label}:{j}" for j in m.joints] for label in _LINKS}
        self.joint_columns = np.array([joint_columns(m, TRANSITION_FOOT[label]).T for label in _LINKS])
        # the ankle actuator's terms and the foot force's work (cost="absolute_power_ankle") at the
        # stance transitions, in _LINKS order, and the ankle's (constant) rate columns
        feet = [label for label in _LINKS if TRANSITION_FOOT[label] is not None]
        self.ankle_keys = [f"power:{label}:ankle" for label in feet]
        self.foot_work_keys = [f"foot_work:{label}" for label in feet]
        self.ankle_columns = np.array([ankle_column(m, TRANSITION_FOOT[label]) for label in feet])
        self._keys: dict[tuple, list[str]] = {}

    def keys(self, idents: tuple) -> list[str]:
        """:func:`gradient_keys` of checks identified by ``(name, where, side)``, memoised."""
        out = self._keys.get(idents)
        if out is None:
            if len(self._keys) > 256:
                self._keys.clear()
            out = self._keys[idents] = _keys_of(idents)
        return out


_STANCE_TORQUE = {"2": "hip_front", "4": "hip_rear"}  # the stance phase -> its constant torque's joint


def _layout(m, eng, N: int) -> _Layout:
    cache = eng.__dict__.setdefault("gradient_layouts", {})
    lay = cache.get(N)
    if lay is None:
        lay = cache[N] = _Layout(m, eng, N)
    return lay


class _Chain:
    """Derivatives carried with ``N + 1`` columns: the decision's ``N`` and the apex pitch
    correction ``delta`` (eliminated by :meth:`total` once the closure is known)."""

    def __init__(self, n_x: int):
        self.N = n_x
        self.ddelta = np.zeros(n_x)

    def total(self, a: np.ndarray) -> np.ndarray:
        a = np.asarray(a, dtype=float)
        return a[..., : self.N] + a[..., self.N:] * self.ddelta


def stride_gradients(model, g, *, closure: str = "solve") -> dict[str, np.ndarray]:
    """The derivative by the decision vector of a complete stride's cost of transport, its
    selection objective SM, the four work measures and every constraint check.

    Parameters
    ----------
    model : QuadrupedModel or str
        The model ``g`` was evaluated on (its formulation's torque mapping is applied here).
    g : GaitResult
        A complete stride (``g.complete``), as :func:`pinospine.evaluate_gait` returned it.
    closure : {"solve", "constraint"}
        The closure it was evaluated with (the result does not record it: pass the same).

    Returns
    -------
    dict
        ``"cost_of_transport"``, ``"selection_objective"``, ``"actuator_work"``,
        ``"kinetic_energy_work"``, ``"joint_work"``, ``"absolute_power_work"``,
        ``"absolute_power_ankle_work"`` (J), one entry per check of
        ``g.constraint_values`` keyed ``name@where`` (a joint range's two limits
        ``joint_range@where/lower`` and ``/upper``), and the signed pieces the work measures
        add up (J): ``work:<transition>:<joint>`` (each joint impulse's work),
        ``power:<transition>:<joint>`` (its impulse times the mean ``|rate|`` through it, the
        absolute power's term: ``energetics.impulse_powers``), ``power:<transition>:ankle`` (the
        ankle impulse's, ``energetics.ankle_power``), ``foot_work:<transition>`` (the foot force's),
        ``contact_work:<transition>`` (the ground's), ``kinetic_energy_change:<transition or
        stance>``, ``stance_work:<stance>`` (``|G|`` times the angle's total variation): arrays
        as long as ``g.decision``, per unit of each decision variable (rad, m, s, m/s, N·m).
    """
    if not g.complete:
        raise ValueError("g must be a complete stride (its gradients need every phase)")
    closure = _checks.choice("closure", closure, ("solve", "constraint"))
    form = g.formulation
    m = model_for(load_model(model), form)  # the torque mapping the stride was evaluated with
    if m.kind != g.kind or m.n != len(g.coordinates):
        raise ValueError(f"model: a {m.kind} model with {m.n} coordinates; g is a {g.kind} stride of "
                         f"{len(g.coordinates)}")
    eng = engine(m)
    ws = workspace(m)
    mdl, data = m.pin_model, ws.data
    P, n, nj = m.cmap.P, m.n, len(m.joints)
    x = np.asarray(g.decision, dtype=float)
    N = len(x)
    W = N + 1
    ch = _Chain(N)
    lay = _layout(m, eng, N)
    d = split(m, x, form.timing)
    speed, sf = g.speed, g.stride_frequency
    sl = speed / sf
    steps = g.metrics.get("refined_max_step", {})

    # ---------------------------------------------------------------- 1. decision and geometry
    base = decision_size(m, timing=form.timing)
    dG = {j: np.zeros(W) for j in ("hip_rear", "hip_front")}
    if N == base + 2:
        dG["hip_rear"][base] = 1.0
        dG["hip_front"][base + 1] = 1.0
    G = dict(g.active_torques)
    gd = geometry_derivatives(m, speed, sf, d.angles, d.foot_front, d.timing, width=W)  # the delta column zero
    dcfg = dict(gd.configs)
    dT, dspeed, dh = gd.durations, gd.phase_speeds, gd.apex_height
    sel = lay.sel

    # ---------------------------------------------------------------- 2. the apex, with delta
    q1b = np.asarray(g.phases["1b"].q0, dtype=float)
    _c, dc, _f, _df = body_offset_jacobians(m, q1b[2:])
    r = lay.r
    dq1b = np.zeros((n, W))
    dq1b[0] = -dc[0] @ sel["1b"]
    dq1b[1] = dh - dc[1] @ sel["1b"]
    dq1b[2:] = sel["1b"]
    dq1b[:2, N] = -dc @ r
    dq1b[2:, N] = r
    dcfg["1b"] = dq1b
    cfg = {lab: np.asarray(g.phases[lab].q0, dtype=float) for lab in PHASE_LABELS}
    ends = {"1b": ("1b", "2"), "2": ("2", "3"), "3": ("3", "4"), "4": ("4", "1a"), "1a": ("1a", "1b")}
    stance_torque = {lab: {j: G[j]} for lab, j in _STANCE_TORQUE.items()}

    # ---------------------------------------------------------------- 3. fixed points
    # each phase's fixed point differentiated along the W columns in one kernel call
    # (Kernel.fixed_point_directions: the flow, the implicit function theorem, and every grid
    # point of the phase's trajectory, the solve's own grid or the finer one it was sampled on)
    dqd0, dqd1, samples, one_grid = {}, {}, {}, {}
    for lab in PHASE_LABELS:
        p = g.phases[lab]
        kind = PHASE_KIND[lab]
        system = eng.systems[kind]
        a, b = ends[lab]
        tq = stance_torque.get(lab, {})
        tau = eng.system_torque(kind, tq)
        q0s = system.conditions(cfg[a], cfg[b])[0]
        v0s = system.velocity(p.qd0)
        B = lay.B[lab]  # the phase's active torque's system torque per N·m (none in flight)
        dt_a = np.array([dG[j] for j in tq]).reshape(len(tq), W)
        dtau = B @ dt_a
        if kind == "flight":
            dq0s, dtarget = P @ dcfg[a], P @ dcfg[b]  # the end's shift by a stride is constant
        else:
            S = system.st.S
            dq0s, dtarget = S @ dcfg[a][2:], S @ dcfg[b][2:]
        ns, grid = n_steps_for(p.duration, steps.get(lab), kind), len(p.trajectory.t) - 1
        fd = eng.kernel.fixed_point_directions(kind, q0s, v0s, tau, p.duration, ns, dq0s, dtarget, B, dt_a, dT[lab],
                                               grid_steps=grid)
        if kind == "flight":
            dqd0[lab], dqd1[lab] = m.cmap.P_inv @ fd.dv0, m.cmap.P_inv @ fd.dv1
        else:
            dqd0[lab] = _stance_velocity(eng, kind, q0s, v0s, dq0s, fd.dv0)
            dqd1[lab] = _stance_velocity(eng, kind, fd.q1, fd.v1, fd.dq1, fd.dv1)
        samples[lab] = (fd, fd.dQ, fd.dV, tau, dtau, len(q0s))
        one_grid[lab] = grid == ns

    # the closure: DL = L(apex, qd0 of 1b) - L(rear lift-off, qd0 of 1a)
    def d_momentum(q, qd, dq, dqd):
        qp = P @ q
        dh_dq = pin.computeCentroidalDynamicsDerivatives(mdl, data, qp, P @ qd, np.zeros(n))[0]
        Ag = pin.computeCentroidalMap(mdl, data, qp)
        return -(dh_dq[4] @ P) @ dq - (Ag[4] @ P) @ dqd

    dDL = (d_momentum(q1b, g.phases["1b"].qd0, dq1b, dqd0["1b"])
           - d_momentum(cfg["1a"], g.phases["1a"].qd0, dcfg["1a"], dqd0["1a"]))
    # the solved closure keeps DL at zero: delta follows x. A closure the solve left open (its
    # iterations ran out, or its slope or a re-solve failed: the stride is complete, the
    # midflight_closure check violated) is differentiated with delta held where the solve left
    # it, as closure="constraint" is: its check's gradient then says how x moves DL.
    dl = g.metrics.get("midflight_angular_momentum_mismatch", 0.0)
    mom_scale = m.total_mass * speed * MOMENT_ARM
    solved = math.isfinite(dl) and abs(dl) <= _stride.CLOSURE_SOLVED * max(mom_scale, 1.0)
    if closure == "solve" and solved and dDL[N] != 0.0:
        ch.ddelta = -dDL[:N] / dDL[N]
    out: dict[str, np.ndarray] = {}

    # ---------------------------------------------------------------- 4. trajectories
    idents = tuple((c.name, c.where, c.side) for c in g.constraint_values)
    keys = lay.keys(idents)
    grads: dict[tuple, np.ndarray] = {}  # (name, where, side) -> (W,)

    def put(name, where, side, value):
        grads[(name, where, side)] = value

    # path checks
    for lab in PHASE_LABELS:
        fl, dQ, dV, tau, dtau, ms = samples[lab]
        kind = PHASE_KIND[lab]
        tr = g.phases[lab].trajectory
        stance_foot = STANCE_FOOT.get(lab)
        if kind == "flight":
            smdl, sdata = mdl, data
        else:
            st = eng.stance[FOOT_OF[kind]]
            smdl, sdata = st.model, ws.stance_data[FOOT_OF[kind]]
        feet = tr.feet if tr.feet is not None else m.feet_along(tr.q)
        for f, frame, ident in lay.swing[lab]:
            # the least height over the samples the check reads (not a lift-off's first or a
            # touchdown's last: the foot is on the ground there)
            z = feet[f][:, 1]
            lo, hi = 1 if LIFTED_OFF.get(lab) == f else 0, len(z) - (1 if TOUCHING_DOWN.get(lab) == f else 0)
            if hi <= lo:
                grads[ident] = np.zeros(W)
                continue
            k = lo + int(np.argmin(z[lo:hi]))
            J = pin.computeFrameJacobian(smdl, sdata, fl.Q[k], frame, _LWA)
            grads[ident] = J[2] @ dQ[k]
        if stance_foot:
            fx, fz = tr.ground_force[:, 0], tr.ground_force[:, 1]

            def d_force(k, kind=kind, fl=fl, dQ=dQ, dV=dV, tau=tau, dtau=dtau):
                # the ground force m (a_com - g): the momentum rate's derivative (the weight is constant)
                return eng.kernel.momentum_rate_directions(kind, fl.Q[k], fl.V[k], tau, dQ[k], dV[k], dtau)

            k = int(np.argmin(fz))
            put("stance_force_compressive", lab, "lower", d_force(k)[1])
            ok = np.flatnonzero(fz > 1e-6)
            dr = np.zeros(W)
            if len(ok):
                ratios = np.abs(fx[ok]) / fz[ok]
                k = int(ok[np.argmax(ratios)])
                if ratios.max() < 1e3:
                    dfx, dfz = d_force(k)
                    dr = np.sign(fx[k]) * dfx / fz[k] - abs(fx[k]) * dfz / fz[k] ** 2
            put("stance_friction", lab, "upper", dr)
        if form.joint_limits:
            # the quantities are linear in q (rows of L): each one's derivative at its own
            # least and largest sample only
            # (per system coordinate: a flight's all n rows, a stance tree's angles through S^-1,
            # the base rows following the foot)
            values = tr.q @ lay.joint_L.T  # (samples, quantities)
            k_lo, k_hi = values.argmin(axis=0), values.argmax(axis=0)
            T = lay.joint_rows[lab][:, None, :]
            lower, upper = lay.joint_idents[lab]
            grads.update(zip(lower, (T @ dQ[k_lo])[:, 0], strict=True))
            grads.update(zip(upper, (T @ dQ[k_hi])[:, 0], strict=True))

    # ---------------------------------------------------------------- 5. transitions
    # every transition's impulses, works and kinetic-energy change (one compiled call each), then
    # what the checks and the energetics read of them in whole-stride arrays (t: transitions in
    # _LINKS order; the foot rows [ix, iz, ankle] of the four at a stance foot)
    X_j, dX_j, w_j, dw_j, dke_t, ddke_t = [], [], [], [], [], []
    X_f, dX_f, w_f, dw_f, vel, wf_rows = [], [], [], [], [], []
    qd_ba, dqd_ba = [], []  # each transition's velocities before and after, and their derivatives
    for label, (before, after, at) in _LINKS.items():
        foot = TRANSITION_FOOT[label]
        t = g.transitions[label]
        qd_ba.append((t.qd_before, t.qd_after))
        dqd_ba.append((dqd1[before], dqd0[after]))
        X, dX, works, dworks, dke, ddke, dvf_b, dvf_a, vf_b = _transition_terms(
            m, ws, np.asarray(t.q, dtype=float), np.asarray(t.qd_before, dtype=float),
            np.asarray(t.qd_after, dtype=float), foot, dcfg[at], dqd1[before], dqd0[after])
        X_j.append(X[:nj])
        dX_j.append(dX[:nj])
        w_j.append(works[:nj])
        dw_j.append(dworks[:nj])
        dke_t.append(dke)
        ddke_t.append(ddke)
        if foot is not None:
            X_f.append(X[nj:nj + 3])
            dX_f.append(dX[nj:nj + 3])
            w_f.append(float(works[nj:].sum()))
            wf_rows.append(works[nj:nj + 2])
            dw_f.append(dworks[nj:])
            vel.append((label, dvf_b, dvf_a, vf_b))
    X_j, dX_j, w_j, dw_j = np.array(X_j), np.array(dX_j), np.array(w_j), np.array(dw_j)
    dke_t, ddke_t = np.array(dke_t), np.array(ddke_t)
    X_f, dX_f = np.array(X_f), np.array(dX_f)
    ix, iz, ank = X_f.T
    dix, diz, dank = dX_f[:, 0], dX_f[:, 1], dX_f[:, 2]
    iz_safe = np.where(iz > 1e-3, iz, 1.0)
    cone = np.where(((iz > 1e-3) & (np.abs(ix) / iz_safe < 1e3))[:, None],
                    np.sign(ix)[:, None] * dix / iz_safe[:, None] - (np.abs(ix) / iz_safe ** 2)[:, None] * diz, 0.0)
    mag = np.hypot(ix, iz)
    dmag = np.where((mag > 0)[:, None], (ix[:, None] * dix + iz[:, None] * diz) / np.where(mag > 0, mag, 1.0)[:, None],
                    0.0)
    dank_abs = np.sign(ank)[:, None] * dank
    for i, (label, dvf_b, dvf_a, vf_b) in enumerate(vel):
        put("impulse_compressive", label, "lower", diz[i])
        put("impulse_friction", label, "upper", cone[i])
        put("ankle_impulse", label, "upper", dank_abs[i])
        put("impulse_magnitude", label, "upper", dmag[i])
        if label in TOUCHDOWNS:
            put("touchdown_direction", label, "upper", dvf_b[1])
        else:
            put("liftoff_direction", label, "lower", dvf_a[1])
        if label == "1b2":
            put("touchdown_foot_velocity", "1b2", "upper", np.sign(vf_b[0]) * dvf_b[0])

    # geometry checks and the closure
    _ca, dca, _fa, dfa = body_offset_jacobians(m, cfg["1a"][2:])
    drise = dh - (dca[1] - dfa["rear"][1]) @ sel["1a"]
    put("apex_height", "1a", "lower", drise)
    if form.min_stance is not None:
        for lab in ("2", "4"):
            put("stance_duration", lab, "lower", dT[lab])
    for lab in PHASE_LABELS:
        put("duration", lab, "lower", dT[lab])
        put("duration_limit", lab, "upper", dT[lab])
        put("forward_travel", lab, "lower", dspeed[lab])
    put("midflight_closure", "1a1b", "upper", np.sign(dl) * dDL / mom_scale)

    # ---------------------------------------------------------------- 6. energetics
    # the transitions' part: each joint impulse's |work|, the ground's work where positive
    # (charged), |dKE| (energetics.work_measures; each |.| differentiated with its sign)
    dcontact = np.array([d.sum(axis=0) for d in dw_f])  # (feet transitions, W)
    contact = np.array(w_f)  # the ground's work at each stance transition (J)
    dcharged = (dcontact * (contact > 0.0)[:, None]).sum(axis=0)
    d_act = np.einsum("tj,tjw->w", np.sign(w_j), dw_j) + dcharged
    d_ke = np.einsum("t,tw->w", np.sign(dke_t), ddke_t)
    # the absolute power: each joint impulse times the mean |rate| through it (energetics.
    # through_impulse; rates before a, after b, on the impulses' columns C)
    C = lay.joint_columns  # (t, joints, n)
    ab = np.einsum("tjn,tkn->ktj", C, np.asarray(qd_ba, dtype=float))
    dab = np.einsum("tjn,tknw->ktjw", C, np.asarray(dqd_ba, dtype=float))
    h, ha, hb = through_impulse(ab[0], ab[1])
    dpow = h[..., None] * dX_j + X_j[..., None] * (ha[..., None] * dab[0] + hb[..., None] * dab[1])
    d_abs = np.einsum("tj,tjw->w", np.sign(X_j), dpow) + dcharged
    # the absolute power with the ankle actuated: the ankle impulse through it (its rate on the
    # lower leg's absolute angle) and the foot force's work where positive, each on its own
    # (energetics.absolute_power_ankle; f: stance transitions in _LINKS order)
    feet_t = [i for i, lab in enumerate(_LINKS) if TRANSITION_FOOT[lab] is not None]
    qd_f, dqd_f = np.asarray(qd_ba, dtype=float)[feet_t], np.asarray(dqd_ba, dtype=float)[feet_t]
    om = np.einsum("fn,fkn->kf", lay.ankle_columns, qd_f)
    dom = np.einsum("fn,fknw->kfw", lay.ankle_columns, dqd_f)
    h_ank, h_ank_a, h_ank_b = through_impulse(om[0], om[1])
    dank_pow = h_ank[:, None] * dank + ank[:, None] * (h_ank_a[:, None] * dom[0] + h_ank_b[:, None] * dom[1])
    foot_w = np.array([float(r[0] + r[1]) for r in wf_rows])  # the foot force's work (J)
    dfoot_w = np.array([d[0] + d[1] for d in dw_f])
    d_ank = (np.einsum("tj,tjw->w", np.sign(X_j), dpow) + np.sign(ank * h_ank) @ dank_pow
             + (dfoot_w * (foot_w > 0.0)[:, None]).sum(axis=0))
    terms: dict[str, np.ndarray] = {}  # the signed pieces the work measures add up (refinement.cost_terms)
    for t_i, names in enumerate(lay.power_keys.values()):
        terms.update(zip(names, dpow[t_i], strict=True))
    terms.update(zip(lay.ankle_keys, dank_pow, strict=True))
    terms.update(zip(lay.foot_work_keys, dfoot_w, strict=True))
    i_f = 0
    for t_i, names in enumerate(lay.work_keys.values()):
        terms[names[0]] = ddke_t[t_i]
        for i, key in enumerate(names[1:1 + nj]):
            terms[key] = dw_j[t_i, i]
        if len(names) > 1 + nj:
            terms[names[-1]] = dcontact[i_f]
            i_f += 1
    # SM (eq. 3.10; energetics.selection_objective): squared impulses, the foot impulse's weighted
    # square and friction ratio, the most tensile vertical impulse
    sm_grad = 2.0 * np.einsum("tj,tjw->w", X_j, dX_j) + 2.0 * ank @ dank
    c1 = np.where(ix * ix + iz * iz < IMPULSE_LIMIT ** 2, 0.1, 0.5)
    sm_grad += 2.0 * (c1 * ix) @ dix + 2.0 * (c1 * iz) @ diz
    iz_cap = np.maximum(iz, 1e-3)
    ratio = np.abs(ix) / iz_cap
    live = ratio < 1e3
    dr = (np.sign(ix)[:, None] * dix / iz_cap[:, None]
          - np.where(iz > 1e-3, np.abs(ix) / iz_safe ** 2, 0.0)[:, None] * diz)
    sm_grad += (np.where(ratio < FRICTION, 0.1, 500.0) * live) @ dr
    k_min = int(np.argmin(iz))
    if iz[k_min] < 0.0:
        sm_grad += -1e3 * diz[k_min]
    for lab, tq in stance_torque.items():
        ((j, gval),) = tq.items()
        fl, dQ, dV, tau, dtau, ms = samples[lab]
        st = eng.stance[FOOT_OF[PHASE_KIND[lab]]]
        column = lay.stance_column[lab]  # the angle's row on the tree's coordinates
        angle = fl.Q @ column
        dangle = np.einsum("j,kjw->kw", column, dQ)
        steps_ = np.diff(angle)
        tv, dtv = float(np.abs(steps_).sum()), (np.sign(steps_)[:, None] * np.diff(dangle, axis=0)).sum(axis=0)
        dstance = np.sign(gval) * dG[j] * tv + abs(gval) * dtv
        d_act = d_act + dstance
        d_abs = d_abs + dstance
        d_ank = d_ank + dstance
        # the stance's kinetic-energy change: end state from the trajectory's last sample
        p = g.phases[lab]
        qK = np.asarray(p.q1, dtype=float)
        if one_grid[lab]:  # the trajectory's last sample is the solve's end state
            dqd_end = dqd1[lab]
        else:
            dqd_end = _stance_velocity(eng, PHASE_KIND[lab], fl.Q[-1], fl.V[-1], dQ[-1], dV[-1])
        dq_end = np.zeros((n, W))
        dq_end[2:] = st.S_inv @ dQ[-1]
        ke1 = _ke(ws, P, qK, np.asarray(p.qd1, dtype=float), m._calls)
        ke0 = _ke(ws, P, cfg[lab], np.asarray(p.qd0, dtype=float), m._calls)
        dke = ke1[0] - ke0[0]
        ddke = ke1[1] @ dq_end + ke1[2] @ dqd_end - ke0[1] @ dcfg[lab] - ke0[2] @ dqd0[lab]
        d_ke = d_ke + np.sign(dke) * ddke
        terms[f"kinetic_energy_change:{lab}"] = ddke
        terms[f"stance_work:{lab}"] = dstance
        sm_grad += 2.0 * gval * p.duration * (dG[j] * p.duration + gval * dT[lab])
    d_joint = d_act - dcharged
    total = {"actuator_work": d_act, "kinetic_energy": d_ke, "joint_work": d_joint,
             "absolute_power": d_abs, "absolute_power_ankle": d_ank}[form.cost]
    weight = m.total_mass * GRAVITY
    rows = {"cost_of_transport": total / (weight * sl), "selection_objective": sm_grad, "actuator_work": d_act,
            "kinetic_energy_work": d_ke, "joint_work": d_joint, "absolute_power_work": d_abs,
            "absolute_power_ankle_work": d_ank, **terms}
    for ident, key in zip(idents, keys, strict=True):
        grad = grads.get(ident)
        if grad is not None:
            rows[key] = grad
    # delta eliminated from every row at once (ch.total of the stacked rows)
    stacked = ch.total(np.array(list(rows.values()), dtype=float))
    out.update(zip(rows, stacked, strict=True))
    return out


def gradient_keys(checks) -> list[str]:
    """The key of each check's entry in ``GaitResult.gradients``: ``name@where``, and
    ``name@where/side`` where one place has two checks (a joint range's two limits)."""
    return _keys_of(tuple((c.name, c.where, c.side) for c in checks))


def _keys_of(idents) -> list[str]:
    keys = [f"{name}@{where}" for name, where, _side in idents]
    seen: dict[str, int] = {}
    for k in keys:
        seen[k] = seen.get(k, 0) + 1
    return [f"{k}/{side}" if seen[k] > 1 else k for k, (_n, _w, side) in zip(keys, idents, strict=True)]


__all__ = ["gradient_keys", "stride_gradients"]
