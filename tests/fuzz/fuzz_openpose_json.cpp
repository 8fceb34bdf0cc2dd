// libFuzzer target: one OpenPose JSON frame file (io::parseOpenPoseJson) for a 25-keypoint set (BODY_25 / BODY_25B).
#include "fuzz_util.hpp"

#include <mmc/io/openpose_json.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const mmc::KeypointSet keypoints = [] {
    mmc::KeypointSet set;
    set.name = "BODY_25B";
    for (int i = 0; i < 25; ++i) set.names.push_back("k" + std::to_string(i));
    return set;
  }();
  const std::string text(reinterpret_cast<const char*>(data), size);
  mmc::fuzz::succeedsOrThrowsMmcError("parseOpenPoseJson", [&] {
    const auto people = mmc::io::parseOpenPoseJson(text, keypoints, "fuzz.json");
    for (const auto& person : people)
      if (person.rows() != keypoints.size()) std::abort();
  });
  return 0;
}
