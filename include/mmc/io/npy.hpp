// NumPy .npy and .npz files: the compact native file of large sessions, readable in Python with numpy.load alone.
//
// .npy (NumPy's "format.py" specification, version 1.0): the magic "\x93NUMPY", the version bytes 1 0, a
// little-endian uint16 header length, then an ASCII Python dict literal
//   {'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }
// padded with spaces and ended by '\n' so that the data starts at a multiple of 64 bytes, then the values in C order.
// mmc writes version 1.0 ('<f8' little-endian doubles, '<U<n>' UTF-32 strings). It reads versions 1.0, 2.0 and 3.0
// (uint32 header length), C order, little- or big-endian floats ('f4', 'f8'), integers ('i1'...'i8', 'u1'...'u8'),
// booleans ('b1') as numbers, and '<U' / '|S' strings (UTF-8 in memory, so '|S' bytes must be UTF-8); not Fortran
// order, structured or object (pickled) arrays.
//
// .npz: a zip archive of `<name>.npy` entries, as numpy.savez writes it. mmc writes the entries uncompressed
// ("stored"), with the zip local headers, central directory and CRC-32 written here, and Zip64 records only when an
// entry or offset exceeds 4 GiB. It reads what numpy.savez writes (stored entries, Zip64 extra fields included), and
// checks every CRC-32; deflated entries (numpy.savez_compressed) are refused with an error that says so.
//
// The Detections file: writeDetectionsNpz() stores `detections` (frames x cameras x keypoints x 3: u, v in pixels and
// the confidence; missing observations are NaN, NaN, 0 as in memory), `camera_names` and `keypoint_names` ('<U'
// arrays) and `fps` (a 0-d '<f8' array). In Python:
//   d = numpy.load("session.npz"); d["detections"][frame, camera, keypoint]  # -> [u, v, confidence]
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/types.hpp>
#include <mmc/io/atomic_file.hpp>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <istream>
#include <limits>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

namespace mmc::io {

/// A NumPy array as read from or written to a .npy file: its dtype string, its shape (empty for a 0-d array), and
/// its values in C order, as doubles for numeric dtypes or as UTF-8 strings for string dtypes.
struct NpyArray {
  std::string descr;                  ///< NumPy dtype string, e.g. "<f8" or "<U12"
  std::vector<std::size_t> shape;     ///< () for a 0-d array
  std::vector<double> numbers;        ///< the values of a numeric array (converted to double on reading)
  std::vector<std::string> strings;   ///< the values of a string array, UTF-8 (trailing NULs dropped)

  /// Whether the dtype is a string kind ('U' or 'S', after an optional byte-order character).
  bool isString() const {
    const bool prefixed = descr.size() > 1 && (descr[0] == '<' || descr[0] == '>' || descr[0] == '|' || descr[0] == '=');
    const char kind = descr.empty() ? '\0' : descr[prefixed ? 1 : 0];
    return kind == 'U' || kind == 'S';
  }
  /// The number of elements (the product of the shape; 1 for a 0-d array).
  std::size_t size() const {
    std::size_t n = 1;
    for (std::size_t d : shape) n *= d;
    return n;
  }

  /// A '<f8' array of the given shape and values (C order).
  static NpyArray doubles(std::vector<std::size_t> shape, std::vector<double> values) {
    NpyArray array;
    array.descr = "<f8";
    array.shape = std::move(shape);
    array.numbers = std::move(values);
    check(array.numbers.size() == array.size(), "NpyArray", array.numbers.size(), " values for ", array.size(),
          " elements");
    return array;
  }
  /// A 0-d '<f8' array holding `value`.
  static NpyArray scalar(double value) { return doubles({}, {value}); }
  /// A 1-d '<U<n>' array of the strings (n: the longest, in code points).
  static NpyArray unicode(std::vector<std::string> values);
};

namespace detail {

inline constexpr char kNpyMagic[] = "\x93NUMPY";

inline bool hostIsLittleEndian() {
  const std::uint16_t one = 1;
  unsigned char first = 0;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

/// CRC-32 of the zip format (ISO 3309 / ITU-T V.42 polynomial 0xEDB88320, reflected), continued from `crc`.
inline std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc = 0) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  const auto* bytes = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (std::size_t i = 0; i < size; ++i) crc = table[(crc ^ bytes[i]) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

/// UTF-8 -> code points; throws mmc::Error(where) for invalid UTF-8.
inline std::u32string utf8ToCodePoints(const std::string& text, const std::string& where) {
  std::u32string out;
  for (std::size_t i = 0; i < text.size();) {
    const auto byte = static_cast<unsigned char>(text[i]);
    int extra = 0;
    char32_t cp = 0;
    if (byte < 0x80) {
      cp = byte;
    } else if ((byte & 0xE0) == 0xC0) {
      cp = byte & 0x1F;
      extra = 1;
    } else if ((byte & 0xF0) == 0xE0) {
      cp = byte & 0x0F;
      extra = 2;
    } else if ((byte & 0xF8) == 0xF0) {
      cp = byte & 0x07;
      extra = 3;
    } else {
      throw Error(where, str("invalid UTF-8 in '", text, "'"));
    }
    check(i + static_cast<std::size_t>(extra) < text.size(), where, "invalid UTF-8 in '", text, "' (truncated)");
    for (int k = 1; k <= extra; ++k) {
      const auto next = static_cast<unsigned char>(text[i + static_cast<std::size_t>(k)]);
      check((next & 0xC0) == 0x80, where, "invalid UTF-8 in '", text, "'");
      cp = (cp << 6) | (next & 0x3F);
    }
    check(cp <= 0x10FFFF && (cp < 0xD800 || cp > 0xDFFF), where, "invalid UTF-8 in '", text,
          "' (a surrogate or a code point beyond U+10FFFF)");
    out.push_back(cp);
    i += static_cast<std::size_t>(extra) + 1;
  }
  return out;
}

inline void appendUtf8(std::string& out, char32_t cp) {
  if (cp < 0x80) {
    out.push_back(static_cast<char>(cp));
  } else if (cp < 0x800) {
    out.push_back(static_cast<char>(0xC0 | (cp >> 6)));
    out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else if (cp < 0x10000) {
    out.push_back(static_cast<char>(0xE0 | (cp >> 12)));
    out.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else {
    out.push_back(static_cast<char>(0xF0 | (cp >> 18)));
    out.push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F)));
    out.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  }
}

template <typename Unsigned>
void putLittleEndian(std::string& out, Unsigned value, int bytes) {
  for (int i = 0; i < bytes; ++i) out.push_back(static_cast<char>((static_cast<std::uint64_t>(value) >> (8 * i)) & 0xFF));
}

inline std::uint64_t getLittleEndian(const unsigned char* bytes, int count) {
  std::uint64_t value = 0;
  for (int i = count - 1; i >= 0; --i) value = (value << 8) | bytes[i];
  return value;
}

/// The bytes of an array to write: the .npy header and a view of (or a buffer holding) the data bytes.
struct NpyBytes {
  std::string header;
  const char* view = nullptr;  ///< the data bytes in the caller's memory, or null when `buffer` holds them
  std::size_t data_size = 0;
  std::string buffer;
  const char* data() const { return view != nullptr ? view : buffer.data(); }
};

/// The .npy version 1.0 header for a dtype and shape, padded so that the data starts at a multiple of 64 bytes.
inline std::string npyHeader(const std::string& descr, const std::vector<std::size_t>& shape) {
  std::string dict = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': (";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    if (i > 0) dict += ", ";
    dict += std::to_string(shape[i]);
  }
  if (shape.size() == 1) dict += ",";
  dict += "), }";
  const std::size_t unpadded = 10 + dict.size() + 1;  // magic (6), version (2), length (2), dict, '\n'
  dict.append((64 - unpadded % 64) % 64, ' ');
  dict += '\n';
  check(dict.size() <= 0xFFFF, "npy", "header too long for .npy version 1.0");
  std::string header(kNpyMagic, 6);
  header.push_back('\x01');
  header.push_back('\x00');
  putLittleEndian(header, static_cast<std::uint16_t>(dict.size()), 2);
  return header + dict;
}

/// '<f8' bytes of doubles: a view of `values` on a little-endian host, a byte-swapped copy otherwise.
inline NpyBytes npyDoubles(const std::vector<std::size_t>& shape, const double* values, std::size_t count) {
  NpyBytes bytes;
  bytes.header = npyHeader("<f8", shape);
  bytes.data_size = count * sizeof(double);
  if (hostIsLittleEndian()) {
    bytes.view = reinterpret_cast<const char*>(values);
  } else {
    for (std::size_t i = 0; i < count; ++i) {
      std::uint64_t bits = 0;
      std::memcpy(&bits, values + i, sizeof(bits));
      putLittleEndian(bytes.buffer, bits, 8);
    }
  }
  return bytes;
}

inline NpyBytes npyBytes(const NpyArray& array, const std::string& where) {
  if (array.isString()) {
    check(array.strings.size() == array.size(), where, array.strings.size(), " strings for ", array.size(),
          " elements");
    std::vector<std::u32string> code_points;
    std::size_t width = 1;  // numpy's '<U0' is odd; use at least one code point
    for (const auto& s : array.strings) {
      code_points.push_back(utf8ToCodePoints(s, where));
      width = std::max(width, code_points.back().size());
    }
    NpyBytes bytes;
    bytes.header = npyHeader("<U" + std::to_string(width), array.shape);
    for (const auto& s : code_points) {
      for (std::size_t i = 0; i < width; ++i) putLittleEndian(bytes.buffer, i < s.size() ? s[i] : 0u, 4);
    }
    bytes.data_size = bytes.buffer.size();
    return bytes;
  }
  check(array.numbers.size() == array.size(), where, array.numbers.size(), " values for ", array.size(),
        " elements");
  NpyBytes bytes = npyDoubles(array.shape, array.numbers.data(), array.numbers.size());
  if (bytes.view != nullptr) {  // own a copy: `array` may be a temporary
    bytes.buffer.assign(bytes.view, bytes.data_size);
    bytes.view = nullptr;
  }
  return bytes;
}

/// A minimal reader of the Python dict literal of a .npy header.
class NpyHeaderParser {
 public:
  NpyHeaderParser(const std::string& text, const std::string& where) : text_(text), where_(where) {}

  void parse(std::string& descr, bool& fortran_order, std::vector<std::size_t>& shape) {
    bool have_descr = false, have_order = false, have_shape = false;
    expect('{');
    while (true) {
      skipSpace();
      if (peek() == '}') break;
      const std::string key = quoted();
      expect(':');
      skipSpace();
      if (key == "descr") {
        if (peek() == '[') fail("structured dtypes (a list of fields) are not supported");
        descr = quoted();
        have_descr = true;
      } else if (key == "fortran_order") {
        fortran_order = boolean();
        have_order = true;
      } else if (key == "shape") {
        shape = tuple();
        have_shape = true;
      } else {
        fail("unexpected key '" + key + "'");
      }
      skipSpace();
      if (peek() == ',') {
        ++pos_;
        continue;
      }
      skipSpace();
      if (peek() != '}') fail("expected ',' or '}'");
    }
    if (!have_descr || !have_order || !have_shape) fail("expected the keys 'descr', 'fortran_order' and 'shape'");
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    std::string header = text_;  // without the padding and the '\n' that ends it: the message stays one line
    while (!header.empty() && std::isspace(static_cast<unsigned char>(header.back()))) header.pop_back();
    for (char& c : header)
      if (c == '\n' || c == '\r') c = ' ';
    throw Error(where_, str("bad .npy header at character ", pos_, ": ", what, " (header: ", header, ")"));
  }
  char peek() const { return pos_ < text_.size() ? text_[pos_] : '\0'; }
  void skipSpace() {
    while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\t' || text_[pos_] == '\n')) ++pos_;
  }
  void expect(char c) {
    skipSpace();
    if (peek() != c) fail(std::string("expected '") + c + "'");
    ++pos_;
  }
  std::string quoted() {
    skipSpace();
    const char quote = peek();
    if (quote != '\'' && quote != '"') fail("expected a quoted string");
    const std::size_t end = text_.find(quote, pos_ + 1);
    if (end == std::string::npos) fail("unterminated string");
    std::string value = text_.substr(pos_ + 1, end - pos_ - 1);
    pos_ = end + 1;
    return value;
  }
  bool boolean() {
    if (text_.compare(pos_, 4, "True") == 0) {
      pos_ += 4;
      return true;
    }
    if (text_.compare(pos_, 5, "False") == 0) {
      pos_ += 5;
      return false;
    }
    fail("expected True or False");
  }
  std::vector<std::size_t> tuple() {
    expect('(');
    std::vector<std::size_t> values;
    while (true) {
      skipSpace();
      if (peek() == ')') {
        ++pos_;
        return values;
      }
      if (!std::isdigit(static_cast<unsigned char>(peek()))) fail("expected a dimension");
      std::size_t value = 0;
      while (std::isdigit(static_cast<unsigned char>(peek()))) {
        const std::size_t digit = static_cast<std::size_t>(peek() - '0');
        if (value > (std::numeric_limits<std::size_t>::max() - digit) / 10) fail("dimension too large");
        value = value * 10 + digit;
        ++pos_;
      }
      if (peek() == 'L') ++pos_;  // Python 2 long
      values.push_back(value);
      skipSpace();
      if (peek() == ',') {
        ++pos_;
      } else if (peek() != ')') {
        fail("expected ',' or ')' in the shape");
      }
    }
  }

  const std::string& text_;
  const std::string& where_;
  std::size_t pos_ = 0;
};

/// The element type a dtype string names.
struct NpyDtype {
  char kind = 0;       ///< 'f', 'i', 'u', 'b', 'U' or 'S'
  std::size_t size = 0;  ///< bytes per element
  bool big_endian = false;
};

inline NpyDtype parseDtype(const std::string& descr, const std::string& where) {
  NpyDtype dtype;
  const auto bad = [&](const std::string& why) {
    return Error(where, str("unsupported .npy dtype '", descr, "': ", why));
  };
  if (descr.size() < 2) throw bad("expected e.g. '<f8'");
  std::size_t i = 0;
  if (descr[0] == '<' || descr[0] == '>' || descr[0] == '|' || descr[0] == '=') {
    dtype.big_endian = descr[0] == '>' || (descr[0] == '=' && !hostIsLittleEndian());
    i = 1;
  }
  dtype.kind = descr[i];
  if (dtype.kind == 'O')
    throw bad("object arrays are pickled Python objects; save names as numpy.array(names) ('<U' strings)");
  const std::string digits = descr.substr(i + 1);
  if (digits.empty() || !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
    throw bad("expected a kind letter and a size");
  if (digits.size() > 9) throw bad("size too large");
  const std::size_t count = std::stoul(digits);
  switch (dtype.kind) {
    case 'f':
      if (count != 4 && count != 8) throw bad("floats must be 4 or 8 bytes");
      dtype.size = count;
      break;
    case 'i':
    case 'u':
      if (count != 1 && count != 2 && count != 4 && count != 8) throw bad("integers must be 1, 2, 4 or 8 bytes");
      dtype.size = count;
      break;
    case 'b':
      if (count != 1) throw bad("booleans are 1 byte");
      dtype.size = 1;
      break;
    case 'U':
    case 'S':
      // A zero-width string would let a shape of any size pass the data-size check with no data at all.
      if (count == 0) throw bad("strings of width 0 (expected e.g. '<U12')");
      dtype.size = dtype.kind == 'U' ? 4 * count : count;
      break;
    default:
      throw bad("mmc reads floats, integers, booleans and strings");
  }
  return dtype;
}

/// Parses a whole .npy file held in `bytes` (its size known); `where` names the file (and entry) in errors.
inline NpyArray parseNpy(const unsigned char* bytes, std::size_t size, const std::string& where) {
  check(size >= 10 && std::memcmp(bytes, kNpyMagic, 6) == 0, where,
        "not a .npy file (expected the magic string \\x93NUMPY)");
  const int major = bytes[6];
  const int minor = bytes[7];
  check((major == 1 || major == 2 || major == 3) && minor == 0, where, "unsupported .npy format version ", major,
        ".", minor, " (expected 1.0, 2.0 or 3.0)");
  const std::size_t length_bytes = major == 1 ? 2 : 4;
  check(size >= 8 + length_bytes, where, "truncated .npy header");
  const std::size_t header_length = static_cast<std::size_t>(getLittleEndian(bytes + 8, static_cast<int>(length_bytes)));
  const std::size_t data_start = 8 + length_bytes + header_length;
  check(data_start <= size, where, "truncated .npy header: it says ", header_length, " bytes, the file has ",
        size - 8 - length_bytes, " after it");
  const std::string header(reinterpret_cast<const char*>(bytes) + 8 + length_bytes, header_length);

  NpyArray array;
  bool fortran_order = false;
  NpyHeaderParser(header, where).parse(array.descr, fortran_order, array.shape);
  check(!fortran_order, where, "Fortran-order arrays are not supported (save a C-order array: numpy.ascontiguousarray)");
  const NpyDtype dtype = parseDtype(array.descr, where);
  std::size_t count = 1;
  for (std::size_t d : array.shape) {
    check(d == 0 || count <= std::numeric_limits<std::size_t>::max() / d, where, "shape too large");
    count *= d;
  }
  check(dtype.size == 0 || count <= std::numeric_limits<std::size_t>::max() / dtype.size, where, "shape too large");
  const std::size_t data_size = count * dtype.size;
  check(size - data_start == data_size, where, "the data should be ", data_size, " bytes (", count, " x ",
        dtype.size, " bytes for shape and dtype '", array.descr, "'), the file has ", size - data_start);
  const unsigned char* data = bytes + data_start;

  if (dtype.kind == 'U' || dtype.kind == 'S') {
    array.strings.reserve(count);
    for (std::size_t e = 0; e < count; ++e) {
      std::string value;
      if (dtype.kind == 'S') {
        const char* chars = reinterpret_cast<const char*>(data + e * dtype.size);
        value.assign(chars, std::find(chars, chars + dtype.size, '\0'));
        // NpyArray::strings are UTF-8 (what writeNpy writes back as '<U'): bytes that are not are refused here.
        utf8ToCodePoints(value, str(where, ": string ", e));
      } else {
        for (std::size_t i = 0; i < dtype.size / 4; ++i) {
          const unsigned char* p = data + e * dtype.size + 4 * i;
          const auto cp = static_cast<char32_t>(
              dtype.big_endian ? (std::uint32_t(p[0]) << 24 | std::uint32_t(p[1]) << 16 | std::uint32_t(p[2]) << 8 | p[3])
                               : static_cast<std::uint32_t>(getLittleEndian(p, 4)));
          if (cp == 0) break;
          check(cp <= 0x10FFFF && (cp < 0xD800 || cp > 0xDFFF), where, "invalid code point ", std::uint32_t(cp),
                " in string ", e);
          appendUtf8(value, cp);
        }
      }
      array.strings.push_back(std::move(value));
    }
    return array;
  }

  array.numbers.resize(count);
  const bool swap = dtype.big_endian == hostIsLittleEndian() && dtype.size > 1;
  for (std::size_t e = 0; e < count; ++e) {
    unsigned char element[8];
    std::memcpy(element, data + e * dtype.size, dtype.size);
    if (swap) std::reverse(element, element + dtype.size);
    double value = 0.0;
    switch (dtype.kind) {
      case 'f':
        if (dtype.size == 8) {
          std::memcpy(&value, element, 8);
        } else {
          float single = 0.0f;
          std::memcpy(&single, element, 4);
          value = single;
        }
        break;
      case 'i': {
        std::int64_t integer = 0;
        if (dtype.size == 1) { std::int8_t v; std::memcpy(&v, element, 1); integer = v; }
        if (dtype.size == 2) { std::int16_t v; std::memcpy(&v, element, 2); integer = v; }
        if (dtype.size == 4) { std::int32_t v; std::memcpy(&v, element, 4); integer = v; }
        if (dtype.size == 8) { std::int64_t v; std::memcpy(&v, element, 8); integer = v; }
        value = static_cast<double>(integer);
        break;
      }
      case 'u': {
        std::uint64_t integer = 0;
        if (dtype.size == 1) { std::uint8_t v; std::memcpy(&v, element, 1); integer = v; }
        if (dtype.size == 2) { std::uint16_t v; std::memcpy(&v, element, 2); integer = v; }
        if (dtype.size == 4) { std::uint32_t v; std::memcpy(&v, element, 4); integer = v; }
        if (dtype.size == 8) { std::uint64_t v; std::memcpy(&v, element, 8); integer = v; }
        value = static_cast<double>(integer);
        break;
      }
      case 'b':
        value = element[0] != 0 ? 1.0 : 0.0;
        break;
      default:
        break;
    }
    array.numbers[e] = value;
  }
  return array;
}

inline std::string readBinaryFile(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  check(in.is_open(), file.string(), "cannot open the file");
  const std::streamoff size = in.tellg();
  check(size >= 0, file.string(), "cannot read the file");
  std::string contents(static_cast<std::size_t>(size), '\0');
  in.seekg(0);
  in.read(contents.data(), size);
  check(!in.fail() && in.gcount() == size, file.string(), "cannot read the file");
  return contents;
}

/// One entry of a zip archive to write.
struct ZipEntry {
  std::string name;
  NpyBytes bytes;
};

/// Writes a zip archive of stored (uncompressed) entries: local headers, data, central directory, end record; Zip64
/// records where a size or offset needs them (or for every entry when `force_zip64`, as numpy.savez does).
inline void writeZip(std::ostream& out, const std::vector<ZipEntry>& entries, bool force_zip64) {
  constexpr std::uint64_t kLimit = 0xFFFFFFFFu;
  const std::uint16_t kDosDate = (0 << 9) | (1 << 5) | 1;  // 1980-01-01, the zip epoch: reproducible files
  std::string central;
  std::uint64_t offset = 0;
  const auto put = [&out, &offset](const std::string& bytes) {
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    offset += bytes.size();
  };
  for (const ZipEntry& entry : entries) {
    const std::uint64_t size = entry.bytes.header.size() + entry.bytes.data_size;
    std::uint32_t crc = crc32(entry.bytes.header.data(), entry.bytes.header.size());
    crc = crc32(entry.bytes.data(), entry.bytes.data_size, crc);
    const bool zip64_size = force_zip64 || size >= kLimit;
    const bool zip64_offset = force_zip64 || offset >= kLimit;
    const bool utf8_name = std::any_of(entry.name.begin(), entry.name.end(),
                                       [](char c) { return static_cast<unsigned char>(c) >= 0x80; });
    const std::uint16_t flags = utf8_name ? (1u << 11) : 0u;
    const std::uint16_t version = (zip64_size || zip64_offset) ? 45 : 20;

    std::string local;
    putLittleEndian(local, 0x04034b50u, 4);
    putLittleEndian(local, version, 2);
    putLittleEndian(local, flags, 2);
    putLittleEndian(local, 0u, 2);  // method: stored
    putLittleEndian(local, 0u, 2);  // time
    putLittleEndian(local, kDosDate, 2);
    putLittleEndian(local, crc, 4);
    putLittleEndian(local, zip64_size ? kLimit : size, 4);  // compressed size
    putLittleEndian(local, zip64_size ? kLimit : size, 4);  // uncompressed size
    putLittleEndian(local, entry.name.size(), 2);
    putLittleEndian(local, zip64_size ? 20u : 0u, 2);
    local += entry.name;
    if (zip64_size) {
      putLittleEndian(local, 0x0001u, 2);
      putLittleEndian(local, 16u, 2);
      putLittleEndian(local, size, 8);
      putLittleEndian(local, size, 8);
    }
    const std::uint64_t local_offset = offset;
    put(local);
    out.write(entry.bytes.header.data(), static_cast<std::streamsize>(entry.bytes.header.size()));
    out.write(entry.bytes.data(), static_cast<std::streamsize>(entry.bytes.data_size));
    offset += size;

    std::string extra;
    if (zip64_size || zip64_offset) {
      putLittleEndian(extra, 0x0001u, 2);
      putLittleEndian(extra, (zip64_size ? 16u : 0u) + (zip64_offset ? 8u : 0u), 2);
      if (zip64_size) {
        putLittleEndian(extra, size, 8);
        putLittleEndian(extra, size, 8);
      }
      if (zip64_offset) putLittleEndian(extra, local_offset, 8);
    }
    putLittleEndian(central, 0x02014b50u, 4);
    putLittleEndian(central, version, 2);  // made by (MS-DOS attributes)
    putLittleEndian(central, version, 2);  // needed
    putLittleEndian(central, flags, 2);
    putLittleEndian(central, 0u, 2);
    putLittleEndian(central, 0u, 2);
    putLittleEndian(central, kDosDate, 2);
    putLittleEndian(central, crc, 4);
    putLittleEndian(central, zip64_size ? kLimit : size, 4);
    putLittleEndian(central, zip64_size ? kLimit : size, 4);
    putLittleEndian(central, entry.name.size(), 2);
    putLittleEndian(central, extra.size(), 2);
    putLittleEndian(central, 0u, 2);  // comment length
    putLittleEndian(central, 0u, 2);  // disk number
    putLittleEndian(central, 0u, 2);  // internal attributes
    putLittleEndian(central, 0u, 4);  // external attributes
    putLittleEndian(central, zip64_offset ? kLimit : local_offset, 4);
    central += entry.name;
    central += extra;
  }
  const std::uint64_t central_offset = offset;
  put(central);
  const bool zip64_end = force_zip64 || entries.size() >= 0xFFFF || central_offset >= kLimit ||
                         central.size() >= kLimit;
  if (zip64_end) {
    const std::uint64_t record_offset = offset;
    std::string record;
    putLittleEndian(record, 0x06064b50u, 4);
    putLittleEndian(record, 44u, 8);  // size of the rest of the record
    putLittleEndian(record, 45u, 2);
    putLittleEndian(record, 45u, 2);
    putLittleEndian(record, 0u, 4);
    putLittleEndian(record, 0u, 4);
    putLittleEndian(record, entries.size(), 8);
    putLittleEndian(record, entries.size(), 8);
    putLittleEndian(record, central.size(), 8);
    putLittleEndian(record, central_offset, 8);
    putLittleEndian(record, 0x07064b50u, 4);  // locator
    putLittleEndian(record, 0u, 4);
    putLittleEndian(record, record_offset, 8);
    putLittleEndian(record, 1u, 4);
    put(record);
  }
  std::string end;
  putLittleEndian(end, 0x06054b50u, 4);
  putLittleEndian(end, 0u, 2);
  putLittleEndian(end, 0u, 2);
  putLittleEndian(end, zip64_end ? 0xFFFFu : entries.size(), 2);
  putLittleEndian(end, zip64_end ? 0xFFFFu : entries.size(), 2);
  putLittleEndian(end, zip64_end ? kLimit : central.size(), 4);
  putLittleEndian(end, zip64_end ? kLimit : central_offset, 4);
  putLittleEndian(end, 0u, 2);
  put(end);
}

/// A stored entry of a zip archive: its name and where its bytes are in the archive.
struct ZipMember {
  std::string name;
  std::size_t offset = 0;
  std::size_t size = 0;
};

/// The stored entries of a zip archive held in `archive`, found through its central directory (so data descriptors
/// and Zip64 extra fields need no special case), each CRC-32 checked. Throws mmc::Error(where) for a truncated or
/// corrupt archive, an encrypted or compressed entry.
inline std::vector<ZipMember> zipMembers(const std::string& archive, const std::string& where) {
  const auto* bytes = reinterpret_cast<const unsigned char*>(archive.data());
  const std::size_t size = archive.size();
  const auto u = [&](std::size_t at, int count) -> std::uint64_t {
    check(at + static_cast<std::size_t>(count) <= size, where, "truncated zip archive (a record at byte ", at,
          " runs past the end of the file)");
    return getLittleEndian(bytes + at, count);
  };
  check(size >= 22, where, "not a zip (.npz) archive: too short for its end record");
  std::size_t end = std::string::npos;
  const std::size_t lowest = size > 22 + 0xFFFF ? size - 22 - 0xFFFF : 0;
  for (std::size_t at = size - 22 + 1; at-- > lowest;) {
    if (getLittleEndian(bytes + at, 4) == 0x06054b50u) {
      end = at;
      break;
    }
  }
  check(end != std::string::npos, where, "not a zip (.npz) archive: no end of central directory record (a ",
        "truncated file?)");
  std::uint64_t count = u(end + 10, 2);
  std::uint64_t central_size = u(end + 12, 4);
  std::uint64_t central_offset = u(end + 16, 4);
  if ((count == 0xFFFF || central_size == 0xFFFFFFFFu || central_offset == 0xFFFFFFFFu) && end >= 20 &&
      u(end - 20, 4) == 0x07064b50u) {
    const std::uint64_t record = u(end - 20 + 8, 8);
    check(record + 56 <= size && u(static_cast<std::size_t>(record), 4) == 0x06064b50u, where,
          "bad Zip64 end of central directory record");
    count = u(static_cast<std::size_t>(record) + 32, 8);
    central_size = u(static_cast<std::size_t>(record) + 40, 8);
    central_offset = u(static_cast<std::size_t>(record) + 48, 8);
  }
  check(central_offset + central_size <= size, where, "truncated zip archive: the central directory (", central_size,
        " bytes at ", central_offset, ") runs past the end of the file (", size, " bytes)");
  std::vector<ZipMember> members;
  std::size_t at = static_cast<std::size_t>(central_offset);
  for (std::uint64_t i = 0; i < count; ++i) {
    check(u(at, 4) == 0x02014b50u, where, "bad zip central directory entry ", i, " at byte ", at);
    const auto flags = static_cast<std::uint32_t>(u(at + 8, 2));
    const auto method = static_cast<std::uint32_t>(u(at + 10, 2));
    const auto crc = static_cast<std::uint32_t>(u(at + 16, 4));
    std::uint64_t compressed = u(at + 20, 4);
    std::uint64_t uncompressed = u(at + 24, 4);
    const std::size_t name_length = static_cast<std::size_t>(u(at + 28, 2));
    const std::size_t extra_length = static_cast<std::size_t>(u(at + 30, 2));
    const std::size_t comment_length = static_cast<std::size_t>(u(at + 32, 2));
    std::uint64_t local = u(at + 42, 4);
    check(at + 46 + name_length + extra_length <= size, where, "truncated zip central directory");
    ZipMember member;
    member.name = archive.substr(at + 46, name_length);
    const std::string entry_where = where + " [" + member.name + "]";
    // Zip64 extended information: the 8-byte values of the fields that are 0xFFFFFFFF, in this order.
    for (std::size_t e = at + 46 + name_length; e + 4 <= at + 46 + name_length + extra_length;) {
      const std::uint64_t id = u(e, 2);
      const std::size_t length = static_cast<std::size_t>(u(e + 2, 2));
      if (id == 0x0001) {
        std::size_t field = e + 4;
        const std::size_t field_end = e + 4 + length;
        for (std::uint64_t* value : {&uncompressed, &compressed, &local}) {
          if (*value == 0xFFFFFFFFu && field + 8 <= field_end) {
            *value = u(field, 8);
            field += 8;
          }
        }
      }
      e += 4 + length;
    }
    check((flags & 1u) == 0, entry_where, "encrypted zip entries are not supported");
    check(method == 0, entry_where, "compressed zip entry (method ", method, method == 8 ? ", deflate" : "",
          "): mmc reads .npz files with stored entries as numpy.savez writes them, not numpy.savez_compressed");
    check(compressed == uncompressed, entry_where, "stored entry with compressed size ", compressed,
          " != uncompressed size ", uncompressed);
    check(local + 30 <= size && u(static_cast<std::size_t>(local), 4) == 0x04034b50u, where, "bad zip local header of '",
          member.name, "' at byte ", local);
    const std::size_t data = static_cast<std::size_t>(local) + 30 + static_cast<std::size_t>(u(local + 26, 2)) +
                             static_cast<std::size_t>(u(local + 28, 2));
    check(data + uncompressed <= size, entry_where, "truncated: the entry's ", uncompressed,
          " bytes run past the end of the file");
    member.offset = data;
    member.size = static_cast<std::size_t>(uncompressed);
    check(crc32(bytes + data, member.size) == crc, entry_where, "CRC-32 mismatch (a corrupt file)");
    members.push_back(std::move(member));
    at += 46 + name_length + extra_length + comment_length;
  }
  return members;
}

}  // namespace detail

inline NpyArray NpyArray::unicode(std::vector<std::string> values) {
  NpyArray array;
  array.shape = {values.size()};
  array.strings = std::move(values);
  std::size_t width = 1;
  for (const auto& s : array.strings) width = std::max(width, detail::utf8ToCodePoints(s, "NpyArray").size());
  array.descr = "<U" + std::to_string(width);
  return array;
}

/// Writes one array as a .npy version 1.0 file, atomically: numeric arrays as '<f8' (whatever `descr` says, the
/// values being doubles), string arrays as '<U<n>'.
inline void writeNpy(const std::filesystem::path& file, const NpyArray& array) {
  const detail::NpyBytes bytes = detail::npyBytes(array, file.string());
  writeFileAtomically(file, [&bytes](std::ostream& out) {
    out.write(bytes.header.data(), static_cast<std::streamsize>(bytes.header.size()));
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.data_size));
  });
}

/// Parses the bytes of a .npy file; `where` names it in errors.
inline NpyArray parseNpy(const std::string& bytes, const std::string& where) {
  return detail::parseNpy(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), where);
}

/// Reads a .npy file. Throws mmc::Error naming the file for a bad magic string, version or header, an unsupported
/// dtype, Fortran order, or a data size that does not match the shape.
inline NpyArray readNpy(const std::filesystem::path& file) {
  return parseNpy(detail::readBinaryFile(file), file.string());
}

/// Writes arrays as a .npz archive of stored `<name>.npy` entries, in the given order, atomically.
inline void writeNpz(const std::filesystem::path& file, const std::vector<std::pair<std::string, NpyArray>>& arrays) {
  std::vector<detail::ZipEntry> entries;
  for (const auto& [name, array] : arrays) {
    check(!name.empty(), file.string(), "an array without a name");
    entries.push_back({name + ".npy", detail::npyBytes(array, file.string() + " [" + name + "]")});
  }
  writeFileAtomically(file, [&entries](std::ostream& out) { detail::writeZip(out, entries, false); });
}

/// Reads every array of a .npz archive, by name (the entry names without ".npy"), in archive order (the archive is
/// read into memory whole, then parsed). Throws
/// mmc::Error naming the file (and the entry) for a truncated or corrupt archive, a compressed entry, an entry that
/// is not a .npy file, or any .npy error.
inline std::vector<std::pair<std::string, NpyArray>> readNpz(const std::filesystem::path& file) {
  const std::string where = file.string();
  const std::string archive = detail::readBinaryFile(file);
  std::vector<std::pair<std::string, NpyArray>> arrays;
  for (const detail::ZipMember& member : detail::zipMembers(archive, where)) {
    const std::string entry_where = where + " [" + member.name + "]";
    check(member.name.size() > 4 && member.name.compare(member.name.size() - 4, 4, ".npy") == 0, entry_where,
          "not a .npy entry");
    arrays.emplace_back(member.name.substr(0, member.name.size() - 4),
                        detail::parseNpy(reinterpret_cast<const unsigned char*>(archive.data()) + member.offset,
                                         member.size, entry_where));
  }
  return arrays;
}

namespace detail {

inline const NpyArray& npzArray(const std::vector<std::pair<std::string, NpyArray>>& arrays, const std::string& name,
                                const std::string& where) {
  for (const auto& [key, array] : arrays)
    if (key == name) return array;
  std::string names;
  for (const auto& entry : arrays) names += (names.empty() ? "" : ", ") + entry.first;
  throw Error(where, str("no array '", name, "' (the file has: ", names.empty() ? "nothing" : names, ")"));
}

inline std::string shapeString(const std::vector<std::size_t>& shape) {
  std::string text = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) text += (i ? ", " : "") + std::to_string(shape[i]);
  return text + (shape.size() == 1 ? ",)" : ")");
}

inline std::vector<std::string> npzNames(const std::vector<std::pair<std::string, NpyArray>>& arrays,
                                         const std::string& name, std::size_t expected, const std::string& where) {
  const NpyArray& array = npzArray(arrays, name, where);
  check(array.isString() && array.shape.size() == 1, where, "'", name, "' must be a 1-d string array, got dtype '",
        array.descr, "' shape ", shapeString(array.shape));
  check(array.shape[0] == expected, where, "'", name, "' has ", array.shape[0], " names, expected ", expected);
  return array.strings;
}

inline double npzFps(const std::vector<std::pair<std::string, NpyArray>>& arrays, const std::string& where) {
  const NpyArray& fps = npzArray(arrays, "fps", where);
  check(!fps.isString() && fps.size() == 1 && fps.shape.size() <= 1, where,
        "'fps' must be a number (a 0-d array), got dtype '", fps.descr, "' shape ", shapeString(fps.shape));
  check(std::isfinite(fps.numbers[0]) && fps.numbers[0] > 0.0, where, "'fps' must be positive, got ", fps.numbers[0]);
  return fps.numbers[0];
}

}  // namespace detail

/// Writes Detections as a .npz archive: `detections` (frames x cameras x keypoints x 3, '<f8': u, v in pixels and the
/// confidence; missing observations NaN, NaN, 0), `camera_names`, `keypoint_names` ('<U'), `fps` (0-d '<f8').
/// Atomic; the detections are written straight from memory. Throws mmc::Error naming the file.
inline void writeDetectionsNpz(const std::filesystem::path& file, const Detections& detections) {
  const std::string where = file.string();
  const std::size_t frames = static_cast<std::size_t>(detections.frames);
  const std::size_t cameras = detections.camera_names.size();
  const std::size_t keypoints = detections.keypoint_names.size();
  check(detections.values.size() == frames * cameras * keypoints * 3, where, "Detections hold ",
        detections.values.size(), " values, expected ", frames, " x ", cameras, " x ", keypoints, " x 3");
  check(std::isfinite(detections.fps) && detections.fps > 0.0, where, "fps must be positive, got ", detections.fps);
  std::vector<detail::ZipEntry> entries;
  entries.push_back({"detections.npy", detail::npyDoubles({frames, cameras, keypoints, 3}, detections.values.data(),
                                                          detections.values.size())});
  entries.push_back({"camera_names.npy", detail::npyBytes(NpyArray::unicode(detections.camera_names), where)});
  entries.push_back({"keypoint_names.npy", detail::npyBytes(NpyArray::unicode(detections.keypoint_names), where)});
  entries.push_back({"fps.npy", detail::npyBytes(NpyArray::scalar(detections.fps), where)});
  writeFileAtomically(file, [&entries](std::ostream& out) { detail::writeZip(out, entries, false); });
}

/// Reads Detections written by writeDetectionsNpz() or by numpy.savez with the same arrays (`detections` of any
/// float or integer dtype, frames x cameras x keypoints x 3; the names as string arrays; `fps` a positive number).
/// Throws mmc::Error naming the file and the array whose dtype or shape is wrong.
inline Detections readDetectionsNpz(const std::filesystem::path& file) {
  const std::string where = file.string();
  auto arrays = readNpz(file);
  const NpyArray& values = detail::npzArray(arrays, "detections", where);
  check(!values.isString() && values.shape.size() == 4 && values.shape[3] == 3, where,
        "'detections' must be a numeric frames x cameras x keypoints x 3 array, got dtype '", values.descr, "' shape ",
        detail::shapeString(values.shape));
  check(values.shape[0] <= static_cast<std::size_t>(std::numeric_limits<int>::max()), where, "too many frames");
  Detections detections;
  detections.camera_names = detail::npzNames(arrays, "camera_names", values.shape[1], where);
  detections.keypoint_names = detail::npzNames(arrays, "keypoint_names", values.shape[2], where);
  detections.fps = detail::npzFps(arrays, where);
  detections.frames = static_cast<int>(values.shape[0]);
  for (auto& [name, array] : arrays)
    if (name == "detections") detections.values = std::move(array.numbers);
  return detections;
}

/// Writes MarkerTrajectories as a .npz archive: `trajectories` (frames x markers x 3, '<f8', metres in the world
/// frame, Z up; missing points NaN), `confidence` (frames x markers), `marker_names` ('<U'), `fps` (0-d '<f8').
inline void writeTrajectoriesNpz(const std::filesystem::path& file, const MarkerTrajectories& trajectories) {
  const std::string where = file.string();
  const std::size_t frames = static_cast<std::size_t>(trajectories.frames);
  const std::size_t markers = trajectories.marker_names.size();
  check(trajectories.xyz.size() == frames * markers * 3 && trajectories.confidence.size() == frames * markers, where,
        "MarkerTrajectories hold ", trajectories.xyz.size(), " coordinates and ", trajectories.confidence.size(),
        " confidences, expected ", frames, " x ", markers, " x 3 and ", frames, " x ", markers);
  check(std::isfinite(trajectories.fps) && trajectories.fps > 0.0, where, "fps must be positive, got ",
        trajectories.fps);
  std::vector<detail::ZipEntry> entries;
  entries.push_back({"trajectories.npy", detail::npyDoubles({frames, markers, 3}, trajectories.xyz.data(),
                                                            trajectories.xyz.size())});
  entries.push_back({"confidence.npy", detail::npyDoubles({frames, markers}, trajectories.confidence.data(),
                                                          trajectories.confidence.size())});
  entries.push_back({"marker_names.npy", detail::npyBytes(NpyArray::unicode(trajectories.marker_names), where)});
  entries.push_back({"fps.npy", detail::npyBytes(NpyArray::scalar(trajectories.fps), where)});
  writeFileAtomically(file, [&entries](std::ostream& out) { detail::writeZip(out, entries, false); });
}

/// Reads MarkerTrajectories written by writeTrajectoriesNpz() (or numpy.savez with the same arrays).
inline MarkerTrajectories readTrajectoriesNpz(const std::filesystem::path& file) {
  const std::string where = file.string();
  auto arrays = readNpz(file);
  const NpyArray& xyz = detail::npzArray(arrays, "trajectories", where);
  check(!xyz.isString() && xyz.shape.size() == 3 && xyz.shape[2] == 3, where,
        "'trajectories' must be a numeric frames x markers x 3 array, got dtype '", xyz.descr, "' shape ",
        detail::shapeString(xyz.shape));
  check(xyz.shape[0] <= static_cast<std::size_t>(std::numeric_limits<int>::max()), where, "too many frames");
  const NpyArray& confidence = detail::npzArray(arrays, "confidence", where);
  check(!confidence.isString() && confidence.shape == std::vector<std::size_t>{xyz.shape[0], xyz.shape[1]}, where,
        "'confidence' must be a numeric frames x markers array ", detail::shapeString({xyz.shape[0], xyz.shape[1]}),
        ", got dtype '", confidence.descr, "' shape ", detail::shapeString(confidence.shape));
  MarkerTrajectories trajectories;
  trajectories.marker_names = detail::npzNames(arrays, "marker_names", xyz.shape[1], where);
  trajectories.fps = detail::npzFps(arrays, where);
  trajectories.frames = static_cast<int>(xyz.shape[0]);
  for (auto& [name, array] : arrays) {
    if (name == "trajectories") trajectories.xyz = std::move(array.numbers);
    if (name == "confidence") trajectories.confidence = std::move(array.numbers);
  }
  return trajectories;
}

}  // namespace mmc::io
