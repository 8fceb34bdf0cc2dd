// The TOML helpers every mmc reader and writer of TOML uses: parsing a file with errors that name it, and the
// number, string and key forms that read back exactly.
#pragma once

#include <mmc/core/error.hpp>

#include <toml++/toml.h>

#include <algorithm>
#include <charconv>
#include <filesystem>
#include <locale>
#include <sstream>
#include <string>
#include <system_error>
#include <utility>

namespace mmc::io {

/// Parses a TOML file; a missing file or a syntax error throws mmc::Error naming the file (and line, column).
inline toml::table parseTomlFile(const std::filesystem::path& file) {
  const std::string where = file.string();
  std::error_code ec;
  check(std::filesystem::is_regular_file(file, ec), where,
        std::filesystem::exists(file, ec) ? "cannot read: not a regular file" : "cannot read: no such file");
#if TOML_EXCEPTIONS
  try {
    return toml::parse_file(where);
  } catch (const toml::parse_error& error) {
    throw Error(where, str("invalid TOML at line ", error.source().begin.line, ", column ",
                           error.source().begin.column, ": ", error.description()));
  }
#else
  toml::parse_result result = toml::parse_file(where);
  if (!result) {
    throw Error(where, str("invalid TOML at line ", result.error().source().begin.line, ", column ",
                           result.error().source().begin.column, ": ", result.error().description()));
  }
  return std::move(result).table();
#endif
}

/// A TOML float that reads back to exactly `value`: the shortest round-trip form where std::to_chars has it (as
/// Python's repr, which Pose2Sim and anipose files use), 17 significant digits otherwise; always with a '.' or an
/// exponent so that it stays a float. `value` must be finite.
inline std::string tomlNumber(double value) {
  std::string text;
#if defined(__cpp_lib_to_chars) && __cpp_lib_to_chars >= 201611L
  char buffer[64];
  const std::to_chars_result result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  text.assign(buffer, result.ptr);
#else
  std::ostringstream out;
  out.imbue(std::locale::classic());
  out.precision(17);
  out << value;
  text = out.str();
#endif
  if (text.find_first_of(".eE") == std::string::npos) text += ".0";
  return text;
}

/// A TOML basic string (quoted, with escapes).
inline std::string tomlString(const std::string& value) {
  static const char* const kHex = "0123456789ABCDEF";
  std::string text = "\"";
  for (const char c : value) {
    const auto byte = static_cast<unsigned char>(c);
    switch (c) {
      case '"': text += "\\\""; break;
      case '\\': text += "\\\\"; break;
      case '\n': text += "\\n"; break;
      case '\t': text += "\\t"; break;
      case '\r': text += "\\r"; break;
      default:
        if (byte < 0x20 || byte == 0x7F) {
          text += "\\u00";
          text += kHex[byte >> 4];
          text += kHex[byte & 0xF];
        } else {
          text += c;
        }
    }
  }
  return text + "\"";
}

/// A TOML key: bare when it is only letters, digits, '_' and '-', a quoted string otherwise.
inline std::string tomlKey(const std::string& key) {
  const bool bare = !key.empty() && std::all_of(key.begin(), key.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
  });
  return bare ? key : tomlString(key);
}

}  // namespace mmc::io
