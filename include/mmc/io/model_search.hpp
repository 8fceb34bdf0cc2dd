// Finding mmc's model files (models/: URDF models, marker sets, keypoint sets) by their path inside a models folder.
#pragma once

#include <mmc/core/error.hpp>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace mmc::io {

/// The models folders, in the order findModelFile() tries them: the environment variable MMC_MODELS_DIR (when set
/// and not empty), then `models` in the working directory, then `more_folders` in the order given (empty paths
/// skipped). The `mmc` tools pass the install location (<prefix>/share/mmc/models) and the source tree's models/.
inline std::vector<std::filesystem::path> modelSearchFolders(
    const std::vector<std::filesystem::path>& more_folders = {}) {
  std::vector<std::filesystem::path> folders;
  if (const char* env = std::getenv("MMC_MODELS_DIR"); env != nullptr && *env != '\0') folders.emplace_back(env);
  folders.emplace_back("models");
  for (const std::filesystem::path& folder : more_folders)
    if (!folder.empty()) folders.push_back(folder);
  return folders;
}

/// `relative` (a path inside a models folder, e.g. "keypoints/body25b.toml" or
/// "rajagopal_neck/rajagopal_neck.urdf") in the first folder of modelSearchFolders(more_folders) where it exists:
/// that folder joined with `relative`. Throws mmc::Error naming `relative` and every path tried, in order, when it
/// exists in none.
inline std::string findModelFile(const std::string& relative,
                                 const std::vector<std::filesystem::path>& more_folders = {}) {
  std::string searched;
  for (const std::filesystem::path& folder : modelSearchFolders(more_folders)) {
    const std::filesystem::path candidate = folder / relative;
    if (std::filesystem::exists(candidate)) return candidate.string();
    searched += (searched.empty() ? "" : ", ") + candidate.string();
  }
  throw Error(relative, str("not found (looked at ", searched, "); set MMC_MODELS_DIR or give a path"));
}

}  // namespace mmc::io
