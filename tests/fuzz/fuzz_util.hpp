// What every mmc libFuzzer target shares: the input as a file for readers that take a path, and the rule of the
// targets, that a reader either succeeds or throws mmc::Error (any other exception is a finding, reported and
// turned into a crash so that libFuzzer keeps the input).
#pragma once

#include <mmc/core/error.hpp>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>
#include <typeinfo>

#include <unistd.h>

namespace mmc::fuzz {

/// A folder of this process's own under the temporary directory (mmc-fuzz-<pid>), created on first use and removed
/// at exit; libFuzzer's workers (-jobs, -fork) are separate processes, so they never share one.
inline const std::filesystem::path& scratchFolder() {
  static const std::filesystem::path folder = [] {
    std::filesystem::path base = std::filesystem::temp_directory_path();
    std::error_code ec;
    if (std::filesystem::is_directory("/dev/shm", ec)) base = "/dev/shm";  // no disk writes per input
    const std::filesystem::path path = base / ("mmc-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(path);
    std::atexit([] {
      std::error_code ignored;
      std::filesystem::remove_all(scratchFolder(), ignored);
    });
    return path;
  }();
  return folder;
}

/// Writes the input bytes to `name` in the scratch folder and returns its path.
inline std::filesystem::path writeInput(const std::string& name, const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path file = scratchFolder() / name;
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write the input to %s\n", file.string().c_str());
    std::abort();
  }
  return file;
}

/// Runs `read()`; returns whether it succeeded. mmc::Error is an accepted outcome (the reader refused the input);
/// any other exception aborts with its type and message.
template <typename Read>
bool succeedsOrThrowsMmcError(const char* reader, Read&& read) {
  try {
    read();
    return true;
  } catch (const mmc::Error&) {
    return false;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: %s threw %s (not mmc::Error): %s\n", reader, typeid(e).name(), e.what());
    std::abort();
  } catch (...) {
    std::fprintf(stderr, "fuzz: %s threw something that is not a std::exception\n", reader);
    std::abort();
  }
}

}  // namespace mmc::fuzz
