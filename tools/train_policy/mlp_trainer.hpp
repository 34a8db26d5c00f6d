// The policy distillation's learner: a 42 -> H -> H -> 4 MLP (tanh hidden layers, tanh-squashed
// output mapped to the action range) fitted by Adam on a weighted MSE to the expert's labels, with
// the observation normalisation the weights file carries (racetick.mlp_policy v1). The network and
// Adam are tools/nn/mlp.hpp's, shared with the PPO trainer.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>
#include <vector>

#include "../nn/mlp.hpp"
#include "racetick/control/policy/mlp_policy.hpp"
#include "racetick/control/policy/observation.hpp"

namespace racetick::train_policy {

/// Observations and the expert's action labels (throttle, roll, pitch, yaw rates), one per tick.
struct Dataset {
  std::vector<obs::Vector> x;
  std::vector<std::array<double, 4>> y;
};

/// 42 -> H -> H -> 4 MLP (tanh hidden, tanh-squashed output mapped to [low, high]), Adam, MSE. The
/// network, its backprop and Adam are the trainers' shared ones (tools/nn/mlp.hpp).
struct Trainer {
  nn::Mlp net;
  nn::Adam adam;
  Eigen::VectorXd mean, inv_std;
  Eigen::Vector4d low{0.0, -1.0, -1.0, -1.0}, high{1.0, 1.0, 1.0, 1.0};
  Eigen::Vector4d loss_weight{4.0, 1.0, 1.0, 1.0};  // throttle errors matter most (altitude)
  double clip = 5.0;

  Trainer(int n_in, int hidden, std::mt19937& rng) : net({n_in, hidden, hidden, 4}) { net.init(rng, 0.1); }

  void fit_normalisation(const Dataset& d) {
    const auto n = static_cast<Eigen::Index>(obs::size);
    mean = Eigen::VectorXd::Zero(n);
    Eigen::VectorXd sq = Eigen::VectorXd::Zero(n);
    for (const auto& x : d.x) {
      const Eigen::Map<const Eigen::VectorXd> v(x.data(), n);
      mean += v;
      sq += v.cwiseProduct(v);
    }
    mean /= static_cast<double>(d.x.size());
    const Eigen::VectorXd var =
        (sq / static_cast<double>(d.x.size()) - mean.cwiseProduct(mean)).cwiseMax(0.0);
    inv_std = (var.array() + 1e-4).sqrt().inverse().matrix();  // the same epsilon goes into the file
    variance = var;
  }
  Eigen::VectorXd variance;

  Eigen::MatrixXd normalise(const Dataset& d, const std::vector<std::size_t>& idx) const {
    const auto n = static_cast<Eigen::Index>(obs::size);
    Eigen::MatrixXd X(n, static_cast<Eigen::Index>(idx.size()));
    for (std::size_t k = 0; k < idx.size(); ++k) {
      const Eigen::Map<const Eigen::VectorXd> v(d.x[idx[k]].data(), n);
      X.col(static_cast<Eigen::Index>(k)) = ((v - mean).cwiseProduct(inv_std)).cwiseMax(-clip).cwiseMin(clip);
    }
    return X;
  }

  /// One Adam step on a minibatch; returns the batch loss.
  double train_batch(const Dataset& d, const std::vector<std::size_t>& idx, double lr) {
    const Eigen::MatrixXd X = normalise(d, idx);
    const auto B = static_cast<double>(idx.size());
    Eigen::MatrixXd Y(4, static_cast<Eigen::Index>(idx.size()));
    for (std::size_t k = 0; k < idx.size(); ++k) {
      for (int j = 0; j < 4; ++j)
        Y(j, static_cast<Eigen::Index>(k)) = d.y[idx[k]][static_cast<std::size_t>(j)];
    }
    nn::Mlp::Cache cache;
    const Eigen::MatrixXd& U = net.forward(X, cache);
    const Eigen::ArrayXXd T = U.array().tanh();
    const Eigen::Array4d half = 0.5 * (high - low).array();
    const Eigen::MatrixXd A = ((T.colwise() * half).colwise() + (low.array() + half)).matrix();
    const Eigen::MatrixXd Err = A - Y;
    const double loss = (Err.array().square().colwise() * loss_weight.array()).sum() / B;
    const Eigen::MatrixXd dA = ((2.0 / B) * Err.array()).colwise() * loss_weight.array();
    const Eigen::MatrixXd dU = (dA.array().colwise() * half * (1.0 - T.square())).matrix();
    Eigen::VectorXd grad = Eigen::VectorXd::Zero(net.params().size());
    net.backward(cache, dU, grad);
    adam.step_once(net.params(), grad, lr);
    return loss;
  }

  double fit(const Dataset& d, int epochs, std::mt19937& rng, double lr) {
    std::vector<std::size_t> order(d.x.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    double last = 0.0;
    const std::size_t batch = 256;
    for (int e = 0; e < epochs; ++e) {
      std::shuffle(order.begin(), order.end(), rng);
      double sum = 0.0;
      int n = 0;
      for (std::size_t s = 0; s < order.size(); s += batch) {
        const std::vector<std::size_t> idx(
            order.begin() + static_cast<std::ptrdiff_t>(s),
            order.begin() + static_cast<std::ptrdiff_t>(std::min(order.size(), s + batch)));
        sum += train_batch(d, idx, lr);
        ++n;
      }
      last = sum / std::max(1, n);
    }
    return last;
  }

  [[nodiscard]] MlpWeights weights(const nlohmann::json& meta) const {
    MlpWeights w;
    w.observation_layout = obs::layout_name;
    w.observation_size = static_cast<int>(obs::size);
    w.obs_mean = mean;
    w.obs_var = variance;
    w.obs_epsilon = 1e-4;
    w.obs_clip = clip;
    w.layers = net.export_layers();
    for (int i = 0; i < 4; ++i) {
      w.action_low[static_cast<std::size_t>(i)] = low[i];
      w.action_high[static_cast<std::size_t>(i)] = high[i];
    }
    w.meta = meta;
    return w;
  }
};

}  // namespace racetick::train_policy
