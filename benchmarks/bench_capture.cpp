// mmc_bench_capture: the frame rate `mmc capture`'s recorder sustains with 2 and 4 GigE Vision fake cameras
// (arv-fake-gv-camera-0.8 processes on 127.0.0.1..4, inside a private network namespace: loopback only), and the
// CPU each camera costs this process while writing lossless FFV1 video.
//
// Each case records `--seconds` (default 2) at a requested rate, 640x480 Mono8, and counts what arrived. A rate is
// sustained when every camera's written frames come at 97 % of the rate or more (frames written per second over
// their span on the camera's clock) with no dropped, incomplete or overrun frame.
// CPU per camera = this process's user + system CPU time over the recording / wall time / cameras (the fakes run
// in their own processes and are not counted). The machine's load average is printed with the table: on a shared
// machine the fakes themselves lose frames long before the recorder does.
//
// Runs itself through tests/capture/netns.sh when it is not inside one already (exit 77 where namespaces are not
// allowed). Google Benchmark's timing rows follow the table (one iteration each; manual time = recording time).
#include <mmc/capture/aravis.hpp>
#include <mmc/capture/recorder.hpp>
#include <mmc/capture/video.hpp>

#include <benchmark/benchmark.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace {

namespace fs = std::filesystem;
using namespace mmc::capture;

double g_seconds = 2.0;
const char* g_fake = "arv-fake-gv-camera-0.8";

/// Whether a UDP socket is bound to address:3956 (reads /proc/net/udp: hex address, little-endian, and port 0F74).
bool udpPortOpen(int last_octet) {
  char wanted[32];
  std::snprintf(wanted, sizeof(wanted), "%02X00007F:0F74", last_octet);
  std::ifstream udp("/proc/net/udp");
  std::string line;
  while (std::getline(udp, line))
    if (line.find(wanted) != std::string::npos) return true;
  return false;
}

/// The fake camera processes of one case, stopped by their process ids.
class FakeCameras {
 public:
  explicit FakeCameras(int n) {
    for (int i = 1; i <= n; ++i) {
      const std::string address = "127.0.0." + std::to_string(i), serial = "BENCH" + std::to_string(i);
      std::vector<std::string> args = {g_fake, "-i", address, "-s", serial};
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      posix_spawn_file_actions_t files;
      posix_spawn_file_actions_init(&files);
      posix_spawn_file_actions_addopen(&files, 1, "/dev/null", O_WRONLY, 0);
      posix_spawn_file_actions_addopen(&files, 2, "/dev/null", O_WRONLY, 0);
      pid_t pid = 0;
      const int rc = posix_spawnp(&pid, g_fake, &files, nullptr, argv.data(), environ);
      posix_spawn_file_actions_destroy(&files);
      if (rc != 0) throw mmc::Error(g_fake, std::string("cannot start: ") + std::strerror(rc));
      pids_.push_back(pid);
      for (int wait = 0; !udpPortOpen(i); ++wait) {
        if (wait > 200) throw mmc::Error(g_fake, "did not open UDP port 3956 on " + address + " in 10 s");
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
    }
  }
  ~FakeCameras() {
    for (pid_t pid : pids_) kill(pid, SIGTERM);
    for (pid_t pid : pids_) waitpid(pid, nullptr, 0);
  }

 private:
  std::vector<pid_t> pids_;
};

double cpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

struct CaseResult {
  int cameras = 0;
  double fps = 0;
  double wall_s = 0, cpu_per_camera = 0;  // CPU fraction of one core per camera
  double min_rate = 0;                    // the slowest camera's received frames / s
  std::int64_t dropped = 0, incomplete = 0, overruns = 0;
  bool sustained = false;
};

CaseResult recordCase(int n, double fps) {
  FakeCameras fakes(n);
  std::vector<std::unique_ptr<AravisSource>> sources;
  std::vector<CameraSource*> pointers;
  CameraConfig config;
  config.fps = fps;
  config.width = 640;
  config.height = 480;
  config.exposure_us = std::min(10000.0, 0.5e6 / fps);
  for (int i = 1; i <= n; ++i) {
    sources.push_back(std::make_unique<AravisSource>("127.0.0." + std::to_string(i)));
    sources.back()->open();
    sources.back()->configure(config);
    pointers.push_back(sources.back().get());
  }
  const fs::path dir = fs::temp_directory_path() / ("mmc_bench_capture_" + std::to_string(getpid()));
  fs::create_directories(dir);
  RecorderOptions options;
  options.duration_s = g_seconds;
  options.progress_period_s = 0.02;
  Recorder recorder(pointers, options, [&](int camera, const Frame& first) {
    return std::make_unique<VideoFrameSink>(dir / ("cam" + std::to_string(camera + 1) + ".avi"), fps, first.width,
                                            first.height);
  });
  // CPU and wall time from the first frame of the last camera to start until the end (a progress callback sees
  // when every camera has frames).
  double cpu0 = cpuSeconds();
  auto wall0 = std::chrono::steady_clock::now();
  bool all_streaming = false;
  const std::vector<CameraLog> logs = recorder.run({}, [&](const RecorderProgress& p) {
    if (all_streaming) return;
    for (std::int64_t r : p.received)
      if (r == 0) return;
    all_streaming = true;
    cpu0 = cpuSeconds();
    wall0 = std::chrono::steady_clock::now();
  });
  CaseResult result;
  result.cameras = n;
  result.fps = fps;
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  result.cpu_per_camera = (cpuSeconds() - cpu0) / result.wall_s / n;
  result.min_rate = 1e9;
  for (const CameraLog& log : logs) {
    // Frames written per second over the span of the written frames (device clock).
    std::int64_t written = 0, first = -1, last = -1;
    for (const FrameRecord& r : log.frames) {
      if (r.fate != FrameFate::kWritten) continue;
      ++written;
      if (first < 0) first = r.device_timestamp_ns;
      last = r.device_timestamp_ns;
    }
    const double rate = written > 1 ? static_cast<double>(written - 1) / (static_cast<double>(last - first) * 1e-9) : 0;
    result.min_rate = std::min(result.min_rate, rate);
    result.dropped += log.dropped;
    result.incomplete += log.incomplete;
    result.overruns += log.overruns;
  }
  result.sustained =
      result.min_rate >= 0.97 * fps && result.dropped == 0 && result.incomplete == 0 && result.overruns == 0;
  fs::remove_all(dir);
  return result;
}

std::vector<CaseResult> g_results;

void BM_Record(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const double fps = static_cast<double>(state.range(1));
  for (auto _ : state) {
    const CaseResult r = recordCase(n, fps);
    state.SetIterationTime(r.wall_s);
    state.counters["received_fps"] = r.min_rate;
    state.counters["cpu_per_camera_pct"] = 100 * r.cpu_per_camera;
    state.counters["dropped"] = static_cast<double>(r.dropped);
    state.counters["incomplete"] = static_cast<double>(r.incomplete);
    state.counters["overruns"] = static_cast<double>(r.overruns);
    g_results.push_back(r);
  }
}
BENCHMARK(BM_Record)
    ->ArgsProduct({{2, 4}, {30, 60, 120, 240}})
    ->ArgNames({"cameras", "fps"})
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kSecond);

}  // namespace

int main(int argc, char** argv) {
  const char* inside = std::getenv("MMC_CAPTURE_NETNS");
  if (!inside || std::string(inside) != "1") {
    std::vector<char*> args = {const_cast<char*>("sh"), const_cast<char*>(MMC_SOURCE_DIR "/tests/capture/netns.sh")};
    for (int i = 0; i < argc; ++i) args.push_back(argv[i]);
    args.push_back(nullptr);
    execv("/bin/sh", args.data());
    std::perror("mmc_bench_capture: cannot run tests/capture/netns.sh");
    return 1;
  }
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--seconds=", 10) == 0)
      g_seconds = std::atof(argv[i] + 10);
    else if (std::strncmp(argv[i], "--fake=", 7) == 0)
      g_fake = argv[i] + 7;
    else
      argv[kept++] = argv[i];
  }
  argc = kept;
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  try {
    benchmark::RunSpecifiedBenchmarks();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mmc_bench_capture: %s\n", e.what());
    return 1;
  }
  benchmark::Shutdown();
  double load[3] = {0, 0, 0};
  getloadavg(load, 3);
  std::printf("\nSustained rates (640x480 Mono8, FFV1 video, %.1f s per case; load average %.1f on %u cores):\n",
              g_seconds, load[0], std::thread::hardware_concurrency());
  std::printf("  cameras  requested fps  slowest written fps  dropped  incomplete  overruns  CPU per camera  sustained\n");
  for (const CaseResult& r : g_results)
    std::printf("  %7d  %13.0f  %19.1f  %7lld  %10lld  %8lld  %13.1f%%  %9s\n", r.cameras, r.fps, r.min_rate,
                static_cast<long long>(r.dropped), static_cast<long long>(r.incomplete),
                static_cast<long long>(r.overruns), 100 * r.cpu_per_camera, r.sustained ? "yes" : "no");
  for (int n : {2, 4}) {
    double best = 0;
    for (const CaseResult& r : g_results)
      if (r.cameras == n && r.sustained) best = std::max(best, r.fps);
    std::printf("  %d cameras: sustained up to %s\n", n, best > 0 ? (std::to_string(static_cast<int>(best)) + " fps").c_str() : "none of the rates tried");
  }
  return 0;
}
