// The implicit MLP trajectory of the published pipeline: a network from time to all keypoints' 3D positions, trained
// with Adam against a TrajectoryLoss (Cotton et al. 2023; the seed's ImplicitTrajectory and optimize_trajectory in
// multi_camera/analysis/optimize_reconstruction.py of IntelligentSensingAndRehabilitation/MultiCameraTracking).
//
// Network (ImplicitMlp), for frame f of a trial of F frames:
//   t = pi f / F (the seed's `x / size * pi`: the trial spans [0, pi), the last frame at pi (F - 1) / F);
//   e = [t, sin(2^0 t), cos(2^0 t), ..., sin(2^5 t), cos(2^5 t)]  (13 values, the seed's interleaving);
//   h_0 = e;  h_{l+1} = relu(LayerNorm_l(W_l h_l + b_l)), then e appended to h_{l+1} for the first four layers;
//   out = 1000 * (W_5 h_5 + b_5): J x 3 in millimetres, as the seed's network (its `x * 1000.0`).
// Widths 128, 256, 512, 1024, 2048; LayerNorm over the features with gain and bias (epsilon 1e-6, flax's default);
// weights LeCun-normal (flax's lecun_normal: truncated to 2 sigma), biases 0, gains 1, LayerNorm biases 0.
//
// Units. The network keeps the seed's millimetres; the loss sees metres (points_m = out_mm / 1000, its gradient is
// scaled back by the same factor). The data term (pixels) is unit free. The seed's regularisers, an L1 of step
// norms and sqrt(mean limb-length variance), are lengths evaluated in millimetres and weighted 0.1; both are
// first-degree homogeneous in length, so on metre-valued terms the same balance is weight 0.1 x 1000 (mm per m):
// ImplicitMlpOptions keeps the seed's 0.1 and multiplies by regulariser_unit_per_metre = 1000. A term of degree 2
// (a squared acceleration) needs 1e6 there instead.
//
// Training (ImplicitMlpTrainer): all frames as one batch; Adam (optax defaults), the learning rate of
// learningRate(), regularisers switched on after step 5000, global-norm clipping at 1, the seed's early stop.
//
// Computation: float32 by default (the seed's), column-major batches (features x frames), every dense layer one
// GEMM per fixed block of `chunk` output rows (the bias is the weight matrix's last column, against a row of ones),
// hand-written backpropagation. Threads: a pool of std::threads runs the blocks (GEMM row blocks, LayerNorm column
// blocks, Adam parameter blocks); each block is a fixed function of the chunk size and never of the thread count,
// and the few reductions add per-block partial sums in block order, so a fixed seed gives bit-identical results for
// any number of threads (with the same chunk size, build and machine). Eigen's own OpenMP GEMM is not used: build
// without -fopenmp, or call Eigen::setNbThreads(1), or the two nest.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/types.hpp>
#include <mmc/trajectory/trajectory_loss.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace mmc::trajectory {

/// Where the global-norm clipping acts. kUpdate is the seed's order (optax.chain(adam, zero_nans,
/// clip_by_global_norm(1)) clips Adam's update, learning rate included; at the published widths and learning rates
/// that norm stays well below 1, so it never triggers); kGradient clips the gradient before Adam (the usual meaning).
enum class ClipTarget { kUpdate, kGradient };

/// Everything the network and its training take, with the published values as defaults.
struct ImplicitMlpOptions {
  // --- network
  std::vector<int> widths{128, 256, 512, 1024, 2048};  ///< hidden dense layers, each followed by LayerNorm and ReLU
  int encoding_frequencies = 6;         ///< sin and cos of 2^k t for k = 0 .. encoding_frequencies - 1
  int concatenated_layers = 4;          ///< the encoding is appended to the outputs of this many first layers
  double layer_norm_epsilon = 1e-6;     ///< flax.linen.LayerNorm's default
  double output_scale_mm = 1000.0;      ///< network output = output_scale_mm x final dense layer, in millimetres

  // --- learning-rate schedule (learningRate()): the seed's optax.warmup_exponential_decay_schedule
  int steps = 50000;                    ///< training steps (the seed's max_iters)
  double initial_learning_rate = 1e-6;  ///< at step 0
  double peak_learning_rate = 1e-4;     ///< reached linearly at warmup_steps
  int warmup_steps = 1000;
  int decay_start = 6000;  ///< first step that decays: the seed's transition_begin 5000 counts after the warmup
  double decay_rate = 0.999;
  /// Steps per factor decay_rate. 0: the seed's rule, steps / floor(log(final / peak) / log(decay_rate)) (10.86 for
  /// 50 000 steps: the rate would reach the floor 50 000 steps after decay_start, 1.74e-6 at step 50 000). 1 with
  /// decay_start 5000 is the plain reading "0.999 per step from step 5000" (floor from step 9603).
  double decay_interval = 0.0;
  double final_learning_rate = 1e-6;  ///< floor of the decay

  // --- loss
  int regulariser_start = 5001;      ///< first step (0-based) with the regularisers on: the seed's `i > 5000`
  double smoothness_weight = 0.1;    ///< on the seed's millimetre-valued term (see the header comment)
  double skeleton_weight = 0.1;      ///< on the seed's millimetre-valued term
  double regulariser_unit_per_metre = 1000.0;  ///< converts the two weights to the loss's metre-valued terms

  // --- Adam (optax.adam's defaults) and clipping
  double adam_beta1 = 0.9;
  double adam_beta2 = 0.999;
  double adam_epsilon = 1e-8;
  double clip_norm = 1.0;  ///< global-norm clipping threshold; 0 or infinity: off
  ClipTarget clip_target = ClipTarget::kUpdate;

  // --- early stop (the seed's): after convergence_start steps, stop when the loss changed by less than
  // convergence_tolerance (relative) over the last convergence_window steps. convergence_start >= steps: off.
  int convergence_start = 40000;
  int convergence_window = 150;
  double convergence_tolerance = 1e-7;

  // --- computation
  std::uint64_t seed = 0;  ///< parameter initialisation
  int threads = 0;         ///< worker threads including the caller; 0: std::thread::hardware_concurrency()
  int chunk = 128;         ///< rows per GEMM block (results depend on it, never on the thread count)
  int report_every = 100;  ///< ImplicitMlpTrainer::train() calls its progress callback every this many steps

  /// Throws mmc::Error naming the first option out of range.
  void validate() const {
    const char* where = "ImplicitMlpOptions";
    check(!widths.empty(), where, "widths: expected at least one hidden layer");
    for (int w : widths) check(w >= 1, where, "widths: expected positive widths, got ", w);
    check(encoding_frequencies >= 0 && encoding_frequencies <= 30, where, "encoding_frequencies: expected 0-30, got ",
          encoding_frequencies);
    check(concatenated_layers >= 0 && concatenated_layers <= static_cast<int>(widths.size()), where,
          "concatenated_layers: expected 0 to the number of hidden layers (", widths.size(), "), got ",
          concatenated_layers);
    check(layer_norm_epsilon > 0, where, "layer_norm_epsilon: expected > 0, got ", layer_norm_epsilon);
    check(output_scale_mm > 0 && std::isfinite(output_scale_mm), where, "output_scale_mm: expected > 0, got ",
          output_scale_mm);
    check(steps >= 0, where, "steps: expected >= 0, got ", steps);
    check(initial_learning_rate >= 0 && peak_learning_rate >= 0 && final_learning_rate >= 0, where,
          "learning rates: expected >= 0");
    check(warmup_steps >= 0 && decay_start >= 0, where, "warmup_steps, decay_start: expected >= 0");
    check(decay_rate > 0 && decay_rate <= 1, where, "decay_rate: expected in (0, 1], got ", decay_rate);
    check(decay_interval >= 0, where, "decay_interval: expected >= 0 (0: the seed's rule), got ", decay_interval);
    check(smoothness_weight >= 0 && skeleton_weight >= 0 && regulariser_unit_per_metre > 0, where,
          "regulariser weights: expected >= 0 (unit factor > 0)");
    check(adam_beta1 >= 0 && adam_beta1 < 1 && adam_beta2 >= 0 && adam_beta2 < 1 && adam_epsilon >= 0, where,
          "Adam: expected 0 <= beta < 1 and epsilon >= 0");
    check(clip_norm >= 0, where, "clip_norm: expected >= 0 (0: off), got ", clip_norm);
    check(convergence_window >= 1 && convergence_tolerance >= 0, where,
          "convergence_window: expected >= 1, convergence_tolerance >= 0");
    check(threads >= 0, where, "threads: expected >= 0 (0: all cores), got ", threads);
    check(chunk >= 1, where, "chunk: expected >= 1, got ", chunk);
    check(report_every >= 1, where, "report_every: expected >= 1, got ", report_every);
  }
};

/// The learning rate of step `step` (0-based; Adam's update number step + 1): linear from initial to peak over
/// warmup_steps, then peak until decay_start, then peak x decay_rate^((step - decay_start) / interval), never below
/// final_learning_rate (optax.warmup_exponential_decay_schedule with the seed's arguments by default).
inline double learningRate(const ImplicitMlpOptions& options, long step) {
  if (step < options.warmup_steps)
    return options.initial_learning_rate +
           (options.peak_learning_rate - options.initial_learning_rate) * static_cast<double>(step) /
               options.warmup_steps;
  if (step <= options.decay_start || options.decay_rate == 1.0) return options.peak_learning_rate;
  double interval = options.decay_interval;
  if (interval == 0.0) {
    // The seed: transition_steps = max_iters / int(log(end / peak) / log(rate)).
    const double decays = std::floor(std::log(options.final_learning_rate / options.peak_learning_rate) /
                                     std::log(options.decay_rate));
    interval = decays >= 1 ? options.steps / decays : 1.0;
  }
  const double rate =
      options.peak_learning_rate * std::pow(options.decay_rate, (step - options.decay_start) / interval);
  return std::max(rate, options.final_learning_rate);
}

/// The positional encoding of all frames of a trial: (1 + 2K) x frames, column f = [t, sin(t), cos(t), sin(2t),
/// cos(2t), ..., sin(2^(K-1) t), cos(2^(K-1) t)] with t = pi f / frames (K = frequencies).
template <typename Scalar = float>
Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> positionalEncoding(int frames, int frequencies) {
  check(frames >= 1, "positionalEncoding", "expected at least one frame, got ", frames);
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> e(1 + 2 * frequencies, frames);
  for (int f = 0; f < frames; ++f) {
    const double t = M_PI * f / frames;
    e(0, f) = static_cast<Scalar>(t);
    for (int k = 0; k < frequencies; ++k) {
      const double x = std::ldexp(t, k);
      e(1 + 2 * k, f) = static_cast<Scalar>(std::sin(x));
      e(2 + 2 * k, f) = static_cast<Scalar>(std::cos(x));
    }
  }
  return e;
}

namespace detail {

/// A fixed set of std::threads that run the tasks of one parallel loop at a time; the caller takes part.
class WorkerPool {
 public:
  explicit WorkerPool(int threads) {
    if (threads <= 0) threads = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
    Eigen::initParallel();
    for (int i = 1; i < threads; ++i) workers_.emplace_back([this] { work(); });
  }
  ~WorkerPool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    for (auto& worker : workers_) worker.join();
  }
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }

  /// Calls task(i) for every i in [0, tasks), spread over the threads; returns when all are done and rethrows the
  /// first exception a task threw.
  void run(int tasks, const std::function<void(int)>& task) {
    if (tasks <= 0) return;
    if (workers_.empty() || tasks == 1) {
      for (int i = 0; i < tasks; ++i) task(i);
      return;
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      task_ = &task;
      tasks_ = tasks;
      next_.store(0);
      busy_ = static_cast<int>(workers_.size());
      error_ = nullptr;
      ++generation_;
    }
    wake_.notify_all();
    drain();
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [this] { return busy_ == 0; });
    task_ = nullptr;
    if (error_) std::rethrow_exception(error_);
  }

 private:
  void drain() {
    for (int i = next_.fetch_add(1); i < tasks_; i = next_.fetch_add(1)) {
      try {
        (*task_)(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!error_) error_ = std::current_exception();
      }
    }
  }
  void work() {
    unsigned seen = 0;
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
      }
      drain();
      std::lock_guard<std::mutex> lock(mutex_);
      if (--busy_ == 0) done_.notify_one();
    }
  }

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  const std::function<void(int)>* task_ = nullptr;
  int tasks_ = 0;
  std::atomic<int> next_{0};
  int busy_ = 0;
  unsigned generation_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
};

/// splitmix64 (Steele et al. 2014): the initialisation's random numbers, the same on every platform.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in (0, 1).
  double uniform() { return (static_cast<double>(next() >> 11) + 0.5) * 0x1.0p-53; }
  /// Standard normal truncated to [-2, 2] (Box-Muller, rejecting the tails).
  double truncatedNormal() {
    for (;;) {
      const double z = std::sqrt(-2.0 * std::log(uniform())) * std::cos(2.0 * M_PI * uniform());
      if (std::abs(z) <= 2.0) return z;
    }
  }

 private:
  std::uint64_t state_;
};

inline int blocks(int n, int chunk) { return (n + chunk - 1) / chunk; }

}  // namespace detail

/// The kinds of parameter a layer has.
enum class ParameterKind { kWeight, kBias, kGain, kShift };  // dense weight, dense bias, LayerNorm gain and bias

/// The implicit MLP's parameters, all in one contiguous array (so Adam and clipping run over one vector), and their
/// layout. Layer l = 0 .. hiddenLayers() - 1 is a hidden layer (dense, LayerNorm, ReLU), layer hiddenLayers() the
/// output layer (dense only). Each dense layer is stored as out x (in + 1), column-major, its last column the bias.
template <typename Scalar = float>
class ImplicitMlp {
 public:
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;

  /// The network for `keypoints` keypoints (output 3 x keypoints), parameters initialised with options.seed.
  ImplicitMlp(int keypoints, const ImplicitMlpOptions& options) : options_(options), keypoints_(keypoints) {
    options.validate();
    check(keypoints >= 1, "ImplicitMlp", "expected at least one keypoint, got ", keypoints);
    const int hidden = hiddenLayers();
    const int encoding = encodingSize();
    std::size_t offset = 0;
    for (int l = 0; l <= hidden; ++l) {
      Layer layer;
      layer.out = l < hidden ? options.widths[l] : 3 * keypoints;
      layer.in = l == 0 ? encoding : options.widths[l - 1] + (l - 1 < options.concatenated_layers ? encoding : 0);
      layer.dense = offset;
      offset += static_cast<std::size_t>(layer.out) * (layer.in + 1);
      if (l < hidden) {
        layer.gain = offset;
        layer.shift = offset + layer.out;
        offset += 2 * static_cast<std::size_t>(layer.out);
      }
      layers_.push_back(layer);
    }
    parameters_.assign(offset, Scalar(0));
    initialize(options.seed);
  }

  /// LeCun-normal weights (truncated normal, sigma = sqrt(1 / fan_in) / 0.8796, flax's lecun_normal), zero biases,
  /// LayerNorm gains 1 and biases 0, from the given seed.
  void initialize(std::uint64_t seed) {
    detail::SplitMix64 random(seed);
    for (int l = 0; l < numLayers(); ++l) {
      const Layer& layer = layers_[l];
      const double sigma = std::sqrt(1.0 / layer.in) / 0.87962566103423978;
      auto w = dense(l);
      for (int c = 0; c < layer.in; ++c)
        for (int r = 0; r < layer.out; ++r) w(r, c) = static_cast<Scalar>(sigma * random.truncatedNormal());
      w.col(layer.in).setZero();
      if (l < hiddenLayers()) {
        gain(l).setOnes();
        shift(l).setZero();
      }
    }
  }

  const ImplicitMlpOptions& options() const { return options_; }
  int keypoints() const { return keypoints_; }
  int hiddenLayers() const { return static_cast<int>(options_.widths.size()); }
  int numLayers() const { return hiddenLayers() + 1; }
  int encodingSize() const { return 1 + 2 * options_.encoding_frequencies; }
  int inputs(int layer) const { return layers_[layer].in; }    ///< inputs of a dense layer, without the bias
  int outputs(int layer) const { return layers_[layer].out; }  ///< outputs of a dense layer
  std::size_t numParameters() const { return parameters_.size(); }

  std::vector<Scalar>& parameters() { return parameters_; }
  const std::vector<Scalar>& parameters() const { return parameters_; }

  /// Offset and size of one kind of parameter of a layer in parameters() (and in a gradient of the same layout);
  /// the weight matrix is out x in, column-major. Gains and shifts exist for hidden layers only.
  std::pair<std::size_t, std::size_t> range(int layer, ParameterKind kind) const {
    check(layer >= 0 && layer < numLayers(), "ImplicitMlp::range", "layer ", layer, " out of 0-", numLayers() - 1);
    const Layer& d = layers_[layer];
    const std::size_t out = d.out;
    switch (kind) {
      case ParameterKind::kWeight: return {d.dense, out * d.in};
      case ParameterKind::kBias: return {d.dense + out * d.in, out};
      default:
        check(layer < hiddenLayers(), "ImplicitMlp::range", "the output layer has no LayerNorm");
        return {kind == ParameterKind::kGain ? d.gain : d.shift, out};
    }
  }

  /// The dense layer as out x (in + 1), its last column the bias (a view into parameters()).
  Eigen::Map<Matrix> dense(int layer) {
    return {parameters_.data() + layers_[layer].dense, outputs(layer), inputs(layer) + 1};
  }
  Eigen::Map<const Matrix> dense(int layer) const {
    return {parameters_.data() + layers_[layer].dense, outputs(layer), inputs(layer) + 1};
  }
  Eigen::Map<Eigen::Matrix<Scalar, Eigen::Dynamic, 1>> gain(int layer) {
    return {parameters_.data() + layers_[layer].gain, outputs(layer)};
  }
  Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>> gain(int layer) const {
    return {parameters_.data() + layers_[layer].gain, outputs(layer)};
  }
  Eigen::Map<Eigen::Matrix<Scalar, Eigen::Dynamic, 1>> shift(int layer) {
    return {parameters_.data() + layers_[layer].shift, outputs(layer)};
  }
  Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>> shift(int layer) const {
    return {parameters_.data() + layers_[layer].shift, outputs(layer)};
  }

  /// Multiply-adds of the dense layers for one frame (forward pass), bias included.
  double multiplyAddsPerFrame() const {
    double total = 0;
    for (const Layer& layer : layers_) total += static_cast<double>(layer.out) * (layer.in + 1);
    return total;
  }
  /// GEMM floating-point operations of one training step (forward, weight gradients, input gradients of all but
  /// the first layer) on `frames` frames; the LayerNorm, ReLU and Adam passes (linear in size) are not counted.
  double trainingStepFlops(int frames) const {
    double total = 2 * multiplyAddsPerFrame();  // forward and weight gradients
    for (int l = 1; l < numLayers(); ++l) total += static_cast<double>(layers_[l].out) * layers_[l - 1].out;
    return 2.0 * frames * total;
  }

 private:
  struct Layer {
    int in = 0, out = 0;
    std::size_t dense = 0, gain = 0, shift = 0;
  };
  ImplicitMlpOptions options_;
  int keypoints_;
  std::vector<Layer> layers_;
  std::vector<Scalar> parameters_;
};

/// The activations of one batch (all frames of a trial) and the forward and backward passes over them.
template <typename Scalar = float>
class ImplicitMlpPass {
 public:
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;

  /// Buffers for `frames` frames of `network`'s shape (they hold the positional encoding and the rows of ones).
  ImplicitMlpPass(const ImplicitMlp<Scalar>& network, int frames) : frames_(frames) {
    check(frames >= 1, "ImplicitMlpPass", "expected at least one frame, got ", frames);
    const Matrix encoding = positionalEncoding<Scalar>(frames, network.options().encoding_frequencies);
    const int hidden = network.hiddenLayers();
    for (int l = 0; l <= hidden; ++l) {
      Matrix x(network.inputs(l) + 1, frames);
      x.setZero();
      const int previous = l == 0 ? 0 : network.outputs(l - 1);
      if (network.inputs(l) > previous) x.middleRows(previous, encoding.rows()) = encoding;
      x.row(network.inputs(l)).setOnes();
      inputs_.push_back(std::move(x));
      if (l < hidden) {
        normalized_.emplace_back(network.outputs(l), frames);
        inverse_std_.emplace_back(frames);
      }
      gradients_.emplace_back(network.outputs(l), frames);
    }
  }

  int frames() const { return frames_; }

  /// The network's output after forward(): (3 x keypoints) x frames in millimetres, column f = frame f's keypoints'
  /// x, y, z (the memory layout of MarkerTrajectories::xyz).
  const Matrix& output() const { return output_; }

  /// Runs the network on all frames.
  void forward(const ImplicitMlp<Scalar>& network, detail::WorkerPool& pool) {
    const int hidden = network.hiddenLayers();
    const int chunk = network.options().chunk;
    const Scalar epsilon = static_cast<Scalar>(network.options().layer_norm_epsilon);
    for (int l = 0; l < hidden; ++l) {
      const auto w = network.dense(l);
      const Matrix& x = inputs_[l];
      Matrix& z = normalized_[l];
      pool.run(detail::blocks(z.rows(), chunk), [&](int b) {
        const int r0 = b * chunk, rows = std::min<int>(chunk, z.rows() - r0);
        z.middleRows(r0, rows).noalias() = w.middleRows(r0, rows) * x;
      });
      // LayerNorm over the features of each frame, then ReLU into the next layer's input.
      const auto gain = network.gain(l);
      const auto shift = network.shift(l);
      Matrix& next = inputs_[l + 1];
      Eigen::Matrix<Scalar, Eigen::Dynamic, 1>& inverse_std = inverse_std_[l];
      const int n = z.rows();
      pool.run(detail::blocks(frames_, kColumnChunk), [&](int b) {
        const int c1 = std::min(frames_, (b + 1) * kColumnChunk);
        for (int c = b * kColumnChunk; c < c1; ++c) {
          auto column = z.col(c);
          const Scalar mean = column.sum() / n;
          column.array() -= mean;
          const Scalar inverse = Scalar(1) / std::sqrt(column.squaredNorm() / n + epsilon);
          column *= inverse;
          inverse_std[c] = inverse;
          next.col(c).head(n) = (gain.array() * column.array() + shift.array()).cwiseMax(Scalar(0));
        }
      });
    }
    const auto w = network.dense(hidden);
    const Matrix& x = inputs_[hidden];
    output_.resize(w.rows(), frames_);
    pool.run(detail::blocks(output_.rows(), chunk), [&](int b) {
      const int r0 = b * chunk, rows = std::min<int>(chunk, output_.rows() - r0);
      output_.middleRows(r0, rows).noalias() = w.middleRows(r0, rows) * x;
    });
    output_ *= static_cast<Scalar>(network.options().output_scale_mm);
  }

  /// Backpropagates d loss / d output_mm (same layout as output(), in loss units per millimetre) after forward()
  /// and writes the gradient of every parameter into `gradient` (network.parameters()'s layout, overwritten).
  void backward(const ImplicitMlp<Scalar>& network, const Matrix& d_output_mm, Scalar* gradient,
                detail::WorkerPool& pool) {
    using Map = Eigen::Map<Matrix>;
    using VectorMap = Eigen::Map<Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>;
    const int hidden = network.hiddenLayers();
    const int chunk = network.options().chunk;
    const auto offset = [&](int l, ParameterKind kind) { return gradient + network.range(l, kind).first; };

    Matrix& top = gradients_[hidden];
    top = d_output_mm * static_cast<Scalar>(network.options().output_scale_mm);
    for (int l = hidden; l >= 0; --l) {
      Matrix& g = gradients_[l];  // d loss / d (dense output of layer l); hidden: still d loss / d activation here
      const int n = g.rows();
      if (l < hidden) {
        // ReLU, then the LayerNorm gain and bias gradients (per feature, summed over frames in order).
        const Matrix& activation = inputs_[l + 1];
        const Matrix& normalized = normalized_[l];
        VectorMap d_gain(offset(l, ParameterKind::kGain), n), d_shift(offset(l, ParameterKind::kShift), n);
        pool.run(detail::blocks(n, chunk), [&](int b) {
          const int r0 = b * chunk, rows = std::min(chunk, n - r0);
          auto dg = d_gain.segment(r0, rows).array();
          auto ds = d_shift.segment(r0, rows).array();
          dg.setZero();
          ds.setZero();
          for (int c = 0; c < frames_; ++c) {
            auto gy = g.col(c).segment(r0, rows).array();
            gy = (activation.col(c).segment(r0, rows).array() > Scalar(0)).select(gy, Scalar(0));
            dg += gy * normalized.col(c).segment(r0, rows).array();
            ds += gy;
          }
        });
        // Through the normalisation: dz = (dxhat - mean(dxhat) - xhat mean(dxhat xhat)) / sigma, per frame.
        const auto gain = network.gain(l);
        const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>& inverse_std = inverse_std_[l];
        pool.run(detail::blocks(frames_, kColumnChunk), [&](int b) {
          const int c1 = std::min(frames_, (b + 1) * kColumnChunk);
          for (int c = b * kColumnChunk; c < c1; ++c) {
            auto column = g.col(c);
            const auto xhat = normalized.col(c);
            column.array() *= gain.array();
            const Scalar mean = column.sum() / n;
            const Scalar mean_x = column.dot(xhat) / n;
            column = inverse_std[c] * (column.array() - mean - xhat.array() * mean_x).matrix();
          }
        });
      }
      // Dense layer: d W_ext = g x_ext^T; d input = W^T g (the activation part only; the first layer's input is the
      // encoding, which has no parameters).
      const Matrix& x = inputs_[l];
      Map d_dense(offset(l, ParameterKind::kWeight), n, x.rows());
      pool.run(detail::blocks(n, chunk), [&](int b) {
        const int r0 = b * chunk, rows = std::min(chunk, n - r0);
        d_dense.middleRows(r0, rows).noalias() = g.middleRows(r0, rows) * x.transpose();
      });
      if (l > 0) {
        const auto w = network.dense(l);
        Matrix& below = gradients_[l - 1];
        pool.run(detail::blocks(below.rows(), chunk), [&](int b) {
          const int r0 = b * chunk, rows = std::min<int>(chunk, below.rows() - r0);
          below.middleRows(r0, rows).noalias() = w.middleCols(r0, rows).transpose() * g;
        });
      }
    }
  }

 private:
  static constexpr int kColumnChunk = 16;
  int frames_;
  std::vector<Matrix> inputs_;      ///< per dense layer: [activation; encoding (if appended); ones] x frames
  std::vector<Matrix> normalized_;  ///< per hidden layer: the LayerNorm's normalised values
  std::vector<Eigen::Matrix<Scalar, Eigen::Dynamic, 1>> inverse_std_;  ///< per hidden layer, per frame
  std::vector<Matrix> gradients_;   ///< per dense layer: d loss / d its output (backward scratch)
  Matrix output_;
};

/// Adam (Kingma and Ba 2015, optax.adam's form: m_hat / (sqrt(v_hat) + epsilon)) with global-norm clipping over
/// one flat parameter vector, in fixed blocks so that the result does not depend on the thread count.
template <typename Scalar = float>
class AdamOptimizer {
 public:
  /// What one update did.
  struct Update {
    double gradient_norm = 0;  ///< global norm of the gradient (before any clipping)
    double update_norm = 0;    ///< global norm of Adam's update, learning rate included, before clipping
    double clip_scale = 1;     ///< factor the clipping applied (1: not clipped)
  };

  AdamOptimizer(std::size_t size, const ImplicitMlpOptions& options)
      : options_(options), m_(size, Scalar(0)), v_(size, Scalar(0)) {}

  long count() const { return count_; }  ///< updates made so far
  const std::vector<Scalar>& firstMoment() const { return m_; }
  const std::vector<Scalar>& secondMoment() const { return v_; }
  void reset() {
    std::fill(m_.begin(), m_.end(), Scalar(0));
    std::fill(v_.begin(), v_.end(), Scalar(0));
    count_ = 0;
  }

  /// parameters += clip(adam(gradient)) at the given learning rate. `gradient` is overwritten (scratch).
  Update update(Scalar* parameters, Scalar* gradient, double learning_rate, detail::WorkerPool& pool) {
    const std::size_t size = m_.size();
    const int blocks = static_cast<int>((size + kBlock - 1) / kBlock);
    std::vector<double> partial(blocks);
    const auto sumOfSquares = [&](const Scalar* values) {
      pool.run(blocks, [&](int b) {
        const std::size_t i0 = b * kBlock, n = std::min(kBlock, size - i0);
        partial[b] = Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>(values + i0, n)
                         .template cast<double>()
                         .squaredNorm();
      });
      double total = 0;
      for (double p : partial) total += p;  // in block order: independent of the thread count
      return std::sqrt(total);
    };
    const bool clipping = options_.clip_norm > 0 && std::isfinite(options_.clip_norm);
    Update result;
    result.gradient_norm = sumOfSquares(gradient);
    double gradient_scale = 1;
    if (clipping && options_.clip_target == ClipTarget::kGradient && result.gradient_norm > options_.clip_norm)
      gradient_scale = result.clip_scale = options_.clip_norm / result.gradient_norm;

    ++count_;
    const double b1 = options_.adam_beta1, b2 = options_.adam_beta2;
    const double correction1 = 1 - std::pow(b1, static_cast<double>(count_));
    const double correction2 = 1 - std::pow(b2, static_cast<double>(count_));
    const Scalar step_size = static_cast<Scalar>(-learning_rate / correction1);
    const Scalar root_correction = static_cast<Scalar>(1 / std::sqrt(correction2));
    const Scalar epsilon = static_cast<Scalar>(options_.adam_epsilon);
    const Scalar sb1 = static_cast<Scalar>(b1), sb2 = static_cast<Scalar>(b2), gs = static_cast<Scalar>(gradient_scale);
    pool.run(blocks, [&](int b) {
      const std::size_t i0 = b * kBlock, i1 = std::min(size, i0 + kBlock);
      for (std::size_t i = i0; i < i1; ++i) {
        const Scalar g = gs * gradient[i];
        m_[i] = sb1 * m_[i] + (Scalar(1) - sb1) * g;
        v_[i] = sb2 * v_[i] + (Scalar(1) - sb2) * g * g;
        gradient[i] = step_size * m_[i] / (std::sqrt(v_[i]) * root_correction + epsilon);  // the update
      }
    });
    result.update_norm = sumOfSquares(gradient);
    Scalar update_scale = 1;
    if (clipping && options_.clip_target == ClipTarget::kUpdate && result.update_norm > options_.clip_norm) {
      result.clip_scale = options_.clip_norm / result.update_norm;
      update_scale = static_cast<Scalar>(result.clip_scale);
    }
    pool.run(blocks, [&](int b) {
      const std::size_t i0 = b * kBlock, i1 = std::min(size, i0 + kBlock);
      for (std::size_t i = i0; i < i1; ++i) parameters[i] += update_scale * gradient[i];
    });
    return result;
  }

 private:
  static constexpr std::size_t kBlock = 1 << 16;
  ImplicitMlpOptions options_;
  std::vector<Scalar> m_, v_;
  long count_ = 0;
};

/// The loss terms at one set of parameters.
struct MlpLossTerms {
  double total = 0;       ///< data + weighted regularisers (the weights in force at that step)
  double data = 0;        ///< TrajectoryLoss::data
  double smoothness = 0;  ///< TrajectoryLoss::smoothness (metre-valued, unweighted)
  double skeleton = 0;    ///< TrajectoryLoss::skeleton (metre-valued, unweighted)
  int nonfinite_gradients = 0;  ///< entries of d loss / d points that were NaN or infinite, set to 0 (optax.zero_nans)
};

/// One training step's record: the loss before the update and what the update did.
struct MlpStepReport {
  long step = 0;  ///< 0-based index of the step
  double learning_rate = 0;
  bool regularisers = false;  ///< whether the regularisers were on
  MlpLossTerms loss;
  double gradient_norm = 0, update_norm = 0, clip_scale = 1;
};

/// The outcome of ImplicitMlpTrainer::train().
struct MlpTrainingReport {
  long steps = 0;          ///< steps run in this call
  bool converged = false;  ///< the early stop triggered
  bool cancelled = false;  ///< the progress callback returned false
  MlpStepReport last;      ///< the last step
  std::vector<double> loss_history;  ///< total loss of every step run
};

/// Trains an ImplicitMlp on a TrajectoryLoss (which must outlive the trainer), all frames of the trial per step.
template <typename Scalar = float>
class ImplicitMlpTrainer {
 public:
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;

  ImplicitMlpTrainer(const TrajectoryLoss& loss, const ImplicitMlpOptions& options = {})
      : loss_(loss),
        options_(options),
        network_(loss.keypoints(), options),
        pass_(network_, loss.frames()),
        adam_(network_.numParameters(), options),
        pool_(options.threads),
        gradient_(network_.numParameters()),
        points_(static_cast<std::size_t>(loss.frames()) * loss.keypoints() * 3),
        d_points_(points_.size()),
        d_term_(points_.size()) {}

  ImplicitMlp<Scalar>& network() { return network_; }
  const ImplicitMlp<Scalar>& network() const { return network_; }
  const ImplicitMlpOptions& options() const { return options_; }
  long stepIndex() const { return adam_.count(); }  ///< steps taken so far
  int threads() const { return pool_.threads(); }
  /// The parameter gradient of the last evaluate() (network().parameters()'s layout).
  const std::vector<Scalar>& gradient() const { return gradient_; }
  /// The trajectories of the last forward pass, frames x keypoints x 3 in metres.
  const std::vector<double>& points() const { return points_; }

  /// The loss at the current parameters, with the regularisers weighted as at step `step`, and (when `gradient`)
  /// the parameter gradient into gradient(). Does not change the parameters.
  MlpLossTerms evaluate(long step, bool gradient = true) {
    pass_.forward(network_, pool_);
    const Matrix& out = pass_.output();
    const double metres_per_mm = 1e-3;
    for (std::size_t i = 0; i < points_.size(); ++i) points_[i] = out.data()[i] * metres_per_mm;
    const bool regularise = step >= options_.regulariser_start;
    const double ws = regularise ? options_.smoothness_weight * options_.regulariser_unit_per_metre : 0.0;
    const double wk = regularise ? options_.skeleton_weight * options_.regulariser_unit_per_metre : 0.0;
    MlpLossTerms terms;
    double* dp = gradient ? d_points_.data() : nullptr;
    if (dp) std::fill(d_points_.begin(), d_points_.end(), 0.0);
    terms.data = loss_.data(points_.data(), dp);
    const auto regulariser = [&](double weight, auto term) {
      double* dt = nullptr;
      if (dp && weight > 0) {
        std::fill(d_term_.begin(), d_term_.end(), 0.0);
        dt = d_term_.data();
      }
      const double value = term(dt);
      if (dt)
        for (std::size_t i = 0; i < d_points_.size(); ++i) d_points_[i] += weight * d_term_[i];
      return value;
    };
    terms.smoothness = regulariser(ws, [&](double* g) { return loss_.smoothness(points_.data(), g); });
    terms.skeleton = regulariser(wk, [&](double* g) { return loss_.skeleton(points_.data(), g); });
    terms.total = terms.data + ws * terms.smoothness + wk * terms.skeleton;
    if (!dp) return terms;
    d_output_.resize(out.rows(), out.cols());
    for (std::size_t i = 0; i < d_points_.size(); ++i) {
      double g = d_points_[i];
      if (!std::isfinite(g)) {
        g = 0;
        ++terms.nonfinite_gradients;
      }
      d_output_.data()[i] = static_cast<Scalar>(g * metres_per_mm);
    }
    pass_.backward(network_, d_output_, gradient_.data(), pool_);
    return terms;
  }

  /// One training step: loss and gradient, then the Adam update at learningRate(options, stepIndex()).
  MlpStepReport step() {
    MlpStepReport report;
    report.step = stepIndex();
    report.learning_rate = learningRate(options_, report.step);
    report.regularisers = report.step >= options_.regulariser_start;
    report.loss = evaluate(report.step, true);
    const auto update = adam_.update(network_.parameters().data(), gradient_.data(), report.learning_rate, pool_);
    report.gradient_norm = update.gradient_norm;
    report.update_norm = update.update_norm;
    report.clip_scale = update.clip_scale;
    return report;
  }

  /// Steps until options().steps steps have been taken in all, the early stop triggers, or `progress` (called every
  /// report_every steps and after the last) returns false.
  MlpTrainingReport train(const std::function<bool(const MlpStepReport&)>& progress = {}) {
    MlpTrainingReport report;
    while (stepIndex() < options_.steps) {
      report.last = step();
      ++report.steps;
      report.loss_history.push_back(report.last.loss.total);
      const long i = report.last.step;
      const std::size_t n = report.loss_history.size();
      report.converged = i > options_.convergence_start && n > static_cast<std::size_t>(options_.convergence_window) &&
                         std::abs(report.loss_history[n - 1 - options_.convergence_window] - report.last.loss.total) <
                             options_.convergence_tolerance * std::abs(report.last.loss.total);
      const bool last = report.converged || stepIndex() >= options_.steps;
      if (progress && ((i + 1) % options_.report_every == 0 || last) && !progress(report.last)) {
        report.cancelled = !last;
        break;
      }
      if (report.converged) break;
    }
    return report;
  }

  /// Starts the output layer's bias at each coordinate's mean over the finite points of `guess` (frames x keypoints
  /// x 3 in metres, e.g. robust triangulation), so the network begins at the subject rather than at the origin: at
  /// learning rates of 1e-4 a far subject otherwise costs thousands of steps. Coordinates with no finite value keep 0.
  void initializeOutputBias(const std::vector<double>& guess) {
    check(guess.size() == points_.size(), "ImplicitMlpTrainer::initializeOutputBias", "expected ", points_.size(),
          " values (frames x keypoints x 3), got ", guess.size());
    const int channels = 3 * network_.keypoints();
    auto dense = network_.dense(network_.hiddenLayers());
    auto bias = dense.col(network_.inputs(network_.hiddenLayers()));
    for (int k = 0; k < channels; ++k) {
      double sum = 0;
      int n = 0;
      for (std::size_t i = k; i < guess.size(); i += channels)
        if (std::isfinite(guess[i])) sum += guess[i], ++n;
      bias[k] = n ? static_cast<Scalar>(sum / n * 1e3 / options_.output_scale_mm) : Scalar(0);
    }
  }

  /// The trajectories at the current parameters as MarkerTrajectories (metres; confidence 1 everywhere: the network
  /// gives every frame a point, and the caller that holds the detections replaces it with the seed's reprojection
  /// confidence).
  MarkerTrajectories trajectories(std::vector<std::string> names, double fps) {
    check(static_cast<int>(names.size()) == network_.keypoints(), "ImplicitMlpTrainer::trajectories", "expected ",
          network_.keypoints(), " names, got ", names.size());
    pass_.forward(network_, pool_);
    MarkerTrajectories result(pass_.frames(), std::move(names), fps);
    const Matrix& out = pass_.output();
    for (std::size_t i = 0; i < result.xyz.size(); ++i) result.xyz[i] = out.data()[i] * 1e-3;
    std::fill(result.confidence.begin(), result.confidence.end(), 1.0);
    return result;
  }

 private:
  const TrajectoryLoss& loss_;
  ImplicitMlpOptions options_;
  ImplicitMlp<Scalar> network_;
  ImplicitMlpPass<Scalar> pass_;
  AdamOptimizer<Scalar> adam_;
  detail::WorkerPool pool_;
  std::vector<Scalar> gradient_;
  std::vector<double> points_, d_points_, d_term_;
  Matrix d_output_;
};

/// The trajectories an ImplicitMlp gives for a trial of `frames` frames, as MarkerTrajectories (metres, confidence
/// 1; see ImplicitMlpTrainer::trajectories()).
template <typename Scalar>
MarkerTrajectories evaluateImplicitMlp(const ImplicitMlp<Scalar>& network, int frames,
                                       std::vector<std::string> names, double fps, int threads = 1) {
  check(static_cast<int>(names.size()) == network.keypoints(), "evaluateImplicitMlp", "expected ",
        network.keypoints(), " names, got ", names.size());
  ImplicitMlpPass<Scalar> pass(network, frames);
  detail::WorkerPool pool(threads);
  pass.forward(network, pool);
  MarkerTrajectories result(frames, std::move(names), fps);
  for (std::size_t i = 0; i < result.xyz.size(); ++i) result.xyz[i] = pass.output().data()[i] * 1e-3;
  std::fill(result.confidence.begin(), result.confidence.end(), 1.0);
  return result;
}

}  // namespace mmc::trajectory
