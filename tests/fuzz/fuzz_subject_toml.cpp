// libFuzzer target: subject TOML files (io::readSubjectToml, and synth::readSubjectToml on top of it).
#include "fuzz_util.hpp"

#include <mmc/io/subject_toml.hpp>
#include <mmc/synth/session.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path file = mmc::fuzz::writeInput("subject.toml", data, size);
  mmc::fuzz::succeedsOrThrowsMmcError("io::readSubjectToml", [&] {
    const mmc::io::SubjectFile subject = mmc::io::readSubjectToml(file);
    // What was read writes and reads back.
    const std::filesystem::path copy = mmc::fuzz::scratchFolder() / "written.toml";
    mmc::io::writeSubjectToml(copy, subject);
    const mmc::io::SubjectFile again = mmc::io::readSubjectToml(copy);
    if (again.body.numMarkers() != subject.body.numMarkers()) std::abort();
  });
  mmc::fuzz::succeedsOrThrowsMmcError("synth::readSubjectToml", [&] { mmc::synth::readSubjectToml(file); });
  return 0;
}
