// train_policy: trains the VQ2 rate-mode MLP policy on the CPU by imitation (behaviour cloning +
// DAgger) of a rate-mode expert — the PID pilot whose angle commands are turned into body rates the
// way the flight controller's angle mode would — in the simulator with truth-fed estimates, and
// writes a racetick.mlp_policy v1 weights file. Observations come from ObservationBuilder, unchanged
// (the layout the runtime uses). Deterministic for a given --seed. This is distillation, not PPO:
// the file format and runtime are the ones a PPO trainer's export would use.
//
//   train_policy [--out PATH] [--iterations K] [--seeds N] [--epochs E] [--hidden H] [--seed S]
//                [--eval-seeds M]
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <numeric>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "racetick/control/pid_pilot.hpp"
#include "racetick/control/policy/policy_controller.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"

using namespace racetick;

namespace {

const std::vector<std::string> k_tracks{"circuit", "height_turns", "split_s"};

std::string track_file(const std::string& n) {
  return std::string(RACETICK_DATA_DIR) + "/tracks/" + n + ".json";
}

/// Angle-mode command -> rate-mode command, as the simulated flight controller's angle mode does it
/// (attitude error on SO(3) times attitude_p), normalised by the rate limits.
Command angle_to_rate(const Command& a, const Eigen::Quaterniond& q_wb, const CommandLimits& lim,
                      double attitude_p) {
  const Eigen::Matrix3d R = q_wb.normalized().toRotationMatrix();
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  const Eigen::Matrix3d R_sp = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(a.pitch * lim.max_tilt_rad, Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(a.roll * lim.max_tilt_rad, Eigen::Vector3d::UnitX()))
                                   .toRotationMatrix();
  const Eigen::Matrix3d E = 0.5 * (R_sp.transpose() * R - R.transpose() * R_sp);
  const double p = -attitude_p * E(2, 1);
  const double q = -attitude_p * E(0, 2);
  const double r = a.yaw * lim.max_yaw_rate_radps;
  return Command{a.throttle, std::clamp(p / lim.max_roll_rate_radps, -1.0, 1.0),
                 std::clamp(q / lim.max_pitch_rate_radps, -1.0, 1.0),
                 std::clamp(r / lim.max_body_yaw_rate_radps, -1.0, 1.0), CommandMode::rate};
}

struct Dataset {
  std::vector<obs::Vector> x;
  std::vector<std::array<double, 4>> y;
};

/// The expert (PID pilot + rate conversion) labels every tick; the executed action is the expert's
/// or, once a policy exists, the policy's (DAgger). Samples are recorded when the estimate is valid.
class DaggerController {
 public:
  DaggerController(PidPilotConfig pilot, CommandLimits limits, double attitude_p, PolicyControllerConfig pcfg,
                   const MlpWeights* policy, Dataset* data)
      : expert_(pilot), limits_(limits), attitude_p_(attitude_p), pcfg_(pcfg), data_(data) {
    if (policy != nullptr) policy_.emplace(*policy);
  }
  void reset() noexcept { expert_.reset(); }
  Command compute(const ControlInput& in) noexcept {
    const obs::Vector& o = builder_.build(in);
    // The pilot holds its TRANSIT pitch from its own previous angle command.
    const ControlInput expert_in{
        in.telemetry,       in.gate,         in.corners, in.camera, last_expert_angle_, in.state,
        in.target_detected, in.gates_passed, in.dt_s};
    const Command angle = expert_.compute(expert_in);
    last_expert_angle_ = angle;
    if (!in.gate.valid) return level_rate_command(in.telemetry.q_wb, pcfg_);
    const Command expert = angle_to_rate(angle, in.telemetry.q_wb, limits_, attitude_p_);
    if (data_ != nullptr) {
      data_->x.push_back(o);
      data_->y.push_back({std::clamp(expert.throttle, 0.0, 1.0), expert.roll, expert.pitch, expert.yaw});
    }
    if (policy_) {
      std::array<double, 4> a{};
      if (policy_->forward(o, a)) return Command{a[0], a[1], a[2], a[3], CommandMode::rate};
    }
    return expert;
  }

 private:
  PidPilot expert_;
  CommandLimits limits_;
  double attitude_p_;
  PolicyControllerConfig pcfg_;
  std::optional<MlpPolicy> policy_;
  ObservationBuilder builder_;
  Dataset* data_;
  Command last_expert_angle_{};
};

template <class Controller>
harness::RaceResult fly(const std::string& track, std::uint64_t seed, Controller controller) {
  sim::SimConfig sc;
  sc.seed = seed;
  sc.render_frames = false;
  sim::Simulator simulator(sc, racetick::load_track_map(track_file(track)));
  harness::TruthSource truth{&simulator};
  harness::TruthRaceTick<Controller, SquarePnpSolver> tick(
      harness::race_tick_config_for(simulator), harness::TruthDetector(&truth),
      harness::TruthKeypoints(&truth), SquarePnpSolver(), harness::TruthFuser(&truth), std::move(controller));
  harness::RaceRunOptions ro;
  ro.vq1_telemetry = false;  // VQ2: no position or velocity telemetry
  ro.max_time_s = 60.0;
  return harness::run_race(simulator, tick, ro);
}

/// 42 -> H -> H -> 4 MLP (tanh hidden, tanh-squashed output mapped to [low, high]), Adam, MSE.
struct Trainer {
  std::array<Eigen::MatrixXd, 3> W;
  std::array<Eigen::VectorXd, 3> b;
  std::array<Eigen::MatrixXd, 3> mW, vW;
  std::array<Eigen::VectorXd, 3> mb, vb;
  Eigen::VectorXd mean, inv_std;
  Eigen::Vector4d low{0.0, -1.0, -1.0, -1.0}, high{1.0, 1.0, 1.0, 1.0};
  Eigen::Vector4d loss_weight{4.0, 1.0, 1.0, 1.0};  // throttle errors matter most (altitude)
  double clip = 5.0;
  long step = 0;

  Trainer(int n_in, int hidden, std::mt19937& rng) {
    const int sizes[4] = {n_in, hidden, hidden, 4};
    for (int l = 0; l < 3; ++l) {
      std::normal_distribution<double> n(0.0, std::sqrt(1.0 / sizes[l]));
      W[static_cast<std::size_t>(l)] =
          Eigen::MatrixXd::NullaryExpr(sizes[l + 1], sizes[l], [&]() { return n(rng); });
      b[static_cast<std::size_t>(l)] = Eigen::VectorXd::Zero(sizes[l + 1]);
    }
    W[2] *= 0.1;
    for (std::size_t l = 0; l < 3; ++l) {
      mW[l] = vW[l] = Eigen::MatrixXd::Zero(W[l].rows(), W[l].cols());
      mb[l] = vb[l] = Eigen::VectorXd::Zero(b[l].size());
    }
  }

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
    const Eigen::MatrixXd H1 = ((W[0] * X).colwise() + b[0]).array().tanh().matrix();
    const Eigen::MatrixXd H2 = ((W[1] * H1).colwise() + b[1]).array().tanh().matrix();
    const Eigen::MatrixXd U = (W[2] * H2).colwise() + b[2];
    const Eigen::ArrayXXd T = U.array().tanh();
    const Eigen::Array4d half = 0.5 * (high - low).array();
    const Eigen::MatrixXd A = ((T.colwise() * half).colwise() + (low.array() + half)).matrix();
    const Eigen::MatrixXd Err = A - Y;
    const double loss = (Err.array().square().colwise() * loss_weight.array()).sum() / B;
    const Eigen::MatrixXd dA = ((2.0 / B) * Err.array()).colwise() * loss_weight.array();
    const Eigen::MatrixXd dU = (dA.array().colwise() * half * (1.0 - T.square())).matrix();
    const Eigen::MatrixXd dH2 = W[2].transpose() * dU;
    const Eigen::MatrixXd dZ2 = (dH2.array() * (1.0 - H2.array().square())).matrix();
    const Eigen::MatrixXd dH1 = W[1].transpose() * dZ2;
    const Eigen::MatrixXd dZ1 = (dH1.array() * (1.0 - H1.array().square())).matrix();
    const std::array<Eigen::MatrixXd, 3> gW{dZ1 * X.transpose(), dZ2 * H1.transpose(), dU * H2.transpose()};
    const std::array<Eigen::VectorXd, 3> gb{dZ1.rowwise().sum(), dZ2.rowwise().sum(), dU.rowwise().sum()};
    ++step;
    const double b1 = 0.9, b2 = 0.999, eps = 1e-8;
    const double c1 = 1.0 - std::pow(b1, static_cast<double>(step)),
                 c2 = 1.0 - std::pow(b2, static_cast<double>(step));
    for (std::size_t l = 0; l < 3; ++l) {
      mW[l] = b1 * mW[l] + (1.0 - b1) * gW[l];
      vW[l] = b2 * vW[l] + (1.0 - b2) * gW[l].cwiseProduct(gW[l]);
      W[l].array() -= lr * (mW[l].array() / c1) / ((vW[l].array() / c2).sqrt() + eps);
      mb[l] = b1 * mb[l] + (1.0 - b1) * gb[l];
      vb[l] = b2 * vb[l] + (1.0 - b2) * gb[l].cwiseProduct(gb[l]);
      b[l].array() -= lr * (mb[l].array() / c1) / ((vb[l].array() / c2).sqrt() + eps);
    }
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
    for (std::size_t l = 0; l < 3; ++l) {
      MlpWeights::Layer layer;
      layer.weight = W[l];
      layer.bias = b[l];
      layer.activation = l < 2 ? Activation::tanh : Activation::identity;
      w.layers.push_back(layer);
    }
    for (int i = 0; i < 4; ++i) {
      w.action_low[static_cast<std::size_t>(i)] = low[i];
      w.action_high[static_cast<std::size_t>(i)] = high[i];
    }
    w.meta = meta;
    return w;
  }
};

struct Eval {
  int success = 0;
  int runs = 0;
  std::vector<double> laps;
};

}  // namespace

int main(int argc, char** argv) {
  std::string out = std::string(RACETICK_DATA_DIR) + "/weights/vq2_policy.json";
  int iterations = 4, seeds = 3, epochs = 25, hidden = 64, eval_seeds = 10;
  std::uint64_t seed = 7;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--out")
      out = v;
    else if (a == "--iterations")
      iterations = std::stoi(v);
    else if (a == "--seeds")
      seeds = std::stoi(v);
    else if (a == "--epochs")
      epochs = std::stoi(v);
    else if (a == "--hidden")
      hidden = std::stoi(v);
    else if (a == "--seed")
      seed = std::stoull(v);
    else if (a == "--eval-seeds")
      eval_seeds = std::stoi(v);
    else {
      std::cerr << "train_policy: unknown option " << a << "\n";
      return 2;
    }
  }
  try {
    const auto t0 = std::chrono::steady_clock::now();
    std::mt19937 rng(static_cast<std::mt19937::result_type>(seed));
    sim::SimConfig probe_cfg;
    const sim::Simulator probe(probe_cfg, racetick::load_track_map(track_file("circuit")));
    PidPilotConfig pilot =
        PidPilotConfig::from_json(std::string(RACETICK_DATA_DIR) + "/config/pid_pilot.json");
    pilot.hover_throttle = probe.hover_throttle();
    PolicyControllerConfig pcfg;
    pcfg.hover_throttle = probe.hover_throttle();
    pcfg.limits = probe.config().limits;
    const CommandLimits limits = probe.config().limits;
    const double attitude_p = probe.flight_controller().params().attitude_p;

    Dataset data;
    Trainer trainer(static_cast<int>(obs::size), hidden, rng);
    std::optional<MlpWeights> current;
    double loss = 0.0;
    for (int it = 0; it <= iterations; ++it) {
      int ok = 0, runs = 0;
      for (const std::string& track : k_tracks) {
        for (int s = 0; s < seeds; ++s) {
          const std::uint64_t race_seed = 1000 + static_cast<std::uint64_t>(it * 100 + s);
          const harness::RaceResult r =
              fly(track, race_seed,
                  DaggerController(pilot, limits, attitude_p, pcfg, current ? &*current : nullptr, &data));
          ok += r.success ? 1 : 0;
          ++runs;
        }
      }
      if (it == 0) trainer.fit_normalisation(data);
      loss = trainer.fit(data, it == 0 ? epochs * 2 : epochs, rng, it == 0 ? 2e-3 : 1e-3);
      current = trainer.weights({});
      std::printf("iteration %d (%s flies): %d/%d races succeeded, dataset %zu samples, loss %.5f\n", it,
                  it == 0 ? "expert" : "policy", ok, runs, data.x.size(), loss);
      std::fflush(stdout);
    }

    // Evaluation: the policy alone (PolicyController, as race_sim --controller ppo runs it).
    nlohmann::json eval = nlohmann::json::object();
    std::printf("%-13s %-8s %-14s %-14s\n", "track", "policy", "median lap s", "PID pilot");
    for (const std::string& track : k_tracks) {
      Eval pe, ex;
      for (int s = 0; s < eval_seeds; ++s) {
        const std::uint64_t es = 1 + static_cast<std::uint64_t>(s);
        const harness::RaceResult rp = fly(track, es, PolicyController(MlpPolicy(*current), pcfg));
        const harness::RaceResult rx = fly(track, es, PidPilot(pilot));
        ++pe.runs;
        ++ex.runs;
        if (rp.success) {
          ++pe.success;
          pe.laps.push_back(rp.lap_time_s);
        }
        if (rx.success) {
          ++ex.success;
          ex.laps.push_back(rx.lap_time_s);
        }
      }
      auto median = [](std::vector<double> v) {
        if (v.empty()) return -1.0;
        std::sort(v.begin(), v.end());
        return v[v.size() / 2];
      };
      std::printf("%-13s %2d/%-5d %-14.2f %2d/%d (%.2f s)\n", track.c_str(), pe.success, pe.runs,
                  median(pe.laps), ex.success, ex.runs, median(ex.laps));
      eval[track] = {{"policy_success", pe.success},
                     {"runs", pe.runs},
                     {"policy_median_lap_s", median(pe.laps)},
                     {"pid_success", ex.success},
                     {"pid_median_lap_s", median(ex.laps)}};
    }
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const nlohmann::json meta{
        {"name", "vq2_policy"},
        {"method",
         "behaviour cloning + DAgger of a rate-mode expert (PID pilot, angle -> body rates as the flight "
         "controller's angle mode), truth-fed estimates, VQ2 telemetry; NOT PPO-trained"},
        {"trainer", "examples/train_policy.cpp"},
        {"seed", seed},
        {"iterations", iterations},
        {"races_per_iteration", seeds * static_cast<int>(k_tracks.size())},
        {"epochs", epochs},
        {"hidden", {hidden, hidden}},
        {"samples", data.x.size()},
        {"final_loss", loss},
        {"train_seconds", secs},
        {"evaluation_truth_pipeline", eval}};
    const MlpWeights w = trainer.weights(meta);
    std::ofstream(out) << w.to_json().dump() << "\n";
    (void)MlpWeights::from_json(out);  // what we wrote must load
    std::printf("wrote %s (%zu samples, %.0f s)\n", out.c_str(), data.x.size(), secs);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "train_policy: " << e.what() << "\n";
    return 1;
  }
}
