// The C++ "floor" for the phase kernel: the same fixed-step explicit Runge-Kutta shoot with
// sensitivities dx/dv0 through the discrete RK map, written as plain C++ against the same
// libpinocchio (the pin wheel's libpinocchio_default.so), with no Python anywhere.
//
//   floor MODEL TABLEAU STATE N_STEPS DURATION SENS [BATCHES CALLS [OUT]]
//     MODEL    text model (written by benchmarks/floor.py, the suite's `floor` family, from the
//              pinocchio.Model the kernel integrates: 1-DoF joints only): gravity (6), nv,
//              armature (nv), njoints-1, then per joint: parent, type (PX PY PZ RX RY RZ, or
//              RU / PU followed by an axis), rotation (9, row-major), translation (3), mass,
//              lever (3), rotational inertia (9)
//     TABLEAU  text: s, then A (s*s, row-major), b (s), c (s)
//     STATE    text: n, then q0 (n), v0 (n), tau (n)
//     SENS     0 or 1
//     BATCHES x CALLS shoots are timed; the median over batches of (batch time / CALLS) is
//     printed as "median_us" (wall clock) and "median_cpu_us" (thread CPU time).
//     OUT (optional) receives q1, v1, dq1/dv0, dv1/dv0 (%.17g).
//
// It interposes malloc/calloc/realloc (glibc) and reports how many heap allocations the timed
// shoots made ("mallocs_per_shoot", expected 0); -DPINOSPINE_FLOOR_NO_MALLOC_COUNT disables that.

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/aba-derivatives.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <iostream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#ifndef PINOSPINE_FLOOR_NO_MALLOC_COUNT
#define PINOSPINE_FLOOR_COUNT_MALLOC
extern "C" void * __libc_malloc(size_t);
extern "C" void * __libc_calloc(size_t, size_t);
extern "C" void * __libc_realloc(void *, size_t);
static volatile long g_mallocs = 0;
extern "C" void * malloc(size_t n)
{
  ++g_mallocs;
  return __libc_malloc(n);
}
extern "C" void * calloc(size_t a, size_t n)
{
  ++g_mallocs;
  return __libc_calloc(a, n);
}
extern "C" void * realloc(void * p, size_t n)
{
  ++g_mallocs;
  return __libc_realloc(p, n);
}
#endif

using Eigen::MatrixXd;
using Eigen::VectorXd;
using CRef = Eigen::Ref<const VectorXd>;

struct Shooter
{
  const pinocchio::Model & model;
  pinocchio::Data data;
  int n, s;
  MatrixXd A;
  VectorXd b;
  // preallocated workspace
  VectorXd tau, x, X;
  MatrixXd K, Phi, dX, dK;

  Shooter(const pinocchio::Model & m, const MatrixXd & A_, const VectorXd & b_)
  : model(m), data(m), n(int(m.nv)), s(int(b_.size())), A(A_), b(b_)
  {
    tau.setZero(n);
    x.setZero(2 * n);
    X.setZero(2 * n);
    K.setZero(2 * n, s);
    Phi.setZero(2 * n, n);
    dX.setZero(2 * n, n);
    dK.setZero(2 * n, n * s);
  }

  template<bool Sens>
  void shoot(const VectorXd & q0, const VectorXd & v0, double duration, long n_steps)
  {
    const double h = duration / double(n_steps);
    x.head(n) = q0;
    x.tail(n) = v0;
    if (Sens)
    {
      Phi.topRows(n).setZero();
      Phi.bottomRows(n).setIdentity();
    }
    for (long k = 0; k < n_steps; ++k)
    {
      for (int i = 0; i < s; ++i)
      {
        X = x;
        if (Sens)
          dX = Phi;
        for (int j = 0; j < i; ++j)
        {
          const double a = A(i, j);
          if (a == 0.0)
            continue;
          X.noalias() += (h * a) * K.col(j);
          if (Sens)
            dX.noalias() += (h * a) * dK.middleCols(j * n, n);
        }
        const CRef q(X.head(n)), v(X.tail(n)), t(tau);
        if (Sens)
          pinocchio::computeABADerivatives(model, data, q, v, t);
        else
          pinocchio::aba(model, data, q, v, t, pinocchio::Convention::WORLD);
        K.col(i).head(n) = X.tail(n);
        K.col(i).tail(n) = data.ddq;
        if (Sens)
        {
          auto dKi = dK.middleCols(i * n, n);
          dKi.topRows(n) = dX.bottomRows(n);
          dKi.bottomRows(n).noalias() = data.ddq_dq * dX.topRows(n);
          dKi.bottomRows(n).noalias() += data.ddq_dv * dX.bottomRows(n);
        }
      }
      for (int i = 0; i < s; ++i)
      {
        if (b(i) == 0.0)
          continue;
        x.noalias() += (h * b(i)) * K.col(i);
        if (Sens)
          Phi.noalias() += (h * b(i)) * dK.middleCols(i * n, n);
      }
    }
  }
};

static double thread_cpu_us()
{
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e6 + double(ts.tv_nsec) * 1e-3;
}

static std::vector<double> read_numbers(const std::string & path)
{
  std::ifstream f(path);
  if (!f)
  {
    std::cerr << "cannot open " << path << "\n";
    std::exit(2);
  }
  std::vector<double> v;
  double d;
  while (f >> d)
    v.push_back(d);
  return v;
}

static pinocchio::Model read_model(const std::string & path)
{
  std::ifstream f(path);
  if (!f)
  {
    std::cerr << "cannot open " << path << "\n";
    std::exit(2);
  }
  auto num = [&]() {
    double d;
    if (!(f >> d))
    {
      std::cerr << "bad model file " << path << "\n";
      std::exit(2);
    }
    return d;
  };
  auto vec3 = [&]() {
    const double a = num(), b = num(), c = num();
    return Eigen::Vector3d(a, b, c);
  };
  auto mat3 = [&]() {
    Eigen::Matrix3d M;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        M(i, j) = num();
    return M;
  };
  pinocchio::Model model;
  const Eigen::Vector3d g_lin = vec3(), g_ang = vec3();
  const int nv = int(num());
  Eigen::VectorXd armature(nv);
  for (int i = 0; i < nv; ++i)
    armature(i) = num();
  const int nj = int(num());
  for (int k = 0; k < nj; ++k)
  {
    const auto parent = pinocchio::JointIndex(num());
    std::string type;
    f >> type;
    pinocchio::JointModel jm;
    if (type == "PX") jm = pinocchio::JointModelPX();
    else if (type == "PY") jm = pinocchio::JointModelPY();
    else if (type == "PZ") jm = pinocchio::JointModelPZ();
    else if (type == "RX") jm = pinocchio::JointModelRX();
    else if (type == "RY") jm = pinocchio::JointModelRY();
    else if (type == "RZ") jm = pinocchio::JointModelRZ();
    else if (type == "RU") jm = pinocchio::JointModelRevoluteUnaligned(vec3());
    else if (type == "PU") jm = pinocchio::JointModelPrismaticUnaligned(vec3());
    else
    {
      std::cerr << "unsupported joint type " << type << "\n";
      std::exit(2);
    }
    const Eigen::Matrix3d R = mat3();
    const Eigen::Vector3d p = vec3();
    const double mass = num();
    const Eigen::Vector3d lever = vec3();
    const Eigen::Matrix3d I = mat3();
    const pinocchio::Inertia Y(mass, lever, pinocchio::Symmetric3(I));
    const auto jid = model.addJoint(parent, jm, pinocchio::SE3(R, p), "j" + std::to_string(k + 1));
    model.appendBodyToJoint(jid, Y, pinocchio::SE3::Identity());
    model.inertias[jid] = Y;
  }
  model.gravity = pinocchio::Motion(g_lin, g_ang);
  model.armature = armature;
  return model;
}

int main(int argc, char ** argv)
{
  if (argc < 7)
  {
    std::cerr << "usage: floor MODEL TABLEAU STATE N_STEPS DURATION SENS [BATCHES CALLS [OUT]]\n";
    return 2;
  }
  const long n_steps = std::atol(argv[4]);
  const double duration = std::atof(argv[5]);
  const bool sens = std::atoi(argv[6]) != 0;
  const int batches = argc > 7 ? std::atoi(argv[7]) : 200;
  const int calls = argc > 8 ? std::atoi(argv[8]) : 10;

  const pinocchio::Model model = read_model(argv[1]);
  const std::vector<double> tab = read_numbers(argv[2]);
  const int s = int(tab.at(0));
  MatrixXd A(s, s);
  VectorXd b(s);
  for (int i = 0; i < s; ++i)
    for (int j = 0; j < s; ++j)
      A(i, j) = tab.at(size_t(1 + i * s + j));
  for (int i = 0; i < s; ++i)
    b(i) = tab.at(size_t(1 + s * s + i));

  const std::vector<double> st = read_numbers(argv[3]);
  const int n = int(st.at(0));
  if (n != model.nv)
  {
    std::cerr << "state has n = " << n << " but the model has nv = " << model.nv << "\n";
    return 2;
  }
  VectorXd q0(n), v0(n);
  Shooter sh(model, A, b);
  for (int i = 0; i < n; ++i)
  {
    q0(i) = st.at(size_t(1 + i));
    v0(i) = st.at(size_t(1 + n + i));
    sh.tau(i) = st.at(size_t(1 + 2 * n + i));
  }

  auto run = [&]() {
    if (sens)
      sh.shoot<true>(q0, v0, duration, n_steps);
    else
      sh.shoot<false>(q0, v0, duration, n_steps);
  };
  for (int w = 0; w < std::max(3, calls); ++w)
    run(); // warm-up
  // one batch of `calls` runs: (wall, thread-CPU) microseconds per run
  auto batch = [&]() {
    const double c0 = thread_cpu_us();
    const auto t0 = std::chrono::steady_clock::now();
    for (int c = 0; c < calls; ++c)
      run();
    const auto t1 = std::chrono::steady_clock::now();
    const double c1 = thread_cpu_us();
    return std::make_pair(std::chrono::duration<double, std::micro>(t1 - t0).count() / calls, (c1 - c0) / calls);
  };
  if (batches < 1)
  {
    std::cerr << "BATCHES must be at least 1, got " << batches << "\n";
    return 2;
  }
  std::vector<double> wall(static_cast<size_t>(batches)), cpu(static_cast<size_t>(batches));
#ifdef PINOSPINE_FLOOR_COUNT_MALLOC
  const long m0 = g_mallocs;
#endif
  for (int k = 0; k < batches; ++k)
    std::tie(wall[size_t(k)], cpu[size_t(k)]) = batch();
#ifdef PINOSPINE_FLOOR_COUNT_MALLOC
  const long m1 = g_mallocs;
  std::printf("mallocs_per_shoot %.3f\n", double(m1 - m0) / double(batches * calls));
#endif
  std::sort(wall.begin(), wall.end());
  std::sort(cpu.begin(), cpu.end());
  std::printf("median_us %.4f\nmin_us %.4f\nmedian_cpu_us %.4f\n", wall[wall.size() / 2],
              wall.front(), cpu[cpu.size() / 2]);

  if (argc > 9)
  {
    std::FILE * out = std::fopen(argv[9], "w");
    auto dump = [&](const MatrixXd & M) {
      for (Eigen::Index i = 0; i < M.rows(); ++i)
        for (Eigen::Index j = 0; j < M.cols(); ++j)
          std::fprintf(out, "%.17g\n", M(i, j));
    };
    dump(sh.x.head(n));
    dump(sh.x.tail(n));
    if (sens)
    {
      dump(sh.Phi.topRows(n));
      dump(sh.Phi.bottomRows(n));
    }
    std::fclose(out);
  }
  return 0;
}
