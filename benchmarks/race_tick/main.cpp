// bench_race_tick: latency of every stage and of the whole RaceTick on racetick::sim frames, against
// the seed's stage budgets (core/stage.hpp), with the vision race's pipeline (harness::VisionRaceTick:
// colour detector, corner model, square PnP, SAMD, IGPP, continuity selector, PID pilot).
// Scenes: approaches to a gate at near (~3 m), mid (~8 m) and far (~20 m) range, vq1 and vq2 looks.
// Then alternatives side by side in the same run, as ratios to a reference: PnP methods, detection
// scale, PID vs policy controller, SAMD on/off (alternatives.hpp; the per-stage budget suite is
// budget_suite.hpp). Progress goes to stderr, the tables to stdout.
//
//   bench_race_tick [--reps 10] [--frames 60] [--json out.json] [--check] [--check-targets]
//                   [--cpu N] [--rt] [--cv-threads 1] [--policy weights.json] [--pilot pid_pilot.json]
//                   [--race-frames 300] [--race-track circuit]
// --check: exit 1 if a stage's p99 (reference pipeline, all scenes) exceeds its seed budget.
// --check-targets: exit 1 if the latency targets (docs/benchmarks.md) are missed (total p99 <= 1 ms, every
// stage p99 <= a tenth of its budget). --cpu N pins the process to CPU N (sched_setaffinity); --rt runs it at
// SCHED_FIFO priority 10 so the other processes of a shared machine do not preempt the ticks (the
// way a flight computer runs its race loop); without it a loaded machine's p99 is the scheduler's.
#include <algorithm>
#include <chrono>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "alternatives.hpp"
#include "budget_suite.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/runtime/budget_monitor_json.hpp"
#include "racetick/sim/point_mass_bound.hpp"
#include "racetick/version.hpp"
#include "scene.hpp"
#include "support/machine.hpp"
#include "support/options.hpp"
#include "support/realtime.hpp"

namespace {

using namespace racetick;
using namespace racetick::bench;
using json = nlohmann::json;

struct Options {
  int reps = 10;
  int frames = 60;
  int race_frames = 300;
  std::string race_track = "circuit";
  std::string json_path;
  bool check = false;
  bool check_targets = false;
  int cpu = -1;
  int cv_threads = 1;
  bool realtime = false;
  std::string policy_path = std::string(RACETICK_DATA_DIR) + "/weights/vq2_policy.json";
  std::string pilot_path = std::string(RACETICK_DATA_DIR) + "/config/pid_pilot.json";
};

Options parse_options(int argc, char** argv) {
  Options o;
  Args args("bench_race_tick", argc, argv);
  while (args.advance()) {
    const std::string a = args.option();
    if (a == "--reps") {
      o.reps = std::max(1, args.next_int());
    } else if (a == "--frames") {
      o.frames = std::max(4, args.next_int());
    } else if (a == "--race-frames") {
      o.race_frames = std::max(0, args.next_int());
    } else if (a == "--race-track") {
      o.race_track = args.next();
    } else if (a == "--json") {
      o.json_path = args.next();
    } else if (a == "--check") {
      o.check = true;
    } else if (a == "--check-targets") {
      o.check_targets = true;
    } else if (a == "--cpu") {
      o.cpu = args.next_int();
    } else if (a == "--rt") {
      o.realtime = true;
    } else if (a == "--cv-threads") {
      o.cv_threads = args.next_int();
    } else if (a == "--policy") {
      o.policy_path = args.next();
    } else if (a == "--pilot") {
      o.pilot_path = args.next();
    } else if (a == "--help" || a == "-h") {
      std::printf(
          "bench_race_tick [--reps N] [--frames N] [--race-frames N] [--race-track NAME] [--json out.json]\n"
          "                [--check] [--check-targets]\n"
          "                [--cpu N] [--cv-threads N] [--policy weights.json] [--pilot pid_pilot.json]\n"
          "  --check          exit 1 if a stage's p99 exceeds its seed budget (reference pipeline)\n"
          "  --check-targets  exit 1 if total p99 > 1 ms or a stage's p99 > a tenth of its budget\n"
          "  --cpu N          pin the process to CPU N; --cv-threads N: OpenCV threads (default 1)\n"
          "  --rt             run at SCHED_FIFO priority 10 (root or CAP_SYS_NICE), as a race loop would\n");
      std::exit(0);
    } else {
      throw std::runtime_error("bench_race_tick: unknown option '" + a + "' (see --help)");
    }
  }
  return o;
}

void progress(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
void progress(const char* fmt, ...) {
  std::fprintf(stderr, "[bench_race_tick] ");
  va_list args;
  va_start(args, fmt);
  std::vfprintf(stderr, fmt, args);
  va_end(args);
  std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Options opt = parse_options(argc, argv);
    RtThrottleGuard guard;
    if (opt.cpu >= 0) pin_to_cpu("bench_race_tick", opt.cpu);
    if (opt.realtime) {
      use_sched_fifo("bench_race_tick");
      guard.enable();
    }
    // One core's worth of work: OpenCV's own thread pool off unless asked for (the race loop runs
    // on one worker thread; the other core belongs to the camera, IMU and logging threads).
    cv::setNumThreads(opt.cv_threads);
    const auto t_start = std::chrono::steady_clock::now();
    const std::string load_start = load_average();

    // The vision race's configuration (race_sim --pipeline vision): the simulator's camera, gate,
    // limits and hover throttle, PID gains from pid_pilot.json, the shipped VQ2 policy weights.
    sim::SimConfig sc;
    sc.render_frames = false;
    const sim::Track track = bench_track();
    const sim::Simulator simulator(sc, track);
    Setup su;
    su.tick_config = harness::race_tick_config_for(simulator);
    // The race scenes come from a longer track: the state machine must not finish (DONE) early.
    su.tick_config.state.gate_count = 1000;
    su.pilot = PidPilotConfig::from_json(opt.pilot_path);
    su.pilot.hover_throttle = simulator.hover_throttle();
    su.policy_config.hover_throttle = simulator.hover_throttle();
    su.policy_weights = MlpWeights::from_json(opt.policy_path);
    PolicyController(MlpPolicy(su.policy_weights), su.policy_config);  // validates the layout now
    const Camera& camera = su.tick_config.camera;
    const std::string policy_name = opt.policy_path.substr(opt.policy_path.find_last_of('/') + 1);

    // 1. Scenes.
    std::vector<Scene> scenes;
    const std::vector<std::pair<std::string, double>> ranges{{"near", 3.0}, {"mid", 8.0}, {"far", 20.0}};
    for (sim::Look look : {sim::Look::vq1, sim::Look::vq2}) {
      for (const auto& [name, range] : ranges) {
        scenes.push_back(make_scene(name, range, look, opt.frames, sc, track));
        progress("rendered %s: %d frames, range %.2f .. %.2f m", scenes.back().name.c_str(), opt.frames,
                 1.25 * range, 0.75 * range);
      }
      if (opt.race_frames > 1) {
        scenes.push_back(race_scene(opt.race_track, look, opt.race_frames, su.pilot));
        progress("rendered %s: %zu frames of a truth-fed PID race on %s (mean range to the next gate %.1f m)",
                 scenes.back().name.c_str(), scenes.back().frames.size(), opt.race_track.c_str(),
                 scenes.back().range_m);
      }
    }

    // 2. Whole-tick variants, interleaved per scene so load on the shared machine hits them alike.
    std::vector<Variant> variants{reference_variant(su)};
    for (Variant& v : alternative_variants(su)) variants.push_back(std::move(v));
    std::vector<VariantResult> results(variants.size());
    for (std::size_t v = 0; v < variants.size(); ++v) {
      results[v].name = variants[v].name;
      results[v].differs = variants[v].differs;
    }
    for (int rep = 0; rep < opt.reps; ++rep) {
      for (const Scene& s : scenes) {
        for (std::size_t v = 0; v < variants.size(); ++v) {
          guard.breathe();
          variants[v].run(s, results[v]);
        }
      }
      const LatencyHistogram& tot = results[0].all.histogram(Stage::total);
      progress(
          "pipeline rep %d/%d: %zu scenes x %zu variants; reference tick so far p50 %.0f us, p99 %.0f us",
          rep + 1, opt.reps, scenes.size(), variants.size(), us(tot.p50()), us(tot.p99()));
    }
    const VariantResult& ref = results[0];

    // 3. Isolated alternatives.
    progress("isolated: detector scale 0.5 vs 1.0");
    json det_per_scene;
    const auto det = bench_detector(scenes, opt.reps, det_per_scene, guard);
    progress("isolated: PnP methods");
    const auto pnp = bench_pnp(scenes, std::max(1, opt.reps * 4), camera, su.tick_config.gate, guard);
    progress("isolated: PID vs policy controller");
    const auto ctl = bench_controllers(scenes, std::max(1, opt.reps * 4), camera, su, policy_name, guard);
    const std::string load_end = load_average();

    // 4. Tables.
    std::printf(
        "racetick %s bench_race_tick: %dx%d camera, %zu scenes (approaches %d frames, races %d frames of %s) "
        "x "
        "%d reps; the first tick of each run is warm-up, reported apart\n",
        RACETICK_VERSION_STRING, camera.intrinsics.width_px, camera.intrinsics.height_px, scenes.size(),
        opt.frames, opt.race_frames, opt.race_track.c_str(), opt.reps);
    std::printf("machine: %s, %u hardware threads, OpenCV threads %d, %s; load average %s (start) %s (end)\n",
                machine_description().c_str(), std::thread::hardware_concurrency(), cv::getNumThreads(),
                (opt.cpu >= 0 ? "pinned to cpu " + std::to_string(opt.cpu) : std::string("not pinned"))
                    .append(opt.realtime ? ", SCHED_FIFO 10" : ", SCHED_OTHER")
                    .c_str(),
                load_start.c_str(), load_end.c_str());
    std::printf("pipeline (reference): %s\n\n", variants[0].name.c_str());
    print_scene_table(scenes, ref);
    // The headline, by look: in the vq2 look the colour detector finds no gate, so those ticks run
    // the detector and the prediction only; mixed in, they would hide what the vq1 race costs.
    for (const auto& [look, what] :
         {std::pair<std::string, const char*>{"vq1", "highlighted gates: the whole chain runs"},
          {"vq2", "plain gates: the colour detector finds none, so detection + prediction only"}}) {
      const auto it = ref.looks.find(look);
      if (it == ref.looks.end()) continue;
      std::printf(
          "\nPer stage, %s scenes (%s; RaceTick's BudgetMonitor; a stage counts the ticks it ran in; "
          "target = budget/10, total 1 ms):\n",
          look.c_str(), what);
      print_stage_table(it->second);
    }
    std::printf("\nPer stage, all scenes together (the budget check below):\n");
    print_stage_table(ref.all);
    std::printf("cold first tick (warm-up, %llu runs): p50 %.1f us, max %.1f us\n",
                static_cast<unsigned long long>(ref.cold_first_tick.count()), us(ref.cold_first_tick.p50()),
                us(ref.cold_first_tick.max()));

    print_variant_table(results);
    print_alternatives(
        "Detector alone (ColorGateDetectorConfig::scale; success = a box on the target gate when "
        "its opening is fully visible)",
        det, false);
    print_detector_by_scene(scenes, det, det_per_scene);
    print_alternatives(
        "PnP alone (SquarePnpSolver methods on the same GateCornerModel corners of fully visible "
        "gates; errors vs the renderer's truth)",
        pnp, true);
    print_alternatives("Controller alone (same inputs: truth-fed fused estimate, APPROACH)", ctl, false);

    // 5. Budget check and targets.
    std::printf("\n");
    const BudgetCheck check = check_budgets(ref.all);
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    std::printf("(%.1f s)\n", elapsed);

    if (!opt.json_path.empty()) {
      json j_variants = json::array();
      for (const VariantResult& r : results) {
        j_variants.push_back(variant_json(r, ref, scenes));
      }
      const json out{
          {"benchmark", "bench_race_tick"},
          {"racetick_version", RACETICK_VERSION_STRING},
          {"machine", machine_description()},
          {"hardware_threads", std::thread::hardware_concurrency()},
          {"load_average", {{"start", load_start}, {"end", load_end}}},
          {"cpu_pinned", opt.cpu},
          {"sched_fifo", opt.realtime},
          {"opencv_threads", cv::getNumThreads()},
          {"camera", {{"width_px", camera.intrinsics.width_px}, {"height_px", camera.intrinsics.height_px}}},
          {"frames_per_scene", opt.frames},
          {"race_frames", opt.race_frames},
          {"race_track", opt.race_track},
          {"reps", opt.reps},
          {"reference", budget_monitor_json(ref.all)},
          {"reference_by_look",
           {{"vq1", ref.looks.count("vq1") ? budget_monitor_json(ref.looks.at("vq1")) : json()},
            {"vq2", ref.looks.count("vq2") ? budget_monitor_json(ref.looks.at("vq2")) : json()}}},
          {"variants", j_variants},
          {"alternatives",
           {{"detector", alternatives_json(det)},
            {"detector_success_by_scene", det_per_scene},
            {"pnp", alternatives_json(pnp)},
            {"controller", alternatives_json(ctl)}}},
          {"check", {{"budget_failures", check.failures}, {"pass", check.failures.empty()}}},
          {"targets",
           {{"stages", check.targets},
            {"misses", check.target_misses},
            {"met", check.target_misses.empty()}}},
          {"elapsed_s", elapsed}};
      std::ofstream f(opt.json_path);
      if (!f) throw std::runtime_error("bench_race_tick: cannot write " + opt.json_path);
      f << out.dump(2) << "\n";
      std::printf("wrote %s\n", opt.json_path.c_str());
    }
    if (opt.check && !check.failures.empty()) return 1;
    if (opt.check_targets && !check.target_misses.empty()) return 1;
    return 0;
  } catch (const std::exception& e) {
    // Messages name the program or the file already.
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
}
