// What a synthetic session folder says about itself: its session.toml's keypoint sets ([session] keypoint_sets)
// and the model files they were observed with ([result] model, marker_sets), as `mmc eval --truth DIR` needs them.
// The full configuration (every knob) is read by synth::readSessionConfig (synth/config_toml.hpp).
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/io/toml.hpp>

#include <toml++/toml.h>

#include <filesystem>
#include <string>
#include <vector>

namespace mmc::io {

/// A session's keypoint sets and model files (model paths relative to the models folder, as written).
struct SessionInfo {
  std::vector<std::string> keypoint_sets;  ///< [session] keypoint_sets, at least one
  std::string model;                       ///< [result] model; empty when the file has none
  std::vector<std::string> marker_sets;    ///< [result] marker_sets, one per keypoint set (may be missing)
};

/// Reads `folder`/session.toml. Throws mmc::Error naming the file when it is missing (a session is complete only
/// once its session.toml is written, last), is not TOML, or lists no keypoint set.
inline SessionInfo readSessionInfo(const std::filesystem::path& folder) {
  const std::filesystem::path file = folder / "session.toml";
  check(std::filesystem::exists(file), file.string(),
        "not found: expected a session folder written by 'mmc synth' (session.toml is written last)");
  const toml::table root = parseTomlFile(file);
  SessionInfo info;
  const auto strings = [&](const toml::node_view<const toml::node>& node, const std::string& key,
                           std::vector<std::string>& out) {
    if (!node) return;
    const toml::array* a = node.as_array();
    check(a != nullptr, file.string(), key, ": expected a list of strings");
    for (const toml::node& n : *a) {
      const auto name = n.value<std::string>();
      check(name.has_value(), file.string(), key, ": expected a list of strings");
      out.push_back(*name);
    }
  };
  strings(root["session"]["keypoint_sets"], "[session] keypoint_sets", info.keypoint_sets);
  check(!info.keypoint_sets.empty(), file.string(), "[session] keypoint_sets: expected a list of keypoint sets");
  info.model = root["result"]["model"].value_or(std::string());
  strings(root["result"]["marker_sets"], "[result] marker_sets", info.marker_sets);
  return info;
}

}  // namespace mmc::io
