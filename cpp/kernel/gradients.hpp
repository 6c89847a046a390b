// pinospine._kernel -- the stride gradients' kernel calls: a fixed point, a body point's velocity and the
// momentum rate, each differentiated along given directions
// One translation unit: cpp/phase_kernel.cpp includes every part, in order, so the compiler
// sees (and inlines) the kernel as a whole.
#pragma once

namespace
{

// System::fixed_point_directions: declared, with what it does, in system.hpp.
inline nb::tuple System::fixed_point_directions(const CRef & q0, const CRef & v0, const CRef & tau, double duration,
                                                long n_steps, const MatrixXd & dq0, const MatrixXd & dtarget,
                                                const MatrixXd & B, const MatrixXd & dtorque, const CRef & dduration,
                                                long grid_steps)
{
  check_steps(duration, n_steps);
  if (grid_steps < 1)
    throw nb::value_error("fixed_point_directions: grid_steps must be >= 1");
  check_inputs(q0, v0, tau);
  const Index n = n_, n2 = 2 * n_, W = dduration.size(), k = B.cols(), w = n2 + k + 1;
  if (dq0.rows() != n || dtarget.rows() != n || dq0.cols() != W || dtarget.cols() != W)
  {
    std::ostringstream os;
    os << "fixed_point_directions: dq0 and dtarget must be " << n << " x " << W
       << " (n x the number of directions, len(dduration))";
    throw nb::value_error(os.str().c_str());
  }
  if (B.rows() != n || k > n || dtorque.rows() != k || dtorque.cols() != W)
  {
    std::ostringstream os;
    os << "fixed_point_directions: B must be " << n << " x k (k <= " << n << " torque directions) and dtorque k x "
       << W;
    throw nb::value_error(os.str().c_str());
  }
  const long K = grid_steps;
  RowMatrixXd Q(K + 1, n), V(K + 1, n), G(K + 1, n2 * w), dQ(K + 1, n * W), dV(K + 1, n * W);
  MatrixXd dv0(n, W), dX(n2, W), E(w, W);
  VectorXd x1(n2);
  bool singular = false;
  {
    nb::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    const bool same = grid_steps == n_steps;
    load(q0, v0, tau);
    integrate_full(duration, n_steps, same ? &Q : nullptr, same ? &V : nullptr, same ? &G : nullptr, &B);
    const auto F = F_.leftCols(w);
    // the implicit function theorem at q1(v0) = target (pinospine.phase_derivatives):
    // A dv0 = dtarget - dq1/dq0 dq0 - dq1/dc dtorque - dq1/dT dT, A = dq1/dv0, dq1/dT = dq1/dh / n_steps
    MatrixXd rhs = dtarget;
    rhs.noalias() -= F.topLeftCorner(n, n) * dq0;
    if (k > 0)
      rhs.noalias() -= F.block(0, n2, n, k) * dtorque;
    rhs.noalias() -= (F.col(w - 1).head(n) / static_cast<double>(n_steps)) * dduration.transpose();
    dv0 = F.block(0, n, n, n).partialPivLu().solve(rhs);
    if (!dv0.allFinite())
      singular = true; // raised below, with the GIL held
    E.topRows(n) = dq0;
    E.middleRows(n, n) = dv0;
    E.middleRows(n2, k) = dtorque;
    E.row(w - 1) = dduration.transpose() / static_cast<double>(n_steps);
    dX.noalias() = F * E; // the end state's derivatives on the solve's grid
    x1 = x_;
    if (!same)
    {
      // the trajectory's own grid (finer sampling): the same start, its own step
      load(q0, v0, tau);
      integrate_full(duration, grid_steps, &Q, &V, &G, &B);
      E.row(w - 1) = dduration.transpose() / static_cast<double>(grid_steps);
    }
    MatrixXd dXk(n2, W);
    for (long j = 0; j <= K; ++j)
    {
      const Eigen::Map<const RowMatrixXd> Gj(G.row(j).data(), n2, w);
      dXk.noalias() = Gj * E;
      Eigen::Map<RowMatrixXd>(dQ.row(j).data(), n, W) = dXk.topRows(n);
      Eigen::Map<RowMatrixXd>(dV.row(j).data(), n, W) = dXk.bottomRows(n);
    }
  }
  if (singular)
    throw nb::value_error("fixed_point_directions: A = dq1/dv0 is singular (or the flow not finite): no derivative "
                          "of the fixed point");
  MatrixXd dq1 = dX.topRows(n), dv1 = dX.bottomRows(n);
  VectorXd q1 = x1.head(n), v1 = x1.tail(n);
  return nb::make_tuple(to_numpy(std::move(Q)), to_numpy(std::move(V)), to_numpy(std::move(dQ)),
                        to_numpy(std::move(dV)), to_numpy(std::move(q1)), to_numpy(std::move(v1)),
                        to_numpy(std::move(dq1)), to_numpy(std::move(dv1)), to_numpy(std::move(dv0)));
}

// System::point_velocity_directions: declared, with what it does, in system.hpp.
inline nb::object System::point_velocity_directions(const CRef & q, const CRef & v, const RowMatrixXd & point,
                                                    const MatrixXd & dq, const MatrixXd & dv)
{
  check_len(q, "q");
  check_len(v, "v");
  if (point.rows() != 1)
    throw nb::value_error("point_velocity_directions: point must be one row (joint, x, y, z)");
  const pinocchio::JointIndex jid = point_joints(point, "point_velocity_directions")[0];
  const Index n = n_, W = dq.cols();
  if (dq.rows() != n || dv.rows() != n || dv.cols() != W)
    throw nb::value_error("point_velocity_directions: dq and dv must both be n x W");
  MatrixXd out(2, W);
  {
    nb::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    using Matrix6x = pinocchio::Data::Matrix6x;
    const VectorXd zero = VectorXd::Zero(n);
    pinocchio::computeForwardKinematicsDerivatives(model_, data_, q, v, CRef(zero));
    Matrix6x Vq = Matrix6x::Zero(6, n), Vv = Matrix6x::Zero(6, n), J = Matrix6x::Zero(6, n);
    // the joint's body velocity (LOCAL: its own moving axes) and its derivatives
    pinocchio::getJointVelocityDerivatives(model_, data_, jid, pinocchio::LOCAL, Vq, Vv);
    pinocchio::getJointJacobian(model_, data_, jid, pinocchio::LOCAL_WORLD_ALIGNED, J);
    const Eigen::Matrix3d R = data_.oMi[jid].rotation();
    const Eigen::Vector3d r = point.row(0).tail<3>().transpose();
    const Eigen::Vector3d vl = data_.v[jid].linear() + data_.v[jid].angular().cross(r); // the point's, local
    const Eigen::Vector3d vw = R * vl;
    Eigen::Matrix3d rx, vwx;
    rx << 0, -r[2], r[1], r[2], 0, -r[0], -r[1], r[0], 0;
    vwx << 0, -vw[2], vw[1], vw[2], 0, -vw[0], -vw[1], vw[0], 0;
    // world velocity R (v + w x r): by v, R (dv - [r]x dw); by q, the same plus dR/dq_k (R vl) =
    // w_k x vw with w_k the joint's world angular Jacobian column
    Eigen::Matrix<double, 3, Eigen::Dynamic> Lq = R * (Vq.topRows(3) - rx * Vq.bottomRows(3)) - vwx * J.bottomRows(3);
    Eigen::Matrix<double, 3, Eigen::Dynamic> Lv = R * (Vv.topRows(3) - rx * Vv.bottomRows(3));
    out.row(0) = Lq.row(0) * dq + Lv.row(0) * dv;
    out.row(1) = Lq.row(2) * dq + Lv.row(2) * dv;
  }
  return to_numpy(std::move(out));
}

// System::momentum_rate_directions: declared, with what it does, in system.hpp.
inline nb::object System::momentum_rate_directions(const CRef & q, const CRef & v, const CRef & tau,
                                                   const MatrixXd & dq, const MatrixXd & dv, const MatrixXd & dtau)
{
  check_len(q, "q");
  check_len(v, "v");
  check_len(tau, "tau");
  const Index n = n_, W = dq.cols();
  if (dq.rows() != n || dv.rows() != n || dtau.rows() != n || dv.cols() != W || dtau.cols() != W)
    throw nb::value_error("momentum_rate_directions: dq, dv and dtau must all be n x W");
  MatrixXd out(2, W);
  {
    nb::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    using Matrix6x = pinocchio::Data::Matrix6x;
    pinocchio::computeABADerivatives(model_, data_, q, v, tau);
    const MatrixXd a_q = data_.ddq_dq, a_v = data_.ddq_dv, Minv = data_.Minv;
    const VectorXd a = data_.ddq;
    Matrix6x h_q = Matrix6x::Zero(6, n), hd_q = Matrix6x::Zero(6, n), hd_v = Matrix6x::Zero(6, n),
             hd_a = Matrix6x::Zero(6, n);
    pinocchio::computeCentroidalDynamicsDerivatives(model_, data_, q, v, CRef(a), h_q, hd_q, hd_v, hd_a);
    // d(dh/dt)/d. with the accelerations ABA's: dhd_dq + dhd_da da/dq, ..., dhd_da Minv per torque
    const Eigen::Matrix<double, 3, Eigen::Dynamic> Ha = hd_a.topRows(3);
    const Eigen::Matrix<double, 3, Eigen::Dynamic> L =
      (hd_q.topRows(3) + Ha * a_q) * dq + (hd_v.topRows(3) + Ha * a_v) * dv + (Ha * Minv) * dtau;
    out.row(0) = L.row(0);
    out.row(1) = L.row(2);
  }
  return to_numpy(std::move(out));
}

} // namespace
