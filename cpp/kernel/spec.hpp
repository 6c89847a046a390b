// pinospine._kernel -- reading the model spec (construction time only)
// One translation unit: cpp/phase_kernel.cpp includes every part, in order, so the compiler
// sees (and inlines) the kernel as a whole.
#pragma once

namespace
{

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


} // namespace
