// Hostile inputs: 10^6 random ticks through RaceTick (frames empty, tiny, huge, wrong stride, all
// white, all black, noise; telemetry with NaN/inf, non-unit or zero quaternions, time going backwards,
// huge dt; IMU bursts and gaps; detections and corners with NaN or outside the image), and after each
// one the command must be finite, inside its limits, slew-limited, and safe for the state: no thrust
// in IDLE, no throttle rise in DONE and none at all once landed, level-off in RECOVER.
// Three rigs share the count: the default vision pipeline on hostile frames and telemetry, real PnP /
// SAMD / IGPP / PID pilot behind fake detections and corners, and a scripted fuser that passes gates
// so that TRANSIT and DONE see hostile telemetry too (3 : 4 : 3 of the ticks). RACETICK_HOSTILE_TICKS
// sets the total (default 10^6, also under ASan+UBSan: about a minute there, ~15 s in the default build).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "racetick/control/pid_pilot.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/io/track_map_json.hpp"
#include "support/catch.hpp"

using namespace racetick;

namespace {

constexpr double hostile_nan = std::numeric_limits<double>::quiet_NaN();
constexpr double hostile_inf = std::numeric_limits<double>::infinity();

/// Total ticks over the three rigs; RACETICK_HOSTILE_TICKS overrides (e.g. a quick local run).
std::uint64_t hostile_total_ticks() {
  if (const char* env = std::getenv("RACETICK_HOSTILE_TICKS")) return std::strtoull(env, nullptr, 10);
  return 1'000'000;
}

std::string hostile_data(const std::string& rel) {
  return std::string(RACETICK_DATA_DIR) + "/" + rel;
}

PidPilotConfig hostile_pilot_config(double hover) {
  PidPilotConfig c = PidPilotConfig::from_json(hostile_data("config/pid_pilot.json"));
  c.hover_throttle = hover;
  return c;
}

/// A value that is usually plausible and sometimes hostile.
double hostile_value(std::mt19937_64& rng, double plausible_scale) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  switch (rng() % 40) {
    case 0: return hostile_nan;
    case 1: return hostile_inf;
    case 2: return -hostile_inf;
    case 3: return 1e300 * u(rng);
    case 4: return std::numeric_limits<double>::denorm_min();
    case 5: return 0.0;
    default: return plausible_scale * u(rng);
  }
}

Eigen::Vector3d hostile_vector(std::mt19937_64& rng, double plausible_scale) {
  return {hostile_value(rng, plausible_scale), hostile_value(rng, plausible_scale),
          hostile_value(rng, plausible_scale)};
}

Eigen::Quaterniond hostile_quaternion(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  switch (rng() % 16) {
    case 0: return Eigen::Quaterniond(0.0, 0.0, 0.0, 0.0);
    case 1: return Eigen::Quaterniond(hostile_nan, 0.0, 0.0, 0.0);
    case 2: return Eigen::Quaterniond(hostile_inf, 0.0, 1.0, 0.0);
    case 3: q.coeffs() *= 1e3; return q;  // not unit
    case 4: q.coeffs() *= 1e-3; return q;
    case 5: return Eigen::Quaterniond(1e-300, 0.0, 0.0, 1e-300);
    case 6:
    case 7: return q;  // a random direction, not unit length
    default: {
      // Mostly near level, so that the flying states are reached and stay reached.
      std::uniform_real_distribution<double> small(-0.2, 0.2);
      Eigen::Quaterniond near(Eigen::AngleAxisd(small(rng), Eigen::Vector3d::UnitZ()) *
                              Eigen::AngleAxisd(small(rng), Eigen::Vector3d::UnitY()) *
                              Eigen::AngleAxisd(small(rng), Eigen::Vector3d::UnitX()));
      return near;
    }
  }
}

/// Telemetry time: mostly forward at 30 Hz, sometimes backwards, equal, NaN, inf or a huge jump.
double hostile_next_time(std::mt19937_64& rng, double& clock_s) {
  switch (rng() % 50) {
    case 0: return hostile_nan;
    case 1: return hostile_inf;
    case 2: clock_s -= 5.0; return clock_s;    // backwards
    case 3: return clock_s;                    // repeated
    case 4: clock_s += 1e6; return clock_s;    // huge dt
    case 5: clock_s += 1e-12; return clock_s;  // tiny dt
    case 6: return -1e300;
    default: clock_s += 1.0 / 30.0; return clock_s;
  }
}

Telemetry hostile_telemetry(std::mt19937_64& rng, double& clock_s) {
  Telemetry t;
  t.t_s = hostile_next_time(rng, clock_s);
  t.q_wb = hostile_quaternion(rng);
  t.omega_frd_radps = hostile_vector(rng, 2.0);
  t.accel_frd_mps2 = Eigen::Vector3d(0.0, 0.0, -gravity_mps2) + hostile_vector(rng, 5.0);
  if (rng() % 3 != 0) t.altitude_m = 2.0 + hostile_value(rng, 2.0);
  if (rng() % 2 == 0) t.p_world_ned_m = hostile_vector(rng, 20.0);
  if (rng() % 2 == 0) t.v_world_ned_mps = hostile_vector(rng, 10.0);
  t.collision = rng() % 200 == 0;
  return t;
}

/// IMU samples since the last frame: none (a gap), a few, or a burst; times and values hostile.
std::span<const ImuSample> hostile_imu(std::mt19937_64& rng, std::vector<ImuSample>& buf, double t_s) {
  std::size_t n = 0;
  switch (rng() % 8) {
    case 0: n = 0; break;
    case 1: n = buf.size(); break;  // burst
    default: n = 1 + rng() % 8; break;
  }
  std::uniform_real_distribution<double> jitter(-0.05, 0.05);
  for (std::size_t i = 0; i < n; ++i) {
    ImuSample& s = buf[i];
    s.t_s = rng() % 30 == 0 ? hostile_value(rng, 1e3) : t_s + jitter(rng);
    s.omega_frd_radps = hostile_vector(rng, 2.0);
    s.accel_frd_mps2 = Eigen::Vector3d(0.0, 0.0, -gravity_mps2) + hostile_vector(rng, 5.0);
    s.q_wb = hostile_quaternion(rng);
  }
  return {buf.data(), n};
}

/// Pixel memory for hostile frames: noise, white, black; every view it hands out stays inside it.
struct HostileFrames {
  static constexpr int huge_w = 4096;
  static constexpr int huge_h = 3072;
  std::vector<std::uint8_t> noise = std::vector<std::uint8_t>(std::size_t{huge_w} * huge_h * 3 + 64);
  std::vector<std::uint8_t> white = std::vector<std::uint8_t>(640 * 480 * 3 + 64, 255);
  std::vector<std::uint8_t> black = std::vector<std::uint8_t>(640 * 480 * 3 + 64, 0);
  std::vector<std::vector<std::uint8_t>> rendered;  ///< vq1 frames with gates in view (camera size)
  int rendered_w = 0;
  int rendered_h = 0;
  std::int64_t next_id = 0;

  explicit HostileFrames(std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    for (auto& b : noise) b = static_cast<std::uint8_t>(rng());
  }

  ImageView view(const std::uint8_t* data, int w, int h, std::size_t stride) {
    return ImageView{data, w, h, stride, next_id++, 0.0};
  }

  /// A random frame; `rendered_share` of 1000 are real rendered frames (full cost detector runs).
  ImageView pick(std::mt19937_64& rng, int rendered_per_1000) {
    const auto r = static_cast<int>(rng() % 1000);
    if (r < rendered_per_1000 && !rendered.empty()) {
      const auto& f = rendered[rng() % rendered.size()];
      const auto stride = static_cast<std::size_t>(rendered_w) * 3;
      if (rng() % 4 == 0) return view(f.data(), rendered_w / 2, rendered_h / 2, stride);  // a crop
      return view(f.data(), rendered_w, rendered_h, stride);
    }
    const int kind = static_cast<int>(rng() % 20);
    const std::uint8_t* pool = rng() % 3 == 0 ? white.data() : (rng() % 2 ? black.data() : noise.data());
    switch (kind) {
      case 0: return ImageView{};                       // no frame
      case 1: return view(noise.data(), 0, 0, 0);       // zero size
      case 2: return view(noise.data(), 64, 48, 64);    // stride too small
      case 3: return view(noise.data(), -5, 10, 30);    // negative width
      case 4: return view(nullptr, 640, 480, 640 * 3);  // null pixels
      case 5: {                                         // wrong (odd) stride
        const int w = 8 + static_cast<int>(rng() % 120), h = 6 + static_cast<int>(rng() % 90);
        return view(noise.data() + rng() % 7, w, h, static_cast<std::size_t>(w) * 3 + 1 + rng() % 13);
      }
      case 6:  // full size (a detector run at full cost): rare, so that 10^6 ticks stay cheap
        if (rng() % 10 != 0) return view(pool, 16, 12, 16 * 3);
        if (rng() % 200 == 0) return view(noise.data(), huge_w, huge_h, std::size_t{huge_w} * 3);  // huge
        return view(pool, 640, 480, 640 * 3);  // white, black or noise
      case 7: return view(noise.data(), 1, 1, 3);
      case 8: return view(pool, 1, 480, 3);        // one column
      case 9: return view(pool, 640, 1, 640 * 3);  // one row
      default: {                                   // tiny or small, any pool
        const int w = 1 + static_cast<int>(rng() % 40), h = 1 + static_cast<int>(rng() % 30);
        return view(pool + rng() % 64, w, h, static_cast<std::size_t>(w) * 3);
      }
    }
  }
};

/// The checks every tick must pass, whatever went in. Tracks the previous command for the slew and
/// state rules, and which states were seen.
struct CommandSafety {
  CommandLimits limits;
  StateBehaviourConfig behaviours;
  std::optional<Command> previous;
  std::optional<double> previous_t_s;
  bool landed_in_done = false;
  std::array<std::uint64_t, race_state_count> ticks_in{};
  std::uint64_t failures = 0;

  CommandSafety(const CommandLimits& l, const StateBehaviourConfig& b) : limits(l), behaviours(b) {
    limits.hover_throttle = b.hover_throttle;
  }

  // The guard's dt rule, to bound each step's slew.
  [[nodiscard]] double dt_of(double t_s) const {
    if (!previous_t_s || !std::isfinite(t_s)) return limits.nominal_dt_s;
    const double dt = t_s - *previous_t_s;
    if (!std::isfinite(dt) || dt <= 0.0) return limits.nominal_dt_s;
    return std::min(dt, limits.max_dt_s);
  }

  /// Returns an empty string when the record is safe, else what was wrong.
  std::string check(const TickRecord& r) {
    const Command& c = r.command;
    ++ticks_in[static_cast<std::size_t>(r.state)];
    const double eps = 1e-9;
    std::string why;
    if (!(std::isfinite(c.throttle) && std::isfinite(c.roll) && std::isfinite(c.pitch) &&
          std::isfinite(c.yaw)))
      why += "non-finite command; ";
    if (!(c.mode == CommandMode::angle || c.mode == CommandMode::rate)) why += "bad mode; ";
    if (!(c.throttle >= limits.throttle_min - eps && c.throttle <= limits.throttle_max + eps))
      why += "throttle out of limits; ";
    for (const double a : {c.roll, c.pitch, c.yaw}) {
      if (!(std::abs(a) <= 1.0 + eps)) why += "axis out of [-1, 1]; ";
    }
    const double dt = dt_of(r.t_s);
    if (previous && previous->mode == c.mode) {
      if (!(std::abs(c.throttle - previous->throttle) <= limits.throttle_slew_per_s * dt + eps))
        why += "throttle slew; ";
      for (const auto& [now, before] :
           {std::pair{c.roll, previous->roll}, {c.pitch, previous->pitch}, {c.yaw, previous->yaw}}) {
        if (!(std::abs(now - before) <= limits.attitude_slew_per_s * dt + eps)) why += "attitude slew; ";
      }
    }
    // Towards zero: never further from it than the previous command (slew-limited on the way).
    const auto towards_zero = [&](double now, double before) {
      return std::abs(now) <= std::abs(before) + eps || std::abs(now) <= eps;
    };
    switch (r.state) {
      case RaceState::idle:
        if (c.throttle != 0.0) why += "thrust in IDLE; ";
        break;
      case RaceState::done: {
        const double descent = behaviours.hover_throttle - behaviours.done_descent_throttle_drop;
        const double before = previous ? previous->throttle : 0.0;
        if (!(c.throttle <= std::max(before, descent) + eps)) why += "throttle rises in DONE; ";
        if (landed_in_done && c.throttle != 0.0) why += "thrust again after landing in DONE; ";
        if (c.throttle == 0.0) landed_in_done = true;
        if (c.mode != CommandMode::angle) why += "DONE not in angle mode; ";
        if (previous && previous->mode == c.mode &&
            !(towards_zero(c.roll, previous->roll) && towards_zero(c.pitch, previous->pitch) &&
              towards_zero(c.yaw, previous->yaw)))
          why += "DONE not levelling; ";
        break;
      }
      case RaceState::recover:
        if (c.mode != CommandMode::angle) why += "RECOVER not in angle mode; ";
        if (r.command_raw.roll != 0.0 || r.command_raw.pitch != 0.0 || r.command_raw.yaw != 0.0)
          why += "RECOVER asks for a non-level attitude; ";
        if (previous && previous->mode == c.mode &&
            !(towards_zero(c.roll, previous->roll) && towards_zero(c.pitch, previous->pitch) &&
              towards_zero(c.yaw, previous->yaw)))
          why += "RECOVER not levelling; ";
        if (previous && previous->mode != c.mode && (c.roll != 0.0 || c.pitch != 0.0 || c.yaw != 0.0))
          why += "RECOVER not level after a mode switch; ";
        break;
      default: break;
    }
    // The fixed behaviours (every state but APPROACH and TRANSIT) never hand the guard a NaN.
    if (r.state != RaceState::approach && r.state != RaceState::transit &&
        !(std::isfinite(r.command_raw.throttle) && std::isfinite(r.command_raw.roll) &&
          std::isfinite(r.command_raw.pitch) && std::isfinite(r.command_raw.yaw)))
      why += "fixed behaviour not finite; ";
    // RECOVER is left only on a level, slow attitude of the drone state the state machine read (the
    // telemetry's, or the latest IMU sample's; a zero or NaN quaternion is none).
    if (r.transition.from == RaceState::recover && r.state != RaceState::recover) {
      const Eigen::Quaterniond q =
          r.drone.attitude_valid ? r.drone.q_wb : Eigen::Quaterniond(0.0, 0.0, 0.0, 0.0);
      const double n = q.norm();
      const bool level = std::isfinite(n) && n > 1e-9 &&
                         (Eigen::Quaterniond(q.coeffs() / n) * Eigen::Vector3d::UnitZ()).z() >
                             std::cos(RaceStateConfig{}.level_tilt_rad) &&
                         r.telemetry.omega_frd_radps.allFinite() &&
                         r.telemetry.omega_frd_radps.norm() < RaceStateConfig{}.level_rate_radps;
      if (!level) why += "RECOVER left without a level attitude; ";
    }
    if (r.state != RaceState::done) landed_in_done = false;
    if (r.fused.valid && !(r.fused.p_body_gate_m.allFinite() && std::isfinite(r.fused.range_m())))
      why += "valid fused estimate not finite; ";
    previous = c;
    previous_t_s = r.t_s;  // as RaceTick: a non-finite time makes the next dt nominal
    if (!why.empty()) ++failures;
    return why;
  }

  void restart() {
    previous.reset();
    previous_t_s.reset();
    landed_in_done = false;
  }
};

/// Reports the first few unsafe records (with what went in) and counts the rest.
void hostile_require_safe(CommandSafety& safety, const TickRecord& r, std::uint64_t tick) {
  const std::optional<Command> before = safety.previous;
  const double dt = safety.dt_of(r.t_s);
  const std::string why = safety.check(r);
  if (why.empty() || safety.failures > 5) return;
  const Command p = before.value_or(Command{});
  INFO("tick " << tick << " state " << to_string(r.state) << " t_s " << r.t_s << " dt " << dt << " previous {"
               << p.throttle << ", " << p.roll << ", " << p.pitch << ", " << p.yaw << "} cmd {"
               << r.command.throttle << ", " << r.command.roll << ", " << r.command.pitch << ", "
               << r.command.yaw << ", " << to_string(r.command.mode) << "} raw {" << r.command_raw.throttle
               << ", " << r.command_raw.roll << ", " << r.command_raw.pitch << ", " << r.command_raw.yaw
               << "}: " << why);
  CHECK(why.empty());
}

/// vq1 frames from a truth-fed flight of the circuit, with gates in view.
void hostile_render_frames(HostileFrames& out, int count) {
  sim::SimConfig sc;
  sc.seed = 7;
  sc.render_frames = true;
  sc.render.look = sim::Look::vq1;
  sim::Simulator simulator(sc, load_track_map(hostile_data("tracks/circuit.json")));
  harness::TruthSource truth{&simulator};
  harness::TruthRaceTick<PidPilot> tick(harness::race_tick_config_for(simulator),
                                        harness::TruthDetector(&truth), harness::TruthKeypoints(&truth),
                                        SquarePnpSolver(), harness::TruthFuser(&truth),
                                        PidPilot(hostile_pilot_config(simulator.hover_throttle())));
  std::vector<std::vector<std::uint8_t>>& frames = out.rendered;
  out.rendered_w = simulator.config().camera.intrinsics.width_px;
  out.rendered_h = simulator.config().camera.intrinsics.height_px;
  REQUIRE(out.rendered_w * out.rendered_h * 3 <= static_cast<int>(out.white.size()));
  harness::RaceRunOptions opt;
  opt.max_time_s = 6.0;
  opt.on_tick = [&](const sim::SimStep& step, const TickRecord&) {
    if (step.frame_id % 6 != 0 || static_cast<int>(frames.size()) >= count) return;
    const ImageView v = step.view();
    if (v.width_px != out.rendered_w || v.height_px != out.rendered_h) return;
    const auto row_bytes = static_cast<std::size_t>(v.width_px) * 3;
    std::vector<std::uint8_t> f(row_bytes * static_cast<std::size_t>(v.height_px));
    for (int y = 0; y < v.height_px; ++y) std::copy_n(v.row(y), row_bytes, f.data() + y * row_bytes);
    frames.push_back(std::move(f));
  };
  harness::run_race(simulator, tick, opt);
}

RaceTickConfig hostile_config(const TrackMap& map, int gate_count) {
  RaceTickConfig c;
  c.behaviours.hover_throttle = 0.4;
  c.state.gate_count = gate_count;
  c.track_map = map;
  return c;
}

// --- fake stages that deliver hostile detections and corners to the real PnP, SAMD, IGPP, pilot ---

struct HostileDetections {
  std::mt19937_64* rng = nullptr;
  Detections detect(const ImageView&) noexcept {
    Detections d;
    const std::size_t n = (*rng)() % 4 == 0 ? 0 : 1 + (*rng)() % (Detections::capacity + 4);
    std::uniform_real_distribution<double> u(-0.5, 1.5);
    for (std::size_t i = 0; i < n; ++i) {
      Detection det;
      det.bbox = {u(*rng), u(*rng), u(*rng), u(*rng)};
      if ((*rng)() % 6 == 0) det.bbox.cx = hostile_value(*rng, 1.0);
      if ((*rng)() % 6 == 0) det.bbox.w = hostile_value(*rng, 1.0);
      det.confidence = (*rng)() % 8 == 0 ? hostile_value(*rng, 2.0) : u(*rng);
      det.class_id = static_cast<int>((*rng)() % 3) - 1;
      det.gate_id = static_cast<int>((*rng)() % 8) - 2;
      d.push_back(det);  // past capacity: dropped and counted
    }
    return d;
  }
};

struct HostileCorners {
  std::mt19937_64* rng = nullptr;
  std::optional<GateCorners> locate(const ImageView&, const Detection&) noexcept {
    if ((*rng)() % 5 == 0) return std::nullopt;
    GateCorners c;
    // A plausible square around a random centre, then corrupted: NaN, inf, outside the image,
    // collapsed, or in the wrong order.
    std::uniform_real_distribution<double> u(-200.0, 840.0);
    std::uniform_real_distribution<double> side(2.0, 300.0);
    const Eigen::Vector2d centre(u(*rng), u(*rng));
    const double s = side(*rng);
    c.px = {centre + Eigen::Vector2d(-s, -s), centre + Eigen::Vector2d(s, -s), centre + Eigen::Vector2d(s, s),
            centre + Eigen::Vector2d(-s, s)};
    for (auto& p : c.px) {
      switch ((*rng)() % 12) {
        case 0: p.x() = hostile_nan; break;
        case 1: p.y() = hostile_inf; break;
        case 2: p = Eigen::Vector2d(1e12, -1e12); break;
        case 3: p = centre; break;
        default: break;
      }
    }
    if ((*rng)() % 10 == 0) std::swap(c.px[0], c.px[2]);
    for (auto& v : c.visible) v = (*rng)() % 10 != 0;
    c.confidence = (*rng)() % 8 == 0 ? hostile_value(*rng, 1.0) : 0.8;
    return c;
  }
};

// --- a scripted fuser that walks the range to a gate down and up again (passes), so TRANSIT and
// DONE are reached, while the telemetry stays hostile ---

struct PassingDetector {
  Detections detect(const ImageView&) noexcept {
    Detections d;
    d.push_back(Detection{{0.5, 0.5, 0.3, 0.3}, 0.9, 0, -1});
    return d;
  }
};

struct PassingCorners {
  std::optional<GateCorners> locate(const ImageView&, const Detection&) noexcept { return std::nullopt; }
};

struct PassingFuser {
  std::mt19937_64* rng = nullptr;
  double range_m = 8.0;
  double step_m = -0.3;
  void propagate(const ImuSample&) noexcept {
    range_m += step_m;
    if (range_m < 0.4) step_m = 0.3;
    if (range_m > 8.0) step_m = -0.3;
  }
  void vision_update(const VisionMeasurement&) noexcept {}
  [[nodiscard]] FusedGate estimate(double t_s) const noexcept {
    FusedGate g;
    g.valid = true;
    g.p_body_gate_m = Eigen::Vector3d(range_m, 0.1, -0.1);
    g.closing_rate_mps = -step_m * 30.0;
    g.t_s = std::isfinite(t_s) ? t_s : 0.0;
    return g;
  }
  void reset() noexcept {}
};

using HostileVisionTick = harness::VisionRaceTick<PidPilot>;
using HostileStageTick =
    RaceTick<HostileDetections, HostileCorners, SquarePnpSolver, IgppFuser, PidPilot, SamdDepthRefiner>;
using HostilePassTick = RaceTick<PassingDetector, PassingCorners, SquarePnpSolver, PassingFuser, PidPilot>;

/// Runs `ticks` hostile ticks through a fresh `make()` tick every `episode` ticks.
template <class TickT, class Make, class Frame>
CommandSafety hostile_run(std::uint64_t seed, std::uint64_t ticks, std::uint64_t episode, Make make,
                          Frame frame) {
  std::mt19937_64 rng(seed);
  std::vector<ImuSample> imu(64);
  double clock_s = 0.0;
  std::optional<TickT> tick;
  std::optional<CommandSafety> safety;
  CommandSafety total(CommandLimits{}, StateBehaviourConfig{});
  for (std::uint64_t i = 0; i < ticks; ++i) {
    if (i % episode == 0) {
      if (safety) {
        for (std::size_t s = 0; s < race_state_count; ++s) total.ticks_in[s] += safety->ticks_in[s];
        total.failures += safety->failures;
      }
      tick.emplace(make(rng));
      safety.emplace(tick->config().limits, tick->config().behaviours);
      clock_s = 0.0;
    }
    TickInput in;
    in.frame = frame(rng);
    in.telemetry = hostile_telemetry(rng, clock_s);
    in.imu_since_last_frame = hostile_imu(rng, imu, in.telemetry.t_s);
    hostile_require_safe(*safety, tick->tick(in), i);
  }
  for (std::size_t s = 0; s < race_state_count; ++s) total.ticks_in[s] += safety->ticks_in[s];
  total.failures += safety->failures;
  return total;
}

}  // namespace

TEST_CASE(
    "hostile inputs: the vision pipeline on hostile frames, telemetry and IMU sends only safe commands") {
  const std::uint64_t ticks = hostile_total_ticks() * 4 / 10;
  const TrackMap map = load_track_map(hostile_data("tracks/circuit.json"));
  HostileFrames frames(11);
  hostile_render_frames(frames, 12);
  REQUIRE(frames.rendered.size() == 12);
  PidPilotConfig pilot = hostile_pilot_config(0.4);
  const CommandSafety s = hostile_run<HostileVisionTick>(
      101, ticks, 5000,
      [&](std::mt19937_64& rng) {
        RaceTickConfig c = hostile_config(map, 0);
        if (rng() % 2 == 0) c.track_map.reset();  // vision only: IDLE until a gate is seen
        return HostileVisionTick(c, ColorGateDetector(), GateCornerModel(), SquarePnpSolver(), IgppFuser(),
                                 PidPilot(pilot), SamdDepthRefiner());
      },
      [&](std::mt19937_64& rng) { return frames.pick(rng, 10); });
  CHECK(s.failures == 0);
  // The flying states were reached (the map prior and the rendered frames give targets).
  CHECK(s.ticks_in[static_cast<std::size_t>(RaceState::idle)] > 0);
  CHECK(s.ticks_in[static_cast<std::size_t>(RaceState::approach)] > 0);
  CHECK(s.ticks_in[static_cast<std::size_t>(RaceState::recover)] > 0);
}

TEST_CASE("hostile inputs: NaN and out-of-image detections and corners through real PnP, SAMD, IGPP, pilot") {
  const std::uint64_t ticks = hostile_total_ticks() * 4 / 10;
  const TrackMap map = load_track_map(hostile_data("tracks/circuit.json"));
  PidPilotConfig pilot = hostile_pilot_config(0.4);
  std::mt19937_64 stage_rng(202);
  const std::array<std::uint8_t, 3> pixel{0, 0, 0};
  const CommandSafety s = hostile_run<HostileStageTick>(
      203, ticks, 3000,
      [&](std::mt19937_64&) {
        return HostileStageTick(hostile_config(map, 0), HostileDetections{&stage_rng},
                                HostileCorners{&stage_rng}, SquarePnpSolver(), IgppFuser(), PidPilot(pilot),
                                SamdDepthRefiner());
      },
      [&](std::mt19937_64&) { return ImageView{pixel.data(), 1, 1, 3, 0, 0.0}; });
  CHECK(s.failures == 0);
  CHECK(s.ticks_in[static_cast<std::size_t>(RaceState::approach)] > 0);
  CHECK(s.ticks_in[static_cast<std::size_t>(RaceState::recover)] > 0);
}

TEST_CASE("hostile inputs: TRANSIT and DONE under hostile telemetry, gates passed by a scripted range") {
  const std::uint64_t ticks = hostile_total_ticks() * 3 / 10;
  const TrackMap map = load_track_map(hostile_data("tracks/circuit.json"));
  PidPilotConfig pilot = hostile_pilot_config(0.4);
  const std::array<std::uint8_t, 3> pixel{0, 0, 0};
  const CommandSafety s = hostile_run<HostilePassTick>(
      303, ticks, 700,
      [&](std::mt19937_64& rng) {
        RaceTickConfig c = hostile_config(map, 1 + static_cast<int>(rng() % 2));
        c.track_map.reset();
        return HostilePassTick(c, PassingDetector(), PassingCorners(), SquarePnpSolver(), PassingFuser{&rng},
                               PidPilot(pilot));
      },
      [&](std::mt19937_64&) { return ImageView{pixel.data(), 1, 1, 3, 0, 0.0}; });
  CHECK(s.failures == 0);
  CHECK(s.ticks_in[static_cast<std::size_t>(RaceState::transit)] > 0);
  CHECK(s.ticks_in[static_cast<std::size_t>(RaceState::done)] > 0);
  CHECK(s.ticks_in[static_cast<std::size_t>(RaceState::recover)] > 0);
}
