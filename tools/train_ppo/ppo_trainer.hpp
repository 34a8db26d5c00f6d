// PpoTrainer: PPO on RaceEnv. Rollouts step the environments on `threads` std::threads, each owning a
// fixed slice of environments, their random streams and its own copy of the networks, so the data is
// the same for a seed whatever the scheduling; then GAE, advantage normalisation and minibatch epochs
// of the clipped-surrogate loss (ppo_loss.hpp) with Adam and global gradient-norm clipping. The
// running observation mean / variance (frozen during a rollout and its update) is exported into the
// weights file with the actor, in the runtime's racetick.mlp_policy format.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <random>
#include <thread>
#include <vector>

#include "../nn/mlp.hpp"
#include "ppo_loss.hpp"
#include "race_env.hpp"
#include "racetick/io/config_json.hpp"

namespace racetick::train_ppo {

struct PpoConfig {
  int envs = 16;
  int threads = 2;
  int steps_per_env = 128;  ///< rollout length per environment and iteration
  int epochs = 4;
  int minibatch = 512;
  int hidden = 64;
  int gradient_chunks = 2;  ///< a minibatch's gradient in this many blocks (threads share them)
  double gamma = 0.99, gae_lambda = 0.95;
  double learning_rate = 3e-4;
  double clip = 0.2, value_coefficient = 0.5, entropy_coefficient = 1e-3;
  double max_grad_norm = 0.5;
  double target_kl = 0.05;  ///< an epoch loop stops early above this approximate KL
  double init_log_std = -1.6;
  double obs_clip = 5.0, obs_epsilon = 1e-4;
};

template <class V>
void fields(V& v, PpoConfig& c) {
  v.field("envs", c.envs, 1, 4096);
  v.field("threads", c.threads, 1, 64);
  v.field("steps_per_env", c.steps_per_env, 1, 100000);
  v.field("epochs", c.epochs, 1, 100);
  v.field("minibatch", c.minibatch, 1, 1 << 20);
  v.field("hidden", c.hidden, 1, 1024);
  v.field("gradient_chunks", c.gradient_chunks, 1, 64);
  v.field("gamma", c.gamma, 0.0, 1.0);
  v.field("gae_lambda", c.gae_lambda, 0.0, 1.0);
  v.field("learning_rate", c.learning_rate, 0.0, 1.0);
  v.field("clip", c.clip, 0.0, 1.0);
  v.field("value_coefficient", c.value_coefficient, 0.0, 100.0);
  v.field("entropy_coefficient", c.entropy_coefficient, 0.0, 1.0);
  v.field("max_grad_norm", c.max_grad_norm, 0.0, 1000.0);
  v.field("target_kl", c.target_kl, 0.0, 100.0);
  v.field("init_log_std", c.init_log_std, -10.0, 2.0);
  v.field("obs_clip", c.obs_clip, 1e-3, 1e6);
  v.field("obs_epsilon", c.obs_epsilon, 0.0, 1.0);
}

/// Running mean / variance of the observations (parallel-merge of batch moments).
struct RunningMoments {
  Eigen::VectorXd mean, var;
  double count = 0.0;
  explicit RunningMoments(int n = 0) : mean(Eigen::VectorXd::Zero(n)), var(Eigen::VectorXd::Ones(n)) {}
  void update(const Eigen::MatrixXd& X) {
    const double n = static_cast<double>(X.cols());
    const Eigen::VectorXd m = X.rowwise().mean();
    const Eigen::VectorXd v = (X.colwise() - m).array().square().rowwise().mean();
    const double tot = count + n;
    const Eigen::VectorXd delta = m - mean;
    mean += delta * (n / tot);
    var = (var * count + v * n + delta.cwiseProduct(delta) * (count * n / tot)) / tot;
    count = tot;
  }
};

struct EpisodeRecord {
  double ret = 0.0;
  bool finished = false, crashed = false;
  double t_s = 0.0;
  int passes = 0;
};

struct IterationStats {
  long iteration = 0;
  long env_steps = 0;
  double steps_per_s = 0.0;
  int episodes = 0;
  double mean_return = 0.0, success_rate = 0.0, crash_rate = 0.0, mean_finish_s = -1.0;
  double mean_passes = 0.0;
  PpoLossTerms loss;
  double grad_norm = 0.0;
};

class PpoTrainer {
 public:
  static constexpr int action_size = 4;
  static constexpr int obs_size = static_cast<int>(obs::size_v2);  ///< racetick.obs.v2
  static constexpr int critic_size = obs_size + RaceEnv::privileged_size;

  PpoTrainer(PpoConfig config, EnvConfig env, std::vector<sim::Track> shipped, std::uint64_t seed)
      : config_(config), env_config_(env), shipped_(std::move(shipped)), seed_(seed), moments_(obs_size) {
    std::mt19937 rng(static_cast<std::mt19937::result_type>(sim::hash_words(seed, 0x6e6574ull)));
    actor_ = nn::Mlp({obs_size, config_.hidden, config_.hidden, action_size});
    critic_ = nn::Mlp({critic_size, config_.hidden, config_.hidden, 1});
    actor_.init(rng, 0.01);
    critic_.init(rng, 1.0);
    log_std_ = Eigen::VectorXd::Constant(action_size, config_.init_log_std);
    make_envs();
    // Start at the nominal hover collective: the throttle output's bias (tanh-squashed into [0, 1]).
    actor_.b(actor_.layers() - 1)[0] = std::atanh(2.0 * envs_.front().hover_throttle() - 1.0);
  }

  [[nodiscard]] const PpoConfig& config() const noexcept { return config_; }
  [[nodiscard]] long iteration() const noexcept { return iteration_; }
  [[nodiscard]] long env_steps() const noexcept { return env_steps_; }
  [[nodiscard]] nn::Mlp& actor() noexcept { return actor_; }
  [[nodiscard]] nn::Mlp& critic() noexcept { return critic_; }
  [[nodiscard]] Eigen::VectorXd& log_std() noexcept { return log_std_; }
  [[nodiscard]] const RunningMoments& moments() const noexcept { return moments_; }
  /// Changes every environment's config (curriculum); takes effect at each one's next episode.
  template <class F>
  void edit_env_config(F&& f) {
    f(env_config_);
    for (RaceEnv& e : envs_) e.config() = env_config_;
  }

  /// Maps a pre-squash action into the command range (throttle [0, 1], rates [-1, 1]).
  static RaceEnv::Action squash(const Eigen::VectorXd& u) {
    RaceEnv::Action a{};
    a[0] = 0.5 * (std::tanh(u[0]) + 1.0);
    for (int j = 1; j < action_size; ++j) a[static_cast<std::size_t>(j)] = std::tanh(u[j]);
    return a;
  }

  /// Rollouts only (no update): env steps per second over `iterations` rollouts (the --bench figure).
  double bench(int iterations) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < iterations; ++i) rollout();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return static_cast<double>(iterations) * config_.envs * config_.steps_per_env / s;
  }

  /// One PPO iteration: rollout, GAE, update, then the observation statistics.
  IterationStats iterate() {
    const auto t0 = std::chrono::steady_clock::now();
    IterationStats st = rollout();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    st.steps_per_s = static_cast<double>(config_.envs * config_.steps_per_env) / std::max(1e-9, s);
    update(st);
    moments_.update(obs_raw_);
    ++iteration_;
    st.iteration = iteration_;
    st.env_steps = env_steps_;
    return st;
  }

  /// The actor as the runtime runs it: normalisation, layers, tanh squash into the command ranges.
  [[nodiscard]] MlpWeights weights(const nlohmann::json& meta) const {
    MlpWeights w;
    w.observation_layout = obs::layout_v2_name;
    w.observation_size = obs_size;
    w.obs_mean = moments_.mean;
    w.obs_var = moments_.var;
    w.obs_clip = config_.obs_clip;
    w.obs_epsilon = config_.obs_epsilon;
    w.observation_gate_source = env_config_.gate_from_map ? "map" : "fused";
    w.layers = actor_.export_layers();
    w.meta = meta;
    return w;
  }

  struct Evaluation {
    int episodes = 0, finished = 0, crashed = 0;
    double mean_return = 0.0, mean_passes = 0.0, mean_finish_s = -1.0;
  };
  /// The deterministic policy through the runtime's own MlpPolicy (the exported weights) on
  /// `episodes` fresh environments seeded from `seed`.
  [[nodiscard]] Evaluation evaluate(int episodes, std::uint64_t seed) const {
    Evaluation ev;
    MlpPolicy policy(weights(nlohmann::json::object()));
    double finish = 0.0;
    for (int i = 0; i < episodes; ++i) {
      RaceEnv env(&shipped_, env_config_,
                  sim::hash_words(seed, 0x6576616cull, static_cast<std::uint64_t>(i)));
      for (;;) {
        std::array<double, MlpWeights::action_size> a{};
        if (!policy.forward(env.observation(), a))  // obs::Vector is the v2 layout, the trainer's
          a = {env.hover_throttle(), 0.0, 0.0, 0.0};
        const EnvStep s = env.step(a);
        ev.mean_return += s.reward;
        ev.mean_passes += s.passed ? 1.0 : 0.0;
        if (s.done || s.truncated) {
          ++ev.episodes;
          ev.finished += s.finished ? 1 : 0;
          ev.crashed += s.crashed ? 1 : 0;
          if (s.finished) finish += s.t_s;
          break;
        }
      }
    }
    if (ev.episodes > 0) {
      ev.mean_return /= ev.episodes;
      ev.mean_passes /= ev.episodes;
    }
    if (ev.finished > 0) ev.mean_finish_s = finish / ev.finished;
    return ev;
  }

  /// Everything the update needs to continue (the environments restart: see docs/training.md).
  [[nodiscard]] nlohmann::json checkpoint() const {
    auto vec = [](const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); };
    return nlohmann::json{{"format", "racetick.ppo_checkpoint"},
                          {"version", 1},
                          {"ppo", config_to_json(config_)},
                          {"seed", seed_},
                          {"iteration", iteration_},
                          {"env_steps", env_steps_},
                          {"actor", vec(actor_.params())},
                          {"critic", vec(critic_.params())},
                          {"log_std", vec(log_std_)},
                          {"adam_step", adam_actor_.step},
                          {"adam_actor", {vec(adam_actor_.m), vec(adam_actor_.v)}},
                          {"adam_critic", {vec(adam_critic_.m), vec(adam_critic_.v)}},
                          {"adam_log_std", {vec(adam_log_std_.m), vec(adam_log_std_.v)}},
                          {"obs_mean", vec(moments_.mean)},
                          {"obs_var", vec(moments_.var)},
                          {"obs_count", moments_.count}};
  }
  void restore(const nlohmann::json& j) {
    auto put = [](Eigen::VectorXd& v, const nlohmann::json& a) {
      const auto x = a.get<std::vector<double>>();
      v = Eigen::Map<const Eigen::VectorXd>(x.data(), static_cast<Eigen::Index>(x.size()));
    };
    if (j.value("format", std::string()) != "racetick.ppo_checkpoint")
      throw std::runtime_error("not a racetick.ppo_checkpoint");
    iteration_ = j.at("iteration").get<long>();
    env_steps_ = j.at("env_steps").get<long>();
    Eigen::VectorXd a, c;
    put(a, j.at("actor"));
    put(c, j.at("critic"));
    if (a.size() != actor_.params().size() || c.size() != critic_.params().size())
      throw std::runtime_error("checkpoint network sizes differ from --hidden");
    actor_.params() = a;
    critic_.params() = c;
    put(log_std_, j.at("log_std"));
    adam_actor_.step = adam_critic_.step = adam_log_std_.step = j.at("adam_step").get<long>();
    put(adam_actor_.m, j.at("adam_actor")[0]);
    put(adam_actor_.v, j.at("adam_actor")[1]);
    put(adam_critic_.m, j.at("adam_critic")[0]);
    put(adam_critic_.v, j.at("adam_critic")[1]);
    put(adam_log_std_.m, j.at("adam_log_std")[0]);
    put(adam_log_std_.v, j.at("adam_log_std")[1]);
    put(moments_.mean, j.at("obs_mean"));
    put(moments_.var, j.at("obs_var"));
    moments_.count = j.at("obs_count").get<double>();
    make_envs();
  }

 private:
  void make_envs() {
    envs_.clear();
    envs_.reserve(static_cast<std::size_t>(config_.envs));
    act_rng_.clear();
    for (int e = 0; e < config_.envs; ++e) {
      const std::uint64_t s = sim::hash_words(seed_, static_cast<std::uint64_t>(e), iteration_ + 1);
      envs_.emplace_back(&shipped_, env_config_, s);
      act_rng_.emplace_back(sim::hash_words(s, 0x616374ull));
    }
    ep_return_.assign(envs_.size(), 0.0);
    ep_passes_.assign(envs_.size(), 0);
  }

  void normalise_into(const double* raw, double* out) const {
    for (int i = 0; i < obs_size; ++i) {
      const double z = (raw[i] - moments_.mean[i]) / std::sqrt(moments_.var[i] + config_.obs_epsilon);
      out[i] = std::clamp(z, -config_.obs_clip, config_.obs_clip);
    }
  }

  /// Steps envs [begin, end) for the whole rollout with its own network copies.
  void run_slice(int begin, int end, std::vector<std::vector<EpisodeRecord>>& episodes) {
    nn::Mlp actor = actor_, critic = critic_;
    const Eigen::ArrayXd sigma = log_std_.array().exp();
    const int T = config_.steps_per_env, N = config_.envs;
    Eigen::VectorXd x(critic_size), u(action_size);
    auto value_of = [&](RaceEnv& env) {
      normalise_into(env.observation().data(), x.data());
      for (int k = 0; k < RaceEnv::privileged_size; ++k)
        x[obs_size + k] = env.privileged()[static_cast<std::size_t>(k)];
      return critic.forward_one(x.data())[0];
    };
    for (int e = begin; e < end; ++e) {
      RaceEnv& env = envs_[static_cast<std::size_t>(e)];
      sim::Rng& rng = act_rng_[static_cast<std::size_t>(e)];
      const auto ue = static_cast<std::size_t>(e);
      for (int t = 0; t < T; ++t) {
        const Eigen::Index col = static_cast<Eigen::Index>(t) * N + e;
        std::copy(env.observation().begin(), env.observation().end(), obs_raw_.col(col).data());
        for (int k = 0; k < RaceEnv::privileged_size; ++k)
          priv_(k, col) = env.privileged()[static_cast<std::size_t>(k)];
        values_[col] = value_of(env);  // fills x with the normalised observation
        const Eigen::VectorXd& mu = actor.forward_one(x.data());
        for (int j = 0; j < action_size; ++j) u[j] = mu[j] + sigma[j] * rng.normal();
        u_.col(col) = u;
        logp_[col] = gaussian_log_prob(u, mu, log_std_);
        const EnvStep s = env.step(squash(u));
        ep_return_[ue] += s.reward;
        ep_passes_[ue] += s.passed ? 1 : 0;
        double r = s.reward;
        if (s.truncated) r += config_.gamma * value_of(env);
        rewards_[col] = r;
        dones_[col] = (s.done || s.truncated) ? 1.0 : 0.0;
        if (s.done || s.truncated) {
          episodes[ue].push_back({ep_return_[ue], s.finished, s.crashed, s.t_s, ep_passes_[ue]});
          ep_return_[ue] = 0.0;
          ep_passes_[ue] = 0;
          env.reset();
        }
      }
      last_values_[e] = value_of(env);
    }
  }

  IterationStats rollout() {
    const int T = config_.steps_per_env, N = config_.envs;
    const Eigen::Index M = static_cast<Eigen::Index>(T) * N;
    obs_raw_.resize(obs_size, M);
    priv_.resize(RaceEnv::privileged_size, M);
    u_.resize(action_size, M);
    logp_.resize(M);
    values_.resize(M);
    rewards_.resize(M);
    dones_.resize(M);
    last_values_.resize(N);
    std::vector<std::vector<EpisodeRecord>> episodes(static_cast<std::size_t>(N));
    const int threads = std::clamp(config_.threads, 1, N);
    std::vector<std::thread> pool;
    for (int k = 1; k < threads; ++k)
      pool.emplace_back([&, k] { run_slice(k * N / threads, (k + 1) * N / threads, episodes); });
    run_slice(0, N / threads, episodes);
    for (std::thread& th : pool) th.join();
    env_steps_ += M;
    IterationStats st;
    double finish = 0.0;
    int finished = 0;
    for (const auto& list : episodes) {
      for (const EpisodeRecord& r : list) {
        ++st.episodes;
        st.mean_return += r.ret;
        st.success_rate += r.finished ? 1.0 : 0.0;
        st.crash_rate += r.crashed ? 1.0 : 0.0;
        st.mean_passes += r.passes;
        if (r.finished) {
          finish += r.t_s;
          ++finished;
        }
      }
    }
    if (st.episodes > 0) {
      st.mean_return /= st.episodes;
      st.success_rate /= st.episodes;
      st.crash_rate /= st.episodes;
      st.mean_passes /= st.episodes;
    }
    st.mean_finish_s = finished > 0 ? finish / finished : -1.0;
    return st;
  }

  /// The minibatch's loss and gradients, computed in `gradient_chunks` column blocks (on up to
  /// `threads` threads) and summed in block order: the same numbers on any thread count.
  PpoLossTerms loss_and_gradients(const PpoBatch& b, const PpoCoefficients& k, PpoGradients& g) const {
    const Eigen::Index B = b.u.cols();
    const int P = static_cast<int>(std::clamp<Eigen::Index>(config_.gradient_chunks, 1, B));
    if (P == 1) return ppo_loss(actor_, log_std_, critic_, b, k, &g);
    std::vector<PpoBatch> parts(static_cast<std::size_t>(P));
    std::vector<PpoGradients> grads(static_cast<std::size_t>(P));
    std::vector<PpoLossTerms> terms(static_cast<std::size_t>(P));
    std::vector<double> share(static_cast<std::size_t>(P));
    for (int p = 0; p < P; ++p) {
      const auto u = static_cast<std::size_t>(p);
      const Eigen::Index lo = p * B / P, n = (p + 1) * B / P - lo;
      parts[u] = PpoBatch{b.actor_in.middleCols(lo, n), b.critic_in.middleCols(lo, n), b.u.middleCols(lo, n),
                          b.logp_old.segment(lo, n),    b.advantage.segment(lo, n),    b.ret.segment(lo, n)};
      share[u] = static_cast<double>(n) / static_cast<double>(B);
    }
    auto run = [&](int first, int stride) {
      for (int p = first; p < P; p += stride) {
        const auto u = static_cast<std::size_t>(p);
        terms[u] = ppo_loss(actor_, log_std_, critic_, parts[u], k, &grads[u]);
      }
    };
    const int threads = std::clamp(config_.threads, 1, P);
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(run, t, threads);
    run(0, threads);
    for (std::thread& th : pool) th.join();
    PpoLossTerms out;
    g = PpoGradients{share[0] * grads[0].actor, share[0] * grads[0].log_std, share[0] * grads[0].critic};
    for (int p = 0; p < P; ++p) {
      const auto u = static_cast<std::size_t>(p);
      if (p > 0) {
        g.actor += share[u] * grads[u].actor;
        g.log_std += share[u] * grads[u].log_std;
        g.critic += share[u] * grads[u].critic;
      }
      out.total += share[u] * terms[u].total;
      out.policy += share[u] * terms[u].policy;
      out.value += share[u] * terms[u].value;
      out.approx_kl += share[u] * terms[u].approx_kl;
      out.clip_fraction += share[u] * terms[u].clip_fraction;
      out.entropy = terms[u].entropy;
    }
    return out;
  }

  void update(IterationStats& st) {
    const int T = config_.steps_per_env, N = config_.envs;
    const Eigen::Index M = static_cast<Eigen::Index>(T) * N;
    Eigen::VectorXd adv(M);
    for (int e = 0; e < N; ++e) {
      double next_adv = 0.0;
      for (int t = T - 1; t >= 0; --t) {
        const Eigen::Index c = static_cast<Eigen::Index>(t) * N + e;
        const double nonterminal = 1.0 - dones_[c];
        const double next_v = t == T - 1 ? last_values_[e] : values_[c + N];
        const double delta = rewards_[c] + config_.gamma * next_v * nonterminal - values_[c];
        next_adv = delta + config_.gamma * config_.gae_lambda * nonterminal * next_adv;
        adv[c] = next_adv;
      }
    }
    const Eigen::VectorXd ret = adv + values_;
    const double am = adv.mean();
    const double as = std::sqrt((adv.array() - am).square().mean()) + 1e-8;
    adv = (adv.array() - am) / as;
    Eigen::MatrixXd X(obs_size, M), XC(critic_size, M);
    for (Eigen::Index c = 0; c < M; ++c) normalise_into(obs_raw_.col(c).data(), X.col(c).data());
    XC.topRows(obs_size) = X;
    XC.bottomRows(RaceEnv::privileged_size) = priv_;
    std::mt19937_64 rng(sim::hash_words(seed_, 0x6d62ull, static_cast<std::uint64_t>(iteration_)));
    std::vector<Eigen::Index> order(static_cast<std::size_t>(M));
    std::iota(order.begin(), order.end(), Eigen::Index{0});
    const PpoCoefficients k{config_.clip, config_.value_coefficient, config_.entropy_coefficient};
    const Eigen::Index mb = std::min<Eigen::Index>(config_.minibatch, M);
    PpoBatch b;
    PpoGradients g;
    for (int ep = 0; ep < config_.epochs; ++ep) {
      std::shuffle(order.begin(), order.end(), rng);
      double kl = 0.0;
      int batches = 0;
      for (Eigen::Index s = 0; s + mb <= M; s += mb) {
        b.actor_in.resize(obs_size, mb);
        b.critic_in.resize(critic_size, mb);
        b.u.resize(action_size, mb);
        b.logp_old.resize(mb);
        b.advantage.resize(mb);
        b.ret.resize(mb);
        for (Eigen::Index i = 0; i < mb; ++i) {
          const Eigen::Index c = order[static_cast<std::size_t>(s + i)];
          b.actor_in.col(i) = X.col(c);
          b.critic_in.col(i) = XC.col(c);
          b.u.col(i) = u_.col(c);
          b.logp_old[i] = logp_[c];
          b.advantage[i] = adv[c];
          b.ret[i] = ret[c];
        }
        st.loss = loss_and_gradients(b, k, g);
        Eigen::VectorXd all(g.actor.size() + g.log_std.size() + g.critic.size());
        all << g.actor, g.log_std, g.critic;
        st.grad_norm = nn::clip_global_norm(all, config_.max_grad_norm);
        const Eigen::Index na = g.actor.size(), nl = g.log_std.size();
        adam_actor_.step_once(actor_.params(), all.head(na), config_.learning_rate);
        adam_log_std_.step_once(log_std_, all.segment(na, nl), config_.learning_rate);
        adam_critic_.step_once(critic_.params(), all.tail(g.critic.size()), config_.learning_rate);
        log_std_ = log_std_.cwiseMax(-4.0).cwiseMin(1.0);
        kl += st.loss.approx_kl;
        ++batches;
      }
      if (batches > 0 && kl / batches > config_.target_kl) break;
    }
  }

  PpoConfig config_;
  EnvConfig env_config_;
  std::vector<sim::Track> shipped_;
  std::uint64_t seed_;
  nn::Mlp actor_, critic_;
  Eigen::VectorXd log_std_;
  nn::Adam adam_actor_, adam_critic_, adam_log_std_;
  RunningMoments moments_;
  std::vector<RaceEnv> envs_;
  std::vector<sim::Rng> act_rng_;
  std::vector<double> ep_return_;
  std::vector<int> ep_passes_;
  long iteration_ = 0, env_steps_ = 0;
  Eigen::MatrixXd obs_raw_, priv_, u_;
  Eigen::VectorXd logp_, values_, rewards_, dones_, last_values_;
};

}  // namespace racetick::train_ppo
