// pinospine._kernel -- what a gait reads: trajectory samples, waypoint geometry, velocity jumps, table lookups
// One translation unit: cpp/phase_kernel.cpp includes every part, in order, so the compiler
// sees (and inlines) the kernel as a whole.
#pragma once

namespace
{

// System::samples: declared, with what it does, in system.hpp.
inline nb::tuple System::samples(const RowMatrixXd & Q, const RowMatrixXd & V, const CRef & tau, const RowMatrixXd & points,
                  long force_joint)
{
  check_len(tau, "tau");
  if (Q.cols() != n_ || V.cols() != n_ || Q.rows() != V.rows())
    throw nb::value_error("samples: Q and V must both be k x n");
  const std::vector<pinocchio::JointIndex> jid = point_joints(points, "samples");
  const Index k = Q.rows(), p = points.rows();
  if (force_joint >= static_cast<long>(model_.njoints) || force_joint == 0)
    throw nb::value_error("samples: force_joint must be a joint index >= 1, or negative for none");
  // non-finite states are allowed: they propagate (a diverged solve's last iterate is
  // reported, not rejected), as in the Python kernel
  RowMatrixXd P(k, 3 * p), Pd(k, 3 * p), F;
  const bool forces = force_joint > 0;
  if (forces)
    F.resize(k, 6);
  {
    nb::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    VectorXd q(n_), v(n_);
    for (Index i = 0; i < k; ++i)
    {
      q = Q.row(i).transpose();
      v = V.row(i).transpose();
      const CRef qr(q), vr(v);
      if (forces)
      {
        pinocchio::aba(model_, data_, qr, vr, tau, pinocchio::Convention::LOCAL);
        const VectorXd a = data_.ddq;
        pinocchio::rnea(model_, data_, qr, vr, CRef(a));
      }
      pinocchio::forwardKinematics(model_, data_, qr, vr); // placements, velocities (data.f untouched)
      for (Index r = 0; r < p; ++r)
      {
        const auto j = jid[static_cast<size_t>(r)];
        const SE3 & M = data_.oMi[j];
        const Eigen::Vector3d loc = points.row(r).tail<3>().transpose();
        const auto & vj = data_.v[j];
        P.row(i).segment<3>(3 * r) = (M.rotation() * loc + M.translation()).transpose();
        Pd.row(i).segment<3>(3 * r) =
          (M.rotation() * (vj.linear() + vj.angular().cross(loc))).transpose();
      }
      if (forces)
      {
        const auto j = static_cast<pinocchio::JointIndex>(force_joint);
        const auto & R = data_.oMi[j].rotation();
        F.row(i).head<3>() = (R * data_.f[j].linear()).transpose();
        F.row(i).tail<3>() = (R * data_.f[j].angular()).transpose();
      }
    }
  }
  nb::object f = forces ? to_numpy(std::move(F)) : nb::none();
  return nb::make_tuple(to_numpy(std::move(P)), to_numpy(std::move(Pd)), f);
}

// System::com_and_points: declared, with what it does, in system.hpp.
inline nb::tuple System::com_and_points(const RowMatrixXd & Q, const RowMatrixXd & points)
{
  if (Q.cols() != model_.nq)
    throw nb::value_error("com_and_points: Q must be k x nq");
  const std::vector<pinocchio::JointIndex> jid = point_joints(points, "com_and_points");
  const Index k = Q.rows(), p = points.rows();
  RowMatrixXd C(k, 3), P(k, 3 * p);
  {
    nb::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    VectorXd q(model_.nq);
    for (Index i = 0; i < k; ++i)
    {
      q = Q.row(i).transpose();
      C.row(i) = pinocchio::centerOfMass(model_, data_, CRef(q), false).transpose();
      for (Index r = 0; r < p; ++r)
      {
        const SE3 & M = data_.oMi[jid[static_cast<size_t>(r)]];
        P.row(i).segment<3>(3 * r) =
          (M.rotation() * points.row(r).tail<3>().transpose() + M.translation()).transpose();
      }
    }
  }
  return nb::make_tuple(to_numpy(std::move(C)), to_numpy(std::move(P)));
}

// System::jumps: declared, with what it does, in system.hpp.
inline nb::tuple System::jumps(const RowMatrixXd & Qt, const RowMatrixXd & Vb, const RowMatrixXd & Va,
                const Eigen::Ref<const Eigen::Matrix<long, Eigen::Dynamic, 1>> & foot, const MatrixXd & P,
                const MatrixXd & JC, const RowMatrixXd & points)
{
  const Index n = n_, k = Qt.rows();
  if (Qt.cols() != n || Vb.cols() != n || Va.cols() != n || Vb.rows() != k || Va.rows() != k)
    throw nb::value_error("jumps: Qt, Vb and Va must all be k x n");
  if (foot.size() != k)
    throw nb::value_error("jumps: foot must have one entry per row");
  if (P.rows() != n || P.cols() != n)
    throw nb::value_error("jumps: P must be n x n");
  const Index nj = JC.cols();
  if (JC.rows() != n || nj + 3 != n)
    throw nb::value_error("jumps: JC must be n x (n - 3)");
  const std::vector<pinocchio::JointIndex> jid = point_joints(points, "jumps");
  for (Index i = 0; i < k; ++i)
    if (foot(i) >= points.rows())
      throw nb::value_error("jumps: a foot index is not a row of points");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  RowMatrixXd X = RowMatrixXd::Constant(k, n, nan), W = RowMatrixXd::Constant(k, n, nan);
  RowMatrixXd H = RowMatrixXd::Zero(k, 3), Vf = RowMatrixXd::Constant(k, 4, nan), E(k, 2);
  {
    nb::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    const Eigen::ColPivHouseholderQR<MatrixXd> qr_joints(JC);
    MatrixXd M(n, n), cols(n, n), Jj(6, n);
    VectorXd q(n), vb(n), va(n);
    for (Index i = 0; i < k; ++i)
    {
      const VectorXd qt = Qt.row(i).transpose(), qdb = Vb.row(i).transpose(), qda = Va.row(i).transpose();
      q.noalias() = P * qt;
      vb.noalias() = P * qdb;
      va.noalias() = P * qda;
      pinocchio::crba(model_, data_, CRef(q), pinocchio::Convention::LOCAL);
      M = data_.M;
      M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
      const VectorXd rhs = P.transpose() * (M * (va - vb));
      const VectorXd mean = 0.5 * (qdb + qda);
      if (foot(i) < 0)
      {
        const VectorXd x = qr_joints.solve(rhs);
        X.row(i).head(nj) = x.transpose();
        W.row(i).head(nj) = x.cwiseProduct(JC.transpose() * mean).transpose();
        pinocchio::computeCentroidalMomentum(model_, data_, CRef(q), CRef(vb));
        const pinocchio::Force hb = data_.hg;
        pinocchio::computeCentroidalMomentum(model_, data_, CRef(q), CRef(va));
        const pinocchio::Force ha = data_.hg;
        H(i, 0) = ha.linear()[0] - hb.linear()[0];
        H(i, 1) = ha.linear()[2] - hb.linear()[2];
        H(i, 2) = -(ha.angular()[1] - hb.angular()[1]);
      }
      else
      {
        const Index r = foot(i);
        const auto j = jid[static_cast<size_t>(r)];
        pinocchio::computeJointJacobians(model_, data_, CRef(q));
        Jj.setZero();
        pinocchio::getJointJacobian(model_, data_, j, pinocchio::LOCAL_WORLD_ALIGNED, Jj);
        // the point's linear velocity: v_joint + w x (R r), world-aligned
        const Eigen::Vector3d arm = data_.oMi[j].rotation() * points.row(r).tail<3>().transpose();
        const MatrixXd Jlin = Jj.topRows<3>() - pinocchio::skew(arm) * Jj.bottomRows<3>();
        cols.leftCols(nj) = JC;
        cols.col(nj) = (Jlin.row(0) * P).transpose();
        cols.col(nj + 1) = (Jlin.row(2) * P).transpose();
        cols.col(nj + 2) = -(Jj.row(4) * P).transpose();
        const VectorXd x = cols.partialPivLu().solve(rhs);
        X.row(i) = x.transpose();
        W.row(i) = x.cwiseProduct(cols.transpose() * mean).transpose();
        Vf(i, 0) = cols.col(nj).dot(qdb);
        Vf(i, 1) = cols.col(nj + 1).dot(qdb);
        Vf(i, 2) = cols.col(nj).dot(qda);
        Vf(i, 3) = cols.col(nj + 1).dot(qda);
      }
      E(i, 0) = pinocchio::computeKineticEnergy(model_, data_, CRef(q), CRef(vb));
      E(i, 1) = pinocchio::computeKineticEnergy(model_, data_, CRef(q), CRef(va));
    }
  }
  return nb::make_tuple(to_numpy(std::move(X)), to_numpy(std::move(H)), to_numpy(std::move(Vf)),
                        to_numpy(std::move(E)), to_numpy(std::move(W)));
}


// The k rows of F (m x f) nearest to x by squared distance: pinospine.fixed_points._Bank.nearest
// in one call. With m > 4k + 8 rows, the 4k rows smallest in |f|^2 - 2 f.x (``norms`` holds
// |f|^2; exact up to rounding ~1e-16 |f|^2) are ranked by their exact squared distances;
// otherwise all rows are. Returns (indices (k',), squared distances (k',)), nearest first.
nb::tuple nearest_rows(const Eigen::Ref<const RowMatrixXd> & F, const Eigen::Ref<const VectorXd> & norms,
                       const Eigen::Ref<const VectorXd> & x, long k)
{
  const Index m = F.rows();
  if (F.cols() != x.size())
    throw nb::value_error("nearest_rows: F must have len(x) columns");
  if (norms.size() < m)
    throw nb::value_error("nearest_rows: norms must have an entry per row of F");
  if (k < 1)
    throw nb::value_error("nearest_rows: k must be >= 1");
  std::vector<Index> cand;
  if (m > 4 * k + 8)
  {
    const VectorXd approx = norms.head(m) - 2.0 * (F * x);
    std::vector<Index> all(static_cast<size_t>(m));
    for (Index i = 0; i < m; ++i)
      all[static_cast<size_t>(i)] = i;
    const auto kth = all.begin() + 4 * k;
    std::nth_element(all.begin(), kth, all.end(), [&](Index a, Index b) { return approx(a) < approx(b); });
    cand.assign(all.begin(), kth);
  }
  else
  {
    cand.resize(static_cast<size_t>(m));
    for (Index i = 0; i < m; ++i)
      cand[static_cast<size_t>(i)] = i;
  }
  std::vector<std::pair<double, Index>> d2;
  d2.reserve(cand.size());
  for (const Index i : cand)
    d2.emplace_back((F.row(i).transpose() - x).squaredNorm(), i);
  const size_t kk = std::min(static_cast<size_t>(k), d2.size());
  std::partial_sort(d2.begin(), d2.begin() + static_cast<long>(kk), d2.end());
  Eigen::Matrix<long, Eigen::Dynamic, 1> idx(static_cast<Index>(kk));
  VectorXd dist(static_cast<Index>(kk));
  for (size_t j = 0; j < kk; ++j)
  {
    dist(static_cast<Index>(j)) = d2[j].first;
    idx(static_cast<Index>(j)) = static_cast<long>(d2[j].second);
  }
  return nb::make_tuple(to_numpy(std::move(idx)), to_numpy(std::move(dist)));
}


} // namespace
