// pinospine._kernel -- the fixed point of a phase: chord Newton with Broyden updates
// One translation unit: cpp/phase_kernel.cpp includes every part, in order, so the compiler
// sees (and inlines) the kernel as a whole.
#pragma once

namespace
{

// System::newton: declared, with what it does, in system.hpp.
inline nb::tuple System::newton(const CRef & q0, const CRef & target, const CRef & tau, double duration, long n_steps,
                 const CRef & v_init, double tol, int max_iter, int max_backtracks, bool probe,
                 double contraction, nb::object jacobian0)
{
  check_steps(duration, n_steps);
  check_inputs(q0, v_init, tau);
  check_len(target, "target");
  const Index n = n_;
  const bool has_j0 = !jacobian0.is_none();
  MatrixXd J0;
  if (has_j0)
  {
    J0 = nb::cast<MatrixXd>(jacobian0);
    if (J0.rows() != n || J0.cols() != n)
      throw nb::value_error("jacobian0 must be n x n");
  }
  VectorXd v = v_init, v_new(n), r(n), r_new(n), dv(n), q1(n), v1(n), qs = q0, ts = tau;
  MatrixXd jac(n, n), work(n, n);
  if (has_j0)
    work = J0;
  // states of the last shot on its grid: the converged shot's trajectory, for the caller
  RowMatrixXd Q(n_steps + 1, n), V(n_steps + 1, n);
  VectorXd T(n_steps + 1);
  bool has_jac = false, converged = false;
  int shots = 0, it = 0, reason = 0;
  double norm = 0.0, jac_norm = std::numeric_limits<double>::infinity();
  {
    nb::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    auto shoot_at = [&](const VectorXd & vv, bool sens) {
      load(qs, vv, ts);
      if (sens)
        integrate<true>(duration, n_steps, &Q, &V, &T);
      else
        integrate<false>(duration, n_steps, &Q, &V, &T);
      ++shots;
    };
    auto maxabs = [](const VectorXd & x) {
      double m = 0.0;
      for (Index i = 0; i < x.size(); ++i)
      {
        if (!std::isfinite(x(i)))
          return std::numeric_limits<double>::quiet_NaN();
        m = std::max(m, std::abs(x(i)));
      }
      return m;
    };
    // Broyden's ("good") rank-one update: the working Jacobian exact along the step dv taken
    auto broyden = [&]() { work.noalias() += ((r_new - r) - work * dv) * (dv.transpose() / dv.squaredNorm()); };
    auto keep_state = [&]() {
      q1 = x_.head(n);
      v1 = x_.tail(n);
    };
    bool done = false;
    if (probe || has_j0)
    {
      shoot_at(v, false);
      r = x_.head(n) - target;
      norm = maxabs(r);
      keep_state();
      if (norm <= tol)
        converged = done = true;
    }
    if (!done)
    {
      bool fresh = true;
      if (has_j0)
        fresh = false; // a neighbour's Jacobian (work = J0): chord steps from the start
      else
      {
        shoot_at(v, true);
        jac = Phi_.topRows(n);
        work = jac;
        has_jac = true;
        r = x_.head(n) - target;
        norm = jac_norm = maxabs(r);
        keep_state();
      }
      int growth = 0;
      double prev_step = std::numeric_limits<double>::infinity();
      Eigen::PartialPivLU<MatrixXd> lu(n);
      while (true)
      {
        if (!std::isfinite(norm)) { reason = 1; break; }
        if (norm <= tol) { converged = true; break; }
        if (it >= max_iter) { reason = 2; break; }
        lu.compute(work);
        // LAPACK's getrf (numpy.linalg.solve) fails on an exactly zero pivot only: the same test
        bool singular = false;
        for (Index i = 0; i < n; ++i)
          if (lu.matrixLU()(i, i) == 0.0)
            singular = true;
        if (singular) { reason = 3; break; }
        dv = lu.solve(-r);
        if (!fresh)
        {
          v_new = v + dv;
          shoot_at(v_new, false);
          r_new = x_.head(n) - target;
          const double n_new = maxabs(r_new);
          if (std::isfinite(n_new) && (n_new <= tol || n_new <= contraction * norm))
          {
            if (n_new > tol) // not on the converging step: its residual change is mostly rounding
              broyden();
            v = v_new;
            r = r_new;
            norm = n_new;
            keep_state();
            ++it;
            continue;
          }
          if (std::isfinite(n_new) && n_new < norm)
          {
            v = v_new;
            norm = n_new;
            ++it;
          }
          shoot_at(v, true);
          jac = Phi_.topRows(n);
          work = jac;
          has_jac = true;
          fresh = true;
          r = x_.head(n) - target;
          norm = jac_norm = maxabs(r);
          keep_state();
          continue;
        }
        const double step = dv.cwiseAbs().maxCoeff();
        growth = step > prev_step ? growth + 1 : 0;
        if (growth >= 3) { reason = 4; break; }
        prev_step = step;
        double lam = 1.0, n_new = 0.0;
        bool found = false, full = true;
        for (int b = 0; b < max_backtracks; ++b)
        {
          v_new = v + lam * dv;
          full = lam == 1.0;
          shoot_at(v_new, !full);
          r_new = x_.head(n) - target;
          n_new = maxabs(r_new);
          if (std::isfinite(n_new) && (n_new < (1.0 - 1e-4 * lam) * norm || n_new <= tol))
          {
            found = true;
            break;
          }
          lam *= 0.5;
        }
        if (!found) { reason = 5; break; }
        if (full)
        {
          if (n_new > tol)
            broyden();
        }
        else
        {
          jac = Phi_.topRows(n);
          jac_norm = n_new;
          work = jac;
        }
        v = v_new;
        r = r_new;
        norm = n_new;
        keep_state();
        fresh = !full;
        ++it;
      }
    }
  }
  nb::object J = nb::none(), W = nb::none();
  if (has_jac)
    J = to_numpy(MatrixXd(jac));
  if (has_jac || has_j0)
    W = to_numpy(MatrixXd(work));
  return nb::make_tuple(to_numpy(std::move(v)), converged, norm, it, reason, to_numpy(std::move(q1)),
                        to_numpy(std::move(v1)), shots, J, jac_norm, to_numpy(std::move(Q)),
                        to_numpy(std::move(V)), W);
}


} // namespace
