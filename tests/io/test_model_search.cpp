// io::findModelFile: the order of the models folders ($MMC_MODELS_DIR, ./models, the caller's) and the error that
// names every path tried.
#include <mmc/io/model_search.hpp>

#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>

namespace {

namespace fs = std::filesystem;

/// Sets MMC_MODELS_DIR to `value`, or unsets it for nullopt.
void setModelsDir(const std::optional<std::string>& value) {
  if (value)
    setenv("MMC_MODELS_DIR", value->c_str(), 1);
  else
    unsetenv("MMC_MODELS_DIR");
}

/// Sets (or, with nullopt, unsets) MMC_MODELS_DIR and the working directory for the test's scope, and puts back
/// what was there.
class ScopedEnvironment {
 public:
  ScopedEnvironment(const std::optional<std::string>& models_dir, const fs::path& working_directory)
      : old_directory_(fs::current_path()) {
    if (const char* old = std::getenv("MMC_MODELS_DIR")) old_models_dir_ = old;
    setModelsDir(models_dir);
    fs::current_path(working_directory);
  }
  ~ScopedEnvironment() {
    fs::current_path(old_directory_);
    setModelsDir(old_models_dir_);
  }
  ScopedEnvironment(const ScopedEnvironment&) = delete;
  ScopedEnvironment& operator=(const ScopedEnvironment&) = delete;

 private:
  fs::path old_directory_;
  std::optional<std::string> old_models_dir_;
};

TEST(ModelSearch, FoldersInOrderFirstMatchWins) {
  const mmc::test::TemporaryFolder tmp("mmc_model_search_");
  const fs::path env = tmp.file("env"), work = tmp.file("work"), install = tmp.file("install"),
                 source = tmp.file("source");
  for (const fs::path& folder : {env, work / "models", install, source}) fs::create_directories(folder);
  tmp.write("env/only_env.toml", "");
  tmp.write("env/everywhere.toml", "");
  tmp.write("work/models/everywhere.toml", "");
  tmp.write("work/models/sets/cwd_and_after.toml", "");
  tmp.write("install/sets/cwd_and_after.toml", "");
  tmp.write("install/install_and_source.toml", "");
  tmp.write("source/install_and_source.toml", "");
  tmp.write("source/only_source.toml", "");

  const ScopedEnvironment scope(env.string(), work);
  const std::vector<fs::path> more = {install, "", source};
  const std::vector<fs::path> folders = mmc::io::modelSearchFolders(more);
  ASSERT_EQ(folders.size(), 4u);  // the empty path is skipped
  EXPECT_EQ(folders[0], env);
  EXPECT_EQ(folders[1], fs::path("models"));
  EXPECT_EQ(folders[2], install);
  EXPECT_EQ(folders[3], source);

  EXPECT_EQ(mmc::io::findModelFile("everywhere.toml", more), (env / "everywhere.toml").string());
  EXPECT_EQ(mmc::io::findModelFile("only_env.toml", more), (env / "only_env.toml").string());
  EXPECT_EQ(mmc::io::findModelFile("sets/cwd_and_after.toml", more), "models/sets/cwd_and_after.toml");
  EXPECT_EQ(mmc::io::findModelFile("install_and_source.toml", more), (install / "install_and_source.toml").string());
  EXPECT_EQ(mmc::io::findModelFile("only_source.toml", more), (source / "only_source.toml").string());
  // Without the caller's folders, only the environment's and ./models are searched.
  EXPECT_THROW(mmc::io::findModelFile("only_source.toml"), mmc::Error);
}

TEST(ModelSearch, NoEnvironmentVariableAndTheErrorNamesEveryPathTried) {
  const mmc::test::TemporaryFolder tmp("mmc_model_search_");
  const fs::path install = tmp.file("install");
  fs::create_directories(install);
  tmp.write("install/keypoints/a.toml", "");

  for (const std::optional<std::string>& env : {std::optional<std::string>(), std::optional<std::string>("")}) {
    const ScopedEnvironment scope(env, tmp.path());  // unset, or set and empty: not searched
    ASSERT_EQ(mmc::io::modelSearchFolders({install}).size(), 2u);
    EXPECT_EQ(mmc::io::findModelFile("keypoints/a.toml", {install}), (install / "keypoints/a.toml").string());
    try {
      mmc::io::findModelFile("keypoints/missing.toml", {install});
      ADD_FAILURE() << "expected an mmc::Error";
    } catch (const mmc::Error& e) {
      EXPECT_EQ(std::string(e.what()), "keypoints/missing.toml: not found (looked at models/keypoints/missing.toml, " +
                                           (install / "keypoints/missing.toml").string() +
                                           "); set MMC_MODELS_DIR or give a path");
    }
  }
}

}  // namespace
