// train_policy: trains the VQ2 rate-mode MLP policy on the CPU by imitation (behaviour cloning +
// DAgger) of a rate-mode expert — the PID pilot whose angle commands are turned into body rates the
// way the flight controller's angle mode would — in the simulator with truth-fed estimates, and
// writes a racetick.mlp_policy v1 weights file. Observations come from ObservationBuilder, unchanged
// (the layout the runtime uses). Deterministic for a given --seed. This is distillation, not PPO:
// the file format and runtime are the ones a PPO trainer's export would use.
//
//   train_policy [--out PATH] [--iterations K] [--seeds N] [--epochs E] [--hidden H] [--seed S]
//                [--eval-seeds M]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "dagger_controller.hpp"
#include "mlp_trainer.hpp"
#include "racetick/control/pid_pilot.hpp"
#include "racetick/control/policy/policy_controller.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/sim/point_mass_bound.hpp"

using namespace racetick;
using namespace racetick::train_policy;

namespace {

const std::vector<std::string> k_tracks{"circuit", "height_turns", "split_s"};

std::string track_file(const std::string& n) {
  return std::string(RACETICK_DATA_DIR) + "/tracks/" + n + ".json";
}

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
        {"training", "distilled"},
        {"trainer", "tools/train_policy"},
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
