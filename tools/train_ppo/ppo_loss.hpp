// The PPO loss and its hand-written gradients: a diagonal Gaussian actor over the pre-squash action u
// (mean from the actor MLP, state-independent log-std), the clipped surrogate on the probability
// ratio, a squared-error value loss on the critic and a Gaussian entropy bonus. The tanh squash maps
// u to the command outside the loss: it is the same for old and new policy, so its Jacobian cancels
// in the ratio. tests/training checks every gradient here against central finite differences.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "../nn/mlp.hpp"

namespace racetick::train_ppo {

/// log N(u; mu, diag(exp(log_std))^2), summed over the action dimensions.
inline double gaussian_log_prob(const Eigen::VectorXd& u, const Eigen::VectorXd& mu,
                                const Eigen::VectorXd& log_std) {
  const Eigen::ArrayXd z = (u - mu).array() / log_std.array().exp();
  return (-0.5 * z.square() - log_std.array()).sum() -
         0.5 * static_cast<double>(u.size()) * std::log(2.0 * std::numbers::pi);
}

/// One minibatch, one sample per column.
struct PpoBatch {
  Eigen::MatrixXd actor_in;   ///< normalised observations
  Eigen::MatrixXd critic_in;  ///< normalised observations + privileged state
  Eigen::MatrixXd u;          ///< pre-squash actions taken
  Eigen::VectorXd logp_old;   ///< log-prob of u under the rollout policy
  Eigen::VectorXd advantage;  ///< GAE advantages (already normalised)
  Eigen::VectorXd ret;        ///< value targets (advantage + old value)
};

struct PpoCoefficients {
  double clip = 0.2;
  double value = 0.5;
  double entropy = 0.0;
};

struct PpoLossTerms {
  double total = 0.0, policy = 0.0, value = 0.0, entropy = 0.0;
  double approx_kl = 0.0;      ///< mean (ratio - 1) - log ratio
  double clip_fraction = 0.0;  ///< share of samples whose ratio left [1 - clip, 1 + clip]
};

/// Gradients of the total loss, flat, shaped like the parameters.
struct PpoGradients {
  Eigen::VectorXd actor, log_std, critic;
};

/// Loss on a batch; with grads != nullptr also its gradients (overwritten).
inline PpoLossTerms ppo_loss(const nn::Mlp& actor, const Eigen::VectorXd& log_std, const nn::Mlp& critic,
                             const PpoBatch& b, const PpoCoefficients& k, PpoGradients* grads) {
  const Eigen::Index B = b.u.cols();
  const double inv_b = 1.0 / static_cast<double>(B);
  nn::Mlp::Cache ca, cc;
  const Eigen::MatrixXd& mu = actor.forward(b.actor_in, ca);
  const Eigen::MatrixXd& v = critic.forward(b.critic_in, cc);
  const Eigen::ArrayXd sigma = log_std.array().exp();
  const Eigen::ArrayXXd z = (b.u - mu).array().colwise() / sigma;
  const double log_norm = 0.5 * static_cast<double>(log_std.size()) * std::log(2.0 * std::numbers::pi);
  PpoLossTerms t;
  Eigen::VectorXd d_ratio(B);  // dL/d ratio_i
  Eigen::VectorXd ratio(B);
  for (Eigen::Index i = 0; i < B; ++i) {
    const double logp = (-0.5 * z.col(i).square()).sum() - log_std.sum() - log_norm;
    const double r = std::exp(logp - b.logp_old[i]);
    const double a = b.advantage[i];
    const double rc = std::clamp(r, 1.0 - k.clip, 1.0 + k.clip);
    t.policy -= inv_b * std::min(r * a, rc * a);
    const bool active = a >= 0.0 ? r <= 1.0 + k.clip : r >= 1.0 - k.clip;
    d_ratio[i] = active ? -inv_b * a : 0.0;
    ratio[i] = r;
    t.approx_kl += inv_b * ((r - 1.0) - (logp - b.logp_old[i]));
    t.clip_fraction += inv_b * (std::abs(r - 1.0) > k.clip ? 1.0 : 0.0);
  }
  const Eigen::ArrayXXd err = v.array() - b.ret.transpose().array();
  t.value = k.value * 0.5 * inv_b * err.square().sum();
  const double entropy = (log_std.array() + 0.5 * std::log(2.0 * std::numbers::pi * std::numbers::e)).sum();
  t.entropy = entropy;
  t.total = t.policy + t.value - k.entropy * entropy;
  if (grads == nullptr) return t;

  // dlogp/dmu = z / sigma; dlogp/dlog_std = z^2 - 1; d ratio / d logp = ratio.
  const Eigen::ArrayXd w = (d_ratio.array() * ratio.array());
  const Eigen::MatrixXd d_mu = ((z.colwise() / sigma).rowwise() * w.transpose()).matrix();
  grads->actor = Eigen::VectorXd::Zero(actor.params().size());
  actor.backward(ca, d_mu, grads->actor);
  grads->log_std = ((z.square() - 1.0).rowwise() * w.transpose()).rowwise().sum().matrix();
  grads->log_std.array() -= k.entropy;
  grads->critic = Eigen::VectorXd::Zero(critic.params().size());
  critic.backward(cc, (k.value * inv_b * err).matrix(), grads->critic);
  return t;
}

}  // namespace racetick::train_ppo
