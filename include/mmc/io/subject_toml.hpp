// The subject TOML: who was measured (sex, stature, mass), the body scales and marker offsets of a Subject, and
// optionally where each marker really was (synthetic truth) and the segment measurements drawn. A synthetic
// session's truth (DIR/<set>/truth/subject.toml), and `mmc eval --subject` for a result.
//
//   [subject]              sex ("male" / "female"), stature (m), mass (kg), model, scale_group_order, marker_order
//                          (the model's orders, which TOML tables do not keep)
//   [scale_groups]         group = [sx, sy, sz]
//   [marker_offsets]       marker = [x, y, z]  offsets in the body frame before scaling (m, as Marker::offset)
//   [marker_bodies]        marker = "body"
//   [marker_displacements] marker = [x, y, z]  the true placement minus the model's (physical, body frame, m)
//   [measurements]         name = value        ANSUR-style segment measurements (mm)
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/subject.hpp>
#include <mmc/io/atomic_file.hpp>
#include <mmc/io/toml.hpp>

#include <toml++/toml.h>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace mmc::io {

/// The contents of a subject TOML.
struct SubjectFile {
  std::string sex = "male";  ///< "male" or "female"
  double stature = 0.0;      ///< m
  double mass = 0.0;         ///< kg
  std::string model;         ///< the model file it is of (for the record)
  Subject body;              ///< scales and marker offsets, in the file's (the model's) order
  std::vector<std::string> marker_bodies;  ///< per marker of `body`, its body's name ("" unknown); may be empty
  /// Per marker of `body` (3 x markers), the true placement minus the model's (m); empty when the file has none.
  Eigen::Matrix3Xd marker_displacements;
  std::vector<std::pair<std::string, double>> measurements;  ///< name, value (mm), in writing order
};

/// The file's text (see the top of this file).
inline std::string subjectTomlString(const SubjectFile& s) {
  auto vec = [](const Eigen::Vector3d& v) {
    return "[" + tomlNumber(v.x()) + ", " + tomlNumber(v.y()) + ", " + tomlNumber(v.z()) + "]";
  };
  auto names = [&](const std::vector<std::string>& items) {
    std::string text = "[";
    for (std::size_t i = 0; i < items.size(); ++i) text += (i ? ", " : "") + tomlString(items[i]);
    return text + "]";
  };
  std::string out = "[subject]\nsex = " + tomlString(s.sex) + "\nstature = " + tomlNumber(s.stature) +
                    "\nmass = " + tomlNumber(s.mass) + "\nmodel = " + tomlString(s.model) + "\n";
  out += "scale_group_order = " + names(s.body.scale_group_names) + "\nmarker_order = " + names(s.body.marker_names) +
         "\n\n[scale_groups]\n";
  for (int g = 0; g < s.body.numScaleGroups(); ++g)
    out += tomlKey(s.body.scale_group_names[g]) + " = " + vec(s.body.group_scales.col(g)) + "\n";
  out += "\n[marker_offsets]\n";
  for (int m = 0; m < s.body.numMarkers(); ++m)
    out += tomlKey(s.body.marker_names[m]) + " = " + vec(s.body.marker_offsets.col(m)) + "\n";
  out += "\n[marker_bodies]\n";
  for (int m = 0; m < s.body.numMarkers(); ++m)
    out += tomlKey(s.body.marker_names[m]) + " = " +
           tomlString(static_cast<std::size_t>(m) < s.marker_bodies.size() ? s.marker_bodies[m] : "") + "\n";
  out += "\n[marker_displacements]\n";
  for (int m = 0; m < s.body.numMarkers() && m < s.marker_displacements.cols(); ++m)
    out += tomlKey(s.body.marker_names[m]) + " = " + vec(s.marker_displacements.col(m)) + "\n";
  out += "\n[measurements]\n";
  for (const auto& [name, value] : s.measurements) out += tomlKey(name) + " = " + tomlNumber(value) + "\n";
  return out;
}

/// Writes subjectTomlString() to `file` atomically. Throws mmc::Error naming the file.
inline void writeSubjectToml(const std::filesystem::path& file, const SubjectFile& subject) {
  writeFileAtomically(file, subjectTomlString(subject));
}

/// Reads a subject TOML: sex, stature, mass, scales and marker offsets (in the model's order when the file gives
/// it, else the file's), displacements, bodies and measurements when present. Throws mmc::Error naming the file and
/// key.
inline SubjectFile readSubjectToml(const std::filesystem::path& file) {
  const std::string where = file.string();
  const toml::table root = parseTomlFile(file);
  SubjectFile s;
  const toml::table* subject = root["subject"].as_table();
  check(subject != nullptr, where, "expected a [subject] table");
  const auto sex = (*subject)["sex"].value<std::string>();
  check(sex && (*sex == "male" || *sex == "female"), where, "[subject] sex: expected \"male\" or \"female\"");
  s.sex = *sex;
  const auto stature = (*subject)["stature"].value<double>(), mass = (*subject)["mass"].value<double>();
  check(stature && mass, where, "[subject]: expected numbers stature and mass");
  // A stature in mm (1800) or NaN would scale every prior silently: metres below 3, kg below 1000 (0: unknown, as
  // `mmc fit` writes a fitted subject).
  check(std::isfinite(*stature) && *stature >= 0.0 && *stature < 3.0, where, "[subject] stature: expected a height ",
        "in metres (0 <= stature < 3, 0 when unknown), got ", *stature);
  check(std::isfinite(*mass) && *mass >= 0.0 && *mass < 1000.0, where, "[subject] mass: expected a mass in kg ",
        "(0 <= mass < 1000, 0 when unknown), got ", *mass);
  s.stature = *stature;
  s.mass = *mass;
  s.model = (*subject)["model"].value_or(std::string());
  auto vectors = [&](const char* name, bool required, std::vector<std::string>& names,
                     std::vector<Eigen::Vector3d>& values) {
    const toml::table* t = root[name].as_table();
    check(t != nullptr || !required, where, "expected a [", name, "] table");
    if (!t) return;
    for (const auto& [key, node] : *t) {
      const toml::array* a = node.as_array();
      check(a != nullptr && a->size() == 3, where,
            str("[", name, "] ", key.str(), " (line ", node.source().begin.line, "): expected an array of 3 numbers"));
      Eigen::Vector3d v;
      for (int i = 0; i < 3; ++i) {
        const auto x = a->get(static_cast<std::size_t>(i))->value<double>();
        check(x.has_value(), where, str("[", name, "] ", key.str(), ": expected numbers"));
        v[i] = *x;
      }
      names.emplace_back(key.str());
      values.push_back(v);
    }
  };
  std::vector<std::string> groups, markers, displaced;
  std::vector<Eigen::Vector3d> scales, offsets, displacements;
  vectors("scale_groups", true, groups, scales);
  vectors("marker_offsets", true, markers, offsets);
  vectors("marker_displacements", false, displaced, displacements);
  // The model's order when the file gives it (TOML tables are unordered).
  auto order = [&](const char* key, const std::vector<std::string>& found) {
    const toml::array* a = (*subject)[key].as_array();
    if (!a) return found;
    std::vector<std::string> ordered;
    for (const toml::node& n : *a) {
      const auto name = n.value<std::string>();
      check(name.has_value() && std::find(found.begin(), found.end(), *name) != found.end(), where,
            str("[subject] ", key, ": every name must have its entry in the file"));
      check(std::find(ordered.begin(), ordered.end(), *name) == ordered.end(), where,
            str("[subject] ", key, ": '", *name, "' is listed twice"));
      ordered.push_back(*name);
    }
    check(ordered.size() == found.size(), where, str("[subject] ", key, ": expected ", found.size(), " names"));
    return ordered;
  };
  s.body = Subject(order("scale_group_order", groups), order("marker_order", markers));
  for (std::size_t i = 0; i < scales.size(); ++i) s.body.group_scales.col(s.body.findScaleGroup(groups[i])) = scales[i];
  for (std::size_t i = 0; i < offsets.size(); ++i) s.body.marker_offsets.col(s.body.findMarker(markers[i])) = offsets[i];
  if (!displaced.empty()) {
    s.marker_displacements = Eigen::Matrix3Xd::Zero(3, s.body.numMarkers());
    for (std::size_t i = 0; i < displaced.size(); ++i) {
      const int m = s.body.findMarker(displaced[i]);
      if (m >= 0) s.marker_displacements.col(m) = displacements[i];
    }
  }
  if (const toml::table* t = root["marker_bodies"].as_table()) {
    s.marker_bodies.assign(static_cast<std::size_t>(s.body.numMarkers()), "");
    for (const auto& [key, node] : *t) {
      const int m = s.body.findMarker(std::string(key.str()));
      if (m >= 0) s.marker_bodies[m] = node.value_or(std::string());
    }
  }
  if (const toml::table* t = root["measurements"].as_table()) {
    // In file order (the writer's), which toml++ tables do not keep: sorted by line.
    std::vector<std::pair<std::uint32_t, std::pair<std::string, double>>> found;
    for (const auto& [key, node] : *t)
      found.push_back({node.source().begin.line, {std::string(key.str()), node.value_or(std::nan(""))}});
    std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    for (auto& item : found) s.measurements.push_back(std::move(item.second));
  }
  try {
    s.body.validate();
  } catch (const Error& e) {
    throw Error(where, e.what());
  }
  return s;
}

}  // namespace mmc::io
