// Generating the synthetic gait lab: a 10 s session of 10 cameras at 30 fps observing the 87 MOVI keypoints (and a
// second person), in memory and written to disk (calibration, 3000 OpenPose JSON files, .npz, truth), plus its
// parts (the gait solve and walk, the observations). It should take seconds, not minutes.
//
// Usage: mmc_bench_synth [Google Benchmark flags]. Run from anywhere: the models are read from the source tree.

#include <mmc/io/load_model.hpp>
#include <mmc/io/model_files.hpp>
#include <mmc/synth/session.hpp>
#include <mmc/synth/world.hpp>

#include <benchmark/benchmark.h>

#include <filesystem>
#include <string>
#include <vector>

namespace {

const std::string kModels = std::string(MMC_SOURCE_DIR) + "/models/";

const std::vector<mmc::synth::KeypointSetModel>& movi87() {
  static const std::vector<mmc::synth::KeypointSetModel> models = [] {
    mmc::synth::KeypointSetModel m;
    m.name = "movi87";
    m.model_file = "rajagopal_neck/rajagopal_neck.urdf";
    m.marker_set_file = "rajagopal_neck/markers_movi87.toml";
    m.keypoints = mmc::io::readKeypointSet(kModels + "keypoints/movi87.toml");
    m.model = mmc::io::loadModel(kModels + m.model_file, kModels + m.marker_set_file);
    return std::vector<mmc::synth::KeypointSetModel>{m};
  }();
  return models;
}

mmc::synth::SessionConfig tenSeconds() {
  mmc::synth::SessionConfig config;
  config.duration = 10.0;  // 300 frames at 30 fps; the default subject walks 1.0 m/s, the walkway is 10.1 m
  config.rig.cameras = 10;
  return config;
}

void BM_SynthSessionInMemory(benchmark::State& state) {
  const auto config = tenSeconds();
  for (auto _ : state) {
    const auto session = mmc::synth::generateSession(config, movi87());
    benchmark::DoNotOptimize(session.sets.front().observations.subject.values.data());
  }
  state.counters["frames"] = 300;
  state.counters["views"] = 3000;
}
BENCHMARK(BM_SynthSessionInMemory)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_SynthSessionWritten(benchmark::State& state) {
  const auto config = tenSeconds();
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "mmc_bench_synth_session";
  for (auto _ : state) {
    std::filesystem::remove_all(dir);
    const auto session = mmc::synth::generateSession(config, movi87());
    const auto files = mmc::synth::writeSession(dir, session, movi87());
    benchmark::DoNotOptimize(files.files.data());
  }
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_SynthSessionWritten)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_SynthWalk(benchmark::State& state) {
  const auto& model = movi87().front().model;
  const mmc::synth::WalkPath path = mmc::synth::walkwayPath({});
  for (auto _ : state) {
    const auto walk = mmc::synth::generateWalk(model, nullptr, 1.70, {}, path, 10.0, 30.0);
    benchmark::DoNotOptimize(walk.motion.values.data());
  }
}
BENCHMARK(BM_SynthWalk)->Unit(benchmark::kMillisecond)->Iterations(5);

void BM_SynthObservations(benchmark::State& state) {
  const auto& m = movi87().front();
  const mmc::synth::WalkPath path = mmc::synth::walkwayPath({});
  const auto subject = mmc::synth::generateSubject(m.model, {}, 1);
  const auto walk = mmc::synth::generateWalk(m.model, subject.body.group_scales.data(), subject.stature, {}, path,
                                             std::min(10.0, path.length() / 1.0), 30.0);
  const mmc::CameraRig rig = mmc::synth::makeRig({}, {}, 1);
  const mmc::synth::ScenePerson person{&m.model, &subject.body, &walk.motion};
  for (auto _ : state) {
    const auto o = mmc::synth::observe(rig, m.keypoints, person, nullptr, {}, 1);
    benchmark::DoNotOptimize(o.subject.values.data());
  }
  state.counters["keypoint_views_per_s"] =
      benchmark::Counter(300.0 * 10 * 87, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_SynthObservations)->Unit(benchmark::kMillisecond)->Iterations(5);

}  // namespace

BENCHMARK_MAIN();
