// Reading outside files: OpenSim's walking2.c3d (Vicon, 44 markers x 1249 frames at 250 Hz, 12 analog channels at
// 2 kHz, 2 force platforms; 1.3 MB), from disk (io::readC3d) and from memory (io::parseC3d: header, parameters,
// markers, analog channels and both platforms' wrenches per analog sample), and writing its forces as a .mot.
//
// The results take about 6 MB (markers, residuals, analog values, four wrench series per platform): when the
// allocator hands back fresh pages each time (as after the disk read's 1.3 MB buffer is freed, or in a new
// process) a parse costs about 10 ms on the 2-core machine this was written on; run alone
// (--benchmark_filter=Parse), with the pages reused, 0.8 ms.
//
// Usage: mmc_bench_io [Google Benchmark flags]. The data are read from ../shared/data next to the source tree.

#include <mmc/io/c3d.hpp>

#include <benchmark/benchmark.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

const std::string kWalking2 =
    std::string(MMC_SOURCE_DIR) + "/../shared/data/c3d-walking/OpenSim/Tests/shared/walking2.c3d";

const std::string& walking2Bytes() {
  static const std::string bytes = [] {
    std::ifstream in(kWalking2, std::ios::binary);
    std::ostringstream contents;
    contents << in.rdbuf();
    return contents.str();
  }();
  return bytes;
}

void BM_ReadC3dWalking2(benchmark::State& state) {
  for (auto _ : state) {
    const mmc::io::C3dFile file = mmc::io::readC3d(kWalking2);
    benchmark::DoNotOptimize(file.markers.xyz.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(walking2Bytes().size()));
}
BENCHMARK(BM_ReadC3dWalking2)->Unit(benchmark::kMillisecond);

void BM_ParseC3dWalking2InMemory(benchmark::State& state) {
  const std::string& bytes = walking2Bytes();
  if (bytes.empty()) {
    state.SkipWithError(("cannot read " + kWalking2).c_str());
    return;
  }
  for (auto _ : state) {
    const mmc::io::C3dFile file = mmc::io::parseC3d(bytes, "walking2.c3d");
    benchmark::DoNotOptimize(file.platforms.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) * static_cast<std::int64_t>(bytes.size()));
}
BENCHMARK(BM_ParseC3dWalking2InMemory)->Unit(benchmark::kMillisecond);

void BM_ForcesMotTextWalking2(benchmark::State& state) {
  const mmc::io::C3dFile file = mmc::io::parseC3d(walking2Bytes(), "walking2.c3d");
  for (auto _ : state) {
    const std::string text = mmc::io::storageString(mmc::io::forcePlatformTable(file), true);
    benchmark::DoNotOptimize(text.data());
  }
}
BENCHMARK(BM_ForcesMotTextWalking2)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
