// The conventions of mmc's JSON outputs (`mmc eval --json`, `mmc model info --json`): nlohmann::json documents,
// written with io::writeFileAtomically, units in the key names, non-finite numbers as null.
#pragma once

#include <nlohmann/json.hpp>

#include <cmath>

namespace mmc::io {

/// A number as mmc's JSON files write it: null when it is not finite (NaN, unbounded limits).
inline nlohmann::json jsonNumber(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }

}  // namespace mmc::io
