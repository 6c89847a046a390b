"""Family ``api``: every model API call next to the raw Pinocchio calls inside it.

Each row times the public method (thesis coordinates in and out, input checks, coordinate
maps) and the sequence of Pinocchio calls the method makes, fed pre-converted Pinocchio
coordinates and a preallocated ``Data`` (``raw``); ``ratio`` = API / raw is the price of the
Python layer. ``core`` is the method's principal Pinocchio call alone (crba, aba, the KKT
``forwardDynamics`` with a 2-row Jacobian, ...). ``mapped`` is what a user would write to get
the same answer in thesis coordinates without the API: the raw calls plus the unavoidable
numpy work (thesis -> Pinocchio maps of the inputs, the map back of the outputs, the x-z rows,
the impulse system and its solve), each in its cheapest form (``ndarray.dot``, slices, the
constant matrices and the joint columns' least-squares inverse built beforehand, the LAPACK
gufunc behind ``np.linalg.solve``), with no argument checks and no result records;
``ratio_mapped`` = API / mapped is the price of the checks and the packaging alone. Row
selections in ``raw`` are slices, not fancy indexing (a ``J[[0, 2]]`` of a 6 x n Jacobian
costs about as much as the Pinocchio call: it would flatter the ratio). States come from the
reference gait, so the stance calls get a velocity with the stance foot at rest.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from pinospine.model_fast_paths import debug_lapack_solve

from .common import Row, Settings, errored, measure

# the LAPACK gufunc np.linalg.solve calls (its wrapper costs ~3 us of a 7x7 solve), as the API's own
# impulse solves call it (None where numpy no longer has it: then both fall back to np.linalg.solve)
_solve1 = debug_lapack_solve()

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_XZ = [0, 2]
_XZI = np.array(_XZ)  # v[_XZI]: the cheapest fresh copy of the x-z entries of a 3-vector


def _solve(a, b):
    return _solve1(a, b, signature="dd->d") if _solve1 is not None else np.linalg.solve(a, b)


def cases(ref):
    """``[(name, variant, api_fn, raw_fn, core_fn, raw_desc, mapped_fn)]`` for one model."""
    m = ref.model
    md, dd = m.pin_model, m.pin_data
    P = np.ascontiguousarray(m.cmap.P)
    PT = np.ascontiguousarray(P.T)
    Pinv = np.ascontiguousarray(m.cmap.P_inv)
    n, nj = m.n, len(m.joints)
    g = ref.gait
    ph = g.phases
    zero = np.zeros(m.n)
    tau0 = m.cmap.pin_torque({})
    fl_q, fl_qd = ph["3"].q0, ph["3"].qd0
    st_q, st_qd = ph["4"].q0, ph["4"].qd0  # rear stance, foot at rest
    st_tq = dict(ph["4"].torques)
    st_tau = m.cmap.pin_torque(st_tq)
    qp, vp = P @ fl_q, P @ fl_qd
    sqp, svp = P @ st_q, P @ st_qd
    fr = m.foot_frame["rear"]
    ff = m.foot_frame["front"]
    tr = g.transitions
    # rear touchdown 34: q = cfg 4, qd before = end of 3, after = start of 4
    t34 = tr["34"]
    t_mid = tr["1a1b"]
    td_q, td_qd = ph["2"].q0, ph["1b"].qd1  # front touchdown 1b2 (passive plastic impact)
    tqp, tvp = P @ td_q, P @ td_qd
    iqp = P @ t34.q
    mqp = P @ t_mid.q
    mvb, mva = P @ t_mid.qd_before, P @ t_mid.qd_after
    jr = m.foot_joint["rear"]

    def raw_stance():
        J = pin.computeFrameJacobian(md, dd, sqp, fr, _LWA)[0:3:2]
        pin.forwardKinematics(md, dd, sqp, svp, zero)
        acc = pin.getFrameClassicalAcceleration(md, dd, fr, _LWA)
        return pin.forwardDynamics(md, dd, sqp, svp, st_tau, J, acc.linear[0:3:2], 0.0)

    def mapped_stance():
        qp, vp = P.dot(st_q), P.dot(st_qd)
        J = pin.computeFrameJacobian(md, dd, qp, fr, _LWA)[0:3:2]
        pin.forwardKinematics(md, dd, qp, vp, zero)
        acc = pin.getFrameClassicalAcceleration(md, dd, fr, _LWA)
        return Pinv.dot(pin.forwardDynamics(md, dd, qp, vp, st_tau, J, acc.linear[0:3:2], 0.0)), dd.lambda_c.copy()

    J_st = pin.computeFrameJacobian(md, dd, sqp, fr, _LWA)[_XZ].copy()
    pin.forwardKinematics(md, dd, sqp, svp, zero)
    gamma_st = pin.getFrameClassicalAcceleration(md, dd, fr, _LWA).linear[_XZ].copy()

    def raw_feet():
        pin.forwardKinematics(md, dd, qp)
        return pin.updateFramePlacement(md, dd, fr), pin.updateFramePlacement(md, dd, ff)

    def mapped_feet():
        pin.forwardKinematics(md, dd, P.dot(fl_q))
        return (pin.updateFramePlacement(md, dd, fr).translation[_XZI],
                pin.updateFramePlacement(md, dd, ff).translation[_XZI])

    def raw_impulses_foot():
        pin.crba(md, dd, iqp)
        pin.computeJointJacobians(md, dd, iqp)
        pin.updateFramePlacements(md, dd)
        return pin.getFrameJacobian(md, dd, fr, _LWA), pin.getJointJacobian(md, dd, jr, _LWA)

    def raw_impulses_mid():
        pin.crba(md, dd, mqp)
        return pin.computeCentroidalMomentum(md, dd, mqp, mvb), pin.computeCentroidalMomentum(md, dd, mqp, mva)

    # the stance transition's square system: row k of cols_t is column k (joints, foot force, ankle)
    cols_t = np.zeros((n, n))
    JC = np.asarray(m.cmap.joint_columns, dtype=float)  # the physical mapping's joint columns
    cols_t[:nj] = JC.T
    negP = -P
    L = np.linalg.solve(JC.T @ JC, JC.T)  # least-squares inverse of the (constant) joint columns

    def mapped_impulses_foot():
        q_, dv = P.dot(t34.q), P.dot(t34.qd_after - t34.qd_before)
        rhs = PT.dot(pin.crba(md, dd, q_).dot(dv))
        pin.computeJointJacobians(md, dd, q_)
        pin.updateFramePlacements(md, dd)
        pin.getFrameJacobian(md, dd, fr, _LWA)[0:3:2].dot(P, cols_t[nj:nj + 2])
        pin.getJointJacobian(md, dd, jr, _LWA)[4].dot(negP, cols_t[nj + 2])
        return _solve(cols_t.T, rhs)

    def mapped_impulses_mid():
        q_, vb, va = P.dot(t_mid.q), P.dot(t_mid.qd_before), P.dot(t_mid.qd_after)
        x = L.dot(PT.dot(pin.crba(md, dd, q_).dot(va - vb)))
        hb = pin.computeCentroidalMomentum(md, dd, q_, vb)
        ha = pin.computeCentroidalMomentum(md, dd, q_, va)
        b, a = hb.vector, ha.vector
        return x, (a[0] - b[0], a[2] - b[2], b[4] - a[4])

    def raw_touchdown():
        J = pin.computeFrameJacobian(md, dd, tqp, ff, _LWA)[0:3:2]
        return pin.impulseDynamics(md, dd, tqp, tvp, J, 0.0, 0.0)

    def mapped_touchdown():
        q_ = P.dot(td_q)
        J = pin.computeFrameJacobian(md, dd, q_, ff, _LWA)[0:3:2]
        return Pinv.dot(pin.impulseDynamics(md, dd, q_, P.dot(td_qd), J, 0.0, 0.0))

    J_td = pin.computeFrameJacobian(md, dd, tqp, ff, _LWA)[_XZ].copy()

    return [
        ("mass_matrix", None, lambda: m.mass_matrix(fl_q), lambda: pin.crba(md, dd, qp),
         lambda: pin.crba(md, dd, qp), "crba",
         lambda: PT.dot(pin.crba(md, dd, P.dot(fl_q))).dot(P)),
        ("flight_acceleration", None, lambda: m.flight_acceleration(fl_q, fl_qd), lambda: pin.aba(md, dd, qp, vp, tau0),
         lambda: pin.aba(md, dd, qp, vp, tau0), "aba",
         lambda: Pinv.dot(pin.aba(md, dd, P.dot(fl_q), P.dot(fl_qd), tau0))),
        ("stance_acceleration", "rear", lambda: m.stance_acceleration(st_q, st_qd, "rear", st_tq), raw_stance,
         lambda: pin.forwardDynamics(md, dd, sqp, svp, st_tau, J_st, gamma_st, 0.0),
         "computeFrameJacobian + forwardKinematics(q, v, 0) + getFrameClassicalAcceleration + "
         "forwardDynamics(KKT, 2-row J)", mapped_stance),
        ("feet", None, lambda: m.feet(fl_q), raw_feet, lambda: pin.forwardKinematics(md, dd, qp),
         "forwardKinematics + 2 x updateFramePlacement (core: forwardKinematics; framesForwardKinematics is "
         "not used by feet())", mapped_feet),
        ("com", None, lambda: m.com(fl_q), lambda: pin.centerOfMass(md, dd, qp), lambda: pin.centerOfMass(md, dd, qp),
         "centerOfMass", lambda: pin.centerOfMass(md, dd, P.dot(fl_q))[_XZI]),
        ("kinetic_energy", None, lambda: m.kinetic_energy(fl_q, fl_qd),
         lambda: pin.computeKineticEnergy(md, dd, qp, vp), lambda: pin.computeKineticEnergy(md, dd, qp, vp),
         "computeKineticEnergy", lambda: pin.computeKineticEnergy(md, dd, P.dot(fl_q), P.dot(fl_qd))),
        ("transition_impulses", "rear", lambda: m.transition_impulses(t34.q, t34.qd_before, t34.qd_after, "rear"),
         raw_impulses_foot, lambda: pin.crba(md, dd, iqp),
         "crba + computeJointJacobians + updateFramePlacements + getFrameJacobian + getJointJacobian "
         "(the API adds a 7x7 / 8x8 solve)", mapped_impulses_foot),
        ("transition_impulses", "mid-flight",
         lambda: m.transition_impulses(t_mid.q, t_mid.qd_before, t_mid.qd_after, None, tolerance=math.inf),
         raw_impulses_mid, lambda: pin.crba(md, dd, mqp),
         "crba + 2 x computeCentroidalMomentum (the API adds the joint columns' least squares)",
         mapped_impulses_mid),
        ("touchdown", "front", lambda: m.touchdown(td_q, td_qd, "front"), raw_touchdown,
         lambda: pin.impulseDynamics(md, dd, tqp, tvp, J_td, 0.0, 0.0),
         "computeFrameJacobian + impulseDynamics(2-row J, restitution 0)", mapped_touchdown),
    ]


def run(refs, settings: Settings, log=print) -> list[Row]:
    """Rows of the ``api`` family for every reference model."""
    rows = []
    for ref in refs:
        mname = ref.model.name
        try:
            model_cases = cases(ref)
        except Exception as exc:
            rows.append(errored("api", "setup", exc, model=mname))
            continue
        for name, variant, api_fn, raw_fn, core_fn, desc, mapped_fn in model_cases:
            try:
                t_api = measure(api_fn, settings.repeats, settings.sample_time)
                t_raw = measure(raw_fn, settings.repeats, settings.sample_time)
                t_core = measure(core_fn, settings.repeats, settings.sample_time)
                t_mapped = measure(mapped_fn, settings.repeats, settings.sample_time)
            except Exception as exc:
                rows.append(errored("api", name, exc, model=mname, phase=variant))
                continue
            rows.append(Row("api", name, model=mname, phase=variant, seconds=t_api.median,
                            ratio=t_api.median / t_raw.median if t_raw.median > 0 else None, ratio_desc="api / raw",
                            notes=f"raw = {desc}",
                            extra={"raw_s": t_raw.median, "core_s": t_core.median, "mapped_s": t_mapped.median,
                                   "ratio_mapped": t_api.median / t_mapped.median if t_mapped.median > 0 else None,
                                   "overhead_s": t_api.median - t_raw.median, "timing": t_api.to_dict(),
                                   "raw_timing": t_raw.to_dict()}))
            log(f"  api {mname:11s} {name}{'[' + variant + ']' if variant else ''}: {t_api.median * 1e6:.2f} us "
                f"vs raw {t_raw.median * 1e6:.2f} us, mapped {t_mapped.median * 1e6:.2f} us")
    return rows
