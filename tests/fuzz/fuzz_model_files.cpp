// libFuzzer target: mmc's model TOML files. The same bytes are read as a marker set (io::readMarkerSet, then applied
// to the full-body model), a keypoint set (io::readKeypointSet) and a model sidecar (io::readModelConfig, then
// applied to the full-body model): one TOML parser, three readers.
#include "fuzz_util.hpp"

#include <mmc/io/load_model.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const mmc::kinematics::Model<double> body =
      mmc::io::loadModel(MMC_SOURCE_DIR "/models/rajagopal_neck/rajagopal_neck.urdf");
  const std::filesystem::path file = mmc::fuzz::writeInput("model_file.toml", data, size);
  mmc::fuzz::succeedsOrThrowsMmcError("readMarkerSet", [&] {
    const mmc::io::MarkerSet set = mmc::io::readMarkerSet(file.string());
    mmc::kinematics::Model<double> model = body;
    mmc::io::applyMarkerSet(model, set, file.string());
  });
  mmc::fuzz::succeedsOrThrowsMmcError("readKeypointSet", [&] {
    const mmc::KeypointSet set = mmc::io::readKeypointSet(file.string());
    for (const auto& [a, b] : set.limbs)
      if (a < 0 || b < 0 || a >= set.size() || b >= set.size()) std::abort();
  });
  mmc::fuzz::succeedsOrThrowsMmcError("readModelConfig", [&] {
    const mmc::io::ModelConfig config = mmc::io::readModelConfig(file.string());
    mmc::kinematics::Model<double> model = body;
    mmc::io::applyModelConfig(model, config, file.string());
  });
  return 0;
}
