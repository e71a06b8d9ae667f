#include "config/model_config.hpp"

#include <Eigen/Eigenvalues>

#include "config/parameters.hpp"

namespace cr10::config {
namespace {

using control::Cr10Model;
using control::kJoints;
using control::Mat3;
using control::Vec3;
using control::Vec6;

constexpr double kAngleBoundRad = 6.2832;  // one turn, rounded up
constexpr Range kAngle{-kAngleBoundRad, kAngleBoundRad};
constexpr Range kLength{-2.0, 2.0};  // the CR10 reaches 1.3 m; anything larger is a typo
constexpr Range kMass{1e-4, 100.0};
constexpr Range kInertiaDiagonal{0.0, 10.0};
constexpr Range kInertiaProduct{-10.0, 10.0};
// The tuning parameters (limits, TCP cap, gravity) are declared in parameters.cpp; these bound the
// geometry and inertials, which are data rather than settings.

void check_name(const YamlReader& entry, const std::string& expected) {
  if (entry.has("name")) {
    const std::string name = entry.get_string("name");
    if (name != expected) {
      entry.fail("'" + name + "' is not in chain order here, expected '" + expected + "'", "name");
    }
  }
}

control::JointOrigin read_joint(const YamlReader& entry, int index) {
  check_name(entry, "joint" + std::to_string(index + 1));
  control::JointOrigin j;
  j.xyz_m = entry.get_vector<3>("xyz_m", kLength);
  j.rpy_rad = entry.get_vector<3>("rpy_rad", kAngle);
  if (entry.has("axis")) {
    const Vec3 axis = entry.get_vector<3>("axis", {-1.0, 1.0});
    if (axis != Vec3::UnitZ()) {
      entry.fail("only [0, 0, 1] is supported (the joint axis is the local z axis)", "axis");
    }
  }
  entry.finish();
  return j;
}

control::LinkInertial read_link(const YamlReader& entry, int index) {
  check_name(entry, "Link" + std::to_string(index + 1));
  control::LinkInertial l;
  l.mass_kg = entry.get_double("mass_kg", kMass);
  l.com_m = entry.get_vector<3>("com_m", kLength);
  const YamlReader in = entry.map("inertia_kgm2");
  const double ixx = in.get_double("ixx", kInertiaDiagonal);
  const double ixy = in.get_double("ixy", kInertiaProduct);
  const double ixz = in.get_double("ixz", kInertiaProduct);
  const double iyy = in.get_double("iyy", kInertiaDiagonal);
  const double iyz = in.get_double("iyz", kInertiaProduct);
  const double izz = in.get_double("izz", kInertiaDiagonal);
  in.finish();
  l.inertia_kgm2 << ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz;
  // A physical inertia tensor is positive definite and its principal moments obey the triangle
  // inequality.
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(l.inertia_kgm2, Eigen::EigenvaluesOnly);
  const Vec3 m = eig.eigenvalues();
  const double tol = 1e-12 * m.cwiseAbs().maxCoeff();
  if (!(m.minCoeff() > 0.0) || m[0] + m[1] < m[2] - tol) {
    in.fail("not a physical inertia tensor (principal moments " + format_number(m[0]) + ", " +
            format_number(m[1]) + ", " + format_number(m[2]) + ")");
  }
  entry.finish();
  return l;
}

void read_limits(const YamlReader& limits, Cr10Model& model) {
  control::JointLimits& out = model.limits;
  if (limits.has("position_limits")) {
    const YamlReader pos = limits.child("position_limits");
    if (pos.is_scalar()) {
      const std::string variant = limits.get_choice("position_limits", {"v4", "v3"});
      const control::JointLimits l = control::cr10_position_limits(
          variant == "v3" ? control::LimitVariant::kOriginalV3 : control::LimitVariant::kWidenedV4);
      out.q_min_rad = l.q_min_rad;
      out.q_max_rad = l.q_max_rad;
    } else if (pos.is_map()) {
      out.q_min_rad = pos.get_vector<kJoints>("q_min_rad", kAngle);
      out.q_max_rad = pos.get_vector<kJoints>("q_max_rad", kAngle);
      for (int i = 0; i < kJoints; ++i) {
        if (!(out.q_min_rad[i] < out.q_max_rad[i])) {
          pos.fail("joint" + std::to_string(i + 1) + ": q_min_rad " +
                   format_number(out.q_min_rad[i]) + " is not below q_max_rad " +
                   format_number(out.q_max_rad[i]));
        }
      }
      pos.finish();
    } else {
      pos.fail("expected v4, v3 or a map {q_min_rad, q_max_rad}");
    }
  }
  read_parameters(limits, model_section("model.limits"), model);
  limits.finish();
}

}  // namespace

control::Cr10Model load_model(const YamlReader& section) {
  if (!section.is_map()) {
    section.fail("expected a map");
  }
  Cr10Model model = control::default_cr10_model();
  for (const Section<Cr10Model>& s : model_sections()) {
    apply_defaults(s, model);
  }
  if (section.has("joints")) {
    const YamlReader joints = section.sequence("joints", kJoints);
    for (int i = 0; i < kJoints; ++i) {
      const YamlReader entry = joints.at(static_cast<std::size_t>(i));
      if (!entry.is_map()) {
        entry.fail("expected a map {xyz_m, rpy_rad}");
      }
      model.joints[static_cast<std::size_t>(i)] = read_joint(entry, i);
    }
  }
  if (section.has("links")) {
    const YamlReader links = section.sequence("links", kJoints);
    for (int i = 0; i < kJoints; ++i) {
      const YamlReader entry = links.at(static_cast<std::size_t>(i));
      if (!entry.is_map()) {
        entry.fail("expected a map {mass_kg, com_m, inertia_kgm2}");
      }
      model.links[static_cast<std::size_t>(i)] = read_link(entry, i);
    }
  }
  if (const auto limits = section.optional_map("limits")) {
    read_limits(*limits, model);
  }
  read_parameters(section, model_section("model"), model);
  if (const auto tool = section.optional_map("tool_offset")) {
    const Vec3 xyz = tool->get_vector<3>("xyz_m", {-1.0, 1.0});
    const Vec3 rpy = tool->get_vector<3>("rpy_rad", kAngle);
    tool->finish();
    model.tool_offset = control::Pose::Identity();
    model.tool_offset.linear() = control::rpy_to_rotation(rpy);
    model.tool_offset.translation() = xyz;
  }
  section.finish();
  model.prepare();
  return model;
}

control::Cr10Model load_model(const YAML::Node& section, const std::string& path) {
  return load_model(YamlReader(section, path));
}

control::Cr10Model load_model_file(const std::string& file_path) {
  const YamlReader root = YamlReader::from_file(file_path);
  if (!root.is_map()) {
    root.fail("expected a map with the key 'model'");
  }
  const Cr10Model model = load_model(root.map("model"));
  root.finish();
  return model;
}

}  // namespace cr10::config
