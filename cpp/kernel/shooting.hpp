// pinospine._kernel -- shooting a phase: shoot, shoot_into, trajectory
// One translation unit: cpp/phase_kernel.cpp includes every part, in order, so the compiler
// sees (and inlines) the kernel as a whole.
#pragma once

namespace
{

// System::shoot: declared, with what it does, in system.hpp.
inline nb::tuple System::shoot(const CRef & q0, const CRef & v0, const CRef & tau, double duration, long n_steps,
                bool sensitivities)
{
  check_steps(duration, n_steps);
  check_inputs(q0, v0, tau);
  const Index m = sensitivities ? n_ : 0;
  VectorXd q1(n_), v1(n_);
  MatrixXd dq(m, m), dv(m, m);
  {
    nb::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    load(q0, v0, tau);
    if (sensitivities)
    {
      integrate<true>(duration, n_steps, nullptr, nullptr, nullptr);
      dq = Phi_.topRows(n_);
      dv = Phi_.bottomRows(n_);
    }
    else
      integrate<false>(duration, n_steps, nullptr, nullptr, nullptr);
    q1 = x_.head(n_);
    v1 = x_.tail(n_);
  }
  if (!sensitivities)
    return nb::make_tuple(to_numpy(std::move(q1)), to_numpy(std::move(v1)), nb::none(), nb::none());
  return nb::make_tuple(to_numpy(std::move(q1)), to_numpy(std::move(v1)), to_numpy(std::move(dq)),
                        to_numpy(std::move(dv)));
}

// System::shoot_into: declared, with what it does, in system.hpp.
inline nb::object System::shoot_into(const CRef & q0, const CRef & v0, const CRef & tau, double duration,
                      long n_steps, bool sensitivities, nb::object out)
{
  check_steps(duration, n_steps);
  check_inputs(q0, v0, tau);
  using OutArray = nb::ndarray<double, nb::c_contig, nb::device::cpu>;
  OutArray arr;
  if (!nb::try_cast<OutArray>(out, arr, false))
    throw nb::type_error("out must be a writable C-contiguous float64 numpy array");
  const Index n2 = 2 * n_;
  const bool ok = sensitivities ? (arr.ndim() == 2 && Index(arr.shape(0)) == n2
                                   && Index(arr.shape(1)) == n_ + 1)
                                : (arr.ndim() == 1 && Index(arr.shape(0)) == n2);
  if (!ok)
  {
    std::ostringstream os;
    os << "out must have shape " << (sensitivities ? "(2n, n+1)" : "(2n,)") << " with n = " << n_;
    throw nb::value_error(os.str().c_str());
  }
  double * dst = arr.data();
  {
    nb::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    load(q0, v0, tau);
    if (sensitivities)
    {
      integrate<true>(duration, n_steps, nullptr, nullptr, nullptr);
      Eigen::Map<RowMatrixXd> M(dst, n2, n_ + 1);
      M.col(0) = x_;
      M.rightCols(n_) = Phi_;
    }
    else
    {
      integrate<false>(duration, n_steps, nullptr, nullptr, nullptr);
      Eigen::Map<VectorXd>(dst, n2) = x_;
    }
  }
  return out;
}

// System::flow: declared, with what it does, in system.hpp.
inline nb::tuple System::flow(const CRef & q0, const CRef & v0, const CRef & tau, double duration, long n_steps,
                              bool grid)
{
  check_steps(duration, n_steps);
  check_inputs(q0, v0, tau);
  const Index n = n_, n2 = 2 * n_, w = 3 * n_ + 1;
  VectorXd q1(n), v1(n);
  RowMatrixXd D(n2, w), Q, V, G;
  if (grid)
  {
    Q.resize(n_steps + 1, n);
    V.resize(n_steps + 1, n);
    G.resize(n_steps + 1, n2 * w);
  }
  {
    nb::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    load(q0, v0, tau);
    integrate_full(duration, n_steps, grid ? &Q : nullptr, grid ? &V : nullptr, grid ? &G : nullptr);
    q1 = x_.head(n);
    v1 = x_.tail(n);
    D = F_;
  }
  if (!grid)
    return nb::make_tuple(to_numpy(std::move(q1)), to_numpy(std::move(v1)), to_numpy(std::move(D)), nb::none(),
                          nb::none(), nb::none());
  return nb::make_tuple(to_numpy(std::move(q1)), to_numpy(std::move(v1)), to_numpy(std::move(D)),
                        to_numpy(std::move(Q)), to_numpy(std::move(V)), to_numpy(std::move(G)));
}

// System::trajectory: declared, with what it does, in system.hpp.
inline nb::tuple System::trajectory(const CRef & q0, const CRef & v0, const CRef & tau, double duration,
                     long n_steps)
{
  check_steps(duration, n_steps);
  check_inputs(q0, v0, tau);
  VectorXd T(n_steps + 1);
  RowMatrixXd Q(n_steps + 1, n_), V(n_steps + 1, n_);
  {
    nb::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    load(q0, v0, tau);
    integrate<false>(duration, n_steps, &Q, &V, &T);
  }
  return nb::make_tuple(to_numpy(std::move(T)), to_numpy(std::move(Q)), to_numpy(std::move(V)));
}


} // namespace
