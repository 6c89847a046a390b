// pinospine._kernel -- includes, aliases, results handed to numpy
// One translation unit: cpp/phase_kernel.cpp includes every part, in order, so the compiler
// sees (and inlines) the kernel as a whole.
#pragma once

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
#include <pinocchio/algorithm/centroidal-derivatives.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/energy.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/kinematics-derivatives.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>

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

} // namespace
