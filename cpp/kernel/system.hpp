// pinospine._kernel -- the System: the model, its Butcher tableau, the integrator core, and every method's declaration
// One translation unit: cpp/phase_kernel.cpp includes every part, in order, so the compiler
// sees (and inlines) the kernel as a whole.
#pragma once

namespace
{

// ------------------------------------------------------------------------------------------
// The integrator
// ------------------------------------------------------------------------------------------

struct Coef
{
  int j;
  double a;
};

class System
{
public:
  System(nb::dict spec, const MatrixXd & A, const VectorXd & b, const VectorXd & c)
  : spec_(nb::borrow<nb::dict>(nb::module_::import_("copy").attr("deepcopy")(spec)))
  , model_(build_model(spec))
  , data_(model_)
  , n_(static_cast<int>(model_.nv))
  , A_(A)
  , b_(b)
  , c_(c)
  {
    s_ = static_cast<int>(b.size());
    if (s_ < 1)
      throw nb::value_error("tableau: b must have at least one entry");
    if (A.rows() != s_ || A.cols() != s_)
      throw nb::value_error("tableau: A must be s x s with s = len(b)");
    if (c.size() != s_)
      throw nb::value_error("tableau: c must have len(b) entries");
    if (!A.allFinite() || !b.allFinite() || !c.allFinite())
      throw nb::value_error("tableau: non-finite coefficient");
    rows_.resize(static_cast<size_t>(s_));
    for (int i = 0; i < s_; ++i)
      for (int j = 0; j < s_; ++j)
      {
        if (A(i, j) == 0.0)
          continue;
        if (j >= i)
          throw nb::value_error("tableau: A must be strictly lower triangular (explicit method)");
        rows_[static_cast<size_t>(i)].push_back({j, A(i, j)});
      }
    for (int i = 0; i < s_; ++i)
      if (b(i) != 0.0)
        bnz_.push_back({i, b(i)});

    const Index n = n_, n2 = 2 * n_;
    tau_.setZero(n);
    x_.setZero(n2);
    X_.setZero(n2);
    K_.setZero(n2, s_);
    Phi_.setZero(n2, n);
    dX_.setZero(n2, n);
    dK_.setZero(n2, n * s_);
    F_.setZero(n2, 3 * n + 1);
    dXF_.setZero(n2, 3 * n + 1);
    dKF_.setZero(n2, (3 * n + 1) * s_);
  }

  int n() const { return n_; }
  int stages() const { return s_; }

  // --- core: integrates from (q0, v0) held in x_; results in x_ (and Phi_). No allocation. ---
  template<bool Sens>
  void integrate(double duration, long n_steps, RowMatrixXd * Q, RowMatrixXd * V, VectorXd * T)
  {
    const Index n = n_;
    const double h = duration / static_cast<double>(n_steps);
    if (Sens)
    {
      Phi_.topRows(n).setZero();
      Phi_.bottomRows(n).setIdentity();
    }
    if (Q)
      record(0, duration, n_steps, *Q, *V, *T);
    for (long step = 0; step < n_steps; ++step)
    {
      for (int i = 0; i < s_; ++i)
      {
        // X_i = x + h sum_j A_ij K_j ; dX_i = Phi + h sum_j A_ij dK_j
        X_ = x_;
        if (Sens)
          dX_ = Phi_;
        for (const Coef & cf : rows_[static_cast<size_t>(i)])
        {
          const double ha = h * cf.a;
          X_.noalias() += ha * K_.col(cf.j);
          if (Sens)
            dX_.noalias() += ha * dK_.middleCols(cf.j * n, n);
        }
        eval<Sens>(i);
      }
      // x += h sum_i b_i K_i ; Phi += h sum_i b_i dK_i
      for (const Coef & cf : bnz_)
      {
        const double hb = h * cf.a;
        x_.noalias() += hb * K_.col(cf.j);
        if (Sens)
          Phi_.noalias() += hb * dK_.middleCols(cf.j * n, n);
      }
      if (Q)
        record(step + 1, duration, n_steps, *Q, *V, *T);
    }
  }

  // --- core of flow(): integrates from x_ with the full derivative F = dx/d[q0, v0, tau, h]
  // (2n x (3n + 1)); X_i = x + h sum_j A_ij K_j gives dX_i = F + h sum_j A_ij dK_j plus, in the
  // h column, sum_j A_ij K_j (and likewise for the step's sum over b). With B (n x k), the
  // derivative by k torque directions instead of every tau entry: F = dx/d[q0, v0, c, h] for
  // tau = tau0 + B c (2n x (2n + k + 1); fixed_point_directions). F is the left columns of F_.
  // No allocation. ---
  void integrate_full(double duration, long n_steps, RowMatrixXd * Q, RowMatrixXd * V, RowMatrixXd * G,
                      const MatrixXd * B = nullptr)
  {
    const Index n = n_, n2 = 2 * n_, k = B ? B->cols() : n_, w = n2 + k + 1;
    const double h = duration / static_cast<double>(n_steps);
    auto F = F_.leftCols(w);
    auto dXF = dXF_.leftCols(w);
    F.setZero();
    F.leftCols(n2).setIdentity();
    auto keep = [&](long step) {
      if (!Q)
        return;
      Q->row(step) = x_.head(n).transpose();
      V->row(step) = x_.tail(n).transpose();
      Eigen::Map<RowMatrixXd>(G->row(step).data(), n2, w) = F;
    };
    keep(0);
    for (long step = 0; step < n_steps; ++step)
    {
      for (int i = 0; i < s_; ++i)
      {
        X_ = x_;
        dXF = F;
        for (const Coef & cf : rows_[static_cast<size_t>(i)])
        {
          const double ha = h * cf.a;
          X_.noalias() += ha * K_.col(cf.j);
          dXF.noalias() += ha * dKF_.middleCols(cf.j * w, w);
          dXF.col(w - 1).noalias() += cf.a * K_.col(cf.j);
        }
        const CRef q(X_.head(n)), v(X_.tail(n)), tau(tau_);
        pinocchio::computeABADerivatives(model_, data_, q, v, tau);
        K_.col(i).head(n) = X_.tail(n);
        K_.col(i).tail(n) = data_.ddq;
        auto dKi = dKF_.middleCols(i * w, w);
        dKi.topRows(n) = dXF.bottomRows(n);
        dKi.bottomRows(n).noalias() = data_.ddq_dq * dXF.topRows(n);
        dKi.bottomRows(n).noalias() += data_.ddq_dv * dXF.bottomRows(n);
        if (B)
          dKi.bottomRows(n).middleCols(n2, k).noalias() += data_.Minv * *B;
        else
          dKi.bottomRows(n).middleCols(n2, n) += data_.Minv;
      }
      for (const Coef & cf : bnz_)
      {
        const double hb = h * cf.a;
        x_.noalias() += hb * K_.col(cf.j);
        F.noalias() += hb * dKF_.middleCols(cf.j * w, w);
        F.col(w - 1).noalias() += cf.a * K_.col(cf.j);
      }
      keep(step + 1);
    }
  }

  // The joints of body points given as p x 4 rows (joint, x, y, z), checked (`where` names the
  // calling method in the error).
  std::vector<pinocchio::JointIndex> point_joints(const RowMatrixXd & points, const char * where) const
  {
    if (points.cols() != 4)
      throw nb::value_error((std::string(where) + ": points must be p x 4 rows (joint, x, y, z)").c_str());
    std::vector<pinocchio::JointIndex> jid(static_cast<size_t>(points.rows()));
    for (Index r = 0; r < points.rows(); ++r)
    {
      const double j = points(r, 0);
      if (!(j >= 1.0 && j < static_cast<double>(model_.njoints)) || j != std::floor(j))
        throw nb::value_error((std::string(where) + ": a point's joint index is not a joint of the model").c_str());
      jid[static_cast<size_t>(r)] = static_cast<pinocchio::JointIndex>(j);
    }
    return jid;
  }

  void check_inputs(const CRef & q0, const CRef & v0, const CRef & tau) const
  {
    check_len(q0, "q0");
    check_len(v0, "v0");
    check_len(tau, "tau");
  }

  void load(const CRef & q0, const CRef & v0, const CRef & tau)
  {
    x_.head(n_) = q0;
    x_.tail(n_) = v0;
    tau_ = tau;
  }

  static void check_steps(double duration, long n_steps)
  {
    if (n_steps < 1)
      throw nb::value_error("n_steps must be >= 1");
    if (!std::isfinite(duration))
      throw nb::value_error("duration must be finite");
  }

  // Locking order: validate with the GIL held, then release the GIL, *then* take the System's
  // mutex (taking the mutex first would deadlock against a thread waiting for the GIL).
  nb::tuple shoot(const CRef & q0, const CRef & v0, const CRef & tau, double duration, long n_steps,
                  bool sensitivities);

  // Allocation-free variant for hot Python loops: writes [q1; v1] (sensitivities=False: shape
  // (2n,)) or [[q1, dq1/dv0]; [v1, dv1/dv0]] (True: shape (2n, n+1), C order) into `out`, which
  // the caller allocates once (and keeps views of). Returns out.
  nb::object shoot_into(const CRef & q0, const CRef & v0, const CRef & tau, double duration,
                        long n_steps, bool sensitivities, nb::object out);

  nb::tuple trajectory(const CRef & q0, const CRef & v0, const CRef & tau, double duration,
                       long n_steps);

  // The discrete Runge-Kutta map's full first derivatives (the gradients of a stride,
  // pinospine.kernel.base.Flow): the end state x1 = [q1; v1] and D = dx1/dp (2n x (3n + 1))
  // with p = [q0 (n), v0 (n), tau (n), h (1)], h = duration / n_steps the step -- the *exact*
  // derivatives of the fixed-step map, propagated stage by stage with computeABADerivatives
  // (ddq_dq, ddq_dv, Minv = ddq_dtau). With grid: also every grid point's state (Q, V:
  // (n_steps + 1) x n) and derivative (G: (n_steps + 1) x 2n(3n + 1), row k the C-order
  // flattening of that point's D). Returns (q1, v1, D, Q or None, V or None, G or None).
  nb::tuple flow(const CRef & q0, const CRef & v0, const CRef & tau, double duration, long n_steps, bool grid);

  // The world [vx, vz] velocity of a body point (one row joint, x, y, z as in samples) at (q, v),
  // differentiated along W directions dq, dv (n x W) of the state: (2 x W). The stance thesis
  // velocity's base rows (pinospine.stride_gradients; pinospine.phase_derivatives._stance_thesis,
  // frame derivatives, is the independent reference).
  nb::object point_velocity_directions(const CRef & q, const CRef & v, const RowMatrixXd & point,
                                       const MatrixXd & dq, const MatrixXd & dv);

  // The rate of the centroidal linear momentum [x, z] (the ground force plus the weight, in
  // stance) at (q, v) under tau with ABA's accelerations, differentiated along W directions dq,
  // dv, dtau (n x W) of the state and the torque: (2 x W) (computeABADerivatives and
  // computeCentroidalDynamicsDerivatives; pinospine.kernel.python.PythonKernel's is the reference).
  nb::object momentum_rate_directions(const CRef & q, const CRef & v, const CRef & tau, const MatrixXd & dq,
                                      const MatrixXd & dv, const MatrixXd & dtau);

  // A converged fixed point's derivatives along W input directions, in one call (the stride
  // gradients, pinospine.kernel.base.Kernel.fixed_point_directions): with the flow's D at
  // (q0, v0) over n_steps, dv0 = A^-1 (dtarget - dq1/dq0 dq0 - dq1/dtau dtau - dq1/dT dT^T), A =
  // dq1/dv0 (dq0, dtarget: n x W; dduration: W; dtau = B dtorque, B (n x k), k <= n, the
  // directions of the k torques that move, dtorque (k x W): the flow differentiates by those k
  // only), and every grid point's state derivative dX_j = G_j [dq0; dv0; dtorque; dT^T / steps]
  // on a grid of K = grid_steps steps (the solve's own, or the trajectory's finer one: integrated
  // again from the same start). Returns (Q, V: (K + 1) x n, dQ, dV: (K + 1) x nW (row j the
  // C-order n x W derivative at grid point j), q1, v1: the solve's end state, dq1, dv1: its
  // derivatives (n x W), dv0 (n x W)); a singular A (or a flow that is not finite) raises
  // ValueError.
  nb::tuple fixed_point_directions(const CRef & q0, const CRef & v0, const CRef & tau, double duration,
                                   long n_steps, const MatrixXd & dq0, const MatrixXd & dtarget,
                                   const MatrixXd & B, const MatrixXd & dtorque, const CRef & dduration,
                                   long grid_steps);

  // Outputs along a trajectory, one row per state (Q, V: k x n, the system's coordinates):
  //   P, Pd (k x 3p): world position and world-aligned linear velocity of p points fixed to
  //     bodies -- point r = (joint, x, y, z) is at local position (x, y, z) in that joint's
  //     frame (a Pinocchio frame's placement translation);
  //   F (k x 6, or None when force_joint < 0): the spatial force [linear; angular] transmitted
  //     through joint force_joint to its body, under the accelerations ABA gives for tau
  //     (RNEA of those accelerations), in world-aligned axes at the joint's origin.
  // The same calls pinospine.kernel.PythonKernel.samples makes per state (aba, rnea,
  // forwardKinematics), in one call, GIL released.
  nb::tuple samples(const RowMatrixXd & Q, const RowMatrixXd & V, const CRef & tau, const RowMatrixXd & points,
                    long force_joint);

  // Centre of mass and body points at k configurations (Q: k x nq, the system's coordinates):
  // C (k x 3) the world centre of mass (pinocchio::centerOfMass, which also places every
  // joint), P (k x 3p) the world positions of points (p x 4 rows joint, x, y, z, as in samples).
  // A gait's waypoint geometry in one call (pinospine.kernel.PythonKernel.com_and_points is the
  // reference loop).
  nb::tuple com_and_points(const RowMatrixXd & Q, const RowMatrixXd & points);

  // Fixed point of q1(v0) = target: the chord Newton with Broyden updates of
  // pinospine.fixed_points.newton (its reference implementation; same decisions, step by step).
  // jacobian0 (n x n or None): an approximate Jacobian to start chord steps with (a neighbouring
  // fixed point's) instead of a first shot with sensitivities.
  // Returns (v, converged, residual, iterations, reason code, q1, v1, shots, jacobian or None,
  // jacobian residual, Q, V, working matrix or None), Q and V the states of the last shot at its
  // n_steps + 1 grid points (at convergence: the fixed point's trajectory on its shooting grid),
  // the working matrix the last computed Jacobian after Broyden's updates. Reason codes:
  // 0 converged, 1 non-finite state, 2 iteration limit, 3 singular Jacobian, 4 diverging,
  // 5 line search without decrease.
  nb::tuple newton(const CRef & q0, const CRef & target, const CRef & tau, double duration, long n_steps,
                   const CRef & v_init, double tol, int max_iter, int max_backtracks, bool probe,
                   double contraction, nb::object jacobian0);

  // Diagnostic: the same shoots timed inside C++ (no Python between calls). Returns the median
  // over batches of (wall us, thread-CPU us) per shoot.
  nb::tuple time_shoot(const CRef & q0, const CRef & v0, const CRef & tau, double duration,
                       long n_steps, bool sensitivities, int batches, int calls);

  // Everything a gait reads at k velocity jumps (pinospine.models.QuadrupedModel._jump, the
  // reference, one jump per call), in one call. Row i: a jump at thesis configuration Qt[i]
  // from thesis velocity Vb[i] to Va[i]; P (n x n) maps thesis to system coordinates
  // (q_sys = P q); JC (n x nj) holds the thesis generalized forces of unit joint impulses.
  // foot[i] = -1: a mid-flight jump, joint impulses only, least squares on JC (column-pivoted
  // QR; JC has full column rank), with the centroidal-momentum change they cannot produce;
  // foot[i] = r >= 0: the stance foot is point r of `points` (rows joint, x, y, z as in
  // samples) and the jump's n unknowns -- nj joint impulses, the foot force [Fx, Fz] and the
  // ankle torque impulse on the foot's body (counter-clockwise: minus the world-y rotation
  // column of that joint's Jacobian) -- solve the square system exactly (partial-pivot LU).
  // Returns (X (k x n): the impulses, NaN beyond nj at mid-flight; H (k x 3): momentum change
  // [dPx, dPz, dL] at mid-flight, zeros at a stance jump; Vf (k x 4): the stance foot's world
  // [vx, vz] before and after, NaN at mid-flight; E (k x 2): kinetic energy before, after (J);
  // W (k x n): each impulse times the mean of the before/after rates it acts on, NaN where X is).
  nb::tuple jumps(const RowMatrixXd & Qt, const RowMatrixXd & Vb, const RowMatrixXd & Va,
                  const Eigen::Ref<const Eigen::Matrix<long, Eigen::Dynamic, 1>> & foot, const MatrixXd & P,
                  const MatrixXd & JC, const RowMatrixXd & points);

  // --- direct access to the rebuilt model's dynamics (tests / debugging) ---
  VectorXd aba(const CRef & q, const CRef & v, const CRef & tau, bool world);

  MatrixXd crba(const CRef & q, bool world);

  nb::tuple aba_derivatives(const CRef & q, const CRef & v, const CRef & tau);

  nb::dict model_info() const
  {
    nb::dict d;
    nb::list names, parents, shortnames, idx_q;
    for (pinocchio::JointIndex i = 0; i < static_cast<pinocchio::JointIndex>(model_.njoints); ++i)
    {
      names.append(model_.names[i]);
      parents.append(static_cast<long>(model_.parents[i]));
      shortnames.append(model_.joints[i].shortname());
      idx_q.append(model_.joints[i].idx_q());
    }
    d["name"] = model_.name;
    d["nq"] = model_.nq;
    d["nv"] = model_.nv;
    d["njoints"] = model_.njoints;
    d["names"] = names;
    d["parents"] = parents;
    d["shortnames"] = shortnames;
    d["idx_q"] = idx_q;
    d["gravity"] = VectorXd(model_.gravity.toVector());
    d["armature"] = VectorXd(model_.armature);
    nb::list masses, levers, inertias, placements;
    for (pinocchio::JointIndex i = 1; i < static_cast<pinocchio::JointIndex>(model_.njoints); ++i)
    {
      masses.append(model_.inertias[i].mass());
      levers.append(Eigen::Vector3d(model_.inertias[i].lever()));
      inertias.append(Eigen::Matrix3d(model_.inertias[i].inertia().matrix()));
      placements.append(Eigen::Matrix4d(model_.jointPlacements[i].toHomogeneousMatrix()));
    }
    d["masses"] = masses;
    d["levers"] = levers;
    d["inertias"] = inertias;
    d["placements"] = placements;
    return d;
  }

  nb::dict spec() const { return spec_; }
  const MatrixXd & A() const { return A_; }
  const VectorXd & b() const { return b_; }
  const VectorXd & c() const { return c_; }

private:
  template<bool Sens>
  void eval(int i)
  {
    const Index n = n_;
    const CRef q(X_.head(n)), v(X_.tail(n)), tau(tau_);
    if (Sens)
      pinocchio::computeABADerivatives(model_, data_, q, v, tau); // fills ddq, ddq_dq, ddq_dv
    else
      pinocchio::aba(model_, data_, q, v, tau, pinocchio::Convention::WORLD);
    auto Ki = K_.col(i);
    Ki.head(n) = X_.tail(n);
    Ki.tail(n) = data_.ddq;
    if (Sens)
    {
      // dK_i = [[0, I], [da/dq, da/dv]] dX_i
      auto dKi = dK_.middleCols(i * n, n);
      dKi.topRows(n) = dX_.bottomRows(n);
      dKi.bottomRows(n).noalias() = data_.ddq_dq * dX_.topRows(n);
      dKi.bottomRows(n).noalias() += data_.ddq_dv * dX_.bottomRows(n);
    }
  }

  void record(long k, double duration, long n_steps, RowMatrixXd & Q, RowMatrixXd & V, VectorXd & T)
  {
    T(k) = duration * static_cast<double>(k) / static_cast<double>(n_steps);
    Q.row(k) = x_.head(n_).transpose();
    V.row(k) = x_.tail(n_).transpose();
  }

  void check_len(const CRef & x, const char * what) const
  {
    if (x.size() != n_)
    {
      std::ostringstream os;
      os << what << " must have " << n_ << " entries, got " << x.size();
      throw nb::value_error(os.str().c_str());
    }
  }

  nb::dict spec_;
  Model model_;
  Data data_;
  int n_;
  int s_ = 0;
  MatrixXd A_;
  VectorXd b_, c_;
  std::vector<std::vector<Coef>> rows_;
  std::vector<Coef> bnz_;
  VectorXd tau_, x_, X_;
  MatrixXd K_, Phi_, dX_, dK_;
  MatrixXd F_, dXF_, dKF_; // flow(): the full derivative and its stage buffers
  std::mutex mutex_;
};

} // namespace
