// libFuzzer target: a synthetic session's session.toml, read both as the session's summary (io::readSessionInfo of
// its folder) and as the full configuration (synth::readSessionConfig, every knob range-checked).
#include "fuzz_util.hpp"

#include <mmc/io/atomic_file.hpp>
#include <mmc/io/session_toml.hpp>
#include <mmc/synth/config_toml.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path file = mmc::fuzz::writeInput("session.toml", data, size);
  mmc::fuzz::succeedsOrThrowsMmcError("readSessionInfo", [&] { mmc::io::readSessionInfo(file.parent_path()); });
  mmc::fuzz::succeedsOrThrowsMmcError("readSessionConfig", [&] {
    const mmc::synth::SessionConfig config = mmc::synth::readSessionConfig(file);
    // What was accepted writes and reads back.
    const std::filesystem::path copy = mmc::fuzz::scratchFolder() / "written.toml";
    mmc::io::writeFileAtomically(copy, mmc::synth::sessionConfigToml(config));
    mmc::synth::readSessionConfig(copy);
  });
  return 0;
}
