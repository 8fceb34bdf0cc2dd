// mmc::Error, the one exception type of mmc, and the checks that build its messages.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace mmc {

/// The one exception mmc throws. Its message names where the problem is (a file, a line or element) and what was
/// expected, e.g. "model.urdf: joint 'knee_r': planar joints are not supported (expected fixed, revolute,
/// continuous, prismatic or floating)". Tools catch it, print `what()` and exit non-zero.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
  Error(const std::string& where, const std::string& message)
      : std::runtime_error(where.empty() ? message : where + ": " + message), where_(where) {}

  /// The file, element or function the error was found in ("" when unknown).
  const std::string& where() const noexcept { return where_; }

 private:
  std::string where_;
};

namespace detail {
inline void appendAll(std::ostringstream&) {}
template <typename First, typename... Rest>
void appendAll(std::ostringstream& out, First&& first, Rest&&... rest) {
  out << std::forward<First>(first);
  appendAll(out, std::forward<Rest>(rest)...);
}
}  // namespace detail

/// Concatenates the arguments with operator<< into a string (for error messages).
template <typename... Args>
std::string str(Args&&... args) {
  std::ostringstream out;
  out.precision(17);
  detail::appendAll(out, std::forward<Args>(args)...);
  return out.str();
}

/// Throws mmc::Error(where, message) unless `condition` holds. `where` (a string literal, a std::string) becomes a
/// std::string only then: a check that passes allocates nothing (forwardKinematics checks on every call).
template <typename Where, typename... Args>
void check(bool condition, const Where& where, Args&&... message) {
  if (!condition) throw Error(std::string(where), str(std::forward<Args>(message)...));
}

}  // namespace mmc
