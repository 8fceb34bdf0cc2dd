// The mmc version (kept equal to the CMake project version; a test checks it).
#pragma once

#define MMC_VERSION_MAJOR 0
#define MMC_VERSION_MINOR 1
#define MMC_VERSION_PATCH 0
#define MMC_VERSION_STRING "0.1.0"

namespace mmc {
inline constexpr const char* kVersion = MMC_VERSION_STRING;
}  // namespace mmc
