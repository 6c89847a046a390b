// pinospine._kernel -- compiled phase kernel over the pin wheel's libpinocchio.
//
// One class, System(spec, A, b, c):
//   * rebuilds a pinocchio::Model from the dict written by pinospine.kernel_spec.model_spec
//     (joints in the given depth-first order, addJoint + appendBodyToJoint);
//   * integrates x = (q, v), f(x) = (v, aba(q, v, tau)) with a fixed-step explicit Runge-Kutta
//     tableau (any number of stages), optionally propagating Phi = dx/dv0 through the *discrete*
//     RK map (exact derivative of the map, using computeABADerivatives at every stage);
//   * preallocates every buffer at construction; the step loop performs no heap allocation.
//
// Dynamics evaluation: aba is called with Convention::WORLD, which is bitwise identical to the
// ddq computed inside computeABADerivatives, so a shoot with and without sensitivities follows
// exactly the same trajectory. Both calls take Eigen::Ref<const VectorXd> arguments so that they
// resolve to the explicit instantiations compiled into libpinocchio_default.so
// (PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION): the same machine code pin's Python bindings run.

#include <nanobind/nanobind.h>
#include <nanobind/eigen/dense.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/aba-derivatives.hpp>
#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/energy.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <limits>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace nb = nanobind;
using namespace nb::literals;

namespace
{

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using CRef = Eigen::Ref<const VectorXd>;

using Model = pinocchio::Model;
using Data = pinocchio::Data;
using JointModel = pinocchio::JointModel;
using SE3 = pinocchio::SE3;
using Inertia = pinocchio::Inertia;

constexpr int kSpecFormat = 1;

double thread_cpu_us()
{
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e6 + double(ts.tv_nsec) * 1e-3;
}

// A dense Eigen result handed to Python as a numpy array without a copy: moved to the heap and
// owned by a capsule. (nanobind's Eigen caster copies results under 1 KB -- nearly all of ours --
// through the Python-level numpy.copy, ~1-2 us of interpreter time an array: measured, about
// 50 arrays a warm gait evaluation.)
template<typename M>
nb::object to_numpy(M && m)
{
  using T = std::decay_t<M>;
  T * heap = new T(std::forward<M>(m));
  nb::capsule owner(heap, [](void * p) noexcept { delete static_cast<T *>(p); });
  if constexpr (T::ColsAtCompileTime == 1)
  {
    size_t shape[1] = {static_cast<size_t>(heap->size())};
    return nb::cast(nb::ndarray<nb::numpy, typename T::Scalar, nb::ndim<1>>(heap->data(), 1, shape, owner),
                    nb::rv_policy::reference);
  }
  else
  {
    size_t shape[2] = {static_cast<size_t>(heap->rows()), static_cast<size_t>(heap->cols())};
    int64_t strides[2] = {static_cast<int64_t>(heap->rowStride()), static_cast<int64_t>(heap->colStride())};
    return nb::cast(nb::ndarray<nb::numpy, typename T::Scalar, nb::ndim<2>>(heap->data(), 2, shape, owner, strides),
                    nb::rv_policy::reference);
  }
}

// ------------------------------------------------------------------------------------------
// Spec parsing (construction time only; allocations are fine here)
// ------------------------------------------------------------------------------------------

[[noreturn]] void spec_error(const std::string & where, const std::string & what)
{
  throw nb::value_error(("model spec: " + where + ": " + what).c_str());
}

nb::handle item(nb::handle d, const char * key, const std::string & where)
{
  if (!nb::isinstance<nb::dict>(d))
    spec_error(where, "expected a dict");
  nb::dict dd = nb::borrow<nb::dict>(d);
  if (!dd.contains(key))
    spec_error(where, std::string("missing key '") + key + "'");
  return dd[key];
}

std::vector<double> floats(nb::handle h, size_t n, const std::string & where)
{
  std::vector<double> out;
  try
  {
    out = nb::cast<std::vector<double>>(h);
  }
  catch (const std::exception &)
  {
    spec_error(where, "expected a flat sequence of numbers");
  }
  if (out.size() != n)
    spec_error(where, "expected " + std::to_string(n) + " numbers, got " + std::to_string(out.size()));
  return out;
}

Eigen::Vector3d vec3(nb::handle h, const std::string & where)
{
  const std::vector<double> f = floats(h, 3, where);
  return Eigen::Vector3d(f[0], f[1], f[2]);
}

Eigen::Matrix3d mat3(nb::handle h, const std::string & where)
{
  // rows of 3 (nested sequence), row-major
  std::vector<std::vector<double>> rows;
  try
  {
    rows = nb::cast<std::vector<std::vector<double>>>(h);
  }
  catch (const std::exception &)
  {
    spec_error(where, "expected a 3x3 nested sequence");
  }
  if (rows.size() != 3)
    spec_error(where, "expected 3 rows");
  Eigen::Matrix3d M;
  for (int i = 0; i < 3; ++i)
  {
    if (rows[i].size() != 3)
      spec_error(where, "expected 3 columns");
    for (int j = 0; j < 3; ++j)
      M(i, j) = rows[i][j];
  }
  return M;
}

SE3 placement(nb::handle h, const std::string & where)
{
  return SE3(mat3(item(h, "rotation", where), where + ".rotation"),
             vec3(item(h, "translation", where), where + ".translation"));
}

std::string str(nb::handle h, const std::string & where)
{
  if (!nb::isinstance<nb::str>(h))
    spec_error(where, "expected a string");
  return nb::cast<std::string>(h);
}

JointModel simple_joint(nb::handle j, const std::string & where)
{
  const std::string t = str(item(j, "type", where), where + ".type");
  if (t == "PX") return pinocchio::JointModelPX();
  if (t == "PY") return pinocchio::JointModelPY();
  if (t == "PZ") return pinocchio::JointModelPZ();
  if (t == "RX") return pinocchio::JointModelRX();
  if (t == "RY") return pinocchio::JointModelRY();
  if (t == "RZ") return pinocchio::JointModelRZ();
  if (t == "RevoluteUnaligned")
    return pinocchio::JointModelRevoluteUnaligned(vec3(item(j, "axis", where), where + ".axis"));
  if (t == "PrismaticUnaligned")
    return pinocchio::JointModelPrismaticUnaligned(vec3(item(j, "axis", where), where + ".axis"));
  spec_error(where, "unsupported joint type '" + t + "' (supported: PX PY PZ RX RY RZ "
                    "RevoluteUnaligned PrismaticUnaligned Composite)");
}

JointModel make_joint(nb::handle j, const std::string & where)
{
  const std::string t = str(item(j, "type", where), where + ".type");
  if (t != "Composite")
    return simple_joint(j, where);
  nb::handle subs = item(j, "subjoints", where);
  if (!nb::isinstance<nb::list>(subs) && !nb::isinstance<nb::tuple>(subs))
    spec_error(where, "'subjoints' must be a list");
  pinocchio::JointModelComposite jc;
  size_t k = 0;
  for (nb::handle s : subs)
  {
    const std::string w = where + ".subjoints[" + std::to_string(k++) + "]";
    const JointModel sj = simple_joint(s, w);
    jc.addJoint(sj, placement(item(s, "placement", w), w + ".placement"));
  }
  if (k == 0)
    spec_error(where, "composite joint without sub-joints");
  return jc;
}

Model build_model(nb::dict spec)
{
  const std::string top = "spec";
  const int fmt = nb::cast<int>(item(spec, "format", top));
  if (fmt != kSpecFormat)
    spec_error(top, "format " + std::to_string(fmt) + " != " + std::to_string(kSpecFormat));

  Model model;
  if (spec.contains("name"))
    model.name = str(spec["name"], "spec.name");

  nb::handle joints = item(spec, "joints", top);
  if (!nb::isinstance<nb::list>(joints))
    spec_error(top, "'joints' must be a list");
  size_t k = 0;
  for (nb::handle j : joints)
  {
    const std::string w = "joints[" + std::to_string(k) + "]";
    const std::string name = str(item(j, "name", w), w + ".name");
    const long parent = nb::cast<long>(item(j, "parent", w));
    const long index = static_cast<long>(k) + 1; // joint 0 is the universe
    if (parent < 0 || parent >= index)
      spec_error(w, "parent " + std::to_string(parent) + " must be in [0, " + std::to_string(index)
                      + ") (joints must be listed in depth-first order)");
    const JointModel jm = make_joint(j, w);
    const SE3 M = placement(item(j, "placement", w), w + ".placement");
    nb::handle in = item(j, "inertia", w);
    const double mass = nb::cast<double>(item(in, "mass", w + ".inertia"));
    const Inertia Y(mass, vec3(item(in, "lever", w + ".inertia"), w + ".inertia.lever"),
                    pinocchio::Symmetric3(mat3(item(in, "inertia", w + ".inertia"),
                                               w + ".inertia.inertia")));
    const auto jid = model.addJoint(static_cast<pinocchio::JointIndex>(parent), jm, M, name);
    model.appendBodyToJoint(jid, Y, SE3::Identity());
    // appendBodyToJoint adds Y onto the zero inertia created by addJoint, which can round the
    // lever by one ulp (m * (1/m) != 1); the spec holds the model's final inertia: use it as is.
    model.inertias[jid] = Y;
    ++k;
  }
  if (k == 0)
    spec_error(top, "no joints");

  // Pinocchio silently computes wrong results for non depth-first orders: verify.
  for (pinocchio::JointIndex i = 1; i < static_cast<pinocchio::JointIndex>(model.njoints); ++i)
  {
    const auto & sub = model.subtrees[i];
    for (size_t a = 0; a < sub.size(); ++a)
      if (sub[a] != i + a)
        spec_error("joints", "joint '" + model.names[i] + "' does not have its subtree right after it"
                                 " (depth-first order required)");
  }

  if (model.nq != model.nv)
    spec_error(top, "nq != nv: only Euclidean (1-DoF prismatic/revolute) joints are supported");

  const std::vector<double> g = floats(item(spec, "gravity", top), 6, "spec.gravity");
  model.gravity = pinocchio::Motion(Eigen::Vector3d(g[0], g[1], g[2]), Eigen::Vector3d(g[3], g[4], g[5]));
  if (spec.contains("armature"))
  {
    const std::vector<double> a = floats(spec["armature"], static_cast<size_t>(model.nv), "spec.armature");
    model.armature = Eigen::Map<const VectorXd>(a.data(), model.nv);
  }
  if (spec.contains("nq") && nb::cast<long>(spec["nq"]) != model.nq)
    spec_error(top, "nq of the rebuilt model differs from spec['nq']");
  return model;
}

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

  // Allocation-free variant for hot Python loops: writes [q1; v1] (sensitivities=False: shape
  // (2n,)) or [[q1, dq1/dv0]; [v1, dv1/dv0]] (True: shape (2n, n+1), C order) into `out`, which
  // the caller allocates once (and keeps views of). Returns out.
  nb::object shoot_into(const CRef & q0, const CRef & v0, const CRef & tau, double duration,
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

  nb::tuple trajectory(const CRef & q0, const CRef & v0, const CRef & tau, double duration,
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

  // Centre of mass and body points at k configurations (Q: k x nq, the system's coordinates):
  // C (k x 3) the world centre of mass (pinocchio::centerOfMass, which also places every
  // joint), P (k x 3p) the world positions of points (p x 4 rows joint, x, y, z, as in samples).
  // A gait's waypoint geometry in one call (pinospine.kernel.PythonKernel.com_and_points is the
  // reference loop).
  nb::tuple com_and_points(const RowMatrixXd & Q, const RowMatrixXd & points)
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

  // Diagnostic: the same shoots timed inside C++ (no Python between calls). Returns the median
  // over batches of (wall us, thread-CPU us) per shoot.
  nb::tuple time_shoot(const CRef & q0, const CRef & v0, const CRef & tau, double duration,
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

  // --- direct access to the rebuilt model's dynamics (tests / debugging) ---
  VectorXd aba(const CRef & q, const CRef & v, const CRef & tau, bool world)
  {
    check_len(q, "q"), check_len(v, "v"), check_len(tau, "tau");
    nb::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    return pinocchio::aba(model_, data_, q, v, tau,
                          world ? pinocchio::Convention::WORLD : pinocchio::Convention::LOCAL);
  }

  MatrixXd crba(const CRef & q, bool world)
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

  nb::tuple aba_derivatives(const CRef & q, const CRef & v, const CRef & tau)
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
  std::mutex mutex_;
};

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

NB_MODULE(_kernel, m)
{
  m.doc() = "pinospine compiled phase kernel (fixed-step explicit RK over libpinocchio)";
  m.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
  m.attr("SPEC_FORMAT") = kSpecFormat;
#ifdef PINOSPINE_KERNEL_CXX_FLAGS
  m.attr("CXX_FLAGS") = PINOSPINE_KERNEL_CXX_FLAGS;
#else
  m.attr("CXX_FLAGS") = "";
#endif
#ifdef __VERSION__
  m.attr("COMPILER") = __VERSION__;
#endif
  {
    std::ostringstream os;
    os << EIGEN_WORLD_VERSION << "." << EIGEN_MAJOR_VERSION << "." << EIGEN_MINOR_VERSION;
    m.attr("EIGEN_VERSION") = os.str();
  }

  m.def("nearest_rows", &nearest_rows, "F"_a, "norms"_a, "x"_a, "k"_a,
        "The k rows of F nearest to x (squared distance), as pinospine.fixed_points._Bank.nearest "
        "ranks them; returns (indices, squared distances), nearest first.");

  nb::class_<System>(m, "System")
    .def(nb::init<nb::dict, const MatrixXd &, const VectorXd &, const VectorXd &>(), "spec"_a,
         "A"_a, "b"_a, "c"_a,
         "Rebuild the model from a pinospine.kernel_spec.model_spec dict and bind a Butcher "
         "tableau (A strictly lower triangular s x s, b (s,), c (s,)).")
    .def_prop_ro("n", &System::n)
    .def_prop_ro("stages", &System::stages)
    .def_prop_ro("A", &System::A)
    .def_prop_ro("b", &System::b)
    .def_prop_ro("c", &System::c)
    .def("shoot", &System::shoot, "q0"_a, "v0"_a, "tau"_a, "duration"_a, "n_steps"_a,
         "sensitivities"_a = true,
         "Integrate n_steps fixed RK steps of size duration/n_steps. Returns (q1, v1, dq1_dv0, "
         "dv1_dv0); the last two are None when sensitivities is False.")
    .def("shoot_into", &System::shoot_into, "q0"_a, "v0"_a, "tau"_a, "duration"_a, "n_steps"_a,
         "sensitivities"_a, "out"_a,
         "Like shoot, without allocating: writes [q1; v1] (shape (2n,)) or, with sensitivities, "
         "[[q1, dq1/dv0], [v1, dv1/dv0]] (shape (2n, n+1), C order) into out and returns it.")
    .def("newton", &System::newton, "q0"_a, "target"_a, "tau"_a, "duration"_a, "n_steps"_a, "v0"_a,
         "tol"_a, "max_iter"_a, "max_backtracks"_a, "probe"_a, "contraction"_a, "jacobian0"_a = nb::none(),
         "Chord Newton with Broyden updates on q1(v0) = target (pinospine.fixed_points.newton). "
         "Returns (v, converged, residual, iterations, reason, q1, v1, shots, jacobian, "
         "jacobian_residual, Q, V, working matrix), Q and V the last shot's states on its grid.")
    .def("trajectory", &System::trajectory, "q0"_a, "v0"_a, "tau"_a, "duration"_a, "n_steps"_a,
         "Same integration without sensitivities; returns (t, Q, V) with n_steps + 1 rows.")
    .def("samples", &System::samples, "Q"_a, "V"_a, "tau"_a, "points"_a, "force_joint"_a,
         "Along states Q, V (k x n): world positions P and linear velocities Pd (k x 3p) of points "
         "(p x 4 rows: joint, local x, y, z) and, for force_joint >= 1, the spatial force through "
         "that joint under ABA accelerations, world-aligned (k x 6; else None). Returns (P, Pd, F).")
    .def("com_and_points", &System::com_and_points, "Q"_a, "points"_a,
         "Centre of mass (k x 3) and world positions of body points (k x 3p; rows joint, x, y, z) "
         "at configurations Q (k x nq). Returns (C, P).")
    .def("jumps", &System::jumps, "Qt"_a, "Vb"_a, "Va"_a, "foot"_a, "P"_a, "JC"_a, "points"_a,
         "Everything a gait reads at k velocity jumps (pinospine.models.QuadrupedModel._jump, row "
         "by row): returns (X impulses, H mid-flight momentum change, Vf stance-foot velocities "
         "before/after, E kinetic energies before/after, W work of each impulse).")
    .def("aba", &System::aba, "q"_a, "v"_a, "tau"_a, "world"_a = false,
         "pinocchio::aba on the rebuilt model (Convention LOCAL like pin.aba, or WORLD).")
    .def("crba", &System::crba, "q"_a, "world"_a = false,
         "Symmetrised joint-space inertia matrix (pinocchio::crba, LOCAL like pin.crba).")
    .def("aba_derivatives", &System::aba_derivatives, "q"_a, "v"_a, "tau"_a,
         "Returns (ddq, ddq_dq, ddq_dv, Minv) from computeABADerivatives.")
    .def("model_info", &System::model_info)
    .def("_time_shoot", &System::time_shoot, "q0"_a, "v0"_a, "tau"_a, "duration"_a, "n_steps"_a,
         "sensitivities"_a, "batches"_a, "calls"_a,
         "Diagnostic: (wall, thread-CPU) median us per shoot timed in C++ (batches x calls).")
    .def("__getstate__",
         [](const System & s) { return nb::make_tuple(s.spec(), s.A(), s.b(), s.c()); })
    .def("__setstate__", [](System & s, const nb::tuple & st) {
      new (&s) System(nb::cast<nb::dict>(st[0]), nb::cast<MatrixXd>(st[1]),
                      nb::cast<VectorXd>(st[2]), nb::cast<VectorXd>(st[3]));
    });
}
