// pinospine._kernel -- DEBUG SECTION: methods only tests and benchmarks call (dynamics of the rebuilt model, in-C++ timing)
// One translation unit: cpp/phase_kernel.cpp includes every part, in order, so the compiler
// sees (and inlines) the kernel as a whole.
#pragma once

namespace
{

// System::time_shoot: declared, with what it does, in system.hpp.
inline nb::tuple System::time_shoot(const CRef & q0, const CRef & v0, const CRef & tau, double duration,
                     long n_steps, bool sensitivities, int batches, int calls)
{
  check_steps(duration, n_steps);
  check_inputs(q0, v0, tau);
  if (batches < 1 || calls < 1)
    throw nb::value_error("batches and calls must be >= 1");
  std::vector<double> wall(static_cast<size_t>(batches)), cpu(static_cast<size_t>(batches));
  {
    nb::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    for (int k = 0; k < batches; ++k)
    {
      const double c0 = thread_cpu_us();
      const auto t0 = std::chrono::steady_clock::now();
      for (int c = 0; c < calls; ++c)
      {
        load(q0, v0, tau);
        if (sensitivities)
          integrate<true>(duration, n_steps, nullptr, nullptr, nullptr);
        else
          integrate<false>(duration, n_steps, nullptr, nullptr, nullptr);
      }
      const auto t1 = std::chrono::steady_clock::now();
      const double c1 = thread_cpu_us();
      wall[static_cast<size_t>(k)] = std::chrono::duration<double, std::micro>(t1 - t0).count() / calls;
      cpu[static_cast<size_t>(k)] = (c1 - c0) / calls;
    }
    std::sort(wall.begin(), wall.end());
    std::sort(cpu.begin(), cpu.end());
  }
  return nb::make_tuple(wall[wall.size() / 2], cpu[cpu.size() / 2]);
}

// System::aba: declared, with what it does, in system.hpp.
inline VectorXd System::aba(const CRef & q, const CRef & v, const CRef & tau, bool world)
{
  check_len(q, "q"), check_len(v, "v"), check_len(tau, "tau");
  nb::gil_scoped_release release;
  std::lock_guard<std::mutex> lock(mutex_);
  return pinocchio::aba(model_, data_, q, v, tau,
                        world ? pinocchio::Convention::WORLD : pinocchio::Convention::LOCAL);
}

// System::crba: declared, with what it does, in system.hpp.
inline MatrixXd System::crba(const CRef & q, bool world)
{
  check_len(q, "q");
  nb::gil_scoped_release release;
  std::lock_guard<std::mutex> lock(mutex_);
  pinocchio::crba(model_, data_, q,
                  world ? pinocchio::Convention::WORLD : pinocchio::Convention::LOCAL);
  MatrixXd M = data_.M;
  M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
  return M;
}

// System::aba_derivatives: declared, with what it does, in system.hpp.
inline nb::tuple System::aba_derivatives(const CRef & q, const CRef & v, const CRef & tau)
{
  check_len(q, "q"), check_len(v, "v"), check_len(tau, "tau");
  VectorXd ddq;
  MatrixXd dq, dv, Minv;
  {
    nb::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    pinocchio::computeABADerivatives(model_, data_, q, v, tau);
    ddq = data_.ddq;
    dq = data_.ddq_dq;
    dv = data_.ddq_dv;
    Minv = data_.Minv;
  }
  Minv.triangularView<Eigen::StrictlyLower>() =
    Minv.transpose().triangularView<Eigen::StrictlyLower>();
  return nb::make_tuple(std::move(ddq), std::move(dq), std::move(dv), std::move(Minv));
}


} // namespace
