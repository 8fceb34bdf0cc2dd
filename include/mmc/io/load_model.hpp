// loadModel(): a kinematics::Model from a URDF, a model sidecar or an OpenSim .osim file, with an optional marker
// set.
#pragma once

#include <mmc/io/model_files.hpp>
#include <mmc/io/osim.hpp>
#include <mmc/io/urdf.hpp>

#include <filesystem>
#include <string>

namespace mmc::io {

/// The model sidecar loadModel() applies for `path`: `path` itself when it is a sidecar (.toml), else the sidecar
/// with the URDF's stem beside it (rajagopal_neck.urdf -> rajagopal_neck.toml) when that file exists, else "".
inline std::string modelSidecarPath(const std::string& path) {
  namespace fs = std::filesystem;
  if (fs::path(path).extension() == ".toml") return path;
  const fs::path sidecar = fs::path(path).replace_extension(".toml");
  return fs::exists(sidecar) ? sidecar.string() : std::string();
}

/// Loads `path`: an OpenSim model (.osim, readOsim(): Z-up, its own markers, one scale group per body), a model
/// sidecar (.toml, naming its URDF) or a URDF. For a URDF, a sidecar with the same stem beside it
/// (rajagopal_neck.urdf -> rajagopal_neck.toml) is applied when present (modelSidecarPath()).
/// `marker_set_path`, when not empty, replaces the markers. Throws mmc::Error naming the file and element on bad
/// input.
inline kinematics::Model<double> loadModel(const std::string& path, const std::string& marker_set_path = "") {
  namespace fs = std::filesystem;
  if (fs::path(path).extension() == ".osim") {
    kinematics::Model<double> model = readOsim(path).model;
    if (!marker_set_path.empty()) applyMarkerSet(model, readMarkerSet(marker_set_path), marker_set_path);
    return model;
  }
  const std::string config_path = modelSidecarPath(path);
  const bool path_is_sidecar = !config_path.empty() && config_path == path;
  ModelConfig config;
  if (!config_path.empty()) config = readModelConfig(config_path);
  const std::string urdf_path = path_is_sidecar ? config.urdf_path : path;
  if (path_is_sidecar)  // name the sidecar that points nowhere, not only the missing URDF
    check(fs::exists(urdf_path), config_path, "[model] urdf = '",
          fs::path(urdf_path).filename().string(), "': no such file (", urdf_path, ")");
  if (!config_path.empty() && !path_is_sidecar)  // a sidecar found beside the URDF must be about this URDF
    check(fs::exists(config.urdf_path) && fs::equivalent(config.urdf_path, urdf_path), config_path,
          "[model] urdf = '", config.urdf_path, "' is not ", urdf_path, " (rename one of them)");
  kinematics::Model<double> model = loadUrdf(urdf_path);
  if (!config_path.empty()) applyModelConfig(model, config, config_path);
  if (!marker_set_path.empty()) applyMarkerSet(model, readMarkerSet(marker_set_path), marker_set_path);
  return model;
}

}  // namespace mmc::io
