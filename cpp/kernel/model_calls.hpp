// pinospine._kernel -- the public model API's calls in thesis coordinates (ModelCalls)
// One translation unit: cpp/phase_kernel.cpp includes every part, in order.
//
// pinospine.QuadrupedModel's public calls (mass_matrix, flight_acceleration, stance_acceleration,
// com, feet, kinetic_energy, transition_impulses; and for the stride gradients
// transition_derivatives, transition_chain, body_offsets, kinetic_energy_gradient, each with its
// Python reference in pinospine) each map thesis vectors to Pinocchio
// coordinates, make one to five Pinocchio calls and map the result back. Made from Python, each
// of those steps costs about a microsecond of interpreter and binding overhead, as much as the
// Pinocchio call itself (benchmarks/api.py). ModelCalls makes the whole call in C++ on the
// rebuilt flight model: the Python method validates nothing twice, it calls one of these and
// only falls back to its checked Python path when this one refuses the input (wrong length, not
// finite: std::invalid_argument -> ValueError), so every bad-input error stays the Python one.
#pragma once

#include <pinocchio/algorithm/contact-dynamics.hpp>
#include <pinocchio/algorithm/frames.hpp>

namespace
{

class ModelCalls
{
public:
  // spec: the flight model's kernel spec; P (n x n) thesis -> Pinocchio coordinates and Pinv its
  // inverse; feet (2 x 4) rows rear, front: (joint of the rebuilt model, local x, y, z) of each foot
  // point; ankle (2,) the rebuilt joint whose rotation is each foot's lower leg; JC (n x nj) the
  // joint columns of the stance impulse system; L (nj x n) the mid-flight least-squares joint impulses
  // on JM (n x nj), the mid-flight joint columns (the physical ones under either torque mapping)
  ModelCalls(nb::dict spec, const MatrixXd & P, const MatrixXd & Pinv, const RowMatrixXd & feet,
             const Eigen::Ref<const Eigen::Matrix<long, Eigen::Dynamic, 1>> & ankle, const MatrixXd & JC,
             const MatrixXd & L, const MatrixXd & JM, const std::vector<std::string> & joints)
  : model_(with_feet(build_model(spec), feet)), data_(model_), free_model_(gravity_free(model_)), free_data_(free_model_)
  , n_(model_.nv), P_(P), PT_(P.transpose()), Pinv_(Pinv), JC_(JC), L_(L), JM_(JM)
  {
    if (static_cast<Index>(joints.size()) != JC.cols())
      throw nb::value_error("ModelCalls: one joint name per column of JC");
    for (const std::string & j : joints)
      joint_names_.push_back(nb::str(j.c_str()));
    rear_ = nb::str("rear"), front_ = nb::str("front");
    const Index n = n_;
    if (P.rows() != n || P.cols() != n || Pinv.rows() != n || Pinv.cols() != n)
      throw nb::value_error("ModelCalls: P and Pinv must be n x n");
    if (feet.rows() != 2 || feet.cols() != 4 || ankle.size() != 2)
      throw nb::value_error("ModelCalls: feet must be 2 x 4 (joint, x, y, z) and ankle (2,)");
    if (JC.rows() != n || JC.cols() + 3 != n || L.rows() != JC.cols() || L.cols() != n)
      throw nb::value_error("ModelCalls: JC must be n x (n - 3) and L (n - 3) x n");
    if (JM.rows() != n || JM.cols() != JC.cols())
      throw nb::value_error("ModelCalls: JM must be n x (n - 3)");
    for (int f = 0; f < 2; ++f)
    {
      const long j = static_cast<long>(feet(f, 0)), a = ankle(f);
      if (j < 1 || j >= static_cast<long>(model_.njoints) || a < 1 || a >= static_cast<long>(model_.njoints))
        throw nb::value_error("ModelCalls: a foot's joint is not a joint of the model");
      foot_joint_[f] = static_cast<pinocchio::JointIndex>(j);
      ankle_joint_[f] = static_cast<pinocchio::JointIndex>(a);
      foot_at_[f] = SE3(Eigen::Matrix3d::Identity(), feet.row(f).tail<3>().transpose());
      foot_frame_[f] = model_.getFrameId(f == 0 ? "pinospine_foot_rear" : "pinospine_foot_front");
    }
    qp_.resize(n), vp_.resize(n), vb_.resize(n), zero_ = VectorXd::Zero(n);
    J_.resize(6, n), Jj_.resize(6, n), cols_.resize(n, n);
    pcols_.resize(static_cast<size_t>(n));
    for (Index i = 0; i < n; ++i)
      for (Index k = 0; k < n; ++k)
        if (P(k, i) != 0.0)
          pcols_[static_cast<size_t>(i)].emplace_back(k, P(k, i));
    cols_.leftCols(JC.cols()) = JC;
  }

  Index n() const { return n_; }

  // P^T M(P q) P (kg, kg m, kg m^2)
  nb::object mass_matrix(const CRef & q)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    map(q, qp_);
    pinocchio::crba(model_, data_, CRef(qp_), pinocchio::Convention::LOCAL);
    // P^T M P over P's nonzeros (one or two a column): out(i, j) = sum a b M(k, l) over the
    // entries a = P(k, i), b = P(l, j); M read from its upper triangle (crba fills that one)
    RowMatrixXd out(n_, n_);
    const auto & M = data_.M;
    for (Index i = 0; i < n_; ++i)
      for (Index j = i; j < n_; ++j)
      {
        double sum = 0.0;
        for (const auto & [k, a] : pcols_[static_cast<size_t>(i)])
          for (const auto & [l, b] : pcols_[static_cast<size_t>(j)])
            sum += a * b * (k <= l ? M(k, l) : M(l, k));
        out(i, j) = out(j, i) = sum;
      }
    return to_numpy(std::move(out));
  }

  // flight accelerations (thesis): Pinv aba(P q, P qd, tau), tau in Pinocchio coordinates
  nb::object flight_acceleration(const CRef & q, const CRef & qd, const CRef & tau)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    map(q, qp_), map(qd, vp_), check_tau(tau);
    pinocchio::aba(model_, data_, CRef(qp_), CRef(vp_), tau, pinocchio::Convention::LOCAL);
    VectorXd out = Pinv_ * data_.ddq;
    return to_numpy(std::move(out));
  }

  // (qdd thesis, ground force [Fx, Fz] on the foot, the foot's velocity [vx, vz]) with foot
  // (0 rear, 1 front) pinned: Pinocchio's KKT contact dynamics, as the Python path
  nb::tuple stance_acceleration(const CRef & q, const CRef & qd, long foot, const CRef & tau)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const int f = check_foot(foot);
    map(q, qp_), map(qd, vp_), check_tau(tau);
    pinocchio::computeJointJacobians(model_, data_, CRef(qp_));
    J_.setZero();
    pinocchio::getFrameJacobian(model_, data_, foot_joint_[f], foot_at_[f], pinocchio::LOCAL_WORLD_ALIGNED, J_);
    Eigen::Matrix<double, 2, Eigen::Dynamic> Jc(2, n_);
    Jc.row(0) = J_.row(0), Jc.row(1) = J_.row(2);
    const Eigen::Vector2d vfoot = Jc * vp_;
    pinocchio::forwardKinematics(model_, data_, CRef(qp_), CRef(vp_), CRef(zero_));
    const pinocchio::Motion acc = pinocchio::getFrameClassicalAcceleration(
      model_, data_, foot_joint_[f], foot_at_[f], pinocchio::LOCAL_WORLD_ALIGNED);
    const Eigen::Vector2d gamma(acc.linear()[0], acc.linear()[2]);
    pinocchio::forwardDynamics(model_, data_, CRef(qp_), CRef(vp_), tau, Jc, gamma, 0.0);
    VectorXd qdd = Pinv_ * data_.ddq;
    Eigen::Vector2d force = data_.lambda_c.head<2>();
    return nb::make_tuple(to_numpy(std::move(qdd)), to_numpy(VectorXd(force)), to_numpy(VectorXd(vfoot)));
  }

  // centre of mass [x, z] (m, world)
  nb::object com(const CRef & q)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    map(q, qp_);
    const Eigen::Vector3d c = pinocchio::centerOfMass(model_, data_, CRef(qp_), false);
    return to_numpy(VectorXd(Eigen::Vector2d(c[0], c[2])));
  }

  // the foot points {"rear": [x, z], "front": [x, z]} (m, world)
  nb::dict feet(const CRef & q)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    map(q, qp_);
    pinocchio::forwardKinematics(model_, data_, CRef(qp_));
    // both points in one heap block: two (2,) arrays over its halves, one owner between them
    double * buf = new double[4];
    for (int f = 0; f < 2; ++f)
    {
      const Eigen::Vector3d p = data_.oMi[foot_joint_[f]].act(foot_at_[f].translation());
      buf[2 * f] = p[0], buf[2 * f + 1] = p[2];
    }
    nb::capsule owner(buf, [](void * p) noexcept { delete[] static_cast<double *>(p); });
    size_t shape[1] = {2};
    using Array = nb::ndarray<nb::numpy, double, nb::ndim<1>>;
    nb::dict d;
    d[rear_] = nb::cast(Array(buf, 1, shape, owner), nb::rv_policy::reference);
    d[front_] = nb::cast(Array(buf + 2, 1, shape, owner), nb::rv_policy::reference);
    return d;
  }

  // kinetic energy (J)
  double kinetic_energy(const CRef & q, const CRef & qd)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    map(q, qp_), map(qd, vp_);
    return pinocchio::computeKineticEnergy(model_, data_, CRef(qp_), CRef(vp_));
  }

  // (joints, force, ankle, dh): the impulses of the jump qd_before -> qd_after at q, the fields
  // of pinospine.TransitionImpulses; foot -1 (mid-flight: {joint: least-squares impulse}, None,
  // None, dh = [dPx, dPz, dL] the momentum change they cannot make) or 0 / 1 ({joint: impulse},
  // the foot's [Fx, Fz], the ankle impulse, dh zero), as QuadrupedModel._jump
  nb::tuple transition_impulses(const CRef & q, const CRef & qd_before, const CRef & qd_after, long foot)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const int f = foot < 0 ? -1 : check_foot(foot);
    map(q, qp_), map(qd_before, vb_), map(qd_after, vp_);
    pinocchio::crba(model_, data_, CRef(qp_), pinocchio::Convention::LOCAL);
    data_.M.triangularView<Eigen::StrictlyLower>() = data_.M.transpose().triangularView<Eigen::StrictlyLower>();
    const VectorXd rhs = PT_ * (data_.M * (vp_ - vb_));
    const Index nj = JC_.cols();
    Eigen::Vector3d dh = Eigen::Vector3d::Zero();
    if (f < 0)
    {
      const VectorXd x = L_ * rhs;
      pinocchio::computeCentroidalMomentum(model_, data_, CRef(qp_), CRef(vb_));
      const pinocchio::Force hb = data_.hg;
      pinocchio::computeCentroidalMomentum(model_, data_, CRef(qp_), CRef(vp_));
      const pinocchio::Force & ha = data_.hg;
      dh << ha.linear()[0] - hb.linear()[0], ha.linear()[2] - hb.linear()[2], -(ha.angular()[1] - hb.angular()[1]);
      return nb::make_tuple(joint_dict(x), nb::none(), nb::none(), to_numpy(VectorXd(dh)));
    }
    fill_columns(f);
    const VectorXd x = cols_.partialPivLu().solve(rhs);
    return nb::make_tuple(joint_dict(x), to_numpy(VectorXd(x.segment<2>(nj))), x(nj + 2), to_numpy(VectorXd(dh)));
  }

  // The exact derivatives of a stance transition's impulses (pinospine.transition_derivatives,
  // the reference): X solves C(q) X = P^T M(P q) P (qd_after - qd_before); with a = P (qd_after -
  // qd_before), C dX = P^T (d(M a)/dq - d(J_foot^T F)/dq) P dq + P^T M P (dqd_after - dqd_before).
  // d(M a)/dq from the gravity-free model's RNEA derivatives at zero velocity; d(J^T F)/dq_k =
  // dJ_k^T F, dJ_k the foot frame's world-aligned Jacobian time variation along the unit velocity
  // e_k. Returns (X (n,), d_q (n x n), d_qd_after (n x n; d_qd_before is its negative), C (n x n),
  // dJ (nv x 3nv: row k the C-order 3 x nv linear part of dJ_k)).
  nb::tuple transition_derivatives(const CRef & q, const CRef & qd_before, const CRef & qd_after, long foot)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const int f = check_foot(foot);
    map(q, qp_), map(qd_before, vb_), map(qd_after, vp_);
    const Index n = n_;
    VectorXd x;
    MatrixXd dq, dv;
    RowMatrixXd dJ(n, 3 * n);
    impulse_derivatives(f, x, dq, dv, dJ);
    MatrixXd C = cols_;
    return nb::make_tuple(to_numpy(std::move(x)), to_numpy(std::move(dq)), to_numpy(std::move(dv)),
                          to_numpy(std::move(C)), to_numpy(std::move(dJ)));
  }

  // Everything the stride gradients read at a transition, along W directions of its state
  // (pinospine.stride_gradients._transition_terms, whose Python is the reference): dq, dqb, dqa
  // (n x W, thesis) the directions of the configuration and the two velocities; foot 0 / 1 a
  // stance transition, -1 mid-flight (midflight_chain). Returns (X, dX (k x W): the impulses of
  // transition_derivatives, k = n at a stance transition, nj at mid-flight; works (k,), dworks:
  // each impulse times the mean rate it acts on (C^T of the mean velocity; the foot rows' rates
  // move with q too); dke (a float), ddke (W,): the kinetic energy's change and its derivative;
  // dvf_before, dvf_after (2 x W), vf_before (2,): the foot's world [vx, vz] velocity before and
  // after, None at mid-flight).
  nb::tuple transition_chain(const CRef & q, const CRef & qd_before, const CRef & qd_after, long foot,
                             const MatrixXd & dq, const MatrixXd & dqb, const MatrixXd & dqa)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const Index n = n_, nj = JC_.cols(), W = dq.cols();
    if (dq.rows() != n || dqb.rows() != n || dqa.rows() != n || dqb.cols() != W || dqa.cols() != W)
      throw std::invalid_argument("ModelCalls: dq, dqb and dqa must be n x W");
    if (foot < 0)
      return midflight_chain(q, qd_before, qd_after, dq, dqb, dqa);
    const int f = check_foot(foot);
    map(q, qp_), map(qd_before, vb_), map(qd_after, vp_);
    VectorXd x;
    MatrixXd Dq, Dv;
    RowMatrixXd dJ(n, 3 * n);
    impulse_derivatives(f, x, Dq, Dv, dJ);
    const MatrixXd dX = Dq * dq + Dv * (dqa - dqb);
    // the foot's velocity rows and their derivative by q: d(J(q) v)/dq_k = dJ_k v (x, z rows)
    auto dvel_dq = [&](const VectorXd & v_thesis) {
      const VectorXd vp = P_ * v_thesis;
      MatrixXd M(2, n);
      for (Index k = 0; k < n; ++k)
      {
        const Eigen::Map<const RowMatrixXd> dJk(dJ.row(k).data(), 3, n);
        M(0, k) = dJk.row(0).dot(vp);
        M(1, k) = dJk.row(2).dot(vp);
      }
      return MatrixXd(M * P_);
    };
    const VectorXd qb = qd_before, qa = qd_after, vbar = 0.5 * (qb + qa);
    const MatrixXd Jf = cols_.middleCols(nj, 2).transpose();
    VectorXd rates = cols_.transpose() * vbar;
    MatrixXd drates = cols_.transpose() * (0.5 * (dqb + dqa));
    drates.middleRows(nj, 2) += dvel_dq(vbar) * dq;
    MatrixXd dvf_b = Jf * dqb + dvel_dq(qb) * dq, dvf_a = Jf * dqa + dvel_dq(qa) * dq;
    VectorXd vf_b = Jf * qb;
    VectorXd works = x.cwiseProduct(rates);
    MatrixXd dworks = rates.asDiagonal() * dX;
    dworks += x.asDiagonal() * drates;
    VectorXd ddke;
    const double dke = kinetic_energy_change(qb, qa, dq, dqb, dqa, ddke);
    return nb::make_tuple(to_numpy(std::move(x)), to_numpy(MatrixXd(dX)), to_numpy(std::move(works)),
                          to_numpy(std::move(dworks)), dke, to_numpy(std::move(ddke)),
                          to_numpy(std::move(dvf_b)), to_numpy(std::move(dvf_a)), to_numpy(std::move(vf_b)));
  }

  // The centre of mass and the feet [x, z] relative to the base point at thesis angles (the
  // base at the origin) and their derivatives by the angles (pinospine.geometry_derivatives.
  // body_offset_jacobians, the reference): (c (2,), dc (2 x (n - 2)), f (2 x 2: rows rear,
  // front), df (4 x (n - 2): rows rear x, rear z, front x, front z)).
  nb::tuple body_offsets(const CRef & angles)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const Index n = n_;
    if (angles.size() != n - 2 || !angles.allFinite())
      throw std::invalid_argument("ModelCalls: angles must be n - 2 finite values");
    VectorXd q = VectorXd::Zero(n);
    q.tail(n - 2) = angles;
    qp_.noalias() = P_ * q;
    pinocchio::jacobianCenterOfMass(model_, data_, CRef(qp_), false);
    const MatrixXd JcP = data_.Jcom * P_;
    VectorXd c(2);
    c << data_.com[0][0], data_.com[0][2];
    MatrixXd dc(2, n - 2);
    dc.row(0) = JcP.row(0).tail(n - 2), dc.row(1) = JcP.row(2).tail(n - 2);
    pinocchio::computeJointJacobians(model_, data_, CRef(qp_));
    RowMatrixXd f(2, 2);
    MatrixXd df(4, n - 2);
    for (int k = 0; k < 2; ++k)
    {
      const pinocchio::SE3 & M = pinocchio::updateFramePlacement(model_, data_, foot_frame_[k]);
      f(k, 0) = M.translation()[0], f(k, 1) = M.translation()[2];
      J_.setZero();
      pinocchio::getFrameJacobian(model_, data_, foot_frame_[k], pinocchio::LOCAL_WORLD_ALIGNED, J_);
      const MatrixXd JP = J_ * P_;
      df.row(2 * k) = JP.row(0).tail(n - 2), df.row(2 * k + 1) = JP.row(2).tail(n - 2);
    }
    return nb::make_tuple(to_numpy(std::move(c)), to_numpy(std::move(dc)), to_numpy(std::move(f)),
                          to_numpy(std::move(df)));
  }

  // The kinetic energy (J) at thesis (q, qd) and its gradients by q and qd, (ke, dke/dq (n,),
  // dke/dqd (n,)): M v and d(M v)/dq from one gravity-free RNEA derivative at zero velocity
  // (pinospine.stride_gradients._ke, the reference)
  nb::tuple kinetic_energy_gradient(const CRef & q, const CRef & qd)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    map(q, qp_), map(qd, vp_);
    pinocchio::computeRNEADerivatives(free_model_, free_data_, CRef(qp_), CRef(zero_), CRef(vp_));
    const VectorXd & Mv = free_data_.tau;
    const double ke = 0.5 * vp_.dot(Mv);
    VectorXd dq = 0.5 * (P_.transpose() * (free_data_.dtau_dq.transpose() * vp_));
    VectorXd dqd = P_.transpose() * Mv;
    return nb::make_tuple(ke, to_numpy(std::move(dq)), to_numpy(std::move(dqd)));
  }

private:
  // transition_chain at mid-flight: the joint impulses in least squares on the constant mid-flight
  // joint columns JM (X = L P^T M (P (qd_after - qd_before)), L = (JM^T JM)^-1 JM^T), their
  // derivatives (d(M a)/dq from the gravity-free RNEA derivatives), works on JM^T of the mean
  // velocity, the kinetic energy change; the foot entries None
  // The kinetic energy's change from thesis velocity qb to qa at configuration qp_ (J) and its
  // derivative along the directions dq, dqb, dqa (n x W) into ddke: 1/2 v^T M v and its
  // gradients from the gravity-free RNEA derivatives at zero velocity (pinospine.stride_gradients
  // ._ke, the reference). Uses vb_ as work space.
  double kinetic_energy_change(const VectorXd & qb, const VectorXd & qa, const MatrixXd & dq, const MatrixXd & dqb,
                               const MatrixXd & dqa, VectorXd & ddke)
  {
    double ke[2];
    VectorXd gq[2], gv[2];
    const VectorXd * vs[2] = {&qb, &qa};
    for (int i = 0; i < 2; ++i)
    {
      vb_.noalias() = P_ * *vs[i];
      pinocchio::computeRNEADerivatives(free_model_, free_data_, CRef(qp_), CRef(zero_), CRef(vb_));
      ke[i] = 0.5 * vb_.dot(free_data_.tau);
      gq[i] = 0.5 * (P_.transpose() * (free_data_.dtau_dq.transpose() * vb_));
      gv[i] = P_.transpose() * free_data_.tau;
    }
    ddke = dq.transpose() * (gq[1] - gq[0]) + dqa.transpose() * gv[1] - dqb.transpose() * gv[0];
    return ke[1] - ke[0];
  }

  // (called with the lock held)
  nb::tuple midflight_chain(const CRef & q, const CRef & qd_before, const CRef & qd_after, const MatrixXd & dq,
                            const MatrixXd & dqb, const MatrixXd & dqa)
  {
    map(q, qp_), map(qd_before, vb_), map(qd_after, vp_);
    const VectorXd a = vp_ - vb_;
    pinocchio::computeRNEADerivatives(free_model_, free_data_, CRef(qp_), CRef(zero_), CRef(a));
    MatrixXd M = free_data_.M;
    M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
    const VectorXd x = L_ * (PT_ * free_data_.tau);
    const MatrixXd dX = L_ * (PT_ * free_data_.dtau_dq * P_ * dq + PT_ * M * P_ * (dqa - dqb));
    const VectorXd qb = qd_before, qa = qd_after;
    const VectorXd rates = JM_.transpose() * (0.5 * (qb + qa));
    const MatrixXd drates = JM_.transpose() * (0.5 * (dqb + dqa));
    VectorXd works = x.cwiseProduct(rates);
    MatrixXd dworks = rates.asDiagonal() * dX;
    dworks += x.asDiagonal() * drates;
    VectorXd ddke;
    const double dke = kinetic_energy_change(qb, qa, dq, dqb, dqa, ddke);
    return nb::make_tuple(to_numpy(VectorXd(x)), to_numpy(MatrixXd(dX)), to_numpy(std::move(works)),
                          to_numpy(std::move(dworks)), dke, to_numpy(std::move(ddke)), nb::none(), nb::none(),
                          nb::none());
  }

  nb::dict joint_dict(const VectorXd & x) const
  {
    nb::dict d;
    for (size_t i = 0; i < joint_names_.size(); ++i)
      d[joint_names_[i]] = x(static_cast<Index>(i));
    return d;
  }

  // At qp_ (configuration), vb_, vp_ (velocities before and after, Pinocchio coordinates), foot
  // f: the impulses x of the stance jump and their derivatives by the thesis configuration (dq)
  // and by the velocity after (dv; by the velocity before: -dv), and the foot frame's Jacobian
  // time variation along each unit velocity (dJ, row k the C-order 3 x nv linear part).
  void impulse_derivatives(int f, VectorXd & x, MatrixXd & dq, MatrixXd & dv, RowMatrixXd & dJ)
  {
    const Index n = n_, nj = JC_.cols();
    const VectorXd a = vp_ - vb_;
    pinocchio::computeRNEADerivatives(free_model_, free_data_, CRef(qp_), CRef(zero_), CRef(a));
    MatrixXd M = free_data_.M;
    M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
    const VectorXd rhs = PT_ * free_data_.tau;
    fill_columns(f);
    const Eigen::PartialPivLU<MatrixXd> lu(cols_);
    x = lu.solve(rhs);
    const Eigen::Vector3d F(x(nj), 0.0, x(nj + 1));
    MatrixXd H(n, n);
    pinocchio::Data::Matrix6x dJk(6, n);
    VectorXd e = VectorXd::Zero(n);
    for (Index k = 0; k < n; ++k)
    {
      e.setZero();
      e(k) = 1.0;
      pinocchio::computeJointJacobiansTimeVariation(model_, data_, CRef(qp_), CRef(e));
      pinocchio::updateFramePlacement(model_, data_, foot_frame_[f]);
      dJk.setZero();
      pinocchio::getFrameJacobianTimeVariation(model_, data_, foot_frame_[f], pinocchio::LOCAL_WORLD_ALIGNED, dJk);
      Eigen::Map<RowMatrixXd>(dJ.row(k).data(), 3, n) = dJk.topRows(3);
      H.col(k) = dJk.topRows(3).transpose() * F; // d(J^T F)/dq_k at fixed F
    }
    MatrixXd B(n, 2 * n);
    B.leftCols(n) = PT_ * (free_data_.dtau_dq - H) * P_;
    B.rightCols(n) = PT_ * M * P_;
    const MatrixXd d = lu.solve(B);
    dq = d.leftCols(n);
    dv = d.rightCols(n);
  }

  // the stance impulse system's columns at qp_ with foot f: the joint columns, the foot's world
  // x and z velocity rows and the ankle column (counter-clockwise = -(rotation about +y))
  void fill_columns(int f)
  {
    const Index nj = JC_.cols();
    pinocchio::computeJointJacobians(model_, data_, CRef(qp_));
    J_.setZero(), Jj_.setZero();
    pinocchio::getFrameJacobian(model_, data_, foot_joint_[f], foot_at_[f], pinocchio::LOCAL_WORLD_ALIGNED, J_);
    pinocchio::getJointJacobian(model_, data_, ankle_joint_[f], pinocchio::LOCAL_WORLD_ALIGNED, Jj_);
    cols_.col(nj) = (J_.row(0) * P_).transpose();
    cols_.col(nj + 1) = (J_.row(2) * P_).transpose();
    cols_.col(nj + 2) = -(Jj_.row(4) * P_).transpose();
  }

  // the rebuilt model with a frame at each foot point (feet: rows rear, front (joint, x, y, z)),
  // for the Jacobians' time variation (pinocchio::getFrameJacobianTimeVariation takes a frame)
  static Model with_feet(Model model, const RowMatrixXd & feet)
  {
    if (feet.rows() != 2 || feet.cols() != 4)
      throw nb::value_error("ModelCalls: feet must be 2 x 4 (joint, x, y, z) and ankle (2,)");
    for (int f = 0; f < 2; ++f)
    {
      const long j = static_cast<long>(feet(f, 0));
      if (j < 1 || j >= static_cast<long>(model.njoints))
        throw nb::value_error("ModelCalls: a foot's joint is not a joint of the model");
      const auto parent = static_cast<pinocchio::JointIndex>(j);
      model.addFrame(pinocchio::Frame(f == 0 ? "pinospine_foot_rear" : "pinospine_foot_front", parent,
                                      SE3(Eigen::Matrix3d::Identity(), feet.row(f).tail<3>().transpose()),
                                      pinocchio::OP_FRAME));
    }
    return model;
  }

  static Model gravity_free(const Model & model)
  {
    Model free = model;
    free.gravity.setZero();
    return free;
  }

  // out = P v, refusing a vector of another length or with a non-finite entry (the Python caller
  // then takes its checked path, which raises the error it always raised)
  void map(const CRef & v, VectorXd & out) const
  {
    if (v.size() != n_ || !v.allFinite())
      throw std::invalid_argument("ModelCalls: not a finite vector of length n");
    out.noalias() = P_ * v;
  }

  void check_tau(const CRef & tau) const
  {
    if (tau.size() != n_)
      throw std::invalid_argument("ModelCalls: tau must have length n");
  }

  static int check_foot(long foot)
  {
    if (foot != 0 && foot != 1)
      throw std::invalid_argument("ModelCalls: foot must be 0 (rear) or 1 (front)");
    return static_cast<int>(foot);
  }

  Model model_;
  Data data_;
  Model free_model_; // gravity set to zero: RNEA at zero velocity is M(q) a
  Data free_data_;
  Index n_;
  MatrixXd P_, PT_, Pinv_, JC_, L_, JM_;
  pinocchio::JointIndex foot_joint_[2] = {0, 0}, ankle_joint_[2] = {0, 0};
  pinocchio::FrameIndex foot_frame_[2] = {0, 0};
  SE3 foot_at_[2];
  VectorXd qp_, vp_, vb_, zero_;
  pinocchio::Data::Matrix6x J_, Jj_;
  MatrixXd cols_;
  std::vector<std::vector<std::pair<Index, double>>> pcols_; // P's nonzeros, column by column
  std::vector<nb::str> joint_names_;
  nb::str rear_, front_;
  std::mutex mutex_;
};

} // namespace
