// writeFileAtomically: the one way mmc writes an output file, so that a failed run never leaves a half-written file.
#pragma once

#include <mmc/core/error.hpp>

#include <filesystem>
#include <fstream>
#include <functional>
#include <ostream>
#include <random>
#include <string>
#include <system_error>

namespace mmc::io {

/// Writes a file through `write_contents(out)` (a binary stream) into a temporary file in the folder of `file`
/// (".<name>.tmp-<random>"), then renames it over `file`. Renaming within one folder replaces the file in one step,
/// so readers see either the old file or the complete new one, never a half-written one; if writing fails or
/// `write_contents` throws, the temporary file is removed and `file` is left as it was. Throws mmc::Error naming
/// `file` (the folder must exist); an exception thrown by `write_contents` is passed on unchanged.
inline void writeFileAtomically(const std::filesystem::path& file,
                                const std::function<void(std::ostream& out)>& write_contents) {
  const std::string where = file.string();
  std::random_device random;
  const std::filesystem::path temporary =
      file.parent_path() / str(".", file.filename().string(), ".tmp-", random(), random());
  const auto remove_temporary = [&temporary] {
    std::error_code ignored;
    std::filesystem::remove(temporary, ignored);
  };
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    check(out.is_open(), where, "cannot write: cannot create the temporary file ", temporary.string());
    try {
      write_contents(out);
    } catch (...) {
      out.close();
      remove_temporary();
      throw;
    }
    out.close();
    if (out.fail()) {
      remove_temporary();
      throw Error(where, str("cannot write the temporary file ", temporary.string()));
    }
  }
  std::error_code ec;
  std::filesystem::rename(temporary, file, ec);
  if (ec) {
    remove_temporary();
    throw Error(where, str("cannot write: renaming ", temporary.string(), " failed: ", ec.message()));
  }
}

/// Writes `contents` (text or binary bytes) to `file` atomically, as above.
inline void writeFileAtomically(const std::filesystem::path& file, const std::string& contents) {
  writeFileAtomically(file, [&contents](std::ostream& out) { out.write(contents.data(), static_cast<std::streamsize>(contents.size())); });
}

}  // namespace mmc::io
