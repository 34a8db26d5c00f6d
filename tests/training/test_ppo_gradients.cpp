// The PPO loss's hand-written gradients (tools/train_ppo/ppo_loss.hpp) against central finite
// differences: actor weights, log-std and critic weights, on a batch with clipped and unclipped
// ratios and advantages of both signs.
#include <Eigen/Core>
#include <cmath>
#include <random>

#include "support/catch.hpp"
#include "train_ppo/ppo_loss.hpp"

using namespace racetick;
using namespace racetick::train_ppo;

namespace {

struct GradRig {
  nn::Mlp actor{{5, 7, 6, 3}}, critic{{8, 6, 1}};
  Eigen::VectorXd log_std = Eigen::Vector3d(-0.3, 0.1, -0.6);
  PpoBatch batch;
  PpoCoefficients k{0.2, 0.7, 0.05};

  GradRig() {
    std::mt19937 rng(3);
    actor.init(rng, 0.5);
    critic.init(rng, 1.0);
    std::normal_distribution<double> n(0.0, 1.0);
    const int B = 24;
    batch.actor_in = Eigen::MatrixXd::NullaryExpr(5, B, [&]() { return n(rng); });
    batch.critic_in = Eigen::MatrixXd::NullaryExpr(8, B, [&]() { return n(rng); });
    batch.u = Eigen::MatrixXd::NullaryExpr(3, B, [&]() { return n(rng); });
    batch.advantage = Eigen::VectorXd::NullaryExpr(B, [&]() { return n(rng); });
    batch.ret = Eigen::VectorXd::NullaryExpr(B, [&]() { return n(rng); });
    // Old log-probs: the current ones shifted so that the ratios spread over [0.6, 1.5].
    nn::Mlp::Cache c;
    const Eigen::MatrixXd mu = actor.forward(batch.actor_in, c);
    batch.logp_old.resize(B);
    std::uniform_real_distribution<double> shift(-0.4, 0.5);
    for (int i = 0; i < B; ++i) {
      batch.logp_old[i] =
          gaussian_log_prob(batch.u.col(i), mu.col(i), log_std) - std::log(std::exp(shift(rng)));
    }
  }
  double loss() const { return ppo_loss(actor, log_std, critic, batch, k, nullptr).total; }
};

/// Max |analytic - numeric| / max(1e-6, |analytic| + |numeric|) over all parameters of `p`.
template <class Loss>
double worst_relative_error(Eigen::VectorXd& p, const Eigen::VectorXd& analytic, Loss&& loss) {
  double worst = 0.0;
  const double h = 1e-6;
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    const double keep = p[i];
    p[i] = keep + h;
    const double lp = loss();
    p[i] = keep - h;
    const double lm = loss();
    p[i] = keep;
    const double numeric = (lp - lm) / (2.0 * h);
    const double err =
        std::abs(analytic[i] - numeric) / std::max(1e-6, std::abs(analytic[i]) + std::abs(numeric));
    if (std::abs(analytic[i] - numeric) > 1e-8) worst = std::max(worst, err);
  }
  return worst;
}

}  // namespace

TEST_CASE("ppo_loss: actor, log-std and critic gradients match central finite differences") {
  GradRig r;
  PpoGradients g;
  const PpoLossTerms t = ppo_loss(r.actor, r.log_std, r.critic, r.batch, r.k, &g);
  INFO("clip fraction " << t.clip_fraction);
  REQUIRE(t.clip_fraction > 0.1);  // both branches of the clipped surrogate are exercised
  REQUIRE(t.clip_fraction < 0.9);
  CHECK(worst_relative_error(r.actor.params(), g.actor, [&] { return r.loss(); }) < 1e-5);
  CHECK(worst_relative_error(r.log_std, g.log_std, [&] { return r.loss(); }) < 1e-5);
  CHECK(worst_relative_error(r.critic.params(), g.critic, [&] { return r.loss(); }) < 1e-5);
}

TEST_CASE("ppo_loss: at the rollout policy the ratio is 1, nothing is clipped, KL is 0") {
  GradRig r;
  nn::Mlp::Cache c;
  const Eigen::MatrixXd mu = r.actor.forward(r.batch.actor_in, c);
  for (Eigen::Index i = 0; i < mu.cols(); ++i)
    r.batch.logp_old[i] = gaussian_log_prob(r.batch.u.col(i), mu.col(i), r.log_std);
  const PpoLossTerms t = ppo_loss(r.actor, r.log_std, r.critic, r.batch, r.k, nullptr);
  CHECK(t.clip_fraction == 0.0);
  CHECK(std::abs(t.approx_kl) < 1e-12);
  CHECK(std::abs(t.policy + r.batch.advantage.mean()) < 1e-12);  // -mean(1 * A)
}

TEST_CASE("gaussian_log_prob: matches the closed form of a 1-D normal density") {
  const Eigen::VectorXd u = Eigen::VectorXd::Constant(1, 0.7), mu = Eigen::VectorXd::Constant(1, 0.2),
                        ls = Eigen::VectorXd::Constant(1, std::log(0.5));
  const double expected = std::log(1.0 / (0.5 * std::sqrt(2.0 * std::numbers::pi)) * std::exp(-0.5 * 1.0));
  CHECK(std::abs(gaussian_log_prob(u, mu, ls) - expected) < 1e-12);
}
