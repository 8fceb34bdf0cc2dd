#include <gtest/gtest.h>

#include <mmc/trajectory/implicit_mlp.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace {

using mmc::trajectory::AdamOptimizer;
using mmc::trajectory::ClipTarget;
using mmc::trajectory::ImplicitMlp;
using mmc::trajectory::ImplicitMlpOptions;
using mmc::trajectory::ImplicitMlpTrainer;
using mmc::trajectory::ParameterKind;

// A loss with known truth: a quadratic pull to target trajectories (metres), a smooth step-length smoothness term
// and the variance over time of one limb's length, each with its analytic gradient.
class TargetLoss : public mmc::trajectory::TrajectoryLoss {
 public:
  TargetLoss(int frames, int keypoints, double pull = 1.0) : frames_(frames), keypoints_(keypoints), pull_(pull) {
    target_.resize(static_cast<std::size_t>(frames) * keypoints * 3);
    for (int f = 0; f < frames; ++f)
      for (int k = 0; k < keypoints; ++k) {
        const double t = 2.0 * M_PI * f / frames;
        double* p = &target_[(static_cast<std::size_t>(f) * keypoints + k) * 3];
        p[0] = 0.5 + 0.3 * std::cos(t + k) + 0.1 * k;
        p[1] = -0.2 + 0.3 * std::sin(t + 0.5 * k);
        p[2] = 0.9 + 0.05 * k + 0.1 * std::sin(2 * t);
      }
  }
  int frames() const override { return frames_; }
  int keypoints() const override { return keypoints_; }
  const std::vector<double>& target() const { return target_; }

  // pull x mean over coordinates of (p - q)^2
  double data(const double* p, double* g) const override {
    const double n = static_cast<double>(target_.size());
    double sum = 0;
    for (std::size_t i = 0; i < target_.size(); ++i) {
      const double d = p[i] - target_[i];
      sum += d * d;
      if (g) g[i] += pull_ * 2 * d / n;
    }
    return pull_ * sum / n;
  }
  // sum over steps of sqrt(|x_{t+1} - x_t|^2 + c^2)
  double smoothness(const double* p, double* g) const override {
    const double c2 = 1e-4;
    double sum = 0;
    for (int f = 0; f + 1 < frames_; ++f)
      for (int k = 0; k < keypoints_; ++k) {
        const double* a = p + (static_cast<std::size_t>(f) * keypoints_ + k) * 3;
        const double* b = a + 3 * keypoints_;
        const double d[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
        const double r = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2] + c2);
        sum += r;
        if (g)
          for (int j = 0; j < 3; ++j) {
            g[(static_cast<std::size_t>(f) * keypoints_ + k) * 3 + j] -= d[j] / r;
            g[(static_cast<std::size_t>(f + 1) * keypoints_ + k) * 3 + j] += d[j] / r;
          }
      }
    return sum;
  }
  // sum over frames of (L_f - mean L)^2, L the distance between keypoints 0 and 1
  double skeleton(const double* p, double* g) const override {
    std::vector<double> length(frames_);
    double mean = 0;
    for (int f = 0; f < frames_; ++f) {
      const double* a = p + static_cast<std::size_t>(f) * keypoints_ * 3;
      length[f] = std::sqrt((a[3] - a[0]) * (a[3] - a[0]) + (a[4] - a[1]) * (a[4] - a[1]) +
                            (a[5] - a[2]) * (a[5] - a[2]));
      mean += length[f] / frames_;
    }
    double sum = 0;
    for (int f = 0; f < frames_; ++f) {
      const double e = length[f] - mean;
      sum += e * e;
      if (!g) continue;
      const double* a = p + static_cast<std::size_t>(f) * keypoints_ * 3;
      double* ga = g + static_cast<std::size_t>(f) * keypoints_ * 3;
      for (int j = 0; j < 3; ++j) {
        const double u = (a[3 + j] - a[j]) / length[f];
        ga[j] -= 2 * e * u;  // the mean's own derivative sums to zero over frames
        ga[3 + j] += 2 * e * u;
      }
    }
    return sum;
  }

 private:
  int frames_, keypoints_;
  double pull_;
  std::vector<double> target_;
};

ImplicitMlpOptions tinyOptions() {
  ImplicitMlpOptions options;
  options.widths = {8, 12, 16};
  options.concatenated_layers = 2;  // layers 0 and 1 get the encoding appended, layer 2 does not
  options.encoding_frequencies = 2;
  options.regulariser_start = 0;
  options.smoothness_weight = 0.01;
  options.skeleton_weight = 0.02;
  options.chunk = 5;  // several GEMM blocks per layer, with a remainder
  options.threads = 2;
  options.seed = 7;
  return options;
}

const char* kindName(ParameterKind kind) {
  switch (kind) {
    case ParameterKind::kWeight: return "weight";
    case ParameterKind::kBias: return "bias";
    case ParameterKind::kGain: return "gain";
    default: return "shift";
  }
}

}  // namespace

TEST(ImplicitMlp, LayoutMatchesThePublishedNetwork) {
  const ImplicitMlp<float> network(87, ImplicitMlpOptions{});
  // Inputs: encoding 13; then each width + 13 for the first four layers; the output layer sees 2048.
  const int in[6] = {13, 128 + 13, 256 + 13, 512 + 13, 1024 + 13, 2048};
  const int out[6] = {128, 256, 512, 1024, 2048, 261};
  std::size_t total = 0;
  for (int l = 0; l < 6; ++l) {
    EXPECT_EQ(network.inputs(l), in[l]) << l;
    EXPECT_EQ(network.outputs(l), out[l]) << l;
    total += static_cast<std::size_t>(out[l]) * (in[l] + 1) + (l < 5 ? 2 * out[l] : 0);
  }
  EXPECT_EQ(network.numParameters(), total);
  EXPECT_EQ(total, 3383557u);
  // LeCun-normal init: the first layer's weights have standard deviation ~ sqrt(1/13) (truncated-normal corrected).
  const auto w = network.dense(0).leftCols(13);
  const double mean = w.mean();
  const double sd = std::sqrt((w.array() - mean).square().mean());
  EXPECT_NEAR(sd, std::sqrt(1.0 / 13), 0.02);
  EXPECT_LE(w.cwiseAbs().maxCoeff(), 2 * std::sqrt(1.0 / 13) / 0.87962566103423978 + 1e-6);
  EXPECT_EQ(network.dense(0).col(13).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_EQ(network.gain(4).minCoeff(), 1.0f);
  EXPECT_EQ(network.shift(4).cwiseAbs().maxCoeff(), 0.0f);
  // 2 x frames x (multiply-adds of forward + weight gradients + input gradients of layers 1-5).
  double input_gradient = 0;
  for (int l = 1; l < 6; ++l) input_gradient += static_cast<double>(out[l]) * out[l - 1];
  EXPECT_DOUBLE_EQ(network.trainingStepFlops(300), 2.0 * 300 * (2.0 * (total - 2 * (128 + 256 + 512 + 1024 + 2048)) +
                                                                 input_gradient));
}

TEST(ImplicitMlp, PositionalEncodingIsTheSeeds) {
  const Eigen::MatrixXd e = mmc::trajectory::positionalEncoding<double>(10, 6);
  ASSERT_EQ(e.rows(), 13);
  const double t = M_PI * 3 / 10;
  EXPECT_DOUBLE_EQ(e(0, 3), t);
  EXPECT_DOUBLE_EQ(e(1, 3), std::sin(t));
  EXPECT_DOUBLE_EQ(e(2, 3), std::cos(t));
  EXPECT_DOUBLE_EQ(e(11, 3), std::sin(32 * t));
  EXPECT_DOUBLE_EQ(e(12, 3), std::cos(32 * t));
  EXPECT_DOUBLE_EQ(e(0, 0), 0.0);
  EXPECT_DOUBLE_EQ(e(2, 0), 1.0);
}

// Backpropagation against central finite differences, in double, for every parameter of every kind.
TEST(ImplicitMlp, BackpropagationMatchesFiniteDifferences) {
  const TargetLoss loss(5, 2);
  ImplicitMlpTrainer<double> trainer(loss, tinyOptions());
  auto& parameters = trainer.network().parameters();
  // Move the LayerNorm gains and biases and the output bias off their initial 1 / 0 so that every term is exercised.
  for (std::size_t i = 0; i < parameters.size(); ++i) parameters[i] += 0.05 * std::sin(1.7 * i);
  const mmc::trajectory::MlpLossTerms terms = trainer.evaluate(0, true);
  EXPECT_GT(terms.smoothness, 0);
  EXPECT_GT(terms.skeleton, 0);
  const std::vector<double> analytic = trainer.gradient();
  const double h = 1e-6;
  const auto& network = trainer.network();
  for (int l = 0; l < network.numLayers(); ++l) {
    for (ParameterKind kind : {ParameterKind::kWeight, ParameterKind::kBias, ParameterKind::kGain, ParameterKind::kShift}) {
      if (l == network.hiddenLayers() && (kind == ParameterKind::kGain || kind == ParameterKind::kShift)) continue;
      const auto [offset, size] = network.range(l, kind);
      double worst = 0, largest = 0;
      for (std::size_t i = offset; i < offset + size; ++i) {
        const double saved = parameters[i];
        parameters[i] = saved + h;
        const double plus = trainer.evaluate(0, false).total;
        parameters[i] = saved - h;
        const double minus = trainer.evaluate(0, false).total;
        parameters[i] = saved;
        const double numeric = (plus - minus) / (2 * h);
        worst = std::max(worst, std::abs(numeric - analytic[i]));
        largest = std::max(largest, std::abs(numeric));
      }
      EXPECT_GT(largest, 1e-4) << "layer " << l << " " << kindName(kind);  // the check is not vacuous
      EXPECT_LT(worst, 1e-7 * std::max(1.0, largest)) << "layer " << l << " " << kindName(kind);
    }
  }
}

// The float network computes the same gradient as the double one, to float precision.
TEST(ImplicitMlp, FloatGradientAgreesWithDouble) {
  const TargetLoss loss(6, 2);
  ImplicitMlpTrainer<double> exact(loss, tinyOptions());
  ImplicitMlpTrainer<float> fast(loss, tinyOptions());
  for (std::size_t i = 0; i < exact.network().parameters().size(); ++i)
    exact.network().parameters()[i] = fast.network().parameters()[i];  // the float initialisation, exactly
  const double value_exact = exact.evaluate(0, true).total;
  const double value_fast = fast.evaluate(0, true).total;
  EXPECT_NEAR(value_fast, value_exact, 1e-5 * value_exact);
  double difference = 0, norm = 0;
  for (std::size_t i = 0; i < exact.gradient().size(); ++i) {
    difference += std::pow(fast.gradient()[i] - exact.gradient()[i], 2);
    norm += std::pow(exact.gradient()[i], 2);
  }
  EXPECT_LT(std::sqrt(difference / norm), 1e-5);
}

TEST(ImplicitMlp, LearningRateScheduleIsTheSeeds) {
  const ImplicitMlpOptions options;  // the published schedule: 50 000 steps
  using mmc::trajectory::learningRate;
  EXPECT_DOUBLE_EQ(learningRate(options, 0), 1e-6);
  EXPECT_DOUBLE_EQ(learningRate(options, 500), 1e-6 + 0.5 * (1e-4 - 1e-6));
  EXPECT_DOUBLE_EQ(learningRate(options, 1000), 1e-4);
  EXPECT_DOUBLE_EQ(learningRate(options, 6000), 1e-4);
  // transition_steps = 50000 / int(log(1e-2) / log(0.999)) = 50000 / 4602 = 10.8648...
  EXPECT_NEAR(learningRate(options, 6001), 9.999079181890872e-05, 1e-17);
  EXPECT_NEAR(learningRate(options, 30000), 1.0969349441557035e-05, 1e-17);
  EXPECT_NEAR(learningRate(options, 50000), 1.7391282032536933e-06, 1e-18);
  // The plain reading: 0.999 per step from step 5000, floor 1e-6 (reached at step 9603).
  ImplicitMlpOptions plain;
  plain.decay_start = 5000;
  plain.decay_interval = 1;
  EXPECT_NEAR(learningRate(plain, 5100), 9.04792147113709e-05, 1e-17);
  EXPECT_GT(learningRate(plain, 9602), 1e-6);
  EXPECT_DOUBLE_EQ(learningRate(plain, 9604), 1e-6);
  EXPECT_DOUBLE_EQ(learningRate(plain, 40000), 1e-6);
}

TEST(ImplicitMlp, AdamMatchesHandComputation) {
  ImplicitMlpOptions options;
  options.clip_norm = 0;  // off
  mmc::trajectory::detail::WorkerPool pool(2);
  AdamOptimizer<double> adam(3, options);
  std::vector<double> x = {1.0, 2.0, 3.0};
  std::vector<double> g = {0.1, -2.0, 0.0};
  const double lr = 0.01;
  auto update = adam.update(x.data(), g.data(), lr, pool);
  // Step 1: m = 0.1 g, v = 0.001 g^2, m_hat = g, v_hat = g^2: x -= lr g / (|g| + 1e-8).
  EXPECT_NEAR(x[0], 1.0 - lr * 0.1 / (0.1 + 1e-8), 1e-15);
  EXPECT_NEAR(x[1], 2.0 + lr * 2.0 / (2.0 + 1e-8), 1e-15);
  EXPECT_EQ(x[2], 3.0);
  EXPECT_NEAR(update.gradient_norm, std::sqrt(0.01 + 4.0), 1e-15);
  EXPECT_NEAR(update.update_norm, lr * std::sqrt(2.0), 1e-9);
  // Step 2 with g = (0.3, 1, -0.5): m = 0.9 m1 + 0.1 g, v = 0.999 v1 + 0.001 g^2, corrections 1 - 0.9^2, 1 - 0.999^2.
  g = {0.3, 1.0, -0.5};
  const double g1[3] = {0.1, -2.0, 0.0}, g2[3] = {0.3, 1.0, -0.5};
  const double before[3] = {x[0], x[1], x[2]};
  adam.update(x.data(), g.data(), lr, pool);
  for (int i = 0; i < 3; ++i) {
    const double m = 0.9 * (0.1 * g1[i]) + 0.1 * g2[i];
    const double v = 0.999 * (0.001 * g1[i] * g1[i]) + 0.001 * g2[i] * g2[i];
    const double expected = before[i] - lr * (m / 0.19) / (std::sqrt(v / (1 - 0.999 * 0.999)) + 1e-8);
    EXPECT_NEAR(x[i], expected, 1e-14) << i;
  }
  EXPECT_EQ(adam.count(), 2);
}

TEST(ImplicitMlp, ClippingActsOnTheUpdateOrOnTheGradient) {
  mmc::trajectory::detail::WorkerPool pool(1);
  // kUpdate (the seed's order): update (-1, +1, 0) x lr 1 has norm sqrt(2) > 0.5: scaled by 0.5 / sqrt(2).
  ImplicitMlpOptions options;
  options.clip_norm = 0.5;
  AdamOptimizer<double> on_update(3, options);
  std::vector<double> x = {0, 0, 0}, g = {3.0, -4.0, 0.0};
  auto update = on_update.update(x.data(), g.data(), 1.0, pool);
  EXPECT_NEAR(update.clip_scale, 0.5 / std::sqrt(2.0), 1e-8);
  EXPECT_NEAR(x[0], -0.5 / std::sqrt(2.0), 1e-8);
  EXPECT_NEAR(x[1], 0.5 / std::sqrt(2.0), 1e-8);
  EXPECT_NEAR(on_update.firstMoment()[0], 0.3, 1e-15);  // the moments see the raw gradient
  // kGradient: |g| = 5 > 0.5, so Adam sees g / 10; its first step is still -lr sign(g), the moments are scaled.
  options.clip_target = ClipTarget::kGradient;
  AdamOptimizer<double> on_gradient(3, options);
  x = {0, 0, 0};
  g = {3.0, -4.0, 0.0};
  update = on_gradient.update(x.data(), g.data(), 1.0, pool);
  EXPECT_NEAR(update.clip_scale, 0.1, 1e-15);
  EXPECT_NEAR(on_gradient.firstMoment()[0], 0.03, 1e-15);
  EXPECT_NEAR(on_gradient.secondMoment()[1], 0.001 * 0.16, 1e-15);
  EXPECT_NEAR(x[0], -1.0, 1e-6);
}

// Training a tiny network pulls it to the target trajectories: from ~0.3 m RMS to 1.35 mm (max 6.2 mm) in 1500 steps.
TEST(ImplicitMlp, TrainingReachesTheTarget) {
  const TargetLoss loss(40, 3);
  ImplicitMlpOptions options;
  options.widths = {32, 32, 32};
  options.concatenated_layers = 2;
  options.steps = 1500;
  options.initial_learning_rate = options.peak_learning_rate = options.final_learning_rate = 3e-3;
  options.warmup_steps = 0;
  options.regulariser_start = options.steps;  // data term only
  options.threads = 2;
  ImplicitMlpTrainer<float> trainer(loss, options);
  const double initial = trainer.evaluate(0, false).data;
  int calls = 0;
  const auto report = trainer.train([&](const mmc::trajectory::MlpStepReport&) { return ++calls > 0; });
  EXPECT_EQ(report.steps, 1500);
  EXPECT_FALSE(report.converged);
  EXPECT_EQ(calls, 15);
  const double final_loss = trainer.evaluate(options.steps, false).data;
  EXPECT_GT(std::sqrt(initial), 0.3);
  EXPECT_LT(std::sqrt(final_loss), 0.0025);
  const auto markers = trainer.trajectories({"a", "b", "c"}, 30.0);
  ASSERT_EQ(markers.frames, 40);
  double worst = 0;
  for (std::size_t i = 0; i < markers.xyz.size(); ++i)
    worst = std::max(worst, std::abs(markers.xyz[i] - loss.target()[i]));
  EXPECT_LT(worst, 0.01);
  EXPECT_EQ(markers.pointConfidence(0, 0), 1.0);
  const auto again = mmc::trajectory::evaluateImplicitMlp(trainer.network(), 40, {"a", "b", "c"}, 30.0);
  EXPECT_EQ(again.xyz, markers.xyz);
}

TEST(ImplicitMlp, FixedSeedGivesTheSameResultForAnyThreadCount) {
  const TargetLoss loss(37, 4);
  ImplicitMlpOptions options = tinyOptions();
  options.widths = {24, 40, 33};
  options.chunk = 8;
  options.initial_learning_rate = options.peak_learning_rate = 1e-2;
  options.warmup_steps = 0;
  std::vector<std::vector<float>> results;
  for (int threads : {1, 2, 3, 1}) {
    options.threads = threads;
    ImplicitMlpTrainer<float> trainer(loss, options);
    for (int s = 0; s < 25; ++s) trainer.step();
    results.push_back(trainer.network().parameters());
  }
  for (std::size_t i = 1; i < results.size(); ++i) EXPECT_TRUE(results[i] == results[0]) << i;
  options.seed += 1;
  ImplicitMlpTrainer<float> other(loss, options);
  EXPECT_FALSE(other.network().parameters() == ImplicitMlpTrainer<float>(loss, tinyOptions()).network().parameters());
}

TEST(ImplicitMlp, RegularisersSwitchOnAtTheirStep) {
  const TargetLoss loss(6, 2);
  ImplicitMlpOptions options = tinyOptions();
  options.regulariser_start = 3;
  ImplicitMlpTrainer<double> trainer(loss, options);
  const auto before = trainer.evaluate(2, false);
  const auto after = trainer.evaluate(3, false);
  EXPECT_DOUBLE_EQ(before.total, before.data);
  EXPECT_NEAR(after.total, after.data + 0.01 * 1000 * after.smoothness + 0.02 * 1000 * after.skeleton, 1e-12);
}

TEST(ImplicitMlp, OutputBiasStartsAtTheGuessMeans) {
  const TargetLoss loss(4, 2);
  ImplicitMlpTrainer<float> trainer(loss, tinyOptions());
  std::vector<double> guess(4 * 2 * 3);
  for (std::size_t i = 0; i < guess.size(); ++i) guess[i] = 0.1 * i;
  guess[0] = std::nan("");  // coordinate 0 keeps frames 1-3: mean of 0.6, 1.2, 1.8
  for (std::size_t i = 5; i < guess.size(); i += 6) guess[i] = std::nan("");  // coordinate 5: never seen
  trainer.initializeOutputBias(guess);
  const auto& network = trainer.network();
  const auto bias = network.dense(network.hiddenLayers()).col(network.inputs(network.hiddenLayers()));
  EXPECT_NEAR(bias[0], 1.2, 1e-6);               // network units: metres x 1000 / output_scale_mm
  EXPECT_NEAR(bias[1], (0.1 + 0.7 + 1.3 + 1.9) / 4, 1e-6);
  EXPECT_EQ(bias[5], 0.0f);
}

TEST(ImplicitMlp, BadOptionsAndNamesAreErrors) {
  ImplicitMlpOptions options;
  options.widths = {16, 0};
  EXPECT_THROW(ImplicitMlp<float>(3, options), mmc::Error);
  options = ImplicitMlpOptions{};
  options.concatenated_layers = 6;
  EXPECT_THROW(ImplicitMlp<float>(3, options), mmc::Error);
  const TargetLoss loss(4, 2);
  ImplicitMlpTrainer<float> trainer(loss, tinyOptions());
  EXPECT_THROW(trainer.trajectories({"only one"}, 30.0), mmc::Error);
  EXPECT_THROW(trainer.initializeOutputBias(std::vector<double>(5)), mmc::Error);
}
