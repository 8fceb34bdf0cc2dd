// Writing a kinematics::Model as mmc's model files: a URDF (plain text, no urdfdom needed), the model sidecar TOML
// (locked coordinates, defaults, scale groups, exact couplings) and a marker-set TOML, the way
// models/rajagopal_neck was generated from an OpenSim model (see its README).
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/io/atomic_file.hpp>
#include <mmc/io/model_files.hpp>
#include <mmc/io/toml.hpp>
#include <mmc/kinematics/model.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace mmc::io {

/// A body's inertial data for the URDF: mass (kg), mass centre (m, in the body frame before any origin move) and
/// inertia about the mass centre in body axes (kg m^2: Ixx Iyy Izz Ixy Ixz Iyz, OpenSim's order).
struct BodyInertial {
  double mass = 0.0;
  Eigen::Vector3d mass_center = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 6, 1> inertia = Eigen::Matrix<double, 6, 1>::Zero();
};

/// A URDF <mimic> standing for a function URDF cannot express: the least-squares line through the function over
/// the driving coordinate's range, and how far the line is from the function there.
struct MimicFit {
  std::string joint;        ///< URDF joint
  std::string coordinate;   ///< the driving coordinate (its URDF joint has the same name)
  std::string kind;         ///< the exact function's kind (AxisFunction::kindName)
  double multiplier = 1.0, offset = 0.0;
  double max_error = 0.0;   ///< over the range (rad or m)
  bool rotation = true;
};

/// A body whose URDF link origin is not its own origin: URDF has no child-side joint placement, so the link origin
/// is the joint centre (Joint::child_from_joint.t, body frame), axes unchanged; its markers, mass centre and child
/// joint placements are re-expressed by `shift`.
struct MovedOrigin {
  std::string body;
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();
};

/// What urdfFromModel() makes of a model: the three files' contents and what a reader of the URDF alone misses.
struct UrdfExport {
  std::string name;
  std::string urdf;            ///< the URDF document (without the sidecar's couplings: linear mimics)
  ModelConfig config;          ///< the sidecar: locked, defaults, scale groups (one per body), couplings
  MarkerSet markers;           ///< the model's markers, re-expressed on moved bodies
  std::vector<MimicFit> mimics;          ///< every mimic whose exact function is not linear (exact in couplings)
  std::vector<MovedOrigin> moved;        ///< bodies whose link origin moved
  std::vector<std::string> notes;        ///< other things the URDF or the sidecar cannot hold
  int links = 0, joints = 0, massless_links = 0, mimic_joints = 0;
};

namespace detail::urdf_writer {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Tf = kinematics::Transform<double>;
using Fn = kinematics::AxisFunction<double>;

/// The shortest decimal that reads back as the same double, always with a '.' or an exponent (io/toml.hpp); no -0.
inline std::string number(double v) { return tomlNumber(v == 0.0 ? 0.0 : v); }

inline std::string numbers(const Vec3& v) { return number(v.x()) + " " + number(v.y()) + " " + number(v.z()); }

inline std::string xmlEscaped(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c;
    }
  }
  return out;
}

inline std::string tomlArray(const std::vector<double>& v) {
  std::string out = "[";
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + number(v[i]);
  return out + "]";
}

inline std::string tomlStrings(const std::vector<std::string>& v) {
  std::string out = "[";
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + tomlString(v[i]);
  return out + "]";
}

/// URDF's rpy (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix; exactly 0 0 0 for the identity.
inline Vec3 rpy(const Mat3& R) {
  if (R == Mat3::Identity()) return Vec3::Zero();
  const double s = std::max(-1.0, std::min(1.0, -R(2, 0)));
  const double pitch = std::asin(s);
  if (std::abs(R(2, 0)) > 1.0 - 1e-12) {  // gimbal lock: roll and yaw about the same axis; put it all in yaw
    const double yaw = std::atan2(-R(0, 1), R(1, 1));
    return Vec3(0.0, R(2, 0) < 0 ? M_PI / 2 : -M_PI / 2, yaw);
  }
  return Vec3(std::atan2(R(2, 1), R(2, 2)), pitch, std::atan2(R(1, 0), R(0, 0)));
}

/// One transform axis of a joint in URDF chain order (translations first, then rotations 1-3).
struct Step {
  bool rotation = true;
  Vec3 axis = Vec3::UnitZ();
  int coordinate = -1;
  Fn function = Fn::constant(0.0);
  std::string slot;  ///< trans1..3, rot1..3; "" for a revolute / prismatic joint
};

inline std::vector<Step> steps(const kinematics::Joint<double>& j) {
  std::vector<Step> out;
  using kinematics::JointType;
  if (j.type == JointType::Revolute || j.type == JointType::Prismatic) {
    out.push_back({j.type == JointType::Revolute, j.axis, j.coordinate, j.motion_function, ""});
  } else if (j.isCustom()) {
    for (int k = 0; k < 3; ++k)
      out.push_back({false, j.translations[k].axis, j.translations[k].coordinate, j.translations[k].function,
                     "trans" + std::to_string(k + 1)});
    for (int k = 0; k < 3; ++k)
      out.push_back({true, j.rotations[k].axis, j.rotations[k].coordinate, j.rotations[k].function,
                     "rot" + std::to_string(k + 1)});
  }
  for (Step& s : out)
    if (s.coordinate < 0 || s.function.kind == Fn::Kind::Constant) {
      s.function = Fn::constant(s.function.evaluate(0.0));
      s.coordinate = -1;
    }
  return out;
}

inline Tf elementary(bool rotation, const Vec3& axis, double value) {
  Tf t;
  if (rotation)
    t.R = kinematics::axisAngleRotation<double>(axis, value);
  else
    t.t = axis * value;
  return t;
}

inline bool unitSlope(const Fn& f) {
  return f.kind == Fn::Kind::Linear && (f.slope == 1.0 || f.slope == -1.0);
}

/// The range a coupled function is fitted over: the coordinate's, clipped to +-pi (rotations) or +-1 m.
inline std::pair<double, double> fitRange(const kinematics::Coordinate<double>& c) {
  const double bound = c.rotational ? M_PI : 1.0;
  double lo = std::max(c.lower, -bound), hi = std::min(c.upper, bound);
  if (!(lo < hi)) lo = hi = std::max(-bound, std::min(bound, c.lower));
  return {lo, hi};
}

/// The least-squares line of f over [lo, hi] (1001 samples): through the origin when the range holds 0 and
/// f(0) = 0 (the model's zero pose stays exact, models/rajagopal_neck's choice), else with a free intercept.
inline MimicFit fitLine(const Fn& f, double lo, double hi) {
  MimicFit fit;
  if (f.kind == Fn::Kind::Linear) {
    fit.multiplier = f.slope;
    fit.offset = f.offset;
    return fit;
  }
  const int n = hi > lo ? 1001 : 1;
  std::vector<double> q(n), v(n);
  for (int i = 0; i < n; ++i) {
    q[i] = n == 1 ? lo : lo + (hi - lo) * i / (n - 1);
    v[i] = f.evaluate(q[i]);
  }
  const bool through_origin = lo <= 0.0 && hi >= 0.0 && std::abs(f.evaluate(0.0)) <= 1e-12;
  if (n == 1) {
    fit.multiplier = 0.0;
    fit.offset = v[0];
  } else if (through_origin) {
    double qq = 0, qv = 0;
    for (int i = 0; i < n; ++i) qq += q[i] * q[i], qv += q[i] * v[i];
    fit.multiplier = qq > 0 ? qv / qq : 0.0;
    fit.offset = 0.0;
  } else {
    double mq = 0, mv = 0;
    for (int i = 0; i < n; ++i) mq += q[i] / n, mv += v[i] / n;
    double qq = 0, qv = 0;
    for (int i = 0; i < n; ++i) qq += (q[i] - mq) * (q[i] - mq), qv += (q[i] - mq) * (v[i] - mv);
    fit.multiplier = qq > 0 ? qv / qq : 0.0;
    fit.offset = mv - fit.multiplier * mq;
  }
  for (int i = 0; i < n; ++i)
    fit.max_error = std::max(fit.max_error, std::abs(fit.multiplier * q[i] + fit.offset - v[i]));
  return fit;
}

}  // namespace detail::urdf_writer

/// A Model<double> as URDF + sidecar + marker set, following models/rajagopal_neck's conventions:
/// - the root link `ground` is the model's world (for readOsim's models: mmc's Z-up world); every body becomes a link
///   with an <inertial> from `inertials` (same index as the bodies; empty: mass 0), its frame the body's frame, except
///   that where the joint has a child placement with a translation (OpenSim's child offset p_BM) the link origin is
///   the joint centre (UrdfExport::moved): markers, mass centre and child joints on it are re-expressed (x - p_BM);
/// - a joint becomes a chain of URDF joints, one per moving axis, in the model's order (translations, then rotations
///   1-3, body-fixed) through massless links `<urdf joint>_link` (no <inertial>): the first carries the parent
///   placement in its origin, the last the child placement's rotation R_MB in its origin with its axis R_BM a
///   (Motion(a, q) [R_MB, 0] = [R_MB, 0] Motion(R_BM a, q)); constant axes fold into the next origin; a joint
///   without moving axes is one fixed joint named after it;
/// - each coordinate is one URDF joint named after it (its first axis with slope +-1: an offset folds into the
///   origin, slope -1 negates the axis), limits from its range (revolute without a finite range: continuous;
///   prismatic: +-1000 m, noted); every other axis it drives is a <mimic> named `<coordinate>_<slot>`
///   (slot trans1..3 / rot1..3; `<joint>` for a revolute or prismatic mmc joint): exact for linear functions, the
///   least-squares line otherwise (fitLine) with the exact function in the sidecar's [couplings.<joint>]; a
///   coordinate whose axes are all non-linear gets a joint that URDF moves by q and the sidecar by its function;
/// - sidecar: locked coordinates, defaults that differ from loadUrdf's (0 clamped into the range), one scale group
///   per body named after it (massless links in none), couplings. Names must be unique among links and joints.
/// Throws mmc::Error when the model cannot be written (a coordinate the tree does not use is noted, not an error).
inline UrdfExport urdfFromModel(const kinematics::Model<double>& model, const std::vector<BodyInertial>& inertials,
                                const std::string& name) {
  using namespace detail::urdf_writer;
  using kinematics::JointType;
  const char* where = "urdfFromModel";
  check(!name.empty(), where, "the model needs a name");
  check(inertials.empty() || static_cast<int>(inertials.size()) == model.numBodies(), where, inertials.size(),
        " inertials for ", model.numBodies(), " bodies");
  UrdfExport out;
  out.name = name;
  out.config.name = name;
  out.config.urdf_path = name + ".urdf";
  out.markers.name = name;
  out.markers.model = name;

  // Names: links (bodies first, then the world and massless links) and joints (coordinates reserved first).
  std::set<std::string> link_names, joint_names;
  const std::string world = "ground";
  for (int b = 0; b < model.numBodies(); ++b) {
    check(model.bodyName(b) != world, where, "a body is named '", world, "' (the URDF's root link)");
    link_names.insert(model.bodyName(b));
  }
  link_names.insert(world);
  for (const auto& c : model.coordinates()) joint_names.insert(c.name);
  auto unique = [](std::set<std::string>& used, const std::string& wanted) {
    std::string n = wanted;
    for (int k = 2; used.count(n); ++k) n = wanted + "_" + std::to_string(k);
    used.insert(n);
    return n;
  };

  // Every body's steps; the primary step of each coordinate (first with slope +-1, else its first).
  std::vector<std::vector<Step>> all_steps(model.numBodies());
  std::vector<std::pair<int, int>> primary(model.numCoordinates(), {-1, -1}), first(model.numCoordinates(), {-1, -1});
  for (int b = 0; b < model.numBodies(); ++b) {
    all_steps[b] = steps(model.joint(b));
    for (int k = 0; k < static_cast<int>(all_steps[b].size()); ++k) {
      const Step& s = all_steps[b][k];
      if (s.coordinate < 0) continue;
      if (first[s.coordinate].first < 0) first[s.coordinate] = {b, k};
      if (primary[s.coordinate].first < 0 && unitSlope(s.function)) primary[s.coordinate] = {b, k};
    }
  }
  for (int c = 0; c < model.numCoordinates(); ++c) {
    if (primary[c].first < 0) primary[c] = first[c];
    if (primary[c].first < 0)
      out.notes.push_back(str("coordinate '", model.coordinate(c).name, "' moves no joint: it is not in the URDF"));
  }

  std::ostringstream links, joints;
  auto shiftOf = [&](int b) { return b < 0 ? Vec3(Vec3::Zero()) : Vec3(model.joint(b).child_from_joint.t); };
  auto linkOf = [&](int b) { return b < 0 ? world : model.bodyName(b); };
  auto writeOrigin = [&](const Tf& T) {
    joints << "    <origin xyz=\"" << numbers(T.t) << "\" rpy=\"" << numbers(rpy(T.R)) << "\"/>\n";
  };
  for (int b = 0; b < model.numBodies(); ++b) {
    const kinematics::Joint<double>& j = model.joint(b);
    const Vec3 shift = shiftOf(b);
    if (shift != Vec3::Zero()) out.moved.push_back({model.bodyName(b), shift});
    // The body's link.
    const BodyInertial inertial = inertials.empty() ? BodyInertial() : inertials[b];
    const auto& I = inertial.inertia;
    links << "  <link name=\"" << xmlEscaped(model.bodyName(b)) << "\">\n    <inertial>\n      <origin xyz=\""
          << numbers(inertial.mass_center - shift) << "\" rpy=\"0.0 0.0 0.0\"/>\n      <mass value=\""
          << number(inertial.mass) << "\"/>\n      <inertia ixx=\"" << number(I[0]) << "\" ixy=\"" << number(I[3])
          << "\" ixz=\"" << number(I[4]) << "\" iyy=\"" << number(I[1]) << "\" iyz=\"" << number(I[5])
          << "\" izz=\"" << number(I[2]) << "\"/>\n    </inertial>\n  </link>\n";
    ++out.links;
    out.config.scale_groups.push_back({model.bodyName(b), {model.bodyName(b)}});

    // The chain: constant axes fold into the pending transform; each moving axis is one URDF joint.
    Tf placement = j.parent_from_joint;
    placement.t -= shiftOf(j.parent);
    Tf child_rotation;  // [R_MB, 0]
    child_rotation.R = j.child_from_joint.R.transpose();
    struct Item {
      Tf origin;
      Step step;
      bool own = false;  ///< the coordinate's own joint (else a mimic)
    };
    std::vector<Item> items;
    // Translations commute and come first: their constant parts (constant axes, offsets of the coordinate's own
    // joint, the value of a coupled function at the reference pose) go into the first joint's placement, which
    // scales with the parent body as OpenSim scales them; the joints move by the rest.
    std::vector<Step> chain = all_steps[b];
    Vec3 constant_translation = Vec3::Zero();
    for (int k = 0; k < static_cast<int>(chain.size()); ++k) {
      Step& s = chain[k];
      if (s.rotation) continue;
      double constant = 0.0;
      if (s.coordinate < 0) {
        constant = s.function.offset;
      } else if (primary[s.coordinate] == std::make_pair(b, k) && unitSlope(s.function)) {
        constant = s.function.offset;
        s.function = Fn::linear(s.function.slope, 0.0);
      } else {
        const auto& c = model.coordinate(s.coordinate);
        constant = s.function.evaluate(std::min(std::max(0.0, c.lower), c.upper));
        s.function = s.function.affine(1.0, -constant);
      }
      constant_translation += s.axis * constant;
    }
    Tf pending = placement;
    pending.t += placement.R * constant_translation;
    for (int k = 0; k < static_cast<int>(chain.size()); ++k) {
      const Step& s = chain[k];
      if (s.coordinate < 0) {
        if (s.rotation && s.function.offset != 0.0) pending = pending * elementary(true, s.axis, s.function.offset);
        continue;
      }
      Item item{pending, s, primary[s.coordinate] == std::make_pair(b, k)};
      if (item.own && unitSlope(s.function)) {  // the coordinate's own joint: identity motion
        if (s.function.offset != 0.0) item.origin = item.origin * elementary(s.rotation, s.axis, s.function.offset);
        item.step.axis = s.axis * s.function.slope;
        item.step.function = Fn::identity();
      }
      items.push_back(item);
      pending = Tf();
    }
    pending = pending * child_rotation;
    bool trailing_fixed = false;
    if (!items.empty()) {
      Item& last = items.back();
      if (pending.t == Vec3::Zero() || !last.step.rotation) {
        last.origin = last.origin * pending;
        last.step.axis = pending.R.transpose() * last.step.axis;
      } else {
        trailing_fixed = true;  // a revolute axis followed by a constant translation (not in OpenSim's order)
      }
    }
    std::string parent_link = linkOf(j.parent);
    for (std::size_t i = 0; i < items.size(); ++i) {
      const Item& item = items[i];
      const Step& s = item.step;
      const bool is_last = i + 1 == items.size() && !trailing_fixed;
      const kinematics::Coordinate<double>& c = model.coordinate(s.coordinate);
      const bool own = item.own;
      std::string joint_name;
      if (own) {
        joint_name = c.name;
      } else if (s.slot.empty()) {
        joint_name = unique(joint_names, j.name);
      } else {
        // On the joint that carries the coordinate's own axis: <coordinate>_<slot> (knee_angle_r_rot2); elsewhere
        // (a coupled patella): <joint>_<slot>.
        const bool same_joint = primary[s.coordinate].first == b;
        joint_name = unique(joint_names, (same_joint ? c.name : j.name) + "_" + s.slot);
      }
      const std::string child_link = is_last ? model.bodyName(b) : unique(link_names, joint_name + "_link");
      if (!is_last) {
        links << "  <link name=\"" << xmlEscaped(child_link) << "\"/>\n";
        ++out.links;
        ++out.massless_links;
      }
      // Limits and the mimic.
      std::string type = s.rotation ? "revolute" : "prismatic";
      double lower = c.lower, upper = c.upper;
      bool mimic = false;
      MimicFit fit;
      if (!own) {
        mimic = true;
        const auto [lo, hi] = fitRange(c);
        fit = fitLine(s.function, lo, hi);
        fit.joint = joint_name;
        fit.coordinate = c.name;
        fit.kind = Fn::kindName(s.function.kind);
        fit.rotation = s.rotation;
        const double a = fit.multiplier * lo + fit.offset, z = fit.multiplier * hi + fit.offset;
        lower = std::min(a, z);
        upper = std::max(a, z);
        if (s.function.kind != Fn::Kind::Linear) {
          out.mimics.push_back(fit);
          out.config.couplings.push_back({joint_name, c.name, s.function});
        }
        ++out.mimic_joints;
      } else if (!s.function.isIdentity()) {
        out.config.couplings.push_back({joint_name, c.name, s.function});
        out.notes.push_back(str("joint '", joint_name, "': coordinate '", c.name, "' drives its axes only through ",
                                Fn::kindName(s.function.kind),
                                " functions: URDF moves this joint by the coordinate, the sidecar by the function"));
      }
      if (!(std::isfinite(lower) && std::isfinite(upper))) {
        if (s.rotation) {
          type = "continuous";
        } else {
          lower = std::isfinite(lower) ? lower : -1000.0;
          upper = std::isfinite(upper) ? upper : 1000.0;
          out.notes.push_back(str("joint '", joint_name, "': coordinate '", c.name,
                                  "' has no finite range; URDF needs one for a prismatic joint: written as [",
                                  number(lower), ", ", number(upper), "] m"));
        }
      }
      joints << "  <joint name=\"" << xmlEscaped(joint_name) << "\" type=\"" << type << "\">\n    <parent link=\""
             << xmlEscaped(parent_link) << "\"/>\n    <child link=\"" << xmlEscaped(child_link) << "\"/>\n";
      writeOrigin(item.origin);
      joints << "    <axis xyz=\"" << numbers(s.axis.normalized()) << "\"/>\n";
      if (type != "continuous")
        joints << "    <limit lower=\"" << number(lower) << "\" upper=\"" << number(upper)
               << "\" effort=\"1000.0\" velocity=\"100.0\"/>\n";
      if (mimic)
        joints << "    <mimic joint=\"" << xmlEscaped(c.name) << "\" multiplier=\"" << number(fit.multiplier)
               << "\" offset=\"" << number(fit.offset) << "\"/>\n";
      joints << "  </joint>\n";
      ++out.joints;
      parent_link = child_link;
    }
    if (items.empty() || trailing_fixed) {
      const std::string joint_name = unique(joint_names, items.empty() ? j.name : j.name + "_child");
      joints << "  <joint name=\"" << xmlEscaped(joint_name) << "\" type=\"fixed\">\n    <parent link=\""
             << xmlEscaped(parent_link) << "\"/>\n    <child link=\"" << xmlEscaped(model.bodyName(b)) << "\"/>\n";
      writeOrigin(pending);
      joints << "  </joint>\n";
      ++out.joints;
    }
  }
  ++out.links;  // the world link

  std::ostringstream doc;
  doc << "<?xml version=\"1.0\"?>\n<robot name=\"" << xmlEscaped(name) << "\">\n  <link name=\"" << world
      << "\"/>\n"
      << links.str() << joints.str() << "</robot>\n";
  out.urdf = doc.str();

  // Sidecar: locks and defaults.
  for (const auto& c : model.coordinates()) {
    if (c.locked) out.config.locked.push_back(c.name);
    const double urdf_default = std::min(std::max(0.0, c.lower), c.upper);
    if (c.default_value != urdf_default) out.config.defaults[c.name] = c.default_value;
  }
  // Markers on their bodies, re-expressed where the origin moved.
  for (const auto& m : model.markers())
    out.markers.markers.push_back({m.name, model.bodyName(m.body), m.offset - shiftOf(m.body), m.kind, m.weight});
  return out;
}

/// The sidecar as TOML (readModelConfig reads it back): `comments` first, one "# " line each.
inline std::string modelConfigToml(const ModelConfig& config, const std::vector<std::string>& comments = {}) {
  using namespace detail::urdf_writer;
  using Kind = kinematics::AxisFunction<double>::Kind;
  std::ostringstream out;
  for (const std::string& line : comments) out << "# " << line << "\n";
  out << "[model]\nname = " << tomlString(config.name) << "\nurdf = "
      << tomlString(std::filesystem::path(config.urdf_path).filename().string()) << "\n";
  if (!config.source.empty()) out << "source = " << tomlString(config.source) << "\n";
  out << "\n[coordinates]\nlocked = " << tomlStrings(config.locked) << "\n\n[coordinates.default]\n";
  for (const auto& [coordinate, value] : config.defaults) out << tomlKey(coordinate) << " = " << number(value) << "\n";
  out << "\n[scale_groups]\n";
  for (const auto& [group, bodies] : config.scale_groups) out << tomlKey(group) << " = " << tomlStrings(bodies) << "\n";
  for (const Coupling& c : config.couplings) {
    out << "\n[couplings." << tomlKey(c.joint) << "]\ncoordinate = " << tomlString(c.coordinate) << "\n";
    const auto& f = c.function;
    switch (f.kind) {
      case Kind::CubicSpline:
        out << "function = "
            << (f.end == kinematics::AxisFunction<double>::SplineEnd::SimmSpline ? "\"simm_spline\"" : "\"natural_spline\"")
            << "\nx = " << tomlArray(f.x) << "\ny = " << tomlArray(f.y) << "\n";
        break;
      case Kind::PiecewiseLinear:
        out << "function = \"piecewise_linear\"\nx = " << tomlArray(f.x) << "\ny = " << tomlArray(f.y) << "\n";
        break;
      case Kind::Polynomial:
        out << "function = \"polynomial\"\ncoefficients = " << tomlArray(f.c) << "\n";
        break;
      case Kind::Linear:
      case Kind::Constant:
        out << "function = \"linear\"\nslope = " << number(f.slope) << "\noffset = " << number(f.offset) << "\n";
        break;
    }
  }
  return out.str();
}

/// A marker set as TOML (readMarkerSet reads it back): `comments` first, one "# " line each.
inline std::string markerSetToml(const MarkerSet& set, const std::vector<std::string>& comments = {}) {
  using namespace detail::urdf_writer;
  std::ostringstream out;
  for (const std::string& line : comments) out << "# " << line << "\n";
  out << "[marker_set]\nname = " << tomlString(set.name) << "\n";
  if (!set.model.empty()) out << "model = " << tomlString(set.model) << "\n";
  for (const MarkerSpec& m : set.markers)
    out << "\n[[marker]]\nname = " << tomlString(m.name) << "\nbody = " << tomlString(m.body) << "\noffset = ["
        << number(m.offset.x()) << ", " << number(m.offset.y()) << ", " << number(m.offset.z()) << "]\nkind = \""
        << kinematics::toString(m.kind) << "\"\nweight = " << number(m.weight) << "\n";
  return out.str();
}

/// The file names writeModelFiles() uses in `folder`: <name>.urdf, <name>.toml, markers_<name>.toml.
struct ModelFilePaths {
  std::string urdf, sidecar, markers;
};

inline ModelFilePaths modelFilePaths(const std::string& folder, const std::string& name) {
  const std::filesystem::path f(folder);
  return {(f / (name + ".urdf")).string(), (f / (name + ".toml")).string(),
          (f / ("markers_" + name + ".toml")).string()};
}

/// Writes the URDF, the sidecar and the marker set (each to a temporary file, then renamed) into `folder` (which
/// must exist). `comments` open the sidecar (and, as an XML comment, the URDF). The marker set is written only when
/// the model has markers (paths.markers is "" otherwise).
inline ModelFilePaths writeModelFiles(const UrdfExport& model, const std::string& folder,
                                      const std::vector<std::string>& comments = {}) {
  ModelFilePaths paths = modelFilePaths(folder, model.name);
  check(std::filesystem::is_directory(folder), folder, "not a folder (create it first)");
  std::string urdf = model.urdf;
  if (!comments.empty()) {
    std::string text;
    for (const std::string& line : comments) text += "     " + line + "\n";
    for (std::size_t at = text.find("--"); at != std::string::npos; at = text.find("--", at)) text.replace(at, 2, "- ");
    const std::size_t after_declaration = urdf.find('\n') + 1;
    urdf.insert(after_declaration, "<!--\n" + text + "-->\n");
  }
  writeFileAtomically(paths.urdf, urdf);
  writeFileAtomically(paths.sidecar, modelConfigToml(model.config, comments));
  if (model.markers.markers.empty())
    paths.markers.clear();
  else
    writeFileAtomically(paths.markers, markerSetToml(model.markers, {"Markers of " + model.name + " (" +
                                                                     std::to_string(model.markers.markers.size()) +
                                                                     "), on the bodies of " + model.name + ".urdf"}));
  return paths;
}

}  // namespace mmc::io
