// The trainers' network: a dense MLP (tanh hidden layers, identity output) whose parameters live in
// one flat vector (layer l: W_l column-major, then b_l), with a batched forward pass that keeps the
// activations, hand-written backprop into a flat gradient, an allocation-free single-sample forward,
// Adam and global gradient-norm clipping. Shared by tools/train_policy (distillation) and
// tools/train_ppo (PPO); exports to the runtime's racetick.mlp_policy layers.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <random>
#include <stdexcept>
#include <vector>

#include "racetick/control/policy/mlp_policy.hpp"

namespace racetick::nn {

class Mlp {
 public:
  Mlp() = default;
  /// sizes: input, hidden..., output. Parameters zero until init().
  explicit Mlp(std::vector<int> sizes) : sizes_(std::move(sizes)) {
    if (sizes_.size() < 2) throw std::invalid_argument("Mlp: needs an input and an output size");
    Eigen::Index n = 0;
    for (std::size_t l = 0; l + 1 < sizes_.size(); ++l) {
      w_off_.push_back(n);
      n += static_cast<Eigen::Index>(sizes_[l + 1]) * sizes_[l];
      b_off_.push_back(n);
      n += sizes_[l + 1];
    }
    params_ = Eigen::VectorXd::Zero(n);
    single_.resize(sizes_.size());
    for (std::size_t l = 0; l < sizes_.size(); ++l) single_[l] = Eigen::VectorXd::Zero(sizes_[l]);
  }

  /// Weights ~ N(0, gain_l^2 / fan_in) per layer (in layer order, each matrix column-major), biases 0;
  /// the last layer's weights are scaled by last_gain.
  void init(std::mt19937& rng, double last_gain = 1.0) {
    for (int l = 0; l < layers(); ++l) {
      std::normal_distribution<double> n(0.0, std::sqrt(1.0 / sizes_[static_cast<std::size_t>(l)]));
      W(l) = Eigen::MatrixXd::NullaryExpr(out(l), in(l), [&]() { return n(rng); });
      b(l).setZero();
    }
    W(layers() - 1) *= last_gain;
  }

  [[nodiscard]] int layers() const noexcept { return static_cast<int>(sizes_.size()) - 1; }
  [[nodiscard]] int in(int l) const noexcept { return sizes_[static_cast<std::size_t>(l)]; }
  [[nodiscard]] int out(int l) const noexcept { return sizes_[static_cast<std::size_t>(l) + 1]; }
  [[nodiscard]] int input_size() const noexcept { return sizes_.front(); }
  [[nodiscard]] int output_size() const noexcept { return sizes_.back(); }
  [[nodiscard]] const std::vector<int>& sizes() const noexcept { return sizes_; }
  [[nodiscard]] Eigen::VectorXd& params() noexcept { return params_; }
  [[nodiscard]] const Eigen::VectorXd& params() const noexcept { return params_; }

  using MatMap = Eigen::Map<Eigen::MatrixXd>;
  using ConstMatMap = Eigen::Map<const Eigen::MatrixXd>;
  using VecMap = Eigen::Map<Eigen::VectorXd>;
  using ConstVecMap = Eigen::Map<const Eigen::VectorXd>;
  MatMap W(int l) { return MatMap(params_.data() + woff(l), out(l), in(l)); }
  [[nodiscard]] ConstMatMap W(int l) const { return ConstMatMap(params_.data() + woff(l), out(l), in(l)); }
  VecMap b(int l) { return VecMap(params_.data() + boff(l), out(l)); }
  [[nodiscard]] ConstVecMap b(int l) const { return ConstVecMap(params_.data() + boff(l), out(l)); }
  /// Views of a flat gradient (same layout as the parameters).
  MatMap W_of(Eigen::VectorXd& g, int l) const { return MatMap(g.data() + woff(l), out(l), in(l)); }
  VecMap b_of(Eigen::VectorXd& g, int l) const { return VecMap(g.data() + boff(l), out(l)); }

  /// Activations of a batched forward pass: a[0] the input, a[l + 1] layer l's output (the last one
  /// linear).
  struct Cache {
    std::vector<Eigen::MatrixXd> a;
  };

  /// Batched forward, one sample per column; returns the output (out x B), kept in the cache.
  const Eigen::MatrixXd& forward(const Eigen::MatrixXd& X, Cache& c) const {
    c.a.resize(sizes_.size());
    c.a[0] = X;
    for (int l = 0; l < layers(); ++l) {
      const auto k = static_cast<std::size_t>(l);
      Eigen::MatrixXd z = (W(l) * c.a[k]).colwise() + b(l);
      if (l + 1 < layers()) z = z.array().tanh().matrix();
      c.a[k + 1] = std::move(z);
    }
    return c.a.back();
  }

  /// Backprop of dL/d(output) (out x B) through the cached pass; adds dL/dparams into grad (sized
  /// like params()). Returns nothing; the input gradient is not needed by the trainers.
  void backward(const Cache& c, const Eigen::MatrixXd& d_out, Eigen::VectorXd& grad) const {
    Eigen::MatrixXd dz = d_out;
    for (int l = layers() - 1; l >= 0; --l) {
      const auto k = static_cast<std::size_t>(l);
      W_of(grad, l).noalias() += dz * c.a[k].transpose();
      b_of(grad, l) += dz.rowwise().sum();
      if (l == 0) break;
      Eigen::MatrixXd da = W(l).transpose() * dz;
      dz = (da.array() * (1.0 - c.a[k].array().square())).matrix();
    }
  }

  /// Single-sample forward into preallocated buffers: allocation-free after construction. The result
  /// stays valid until the next call. Not thread-safe on one object: each thread uses its own copy.
  const Eigen::VectorXd& forward_one(const double* x) {
    single_[0] = ConstVecMap(x, input_size());
    for (int l = 0; l < layers(); ++l) {
      const auto k = static_cast<std::size_t>(l);
      single_[k + 1].noalias() = W(l) * single_[k];
      single_[k + 1] += b(l);
      if (l + 1 < layers()) single_[k + 1] = single_[k + 1].array().tanh().matrix();
    }
    return single_.back();
  }

  /// The runtime's layers (tanh hidden, identity output).
  [[nodiscard]] std::vector<MlpWeights::Layer> export_layers() const {
    std::vector<MlpWeights::Layer> out_layers;
    for (int l = 0; l < layers(); ++l) {
      MlpWeights::Layer layer;
      layer.weight = W(l);
      layer.bias = b(l);
      layer.activation = l + 1 < layers() ? Activation::tanh : Activation::identity;
      out_layers.push_back(std::move(layer));
    }
    return out_layers;
  }

 private:
  [[nodiscard]] Eigen::Index woff(int l) const { return w_off_[static_cast<std::size_t>(l)]; }
  [[nodiscard]] Eigen::Index boff(int l) const { return b_off_[static_cast<std::size_t>(l)]; }

  std::vector<int> sizes_;
  std::vector<Eigen::Index> w_off_, b_off_;
  Eigen::VectorXd params_;
  std::vector<Eigen::VectorXd> single_;
};

/// Adam on a flat parameter vector (bias-corrected moments).
struct Adam {
  double beta1 = 0.9, beta2 = 0.999, eps = 1e-8;
  Eigen::VectorXd m, v;
  long step = 0;

  void step_once(Eigen::Ref<Eigen::VectorXd> params, const Eigen::VectorXd& grad, double lr) {
    if (m.size() != params.size()) {
      m = Eigen::VectorXd::Zero(params.size());
      v = Eigen::VectorXd::Zero(params.size());
    }
    ++step;
    const double c1 = 1.0 - std::pow(beta1, static_cast<double>(step));
    const double c2 = 1.0 - std::pow(beta2, static_cast<double>(step));
    m = beta1 * m + (1.0 - beta1) * grad;
    v = beta2 * v + (1.0 - beta2) * grad.cwiseProduct(grad);
    params.array() -= lr * (m.array() / c1) / ((v.array() / c2).sqrt() + eps);
  }
};

/// Scales grad so that its 2-norm is at most max_norm; returns the norm before clipping.
inline double clip_global_norm(Eigen::VectorXd& grad, double max_norm) {
  const double n = grad.norm();
  if (max_norm > 0.0 && n > max_norm) grad *= max_norm / n;
  return n;
}

}  // namespace racetick::nn
