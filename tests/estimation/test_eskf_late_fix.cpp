// EskfEstimator and late gate fixes (a frame delivered after its capture time): a fix taken at its
// capture time, by going back and re-running the IMU since, leaves the filter where the same fix on
// time and the same IMU would (to rounding), also when fixes were taken since (they are re-run);
// taken at the filter's time instead, it does not; and a fix too old for the history or for
// max_fix_delay_s is dropped and counted. Along the analytic flight of gate_scenario.hpp, noisy
// 55 Hz IMU, 30 Hz frames.
#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

#include "gate_scenario.hpp"
#include "racetick/core/camera.hpp"
#include "racetick/core/track_map.hpp"
#include "racetick/estimation/eskf_estimator.hpp"
#include "support/catch.hpp"

using namespace racetick;

namespace {

constexpr double late_imu_hz = 55.0;
constexpr double late_frame_hz = 30.0;

/// One gate fix: captured at capture_s, delivered at frame tick deliver_tick (-1: on time, at its
/// capture time between the IMU samples).
struct LateFixEvent {
  double capture_s = 0.0;
  int deliver_tick = -1;
};

TrackGate late_fix_gate() {
  TrackGate g;
  g.id = 0;
  g.p_world_ned_m = {30.0, 0.5, -2.2};
  g.yaw_rad = 0.0;
  return g;
}

GatePose late_fix_seen(const Camera& cam, const TrackGate& g, const test::Flight& f, double t) {
  const Eigen::Isometry3d T_wc = Eigen::Translation3d(f.position(t)) * f.attitude(t) * cam.T_body_cam;
  const Eigen::Isometry3d T_cg = T_wc.inverse() * g.T_world_gate();
  return GatePose{T_cg.translation(), T_cg.linear()};
}

/// Flies `est` along the flight to t_end_s: IMU samples at 55 Hz (one seeded noisy stream), a frame
/// tick at 30 Hz (telemetry_update), and the fixes of `fixes` when they are delivered.
void fly_late_fixes(EskfEstimator& est, const std::vector<LateFixEvent>& fixes, double t_end_s) {
  const test::Flight flight;
  const test::ImuModel imu;
  const Camera cam = Camera::ai_grand_prix();
  const TrackGate gate = late_fix_gate();
  std::mt19937 rng(7);
  const auto fix_at = [&](double t) {
    return GateFix{late_fix_seen(cam, gate, flight, t), cam.T_body_cam, 0, 0.9, FusedGate{}, t};
  };
  est.initialise_at(0.0, flight.attitude(0.0), flight.position(0.0) + Eigen::Vector3d(0.0, 0.3, -0.1),
                    flight.velocity(0.0));
  int k_imu = 1, k_tick = 1;
  std::size_t next_on_time = 0;
  while (true) {
    const double t_imu = k_imu / late_imu_hz;
    const double t_tick = k_tick / late_frame_hz;
    while (next_on_time < fixes.size() && fixes[next_on_time].deliver_tick >= 0) ++next_on_time;
    const double t_fix = next_on_time < fixes.size() ? fixes[next_on_time].capture_s : 1e9;
    const double t = std::min({t_imu, t_tick, t_fix});
    if (t > t_end_s) break;
    if (t == t_fix) {
      est.gate_update(fix_at(t_fix));
      ++next_on_time;
    } else if (t == t_imu) {
      est.propagate(imu.sample(flight, t_imu, rng));
      ++k_imu;
    } else {
      Telemetry tel;
      tel.t_s = t_tick;
      est.telemetry_update(tel);
      for (const LateFixEvent& e : fixes)
        if (e.deliver_tick == k_tick) est.gate_update(fix_at(e.capture_s));
      ++k_tick;
    }
  }
}

/// Settling fixes on time, one per frame up to 0.5 s (captured between the frame ticks).
std::vector<LateFixEvent> settling_fixes() {
  std::vector<LateFixEvent> v;
  for (int k = 1; k <= 15; ++k) v.push_back({k / late_frame_hz - 0.004, -1});
  return v;
}

double state_gap(const EskfEstimator& a, const EskfEstimator& b) {
  const DroneState x = a.state(), y = b.state();
  return std::max({(x.p_world_ned_m - y.p_world_ned_m).cwiseAbs().maxCoeff(),
                   (x.v_world_ned_mps - y.v_world_ned_mps).cwiseAbs().maxCoeff(),
                   x.q_wb.angularDistance(y.q_wb),
                   (x.gyro_bias_radps - y.gyro_bias_radps).cwiseAbs().maxCoeff(),
                   (x.accel_bias_mps2 - y.accel_bias_mps2).cwiseAbs().maxCoeff(),
                   (a.covariance() - b.covariance()).cwiseAbs().maxCoeff(), std::abs(x.t_s - y.t_s)});
}

EskfEstimator flown_late_fixes(const EskfConfig& cfg, const std::vector<LateFixEvent>& fixes,
                               double t_end_s) {
  TrackMap map;
  map.gates = {late_fix_gate()};
  EskfEstimator est(cfg, map);
  fly_late_fixes(est, fixes, t_end_s);
  return est;
}

}  // namespace

TEST_CASE("ESKF late fix: taken at its capture time it equals the fix on time and the same IMU after") {
  // The fix captured at 0.555 s (between IMU samples and frame ticks) is delivered with the frame
  // tick of 0.6 s (45 ms late; 3 IMU samples and 2 frame ticks since); no fix after it.
  const double t_capture = 0.555;
  const int deliver_tick = 18;  // 0.6 s
  std::vector<LateFixEvent> on_time = settling_fixes();
  on_time.push_back({t_capture, -1});
  std::vector<LateFixEvent> late = settling_fixes();
  late.push_back({t_capture, deliver_tick});
  const double just_after_s = 0.6 + 1e-6;

  for (const double t_end : {just_after_s, 0.8}) {
    const EskfEstimator a = flown_late_fixes(EskfConfig{}, on_time, t_end);
    const EskfEstimator b = flown_late_fixes(EskfConfig{}, late, t_end);
    const EskfEstimator none = flown_late_fixes(EskfConfig{}, settling_fixes(), t_end);
    INFO("until " << t_end << " s");
    REQUIRE(a.state().fixes_accepted == 16);
    REQUIRE(b.state().fixes_accepted == 16);
    CHECK(b.late_fixes() == 1);
    CHECK(b.late_fixes_dropped() == 0);
    CHECK(a.late_fixes() == 0);
    CHECK(b.state().last_fix_t_s == t_capture);
    CHECK(state_gap(a, b) < 1e-9);
    CHECK(state_gap(a, none) > 1e-3);  // the fix moved the state: the equality is worth something
  }
  const EskfEstimator a = flown_late_fixes(EskfConfig{}, on_time, just_after_s);

  SECTION("taken at the filter's time (max_fix_delay_s 0) it is not the same") {
    EskfConfig cfg;
    cfg.max_fix_delay_s = 0.0;
    const EskfEstimator c = flown_late_fixes(cfg, late, just_after_s);
    CHECK(c.state().fixes_accepted == 16);
    CHECK(c.late_fixes() == 0);
    // 45 ms at ~10 m/s: the fix's position is ~0.45 m behind; the filter moves part of the way.
    CHECK((c.state().p_world_ned_m - a.state().p_world_ned_m).norm() > 0.02);
  }
  SECTION("older than max_fix_delay_s it is dropped, counted, and the state is the one without it") {
    EskfConfig cfg;
    cfg.max_fix_delay_s = 0.03;
    const EskfEstimator c = flown_late_fixes(cfg, late, just_after_s);
    const EskfEstimator c_none = flown_late_fixes(cfg, settling_fixes(), just_after_s);
    CHECK(c.late_fixes_dropped() == 1);
    CHECK(c.last_fix().result == GateFixInfo::Result::late_dropped);
    CHECK(c.state().fixes_accepted == 15);
    CHECK(state_gap(c, c_none) == 0.0);
    CHECK(state_gap(c, a) > 1e-3);
  }
  SECTION("older than the history it is dropped and counted") {
    EskfConfig cfg;
    cfg.history_steps = 3;  // 5 steps since the capture (3 IMU samples, 2 frame ticks)
    const EskfEstimator c = flown_late_fixes(cfg, late, just_after_s);
    CHECK(c.late_fixes_dropped() == 1);
    CHECK(c.state().fixes_accepted == 15);
  }
  SECTION("older than a fix taken since, it is taken and the later fix re-run: as if both were on time") {
    std::vector<LateFixEvent> crossed = late;
    crossed.push_back({0.58, -1});  // captured and taken on time after 0.555 s, before the delivery
    std::vector<LateFixEvent> in_order = on_time;
    in_order.push_back({0.58, -1});
    const EskfEstimator c = flown_late_fixes(EskfConfig{}, crossed, just_after_s);
    const EskfEstimator d = flown_late_fixes(EskfConfig{}, in_order, just_after_s);
    const EskfEstimator only_later = flown_late_fixes(
        EskfConfig{},
        [&] {
          std::vector<LateFixEvent> v = settling_fixes();
          v.push_back({0.58, -1});
          return v;
        }(),
        just_after_s);
    CHECK(c.late_fixes() == 1);
    CHECK(c.late_fixes_dropped() == 0);
    CHECK(c.last_fix().result == GateFixInfo::Result::accepted);
    // Counted once each: 15 settling fixes, the late one, the re-run one.
    CHECK(c.state().fixes_accepted == 17);
    CHECK(d.state().fixes_accepted == 17);
    CHECK(c.state().last_fix_t_s == 0.58);  // the newest fix in time, not the last delivered
    CHECK(state_gap(c, d) < 1e-9);
    CHECK(state_gap(c, only_later) > 1e-4);  // the late fix counts: not the state without it
  }
}
