// The implicit MLP of the published pipeline (trajectory/implicit_mlp.hpp) at its published size: one training step
// on 300 frames x 87 keypoints (forward, backward, Adam) in GFLOP/s against this machine's sgemm peak measured in the
// same binary (Eigen's: no optimised BLAS is linked), the projected wall time of the published 50 000 steps, and the
// accuracy against steps on a synthetic trial with known truth.
//
// Speed: the step's GEMM operations (ImplicitMlp::trainingStepFlops: 6.1 GFLOP at 300 frames) over its wall time;
// the loss for the speed figures is a cheap quadratic pull, so the figure is the network's. The peak is Eigen's
// sgemm on 2048 x 2048 x 2048, once on one thread and once split into one row block per thread.
//
// Accuracy (--accuracy-steps N, 0 to skip): 8 cameras (1920 x 1080, f ~ 1100 px) on a ring of radius 5 m; a walker
// of 15 rigid segments carrying 87 keypoints crosses 4 m in 300 frames at 30 fps with ~1 Hz limb swings; every
// detection gets 1.5 px noise and confidence 0.9; 5 % are confident outliers 60-200 px off, 5 % occluded
// (confidence 0.1). The loss is the seed's, written here after optimize_reconstruction.py until the project's
// cost functors land: nanmean over cameras x frames x keypoints of conf x huber(|reprojection error|, delta 5 px,
// max 10, slope 0.1) (confidences below 0.5 count 0), the L1 of step norms and sqrt(mean over limbs of the
// variance of the limb length), limbs being keypoint pairs on one segment. The network's output bias starts at the
// robust triangulation's means (ImplicitMlpTrainer::initializeOutputBias). The table prints the distance to the
// true points after a number of steps (median, p95, max, RMS) and mmc's robust triangulation of the same detections.
//
// Measured 2026-12-21 on the 2-core AMD EPYC (Zen 5) shared with four builds (baseline x86-64 flags, load 9): Eigen
// sgemm 20.6-25.7 GFLOP/s on 1 thread, 31.5-31.8 on 2; a step 246-272 ms = 22-25 GFLOP/s = 70-78 % of the 2-thread
// peak, so 3.4-3.8 h for the published 50 000 steps (load 17-19: 1.3-1.4 s a step, 69-76 % of that load's peak).
// The seed loss with its gradient: 15.6 ms. Accuracy (--accuracy-steps 2000, load 17-20): robust triangulation
// median / p95 / max / RMS 4.9 / 9.4 / 828 / 7.7 mm; the MLP after 250 steps 93 / 279 / 925 / 142, 500 steps
// 16.4 / 63 / 406 / 31.8, 1000 steps 12.9 / 22.6 / 151 / 14.7, 2000 steps 8.3 / 13.5 / 41.6 / 8.9 mm (the warmup
// ends at 1000 and the regularisers start after 5000, so 2000 steps are early in the published 50 000).
//
// Usage: mmc_bench_mlp [--check-only] [--accuracy-steps N] [--threads T] [Google Benchmark flags].
#include <mmc/camera/camera.hpp>
#include <mmc/core/types.hpp>
#include <mmc/trajectory/implicit_mlp.hpp>
#include <mmc/triangulation/robust.hpp>

#include <benchmark/benchmark.h>

#include "common.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

namespace {

using mmc::trajectory::ImplicitMlpOptions;
using mmc::trajectory::ImplicitMlpTrainer;

constexpr int kFrames = 300;
constexpr int kKeypoints = 87;
int g_accuracy_steps = 0;
int g_threads = 0;

double seconds(std::chrono::steady_clock::duration d) { return std::chrono::duration<double>(d).count(); }

// --- a cheap loss for the speed figures -----------------------------------------------------------------------------
class PullLoss : public mmc::trajectory::TrajectoryLoss {
 public:
  PullLoss(int frames, int keypoints) : frames_(frames), keypoints_(keypoints), target_(frames * keypoints * 3) {
    for (std::size_t i = 0; i < target_.size(); ++i) target_[i] = 0.5 * std::sin(0.01 * i);
  }
  int frames() const override { return frames_; }
  int keypoints() const override { return keypoints_; }
  double data(const double* p, double* g) const override {
    double sum = 0;
    for (std::size_t i = 0; i < target_.size(); ++i) {
      const double d = p[i] - target_[i];
      sum += d * d;
      if (g) g[i] += 2 * d / target_.size();
    }
    return sum / target_.size();
  }
  double smoothness(const double*, double*) const override { return 0; }
  double skeleton(const double*, double*) const override { return 0; }

 private:
  int frames_, keypoints_;
  std::vector<double> target_;
};

// --- the sgemm peak --------------------------------------------------------------------------------------------------
struct Peak {
  double one_thread = 0, all_threads = 0;  // GFLOP/s
  int threads = 1;
};

Peak measurePeak(int threads) {
  const int n = 2048;
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(n, n), b = Eigen::MatrixXf::Random(n, n), c(n, n);
  mmc::trajectory::detail::WorkerPool pool(threads);
  const double flops = 2.0 * n * n * n;
  const auto best = [&](auto&& run) {
    double fastest = 1e30;
    for (int r = 0; r < 4; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      run();
      fastest = std::min(fastest, seconds(std::chrono::steady_clock::now() - t0));
    }
    return flops / fastest * 1e-9;
  };
  Peak peak;
  peak.threads = pool.threads();
  peak.one_thread = best([&] { c.noalias() = a * b; });
  const int block = (n + pool.threads() - 1) / pool.threads();
  peak.all_threads = best([&] {
    pool.run(pool.threads(), [&](int t) {
      const int r0 = t * block, rows = std::min(block, n - r0);
      c.middleRows(r0, rows).noalias() = a.middleRows(r0, rows) * b;
    });
  });
  return peak;
}

// --- the synthetic trial for the accuracy table ----------------------------------------------------------------------
mmc::Camera lookAt(int index, const Eigen::Vector3d& center, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - center).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d rotation;
  rotation << x.transpose(), y.transpose(), z.transpose();
  const double focal = 1100.0 + 10.0 * index;
  return mmc::Camera("cam" + std::to_string(index), 1920, 1080, mmc::CameraModelKind::BrownConrady,
                     {focal, focal, 960.0, 540.0}, {0.0, 0.0, 0.0, 0.0, 0.0}, rotation, -rotation * center);
}

struct Trial {
  Trial() {
    const int cameras = 8;
    for (int i = 0; i < cameras; ++i) {
      const double angle = 2.0 * M_PI * i / cameras;
      rig.add(lookAt(i, Eigen::Vector3d(5.0 * std::cos(angle), 5.0 * std::sin(angle), 1.2 + 0.6 * (i % 3)),
                     Eigen::Vector3d(0.0, 0.0, 0.9)));
    }
    std::vector<std::string> camera_names, names;
    for (int i = 0; i < cameras; ++i) camera_names.push_back(rig[i].name());
    for (int k = 0; k < kKeypoints; ++k) names.push_back("kp" + std::to_string(k));
    detections = mmc::Detections(kFrames, camera_names, names, 30.0);
    std::mt19937 rng(2023);
    std::uniform_real_distribution<double> local(-0.08, 0.08), unit(0.0, 1.0), offset(60.0, 200.0),
        angle(0.0, 2.0 * M_PI);
    std::normal_distribution<double> noise(0.0, 1.5);
    std::vector<Eigen::Vector3d> offsets(kKeypoints);
    for (auto& o : offsets) o = Eigen::Vector3d(local(rng), local(rng), local(rng));
    truth.resize(static_cast<std::size_t>(kFrames) * kKeypoints * 3);
    for (int f = 0; f < kFrames; ++f) {
      const double t = f / 30.0;
      for (int k = 0; k < kKeypoints; ++k) {
        const int s = k % kSegments;
        const double phase = (s % 2 ? M_PI : 0.0) + 0.3 * s;
        const double swing = (s < 8 ? 0.25 : 0.1) * std::sin(2 * M_PI * 0.9 * t + phase);
        const Eigen::Vector3d center(-2.0 + 0.4 * t + swing, 0.25 * std::sin(1.3 * s),
                                     0.1 + 1.7 * s / (kSegments - 1) + 0.02 * std::sin(2 * M_PI * 1.8 * t));
        const double yaw = 0.3 * std::sin(2 * M_PI * 0.9 * t + phase);
        const Eigen::Vector3d p = center + Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * offsets[k];
        for (int j = 0; j < 3; ++j) truth[(static_cast<std::size_t>(f) * kKeypoints + k) * 3 + j] = p[j];
        for (int c = 0; c < cameras; ++c) {
          Eigen::Vector2d uv;
          if (!rig[c].project(p, uv)) continue;
          uv += Eigen::Vector2d(noise(rng), noise(rng));
          double w = 0.9;
          const double draw = unit(rng);
          if (draw < 0.05) {
            const double a = angle(rng), d = offset(rng);
            uv += d * Eigen::Vector2d(std::cos(a), std::sin(a));
          } else if (draw < 0.10) {
            w = 0.1;
          }
          detections.set(f, c, k, uv.x(), uv.y(), w);
        }
      }
    }
    for (int k = 0; k + kSegments < kKeypoints; ++k) limbs.emplace_back(k, k + kSegments);
  }
  static constexpr int kSegments = 15;
  mmc::CameraRig rig;
  mmc::Detections detections;
  std::vector<double> truth;  ///< frames x keypoints x 3
  std::vector<std::pair<int, int>> limbs;
};

/// The seed's loss terms (optimize_reconstruction.py) over the trial, with analytic gradients.
class SeedLoss : public mmc::trajectory::TrajectoryLoss {
 public:
  explicit SeedLoss(const Trial& trial) : trial_(trial) {
    long count = 0;  // nanmean: the finite detections, whatever their confidence
    const std::vector<double>& values = trial.detections.values;
    for (std::size_t i = 0; i < values.size(); i += 3) count += std::isfinite(values[i]) ? 1 : 0;
    inverse_count_ = 1.0 / std::max(1L, count);
  }
  int frames() const override { return kFrames; }
  int keypoints() const override { return kKeypoints; }

  double data(const double* p, double* g) const override {
    const mmc::Detections& d = trial_.detections;
    double sum = 0;
    for (int f = 0; f < kFrames; ++f)
      for (int c = 0; c < d.numCameras(); ++c)
        for (int k = 0; k < kKeypoints; ++k) {
          const double conf = d.confidence(f, c, k);
          if (!std::isfinite(d.u(f, c, k)) || !(conf > 0.5)) continue;
          const std::size_t i = (static_cast<std::size_t>(f) * kKeypoints + k) * 3;
          Eigen::Vector2d uv;
          Eigen::Matrix<double, 2, 3> J;
          if (!trial_.rig[c].projectWithJacobian(Eigen::Vector3d(p[i], p[i + 1], p[i + 2]), uv, J)) continue;
          const Eigen::Vector2d residual = uv - Eigen::Vector2d(d.u(f, c, k), d.v(f, c, k));
          const double r = residual.norm();
          double h = r < 5 ? 0.5 * r * r : 5 * (r - 2.5), slope = r < 5 ? r : 5.0;
          if (h > 10) h = 10 + 0.1 * (h - 10), slope *= 0.1;
          sum += conf * h;
          if (g && r > 0) {
            const Eigen::Vector3d grad = (inverse_count_ * conf * slope / r) * (J.transpose() * residual);
            for (int j = 0; j < 3; ++j) g[i + j] += grad[j];
          }
        }
    return sum * inverse_count_;
  }
  double smoothness(const double* p, double* g) const override {
    double sum = 0;
    const double n = static_cast<double>(kFrames - 1) * kKeypoints;
    for (int f = 0; f + 1 < kFrames; ++f)
      for (int k = 0; k < kKeypoints; ++k) {
        const std::size_t i = (static_cast<std::size_t>(f) * kKeypoints + k) * 3, i1 = i + 3 * kKeypoints;
        const Eigen::Vector3d d(p[i1] - p[i], p[i1 + 1] - p[i + 1], p[i1 + 2] - p[i + 2]);
        const double r = d.norm();
        sum += r;
        if (g && r > 0)
          for (int j = 0; j < 3; ++j) g[i + j] -= d[j] / r / n, g[i1 + j] += d[j] / r / n;
      }
    return sum / n;
  }
  double skeleton(const double* p, double* g) const override {
    const int limbs = static_cast<int>(trial_.limbs.size());
    std::vector<double> length(static_cast<std::size_t>(kFrames) * limbs), mean(limbs, 0.0);
    for (int f = 0; f < kFrames; ++f)
      for (int l = 0; l < limbs; ++l) {
        const double* a = p + (static_cast<std::size_t>(f) * kKeypoints + trial_.limbs[l].first) * 3;
        const double* b = p + (static_cast<std::size_t>(f) * kKeypoints + trial_.limbs[l].second) * 3;
        length[f * limbs + l] = std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                                          (a[2] - b[2]) * (a[2] - b[2]));
        mean[l] += length[f * limbs + l] / kFrames;
      }
    double variance = 0;
    for (int f = 0; f < kFrames; ++f)
      for (int l = 0; l < limbs; ++l) variance += std::pow(length[f * limbs + l] - mean[l], 2) / kFrames / limbs;
    const double value = std::sqrt(variance);
    if (g && value > 0)
      for (int f = 0; f < kFrames; ++f)
        for (int l = 0; l < limbs; ++l) {
          const std::size_t ia = (static_cast<std::size_t>(f) * kKeypoints + trial_.limbs[l].first) * 3;
          const std::size_t ib = (static_cast<std::size_t>(f) * kKeypoints + trial_.limbs[l].second) * 3;
          const double dl = (length[f * limbs + l] - mean[l]) / (kFrames * limbs * value);  // d value / d length
          for (int j = 0; j < 3; ++j) {
            const double u = (p[ia + j] - p[ib + j]) / length[f * limbs + l];
            g[ia + j] += dl * u;
            g[ib + j] -= dl * u;
          }
        }
    return value;
  }

 private:
  const Trial& trial_;
  double inverse_count_ = 0;
};

/// Distances (m) from `points` to the truth over the finite points.
struct Errors {
  double median = NAN, p95 = NAN, max = NAN, rms = NAN;
  int points = 0;
};
Errors errors(const std::vector<double>& points, const std::vector<double>& truth) {
  std::vector<double> d;
  double squares = 0;
  for (std::size_t i = 0; i < truth.size(); i += 3) {
    if (!std::isfinite(points[i])) continue;
    const double e = std::sqrt(std::pow(points[i] - truth[i], 2) + std::pow(points[i + 1] - truth[i + 1], 2) +
                               std::pow(points[i + 2] - truth[i + 2], 2));
    d.push_back(e);
    squares += e * e;
  }
  Errors result;
  result.points = static_cast<int>(d.size());
  if (d.empty()) return result;
  std::sort(d.begin(), d.end());
  result.median = d[d.size() / 2];
  result.p95 = d[std::min(d.size() - 1, static_cast<std::size_t>(0.95 * d.size()))];
  result.max = d.back();
  result.rms = std::sqrt(squares / d.size());
  return result;
}

void printErrors(const char* what, const Errors& e, double wall, const mmc::trajectory::MlpStepReport* step = nullptr) {
  std::printf("  %-30s %6d %8.1f %8.1f %8.1f %8.1f %9.1f", what, e.points, 1e3 * e.median, 1e3 * e.p95, 1e3 * e.max,
              1e3 * e.rms, wall);
  if (step)
    std::printf(" %9.3f %9.2e %9.2e", step->loss.data, step->gradient_norm, step->update_norm);
  std::printf("\n");
}

void accuracyTable(int steps) {
  const Trial trial;
  const auto t0 = std::chrono::steady_clock::now();
  const mmc::MarkerTrajectories robust = mmc::triangulation::triangulate(trial.rig, trial.detections);
  const double robust_time = seconds(std::chrono::steady_clock::now() - t0);
  std::printf("\nAccuracy against steps: synthetic walk, 8 cameras, %d frames x %d keypoints, 1.5 px noise, 5 %% "
              "outliers, 5 %% occluded\n", kFrames, kKeypoints);
  std::printf("  %-30s %6s %8s %8s %8s %8s %9s %9s %9s %9s\n", "method", "points", "med mm", "p95 mm", "max mm",
              "RMS mm", "wall s", "data", "|grad|", "|update|");
  printErrors("robust triangulation", errors(robust.xyz, trial.truth), robust_time);
  const SeedLoss loss(trial);
  ImplicitMlpOptions options;
  options.threads = g_threads;
  ImplicitMlpTrainer<float> trainer(loss, options);
  trainer.initializeOutputBias(robust.xyz);
  trainer.evaluate(0, false);
  printErrors("implicit MLP, initial", errors(trainer.points(), trial.truth), 0.0);
  const auto start = std::chrono::steady_clock::now();
  for (long s = 0, next = 250; s < steps; next *= 2) {
    const long until = std::min<long>(next, steps);
    mmc::trajectory::MlpStepReport report;
    for (; s < until; ++s) report = trainer.step();
    const double wall = seconds(std::chrono::steady_clock::now() - start);
    trainer.evaluate(s, false);
    char label[64];
    std::snprintf(label, sizeof label, "implicit MLP, %ld steps", s);
    printErrors(label, errors(trainer.points(), trial.truth), wall, &report);
    std::fflush(stdout);
  }
}

// --- the check, the table, and the timed benchmarks ------------------------------------------------------------------
bool check() {
  // The row-block split that the peak and the network use computes the same product as one GEMM.
  mmc::trajectory::detail::WorkerPool pool(g_threads);
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(300, 200), b = Eigen::MatrixXf::Random(200, 50), c(300, 50);
  pool.run(3, [&](int t) { c.middleRows(100 * t, 100).noalias() = a.middleRows(100 * t, 100) * b; });
  const Eigen::MatrixXd exact = a.cast<double>() * b.cast<double>();
  const double product_error = (c.cast<double>() - exact).cwiseAbs().maxCoeff();
  // One published-size step on 300 frames: finite, and a few steps lower the pull loss.
  const PullLoss pull(kFrames, kKeypoints);
  ImplicitMlpOptions options;
  options.threads = g_threads;
  options.initial_learning_rate = options.peak_learning_rate = 1e-4;
  ImplicitMlpTrainer<float> trainer(pull, options);
  const Peak peak = measurePeak(g_threads);
  std::vector<double> times;
  double first = 0, last = 0;
  for (int s = 0; s < 6; ++s) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto report = trainer.step();
    times.push_back(seconds(std::chrono::steady_clock::now() - t0));
    if (s == 0) first = report.loss.total;
    last = report.loss.total;
  }
  std::sort(times.begin(), times.end());
  const double step = times[times.size() / 2];
  const double flops = trainer.network().trainingStepFlops(kFrames);
  std::printf("Implicit MLP (widths 128-2048, %zu parameters), one training step on %d frames x %d keypoints, "
              "%d threads\n", trainer.network().numParameters(), kFrames, kKeypoints, trainer.threads());
  std::printf("  sgemm peak (Eigen, 2048^3): %.1f GFLOP/s on 1 thread, %.1f GFLOP/s on %d threads\n",
              peak.one_thread, peak.all_threads, peak.threads);
  std::printf("  step: %.1f ms (median of 6), %.2f GFLOP -> %.1f GFLOP/s = %.0f %% of the %d-thread peak\n",
              1e3 * step, flops * 1e-9, flops / step * 1e-9, 100 * flops / step * 1e-9 / peak.all_threads,
              peak.threads);
  std::printf("  the published 50 000 steps: %.2f h at this speed\n", 50000 * step / 3600);
  std::printf("  check: split GEMM max error %.2e; pull loss %.4f -> %.4f over 6 steps\n", product_error, first,
              last);
  // The accuracy table's loss: its analytic gradient against central differences at perturbed truth.
  const Trial trial;
  const SeedLoss loss(trial);
  std::vector<double> p = trial.truth, g(p.size(), 0.0);
  std::mt19937 rng(5);
  std::normal_distribution<double> jitter(0.0, 0.01);
  for (double& x : p) x += jitter(rng);
  const double ws = 3.0, wk = 7.0;
  std::vector<double> gs(p.size(), 0.0), gk(p.size(), 0.0);
  const auto total = [&](bool gradient) {
    return loss.data(p.data(), gradient ? g.data() : nullptr) +
           ws * loss.smoothness(p.data(), gradient ? gs.data() : nullptr) +
           wk * loss.skeleton(p.data(), gradient ? gk.data() : nullptr);
  };
  total(true);
  for (std::size_t i = 0; i < p.size(); ++i) g[i] += ws * gs[i] + wk * gk[i];
  double loss_error = 0, loss_scale = 0;
  for (std::size_t i = 0; i < p.size(); i += 97) {
    const double saved = p[i], h = 1e-6;
    p[i] = saved + h;
    const double plus = total(false);
    p[i] = saved - h;
    const double minus = total(false);
    p[i] = saved;
    loss_error = std::max(loss_error, std::abs((plus - minus) / (2 * h) - g[i]));
    loss_scale = std::max(loss_scale, std::abs(g[i]));
  }
  std::printf("  check: the accuracy loss's gradient vs central differences: max error %.2e (largest entry %.2e)\n",
              loss_error, loss_scale);
  std::fflush(stdout);
  if (!(product_error < 1e-3) || !std::isfinite(last) || !(last < first)) return false;
  if (!(loss_error < 1e-5 * loss_scale)) return false;
  if (g_accuracy_steps > 0) accuracyTable(g_accuracy_steps);
  return true;
}

void BM_EigenSgemm2048(benchmark::State& state) {
  const int n = 2048, threads = static_cast<int>(state.range(0));
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(n, n), b = Eigen::MatrixXf::Random(n, n), c(n, n);
  mmc::trajectory::detail::WorkerPool pool(threads);
  const int block = (n + pool.threads() - 1) / pool.threads();
  for (auto _ : state) {
    pool.run(pool.threads(), [&](int t) {
      const int r0 = t * block, rows = std::min(block, n - r0);
      c.middleRows(r0, rows).noalias() = a.middleRows(r0, rows) * b;
    });
    benchmark::DoNotOptimize(c.data());
  }
  state.counters["GFLOP/s"] = benchmark::Counter(2e-9 * n * n * n * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_EigenSgemm2048)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_MlpTrainingStep300Frames(benchmark::State& state) {
  const PullLoss pull(kFrames, kKeypoints);
  ImplicitMlpOptions options;
  options.threads = static_cast<int>(state.range(0));
  ImplicitMlpTrainer<float> trainer(pull, options);
  for (auto _ : state) benchmark::DoNotOptimize(trainer.step().loss.total);
  const double flops = trainer.network().trainingStepFlops(kFrames);
  state.counters["GFLOP/s"] = benchmark::Counter(flops * 1e-9 * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_MlpTrainingStep300Frames)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SeedLossWithGradient(benchmark::State& state) {
  static const Trial trial;
  const SeedLoss loss(trial);
  std::vector<double> p = trial.truth, g(p.size());
  for (auto _ : state) {
    std::fill(g.begin(), g.end(), 0.0);
    benchmark::DoNotOptimize(loss.data(p.data(), g.data()) + loss.smoothness(p.data(), g.data()) +
                             loss.skeleton(p.data(), g.data()));
  }
}
BENCHMARK(BM_SeedLossWithGradient)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--accuracy-steps") == 0 && i + 1 < argc)
      g_accuracy_steps = std::atoi(argv[++i]);
    else if (std::strcmp(argv[i], "--threads") == 0 && i + 1 < argc)
      g_threads = std::atoi(argv[++i]);
    else
      argv[kept++] = argv[i];
  }
  return mmc::bench::checkThenRunBenchmarks(kept, argv, "mmc_bench_mlp", check,
                                            "a training step is not finite or does not lower the loss");
}
