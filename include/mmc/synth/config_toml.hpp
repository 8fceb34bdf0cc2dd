// The synthetic session's configuration as a TOML file: every knob of SessionConfig under its section, with the
// defaults for whatever a file leaves out. The one synth header that needs toml++ (the core synth headers do not).
//
//   [session]       seed, duration, keypoint_sets, start_phase
//   [room]          width, depth, walkway_margin
//   [rig]           cameras, image_width, image_height, pixel_size, fps, k1_at_4mm4, principal_point_sd, mount_jitter
//   [subject]       sex, female_fraction, stature, stature_min, stature_max, mass, proportion_variation, ...
//   [gait]          speed, cadence, stride_length, step_width, stance_fraction, impairment, affected_side, ...
//   [observations]  preset (correlated / independent, applied first), noise, noise_scale, noise_dof, the correlated
//                   error, keypoint bias and confidence coupling, occluded_noise_factor, confidences, outlier and
//                   swap rates, ...
//   [second_person] enabled, speed, start, end; [second_person.subject], [second_person.gait] as above
//
// A top-level [result] table (what writeSession() records about the generated session) is ignored, so a session's
// own session.toml regenerates it. Unknown keys are errors (a misspelt knob would otherwise be silently ignored), and
// so is a value outside its knob's range (validate() in world.hpp lists the ranges).
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/io/toml.hpp>
#include <mmc/synth/world.hpp>

#include <toml++/toml.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace mmc::synth {

namespace detail {

/// One knob: its key, how to read it from a TOML node and how to write it.
struct TomlField {
  std::string key;
  std::function<void(const toml::node& node, const std::string& where)> read;
  std::function<std::string()> write;
};

inline std::string nodeWhere(const std::string& where, const std::string& key, const toml::node& node) {
  return str(where, " ", key, " (line ", node.source().begin.line, ")");
}

inline TomlField number(const std::string& key, double& value) {
  return {key,
          [&value, key](const toml::node& node, const std::string& where) {
            if (const auto* f = node.as_floating_point()) {
              value = f->get();
            } else if (const auto* i = node.as_integer()) {
              value = static_cast<double>(i->get());
            } else {
              throw Error(nodeWhere(where, key, node), "expected a number");
            }
          },
          [&value] { return io::tomlNumber(value); }};
}
inline TomlField integer(const std::string& key, int& value) {
  return {key,
          [&value, key](const toml::node& node, const std::string& where) {
            const auto* i = node.as_integer();
            check(i != nullptr, nodeWhere(where, key, node), "expected an integer");
            value = static_cast<int>(i->get());
          },
          [&value] { return std::to_string(value); }};
}
inline TomlField seedField(const std::string& key, std::uint64_t& value) {
  return {key,
          [&value, key](const toml::node& node, const std::string& where) {
            const auto* i = node.as_integer();
            check(i != nullptr && i->get() >= 0, nodeWhere(where, key, node), "expected a non-negative integer");
            value = static_cast<std::uint64_t>(i->get());
          },
          [&value] { return std::to_string(value); }};
}
inline TomlField boolean(const std::string& key, bool& value) {
  return {key,
          [&value, key](const toml::node& node, const std::string& where) {
            const auto* b = node.as_boolean();
            check(b != nullptr, nodeWhere(where, key, node), "expected true or false");
            value = b->get();
          },
          [&value] { return std::string(value ? "true" : "false"); }};
}
inline TomlField text(const std::string& key, std::string& value) {
  return {key,
          [&value, key](const toml::node& node, const std::string& where) {
            const auto* s = node.as_string();
            check(s != nullptr, nodeWhere(where, key, node), "expected a string");
            value = s->get();
          },
          [&value] { return io::tomlString(value); }};
}
inline TomlField textList(const std::string& key, std::vector<std::string>& value) {
  return {key,
          [&value, key](const toml::node& node, const std::string& where) {
            const auto* a = node.as_array();
            check(a != nullptr, nodeWhere(where, key, node), "expected an array of strings");
            value.clear();
            for (const toml::node& element : *a) {
              const auto* s = element.as_string();
              check(s != nullptr, nodeWhere(where, key, node), "expected an array of strings");
              value.push_back(s->get());
            }
          },
          [&value] {
            std::string out = "[";
            for (std::size_t i = 0; i < value.size(); ++i) out += (i ? ", " : "") + io::tomlString(value[i]);
            return out + "]";
          }};
}
inline TomlField point2(const std::string& key, Eigen::Vector2d& value) {
  return {key,
          [&value, key](const toml::node& node, const std::string& where) {
            const auto* a = node.as_array();
            check(a != nullptr && a->size() == 2, nodeWhere(where, key, node), "expected an array of 2 numbers");
            for (int i = 0; i < 2; ++i) {
              const toml::node& e = *a->get(static_cast<std::size_t>(i));
              if (const auto* f = e.as_floating_point())
                value[i] = f->get();
              else if (const auto* n = e.as_integer())
                value[i] = static_cast<double>(n->get());
              else
                throw Error(nodeWhere(where, key, node), "expected an array of 2 numbers");
            }
          },
          [&value] { return "[" + io::tomlNumber(value.x()) + ", " + io::tomlNumber(value.y()) + "]"; }};
}
inline TomlField impairment(const std::string& key, Impairment& value) {
  return {key,
          [&value, key](const toml::node& node, const std::string& where) {
            const auto* s = node.as_string();
            check(s != nullptr, nodeWhere(where, key, node), "expected a string");
            try {
              value = impairmentFromName(s->get());
            } catch (const Error& e) {
              throw Error(nodeWhere(where, key, node), e.what());
            }
          },
          [&value] { return io::tomlString(toString(value)); }};
}
inline TomlField side(const std::string& key, Side& value) {
  return {key,
          [&value, key](const toml::node& node, const std::string& where) {
            const auto* s = node.as_string();
            check(s != nullptr && (s->get() == "right" || s->get() == "left"), nodeWhere(where, key, node),
                  "expected \"right\" or \"left\"");
            value = s->get() == "right" ? Side::Right : Side::Left;
          },
          [&value] { return io::tomlString(toString(value)); }};
}

inline std::vector<TomlField> subjectFields(SubjectConfig& c) {
  return {text("sex", c.sex),
          number("female_fraction", c.female_fraction),
          number("stature", c.stature),
          number("stature_min", c.stature_min),
          number("stature_max", c.stature_max),
          number("mass", c.mass),
          number("proportion_variation", c.proportion_variation),
          number("max_scale_deviation", c.max_scale_deviation),
          number("asymmetry_sd", c.asymmetry_sd),
          number("asymmetry_max", c.asymmetry_max),
          number("marker_offset_max", c.marker_offset_max),
          number("surface_marker_radius", c.surface_marker_radius)};
}
inline std::vector<TomlField> gaitFields(GaitConfig& c) {
  return {number("speed", c.speed),
          number("cadence", c.cadence),
          number("stride_length", c.stride_length),
          number("step_width", c.step_width),
          number("stance_fraction", c.stance_fraction),
          impairment("impairment", c.impairment),
          side("affected_side", c.affected_side),
          number("severity", c.severity),
          number("step_asymmetry", c.step_asymmetry),
          number("min_toe_clearance", c.min_toe_clearance),
          number("double_support_blend", c.double_support_blend),
          number("head_stabilisation", c.head_stabilisation)};
}

/// The sections of a SessionConfig: name -> fields (bound to the config's members).
struct TomlSection {
  std::string name;  ///< "session", "room", ..., "second_person.subject"
  std::vector<TomlField> fields;
};
inline std::vector<TomlSection> sessionSections(SessionConfig& c) {
  std::vector<TomlSection> s;
  s.push_back({"session",
               {seedField("seed", c.seed), number("duration", c.duration), textList("keypoint_sets", c.keypoint_sets),
                number("start_phase", c.start_phase)}});
  s.push_back({"room",
               {number("width", c.room.width), number("depth", c.room.depth),
                number("walkway_margin", c.room.walkway_margin)}});
  s.push_back({"rig",
               {integer("cameras", c.rig.cameras), integer("image_width", c.rig.image_width),
                integer("image_height", c.rig.image_height), number("pixel_size", c.rig.pixel_size),
                number("fps", c.rig.fps), number("k1_at_4mm4", c.rig.k1_at_4mm4),
                number("principal_point_sd", c.rig.principal_point_sd), number("mount_jitter", c.rig.mount_jitter)}});
  s.push_back({"subject", subjectFields(c.subject)});
  s.push_back({"gait", gaitFields(c.gait)});
  ObservationConfig& o = c.observations;
  s.push_back({"observations",
               {boolean("noise", o.noise),
                number("noise_scale", o.noise_scale),
                number("noise_dof", o.noise_dof),
                number("correlated_noise_px", o.correlated_noise_px),
                number("noise_correlation_time", o.noise_correlation_time),
                number("keypoint_bias_min", o.keypoint_bias_min),
                number("keypoint_bias_max", o.keypoint_bias_max),
                number("confidence_error_scale", o.confidence_error_scale),
                number("occluded_noise_factor", o.occluded_noise_factor),
                number("visible_confidence", o.visible_confidence),
                number("visible_confidence_sd", o.visible_confidence_sd),
                number("occluded_confidence", o.occluded_confidence),
                number("occluded_confidence_sd", o.occluded_confidence_sd),
                number("image_margin", o.image_margin),
                number("outlier_probability", o.outlier_probability),
                number("left_right_swap_probability", o.left_right_swap_probability),
                number("dropout_probability", o.dropout_probability),
                number("min_visible_fraction", o.min_visible_fraction),
                number("second_person_detection_probability", o.second_person_detection_probability),
                number("identity_swap_start_probability", o.identity_swap_start_probability),
                number("identity_swap_mean_frames", o.identity_swap_mean_frames),
                number("capsule_radius_scale", o.capsule_radius_scale)}});
  s.push_back({"second_person",
               {boolean("enabled", c.second_person.enabled), number("speed", c.second_person.speed),
                point2("start", c.second_person.start), point2("end", c.second_person.end)}});
  s.push_back({"second_person.subject", subjectFields(c.second_person.subject)});
  s.push_back({"second_person.gait", gaitFields(c.second_person.gait)});
  return s;
}

inline void readSection(const toml::table& table, TomlSection& section, const std::string& where,
                        const std::vector<std::string>& subtables) {
  const std::string here = str(where, ": [", section.name, "]");
  for (const auto& [key_view, node] : table) {
    const std::string key(key_view.str());
    if (std::find(subtables.begin(), subtables.end(), key) != subtables.end()) continue;
    bool found = false;
    for (TomlField& field : section.fields) {
      if (field.key != key) continue;
      field.read(node, here);
      found = true;
      break;
    }
    if (!found) {
      std::string known;
      for (const TomlField& field : section.fields) known += (known.empty() ? "" : ", ") + field.key;
      throw Error(str(here, " ", key, " (line ", node.source().begin.line, ")"),
                  str("unknown key (expected one of: ", known, ")"));
    }
  }
}

}  // namespace detail

/// Reads a session configuration from a parsed TOML table; `where` names the file in errors. Keys not given keep
/// their defaults (SessionConfig{}). Throws mmc::Error naming the file, section, key and line for an unknown key,
/// a value of the wrong type or a value out of its range (validate()).
inline SessionConfig sessionConfigFromToml(const toml::table& root, const std::string& where) {
  SessionConfig config;
  std::vector<detail::TomlSection> sections = detail::sessionSections(config);
  for (const auto& [key_view, node] : root) {
    const std::string key(key_view.str());
    if (key == "result") continue;
    const toml::table* table = node.as_table();
    bool known = false;
    for (detail::TomlSection& section : sections) {
      if (section.name != key) continue;
      check(table != nullptr, str(where, ": ", key, " (line ", node.source().begin.line, ")"), "expected a table");
      known = true;
      if (key == "second_person") {
        detail::readSection(*table, section, where, {"subject", "gait"});
        for (const char* sub : {"subject", "gait"}) {
          if (const toml::node* n = table->get(sub)) {
            const toml::table* t = n->as_table();
            check(t != nullptr, str(where, ": [second_person] ", sub), "expected a table");
            for (detail::TomlSection& s2 : sections)
              if (s2.name == std::string("second_person.") + sub) detail::readSection(*t, s2, where, {});
          }
        }
      } else if (key == "observations") {
        // A detector preset sets every observation knob first; the other keys then override it.
        if (const toml::node* preset = table->get("preset")) {
          const auto* name = preset->as_string();
          const std::string at = str(where, ": [observations] preset (line ", preset->source().begin.line, ")");
          check(name != nullptr, at, "expected a string (correlated or independent)");
          try {
            config.observations = detectorPreset(name->get());
          } catch (const Error& e) {
            throw Error(at, e.what());
          }
        }
        detail::readSection(*table, section, where, {"preset"});
      } else {
        detail::readSection(*table, section, where, {});
      }
    }
    if (!known) {
      throw Error(str(where, ": [", key, "] (line ", node.source().begin.line, ")"),
                  "unknown section (expected session, room, rig, subject, gait, observations, second_person or result)");
    }
  }
  // The line of a knob the file gives (a default has none).
  const auto locate = [&root](const std::string& section, const std::string& key) -> std::string {
    const toml::node* node = &root;
    for (std::size_t begin = 0;;) {
      const std::size_t dot = section.find('.', begin);
      const toml::table* table = node->as_table();
      node = table ? table->get(section.substr(begin, dot == std::string::npos ? std::string::npos : dot - begin))
                   : nullptr;
      if (node == nullptr || dot == std::string::npos) break;
      begin = dot + 1;
    }
    const toml::table* table = node ? node->as_table() : nullptr;
    const toml::node* value = table ? table->get(key) : nullptr;
    return value ? str(" (line ", value->source().begin.line, ")") : std::string();
  };
  detail::validateSessionConfig(config, detail::KnobChecker(where, locate));
  return config;
}

/// Reads a session configuration file (see sessionConfigFromToml()); errors name the file.
inline SessionConfig readSessionConfig(const std::filesystem::path& file) {
  return sessionConfigFromToml(io::parseTomlFile(file), file.string());
}

/// The TOML text of a configuration: every section and key, in the order above, numbers in their shortest exact
/// form, so that reading it back gives the same configuration.
inline std::string sessionConfigToml(const SessionConfig& config) {
  SessionConfig copy = config;
  std::string out;
  for (detail::TomlSection& section : detail::sessionSections(copy)) {
    out += (out.empty() ? "" : "\n") + std::string("[") + section.name + "]\n";
    for (detail::TomlField& field : section.fields) out += field.key + " = " + field.write() + "\n";
  }
  return out;
}

}  // namespace mmc::synth
