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

// The parts (cpp/kernel/): common.hpp (includes, aliases), spec.hpp (reading the model spec),
// system.hpp (the System: integrator core and declarations), shooting.hpp, gradients.hpp (the stride
// gradients' calls: a fixed point, a body point's velocity, the momentum rate along directions), newton.hpp,
// outputs.hpp (samples, geometry, jumps, nearest rows), model_calls.hpp (the public model API's
// calls in thesis coordinates), debug.hpp (tests and benchmarks only).
#include "kernel/common.hpp"
#include "kernel/spec.hpp"
#include "kernel/system.hpp"
#include "kernel/shooting.hpp"
#include "kernel/gradients.hpp"
#include "kernel/newton.hpp"
#include "kernel/outputs.hpp"
#include "kernel/model_calls.hpp"
#include "kernel/debug.hpp"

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

  nb::class_<ModelCalls>(m, "ModelCalls")
    .def(nb::init<nb::dict, const MatrixXd &, const MatrixXd &, const RowMatrixXd &,
                  const Eigen::Ref<const Eigen::Matrix<long, Eigen::Dynamic, 1>> &, const MatrixXd &,
                  const MatrixXd &, const MatrixXd &, const std::vector<std::string> &>(),
         "spec"_a, "P"_a, "Pinv"_a, "feet"_a, "ankle"_a, "JC"_a, "L"_a, "JM"_a, "joints"_a,
         "pinospine.QuadrupedModel's public calls in thesis coordinates on the flight model rebuilt "
         "from spec (joint for joint): P, Pinv thesis <-> Pinocchio coordinates, feet (2 x 4) rows "
         "rear, front (joint, local x, y, z), ankle (2,) each foot's lower-leg joint, JC the stance "
         "impulse system's joint columns, L the mid-flight least-squares joint impulses on JM, the mid-flight "
         "joint columns, joints their "
         "names. A vector "
         "of another length or with a non-finite entry raises ValueError.")
    .def_prop_ro("n", &ModelCalls::n)
    .def("mass_matrix", &ModelCalls::mass_matrix, "q"_a, "P^T M(P q) P.")
    .def("flight_acceleration", &ModelCalls::flight_acceleration, "q"_a, "qd"_a, "tau"_a,
         "Pinv aba(P q, P qd, tau), tau in Pinocchio coordinates.")
    .def("stance_acceleration", &ModelCalls::stance_acceleration, "q"_a, "qd"_a, "foot"_a, "tau"_a,
         "(qdd, ground force [Fx, Fz], foot velocity [vx, vz]) with foot (0 rear, 1 front) pinned.")
    .def("com", &ModelCalls::com, "q"_a, "Centre of mass [x, z].")
    .def("feet", &ModelCalls::feet, "q"_a, "Foot points {'rear': [x, z], 'front': [x, z]}.")
    .def("kinetic_energy", &ModelCalls::kinetic_energy, "q"_a, "qd"_a, "Kinetic energy (J).")
    .def("transition_derivatives", &ModelCalls::transition_derivatives, "q"_a, "qd_before"_a, "qd_after"_a,
         "foot"_a,
         "A stance transition's impulses and their exact derivatives (pinospine.transition_derivatives): "
         "(X, d_q, d_qd_after, C, dJ), foot 0 / 1.")
    .def("transition_chain", &ModelCalls::transition_chain, "q"_a, "qd_before"_a, "qd_after"_a, "foot"_a, "dq"_a,
         "dqb"_a, "dqa"_a,
         "What the stride gradients read at a transition along W directions (dq, dqb, dqa n x W; foot 0 / 1, "
         "or -1 mid-flight): (X, dX, works, dworks, dke, ddke, dvf_before, dvf_after, vf_before), the foot "
         "entries None at mid-flight.")
    .def("body_offsets", &ModelCalls::body_offsets, "angles"_a,
         "(c, dc, f, df): the centre of mass and the feet [x, z] relative to the base point at thesis "
         "angles, and their derivatives by the angles.")
    .def("kinetic_energy_gradient", &ModelCalls::kinetic_energy_gradient, "q"_a, "qd"_a,
         "(kinetic energy (J), its gradient by q, by qd), thesis coordinates.")
    .def("transition_impulses", &ModelCalls::transition_impulses, "q"_a, "qd_before"_a, "qd_after"_a, "foot"_a,
         "(joints, force, ankle, dh), the fields of pinospine.TransitionImpulses; foot -1 mid-flight "
         "(least-squares joint impulses, None, None, the momentum change [dPx, dPz, dL] they cannot make) "
         "or 0 / 1 (dh zero).");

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
    .def("flow", &System::flow, "q0"_a, "v0"_a, "tau"_a, "duration"_a, "n_steps"_a, "grid"_a = false,
         "The RK map's exact first derivatives: returns (q1, v1, D, Q, V, G), D = d[q1; v1]/d[q0, "
         "v0, tau, h] (2n x (3n + 1), h the step); with grid, Q, V and G (each grid point's state "
         "and C-order flattened D), else None.")
    .def("fixed_point_directions", &System::fixed_point_directions, "q0"_a, "v0"_a, "tau"_a, "duration"_a,
         "n_steps"_a, "dq0"_a, "dtarget"_a, "B"_a, "dtorque"_a, "dduration"_a, "grid_steps"_a,
         "A converged fixed point's derivatives along W input directions (dq0, dtarget n x W, the torques' "
         "B dtorque with B n x k, dtorque k x W, dduration (W,)): returns (Q, V, dQ, dV, q1, v1, dq1, dv1, "
         "dv0), dQ and dV (K + 1) x nW on a grid of K = grid_steps steps "
         "(pinospine.kernel.base.Kernel.fixed_point_directions).")
    .def("point_velocity_directions", &System::point_velocity_directions, "q"_a, "v"_a, "point"_a, "dq"_a, "dv"_a,
         "The world [vx, vz] velocity of a body point (1 x 4: joint, x, y, z) at (q, v) differentiated along "
         "directions dq, dv (n x W): returns 2 x W.")
    .def("momentum_rate_directions", &System::momentum_rate_directions, "q"_a, "v"_a, "tau"_a, "dq"_a, "dv"_a,
         "dtau"_a,
         "The centroidal linear momentum rate [x, z] at (q, v, tau) differentiated along directions dq, dv, "
         "dtau (n x W): returns 2 x W.")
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
