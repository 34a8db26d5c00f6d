// train_ppo: trains the VQ2 rate-mode policy by PPO on the library's simulator (tools/train_ppo,
// docs/training.md) and writes a racetick.mlp_policy v1 weights file (meta.training "ppo").
// `train_ppo --help` lists the options (docs/training.md explains each).
// gate: one gate ahead on a random straight track (the quick task the tests learn); tracks: the
// shipped tracks and random ones, with a curriculum on the random tracks' turns over K iterations.
// --gate-source map: the policy sees the map's gate from the drone state estimate, no corners
// (EnvConfig::gate_from_map); fused (default): the fused gate and the corners, as perception gives.
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "ppo_trainer.hpp"

using namespace racetick;
using namespace racetick::train_ppo;

namespace {

// Difficulty d in [0, 1]. At d = 1 the random tracks span the shipped ones' geometry: height_turns'
// gates face 33-40 deg off their leg and climb 2.5 m in 11 m; split_s' legs are as short as 4 m.
// `shipped_at_end`: the share of episodes on the shipped tracks at d = 1 (it grows from 0.2); the
// rest fly random tracks, which is what makes a policy fly tracks it never trained on.
void curriculum(EnvConfig& e, double d, double shipped_at_end) {
  e.random.gates = 2 + static_cast<int>(3.0 * d);
  e.random.max_turn_rad = 0.2 + 1.3 * d;
  e.random.max_gate_yaw_rad = 0.1 + 0.6 * d;
  e.random.min_spacing_m = 6.0 - 2.0 * d;
  e.random.max_climb_m = 1.0 + 2.0 * d;
  e.shipped_track_probability = 0.2 + (shipped_at_end - 0.2) * d;
  if (e.gate_from_map) {
    // The gate comes from the map and the drone state estimate: its errors are the estimator's
    // (docs/estimation.md, VQ2 telemetry, worst seed: position p95 0.2 m, velocity p95 0.3 m/s,
    // attitude p95 2 deg), grown a little beyond them; no corners, so no frame losses to model.
    e.gate_bias_m = 0.05 + 0.2 * d;
    e.gate_bias_per_m = 0.0;
    e.gate_jitter_m = 0.02 + 0.03 * d;
    e.velocity_noise_mps = 0.1 + 0.2 * d;
    e.attitude_noise_rad = 0.01 + 0.02 * d;
    return;
  }
  // Perception gets worse as the tracks get harder. The vision pipeline at 10-17 m/s gives the
  // target's corners on only a few frames of an approach (traced on circuit), and its fused gate is
  // off by 0.5-1 m where the truth stages' is exact: at d = 1 an episode misses up to 95 % of the
  // frames, in bursts, and the fused gate's bias is 0.3 m + 6 % of the range (1 sigma).
  e.frame_miss_probability = 0.1 + 0.85 * d;
  e.frame_miss_burst_probability = 0.8 * d;
  e.gate_bias_m = 0.05 + 0.25 * d;
  e.gate_bias_per_m = 0.03 + 0.03 * d;
}

}  // namespace

int main(int argc, char** argv) {
  std::string task = "gate", out, checkpoint, resume, csv, gate_source = "fused";
  int iterations = 50, eval_episodes = 20, bench = 0, curriculum_iterations = 200, snapshot_every = 0;
  std::string snapshot_prefix = "ppo_snapshot_";
  double shipped_at_end = 0.6;
  std::uint64_t seed = 1;
  double crash_penalty = EnvConfig{}.crash_penalty, track_start = 0.0;
  PpoConfig pc;
  for (int i = 1; i < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout
          << "usage: train_ppo [--task gate|tracks] [--iterations K] [--envs N] [--threads T] [--steps S]\n"
             "  [--seed X] [--out FILE] [--checkpoint FILE] [--resume FILE] [--csv FILE]\n"
             "  [--eval-episodes E] [--curriculum K] [--gate-source fused|map] [--shipped-probability P]\n"
             "  [--crash-penalty R] [--track-start-probability P] [--bench K] [--lr L] [--minibatch M]\n"
             "  [--hidden H] [--epochs E] [--log-std S] [--snapshot-every K] [--snapshot-prefix P]\n"
             "  (docs/training.md)\n";
      return 0;
    }
    if (i + 1 >= argc) {
      std::cerr << "train_ppo: option " << a << " needs a value (--help lists them)\n";
      return 2;
    }
    const std::string v = argv[i + 1];
    try {
      if (a == "--task")
        task = v;
      else if (a == "--iterations")
        iterations = std::stoi(v);
      else if (a == "--envs")
        pc.envs = std::stoi(v);
      else if (a == "--threads")
        pc.threads = std::stoi(v);
      else if (a == "--steps")
        pc.steps_per_env = std::stoi(v);
      else if (a == "--seed")
        seed = std::stoull(v);
      else if (a == "--out")
        out = v;
      else if (a == "--checkpoint")
        checkpoint = v;
      else if (a == "--resume")
        resume = v;
      else if (a == "--csv")
        csv = v;
      else if (a == "--shipped-probability")
        shipped_at_end = std::stod(v);
      else if (a == "--gate-source")
        gate_source = v;
      else if (a == "--crash-penalty")
        crash_penalty = std::stod(v);
      else if (a == "--track-start-probability")
        track_start = std::stod(v);
      else if (a == "--snapshot-every")
        snapshot_every = std::stoi(v);
      else if (a == "--snapshot-prefix")
        snapshot_prefix = v;
      else if (a == "--eval-episodes")
        eval_episodes = std::stoi(v);
      else if (a == "--curriculum")
        curriculum_iterations = std::stoi(v);
      else if (a == "--bench")
        bench = std::stoi(v);
      else if (a == "--lr")
        pc.learning_rate = std::stod(v);
      else if (a == "--minibatch")
        pc.minibatch = std::stoi(v);
      else if (a == "--hidden")
        pc.hidden = std::stoi(v);
      else if (a == "--epochs")
        pc.epochs = std::stoi(v);
      else if (a == "--log-std")
        pc.init_log_std = std::stod(v);
      else {
        std::cerr << "train_ppo: unknown option " << a << " (--help lists them)\n";
        return 2;
      }
    } catch (const std::logic_error&) {  // std::stoi / stod: not a number, or out of range
      std::cerr << "train_ppo: option " << a << ": expected a number, got '" << v << "'\n";
      return 2;
    }
  }
  if (task != "gate" && task != "tracks") {
    std::cerr << "train_ppo: --task is gate or tracks, got " << task << "\n";
    return 2;
  }
  if (gate_source != "fused" && gate_source != "map") {
    std::cerr << "train_ppo: --gate-source is fused or map, got " << gate_source << "\n";
    return 2;
  }
  try {
    std::vector<sim::Track> shipped;
    EnvConfig env = one_gate_task();
    if (task == "tracks") {
      env = EnvConfig{};
      for (const char* n : {"circuit", "height_turns", "split_s"})
        shipped.push_back(load_track_map(std::string(RACETICK_DATA_DIR) + "/tracks/" + n + ".json"));
    }
    env.gate_from_map = gate_source == "map";
    auto in_range = [](const char* option, double value, double lo, double hi) {
      if (value >= lo && value <= hi) return true;
      std::cerr << "train_ppo: " << option << " is in [" << lo << ", " << hi << "], got " << value << "\n";
      return false;
    };
    if (!in_range("--crash-penalty", crash_penalty, 0.0, 1000.0) ||
        !in_range("--track-start-probability", track_start, 0.0, 1.0) ||
        !in_range("--shipped-probability", shipped_at_end, 0.0, 1.0))
      return 2;
    env.crash_penalty = crash_penalty;
    env.random_track_start_probability = track_start;
    if (task == "tracks") curriculum(env, 0.0, shipped_at_end);
    PpoTrainer trainer(pc, env, shipped, seed);
    if (bench > 0) {
      const double sps = trainer.bench(bench);
      std::printf("bench: %d envs on %d threads, %d steps each x %d rollouts: %.0f env steps/s\n", pc.envs,
                  pc.threads, pc.steps_per_env, bench, sps);
      // The network costs behind the libtorch argument (docs/training.md), one thread.
      nn::Mlp actor = trainer.actor();
      std::vector<double> x(PpoTrainer::obs_size, 0.1);
      double sink = 0.0;
      auto t0 = std::chrono::steady_clock::now();
      const int calls = 20000;
      for (int i = 0; i < calls; ++i) {
        x[0] = 1e-6 * i;
        sink += actor.forward_one(x.data())[0];
      }
      const double fwd_us =
          1e6 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / calls;
      PpoBatch b;
      const int B = 512;
      std::mt19937 rng(1);
      std::normal_distribution<double> n(0.0, 1.0);
      b.actor_in = Eigen::MatrixXd::NullaryExpr(PpoTrainer::obs_size, B, [&]() { return n(rng); });
      b.critic_in = Eigen::MatrixXd::NullaryExpr(PpoTrainer::critic_size, B, [&]() { return n(rng); });
      b.u = Eigen::MatrixXd::NullaryExpr(4, B, [&]() { return n(rng); });
      b.logp_old = Eigen::VectorXd::Zero(B);
      b.advantage = Eigen::VectorXd::NullaryExpr(B, [&]() { return n(rng); });
      b.ret = b.advantage;
      PpoGradients g;
      t0 = std::chrono::steady_clock::now();
      const int reps = 50;
      for (int i = 0; i < reps; ++i)
        sink += ppo_loss(trainer.actor(), trainer.log_std(), trainer.critic(), b, {}, &g).total;
      const double grad_ms =
          1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / reps;
      std::printf(
          "actor forward (one sample, %d-%d-%d-4): %.2f us; PPO loss + gradients (actor + critic, "
          "minibatch %d): %.2f ms (%.1f us per sample)%s\n",
          PpoTrainer::obs_size, pc.hidden, pc.hidden, fwd_us, B, grad_ms, 1e3 * grad_ms / B,
          sink == 12345.0 ? " " : "");
      return 0;
    }
    if (!resume.empty()) {
      trainer.restore(json_fields::load_file(resume));
      std::printf("resumed %s at iteration %ld (%ld env steps)\n", resume.c_str(), trainer.iteration(),
                  trainer.env_steps());
    }
    // The weights file's meta: how it was made (the command, and the checkpoint it resumed from).
    const long resumed_at = trainer.iteration();
    auto weights_meta = [&](long iteration) {
      std::ostringstream cmd;
      for (int i = 0; i < argc; ++i) cmd << (i ? " " : "") << (i ? argv[i] : "train_ppo");
      nlohmann::json meta{
          {"name", "ppo_policy"},
          {"training", "ppo"},
          {"trainer", "tools/train_ppo"},
          {"command", cmd.str()},
          {"task", task},
          {"gate_source", gate_source},
          {"shipped_probability", shipped_at_end},
          {"crash_penalty", crash_penalty},
          {"track_start_probability", track_start},
          {"seed", seed},
          {"iterations", iteration},
          {"env_steps", trainer.env_steps()},
          {"ppo", config_to_json(trainer.config())},
          {"log_std", std::vector<double>(trainer.log_std().data(), trainer.log_std().data() + 4)}};
      if (!resume.empty()) meta["resumed"] = {{"checkpoint", resume}, {"at_iteration", resumed_at}};
      return meta;
    };
    auto write_weights = [&](const std::string& path, const nlohmann::json& meta) {
      std::ofstream(path) << trainer.weights(meta).to_json().dump() << "\n";
      (void)MlpWeights::from_json(path);
      std::printf("wrote %s\n", path.c_str());
    };
    std::ofstream curve;
    if (!csv.empty()) {
      curve.open(csv, trainer.iteration() > 0 ? std::ios::app : std::ios::trunc);
      if (trainer.iteration() == 0)
        curve << "iteration,env_steps,steps_per_s,episodes,mean_return,success_rate,crash_rate,"
                 "mean_passes,mean_finish_s,policy_loss,value_loss,approx_kl,clip_fraction,seconds\n";
    }
    const auto t0 = std::chrono::steady_clock::now();
    while (trainer.iteration() < iterations) {
      if (task == "tracks") {
        const double d = std::min(1.0, static_cast<double>(trainer.iteration()) / curriculum_iterations);
        trainer.edit_env_config([&](EnvConfig& e) { curriculum(e, d, shipped_at_end); });
      }
      const IterationStats s = trainer.iterate();
      const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::printf(
          "iter %4ld  steps %9ld  %6.0f steps/s  episodes %4d  return %8.2f  success %.2f  crash %.2f  "
          "passes %.2f  finish %5.2f s  kl %.4f\n",
          s.iteration, s.env_steps, s.steps_per_s, s.episodes, s.mean_return, s.success_rate, s.crash_rate,
          s.mean_passes, s.mean_finish_s, s.loss.approx_kl);
      std::fflush(stdout);
      if (curve.is_open()) {
        curve << s.iteration << ',' << s.env_steps << ',' << s.steps_per_s << ',' << s.episodes << ','
              << s.mean_return << ',' << s.success_rate << ',' << s.crash_rate << ',' << s.mean_passes << ','
              << s.mean_finish_s << ',' << s.loss.policy << ',' << s.loss.value << ',' << s.loss.approx_kl
              << ',' << s.loss.clip_fraction << ',' << secs << "\n";
        curve.flush();
      }
      if (!checkpoint.empty() && (s.iteration % 10 == 0 || s.iteration == iterations))
        std::ofstream(checkpoint) << trainer.checkpoint().dump() << "\n";
      // Weights along the way, to choose among on tracks that are neither trained on nor held out.
      if (snapshot_every > 0 && s.iteration % snapshot_every == 0)
        write_weights(snapshot_prefix + std::to_string(s.iteration) + ".json", weights_meta(s.iteration));
    }
    const PpoTrainer::Evaluation ev = trainer.evaluate(eval_episodes, seed + 1000);
    std::printf(
        "evaluation (deterministic, %d episodes): finished %d, crashed %d, passes %.2f, finish %.2f s\n",
        ev.episodes, ev.finished, ev.crashed, ev.mean_passes, ev.mean_finish_s);
    if (!out.empty()) {
      nlohmann::json meta = weights_meta(trainer.iteration());
      meta["evaluation_training_env"] = {{"episodes", ev.episodes},
                                         {"finished", ev.finished},
                                         {"crashed", ev.crashed},
                                         {"mean_passes", ev.mean_passes}};
      write_weights(out, meta);
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "train_ppo: " << e.what() << "\n";
    return 1;
  }
}
