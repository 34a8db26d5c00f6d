// Point-mass planning: the 1-D bang-bang profiles against hand-computed times, synchronisation to
// a longer duration, a straight two-gate race, passing inside the opening (not only the centre),
// the limits along the time-optimal reference of a shipped track, replanning along a plan without
// arriving later, and the tube that keeps the path off the frame.
#include <Eigen/Geometry>
#include <cmath>
#include <memory>
#include <numbers>
#include <vector>

#include "racetick/io/track_map_json.hpp"
#include "racetick/planning/gate_sequence_planner.hpp"
#include "racetick/planning/min_time_reference.hpp"
#include "racetick/planning/point_mass_trajectory.hpp"
#include "support/catch.hpp"

using namespace racetick;
using namespace racetick::planning;

namespace {

GateOpening north_gate(double x_m, double y_m, double z_m) {
  TrackGate g;
  g.p_world_ned_m = {x_m, y_m, z_m};
  return GateOpening{g.p_world_ned_m, g.R_world_gate()};
}

}  // namespace

TEST_CASE("point_mass: 1-D minimum time, rest to rest, with and without the speed cap") {
  // 10 m at 5 m/s^2: accelerate half way, brake half way, T = 2 sqrt(d / a).
  const auto p = detail::min_time_profile(0.0, 0.0, 10.0, 0.0, 5.0, 100.0);
  CHECK(p.feasible);
  CHECK(p.duration() == Approx(2.0 * std::sqrt(2.0)).epsilon(1e-9));
  CHECK(p.a1 == Approx(5.0));
  double x = 0, v = 0, a = 0;
  p.sample(p.duration(), x, v, a);
  CHECK(x == Approx(10.0));
  CHECK(v == Approx(0.0).margin(1e-9));
  // 100 m at 10 m/s^2 capped at 10 m/s: 1 s up (5 m), 9 s coasting (90 m), 1 s down (5 m).
  const auto c = detail::min_time_profile(0.0, 0.0, 100.0, 0.0, 10.0, 10.0);
  CHECK(c.duration() == Approx(11.0));
  CHECK(c.tc == Approx(9.0));
  // Moving the wrong way at 4 m/s, 0 m to go, to rest at 2 m/s^2: stop (2 s, 4 m back), come back
  // 4 m from rest to rest (2 sqrt(2) s).
  const auto r = detail::min_time_profile(0.0, -4.0, 0.0, 0.0, 2.0, 100.0);
  CHECK(r.duration() == Approx(2.0 + 2.0 * std::sqrt(2.0)));
}

TEST_CASE("point_mass: a profile stretched to a longer duration lowers its acceleration") {
  // 10 m rest to rest in 4 s: alpha (T/2)^2 = 10 -> alpha = 2.5 m/s^2.
  const auto p = detail::profile_for_time(0.0, 0.0, 10.0, 0.0, 4.0, 5.0, 100.0);
  REQUIRE(p.feasible);
  CHECK(p.a1 == Approx(2.5));
  CHECK(p.duration() == Approx(4.0));
  double x = 0, v = 0, a = 0;
  p.sample(4.0, x, v, a);
  CHECK(x == Approx(10.0));
  CHECK(v == Approx(0.0).margin(1e-9));
  // Below the minimum time it is infeasible.
  CHECK_FALSE(detail::profile_for_time(0.0, 0.0, 10.0, 0.0, 2.0, 5.0, 100.0).feasible);
  // With a speed cap of 3 m/s, 10 m in 4 s: ramp to 3 m/s, coast, ramp down; 3 (4 - 3 / a) = 10 ->
  // a = 9 / 2 = 4.5 m/s^2.
  const auto c = detail::profile_for_time(0.0, 0.0, 10.0, 0.0, 4.0, 5.0, 3.0);
  REQUIRE(c.feasible);
  CHECK(c.a1 == Approx(4.5));
  c.sample(4.0, x, v, a);
  CHECK(x == Approx(10.0));
  // Random boundary states: the stretched profile ends where it must, within the bounds.
  for (int k = 0; k < 200; ++k) {
    const double p0 = std::sin(k * 1.3) * 5, v0 = std::cos(k * 0.7) * 6, p1 = std::sin(k * 2.1) * 8,
                 v1 = std::cos(k * 1.9) * 6;
    const auto m = detail::min_time_profile(p0, v0, p1, v1, 8.0, 10.0);
    const auto s = detail::profile_for_time(p0, v0, p1, v1, m.duration() * 1.4 + 0.1, 8.0, 10.0);
    if (!s.feasible) continue;  // a gap in the reachable times: plan_segment pushes T on
    s.sample(s.duration(), x, v, a);
    CHECK(x == Approx(p1).margin(1e-6));
    CHECK(v == Approx(v1).margin(1e-6));
    CHECK(s.max_abs_accel() <= 8.0 + 1e-6);
  }
}

TEST_CASE("point_mass: a straight two-gate race accelerates through both gates to the speed cap") {
  // Start at rest, gates 10 m and 20 m north at the start height. The box gives the north axis the
  // whole ball: a = g sqrt(TWR^2 - 1) = 43.03 m/s^2 (TWR 4.5); the cap 27.4 m/s is reached after
  // 27.4^2 / (2 a) = 8.72 m (0.637 s), then 11.28 m coasting (0.412 s): 1.048 s.
  PointMassLimits lim;
  const std::vector<GateOpening> gates{north_gate(10.0, 0.0, -2.0), north_gate(20.0, 0.0, -2.0)};
  GateSequencePlanner<4> planner(PlannerConfig{}, lim);
  planner.plan(Eigen::Vector3d(0.0, 0.0, -2.0), Eigen::Vector3d::Zero(), gates, 200);
  const double a = gravity_mps2 * std::sqrt(4.5 * 4.5 - 1.0);
  const double expected = 27.4 / a + (20.0 - 27.4 * 27.4 / (2.0 * a)) / 27.4;
  CHECK(planner.total_time_s() == Approx(expected).epsilon(0.01));
  CHECK(planner.passing_velocity(0).x() == Approx(27.4).epsilon(0.01));
}

TEST_CASE("point_mass: the path passes inside the opening's margin, not only through the centre") {
  // Start 3 m to the east of the gates' line: the fastest path cuts the first opening at its east
  // edge (0.75 m - 0.35 m margin = 0.4 m from the centre), never outside it.
  PlannerConfig cfg;
  GateSequencePlanner<4> planner(cfg, PointMassLimits{});
  const std::vector<GateOpening> gates{north_gate(6.0, 0.0, -2.0), north_gate(12.0, 3.0, -2.0)};
  planner.plan(Eigen::Vector3d(0.0, 3.0, -2.0), Eigen::Vector3d::Zero(), gates, 300);
  const Eigen::Vector3d p = planner.passing_point(0);
  CHECK(p.y() == Approx(0.4).margin(0.02));
  CHECK(std::abs(p.z() + 2.0) <= 0.4 + 1e-9);
  CHECK(planner.passing_velocity(0).x() >= cfg.through_speed_min_mps - 1e-9);
  // Against the centre-only path: faster.
  PlannerConfig centre = cfg;
  centre.gate_margin_m = cfg.opening_half_m;
  GateSequencePlanner<4> c(centre, PointMassLimits{});
  c.plan(Eigen::Vector3d(0.0, 3.0, -2.0), Eigen::Vector3d::Zero(), gates, 300);
  CHECK(c.passing_point(0).y() == Approx(0.0).margin(1e-9));
  CHECK(planner.total_time_s() < c.total_time_s());
}

TEST_CASE("point_mass: the reference of a shipped track keeps every limit along the trajectory") {
  const TrackMap track = load_track_map(std::string(RACETICK_DATA_DIR) + "/tracks/height_turns.json");
  PointMassLimits lim;
  lim.speed_max_mps = 20.0;
  lim.max_tilt_rad = 70.0 * std::numbers::pi / 180.0;
  PlannerConfig cfg;
  std::vector<GateOpening> gates;
  openings_of(track, track.laps, [&](const GateOpening& g) { gates.push_back(g); });
  auto planner = std::make_unique<GateSequencePlanner<reference_max_gates>>(cfg, lim);
  const auto& traj = planner->plan(track.start_p_world_ned_m, Eigen::Vector3d::Zero(), gates, 200);
  REQUIRE(traj.size() == gates.size());
  const Eigen::Vector3d g(0.0, 0.0, gravity_mps2);
  const double T = traj.duration_s();
  REQUIRE(T > 2.0);
  REQUIRE(T < 15.0);
  TrajectorySample prev = traj.sample(0.0);
  CHECK((prev.p_world_ned_m - track.start_p_world_ned_m).norm() < 1e-9);
  for (double t = 0.0; t <= T; t += 0.002) {
    const TrajectorySample s = traj.sample(t);
    const Eigen::Vector3d f = s.a_world_ned_mps2 - g;
    CHECK(f.norm() <= lim.thrust_accel_max_mps2 * (1.0 + 1e-9));
    CHECK(std::hypot(f.x(), f.y()) <= std::tan(lim.max_tilt_rad) * -f.z() * (1.0 + 1e-9) + 1e-9);
    CHECK(s.v_world_ned_mps.cwiseAbs().maxCoeff() <= lim.speed_max_mps + 1e-9);
    // Continuous position and velocity (also across the joints of segments).
    CHECK((s.p_world_ned_m - prev.p_world_ned_m).norm() <= 0.002 * lim.speed_max_mps * 1.8 + 1e-9);
    CHECK((s.v_world_ned_mps - prev.v_world_ned_mps).norm() <=
          0.002 * lim.thrust_accel_max_mps2 * 1.01 + 1e-9);
    prev = s;
  }
  for (std::size_t i = 0; i < gates.size(); ++i) {
    // Reached at the end of segment i, inside the opening's margin, moving through it.
    const TrajectorySample s = traj.sample(traj.end_time_s(i));
    const Eigen::Vector3d in_gate =
        gates[i].R_world_gate.transpose() * (s.p_world_ned_m - gates[i].centre_world_ned_m);
    CHECK(std::abs(in_gate.z()) < 1e-6);
    CHECK(std::abs(in_gate.x()) <= 0.4 + 1e-9);
    CHECK(std::abs(in_gate.y()) <= 0.4 + 1e-9);
    CHECK(s.v_world_ned_mps.dot(gates[i].R_world_gate.col(2)) >= cfg.through_speed_min_mps - 1e-6);
  }
  // The reference function agrees with the plan above (same optimiser, more iterations: no slower).
  const MinTimeReference ref = min_time_reference(track, lim, cfg, 200);
  CHECK(ref.complete);
  CHECK(ref.race_time_s == Approx(T).epsilon(1e-9));
}

TEST_CASE("point_mass: a shifted profile is the same motion, later") {
  for (int k = 0; k < 100; ++k) {
    const double p0 = std::sin(k * 1.3) * 5, v0 = std::cos(k * 0.7) * 6, p1 = std::sin(k * 2.1) * 8,
                 v1 = std::cos(k * 1.9) * 6;
    const auto m = detail::min_time_profile(p0, v0, p1, v1, 8.0, 7.0);
    const double dt = m.duration() * (0.05 + 0.9 * std::abs(std::sin(k * 0.37)));
    const auto s = detail::shifted(m, dt);
    CHECK(s.duration() == Approx(m.duration() - dt).margin(1e-12));
    for (int i = 0; i <= 7; ++i) {
      const double t = s.duration() * i / 7.0;
      double x = 0, v = 0, a = 0, xe = 0, ve = 0, ae = 0;
      s.sample(t, x, v, a);
      m.sample(t + dt, xe, ve, ae);
      CHECK(x == Approx(xe).margin(1e-9));
      CHECK(v == Approx(ve).margin(1e-9));
    }
  }
}

namespace {

// The gates of a shipped track from race-order index `first`, `count` of them (laps wrapping).
std::vector<GateOpening> track_gates(const char* name, std::size_t first, std::size_t count) {
  const TrackMap track = load_track_map(std::string(RACETICK_DATA_DIR) + "/tracks/" + name + ".json");
  std::vector<GateOpening> out;
  for (std::size_t i = first; i < first + count; ++i) {
    const TrackGate& g = track.gates[i % track.gates.size()];
    out.push_back(GateOpening{g.p_world_ned_m, g.R_world_gate()});
  }
  return out;
}

// The trajectory pilot's planner settings (data/config/trajectory_pilot.json before 2026-12-24), with
// the plan's share of a vehicle's thrust acceleration.
PlannerConfig pilot_planner_config() {
  PlannerConfig cfg;
  cfg.gate_margin_m = 0.5;
  cfg.through_speed_min_mps = 2.0;
  cfg.cold_iterations = 40;
  cfg.warm_iterations = 3;
  cfg.redistribution_rounds = 1;
  return cfg;
}
PointMassLimits pilot_limits(double thrust_accel_max_mps2) {
  PointMassLimits lim;
  lim.thrust_accel_max_mps2 = 0.55 * thrust_accel_max_mps2;
  lim.speed_max_mps = 9.0;
  lim.max_tilt_rad = 1.1;
  return lim;
}

// Flies along the plan frame by frame (the state the plan says, 1/30 s on), replanning each frame,
// and returns how far the arrival time at the last gate rose between two frames at most.
double worst_arrival_rise(bool continued) {
  const std::vector<GateOpening> gates = track_gates("circuit", 2, 3);
  GateSequencePlanner<6> planner(pilot_planner_config(), pilot_limits(78.48));  // racer_5inch_twr8
  // A state between gates 1 and 2 of circuit, where replanning from the plan's own state used to
  // make the arrival a second later within one frame.
  planner.plan(Eigen::Vector3d(30.8943, 4.9621, -2.58062), Eigen::Vector3d(9.0, 8.29108, 0.134006), gates);
  const double dt = 1.0 / 30.0;
  double t = 0.0, eta = planner.total_time_s(), worst = 0.0;
  for (int frame = 0; frame < 60; ++frame) {
    const TrajectorySample s = planner.trajectory().sample(dt);
    if (s.segment != 0) break;  // the first gate is reached: its plane is the next target's business
    planner.plan(s.p_world_ned_m, s.v_world_ned_mps, gates, -1, continued ? dt : 0.0);
    t += dt;
    worst = std::max(worst, t + planner.total_time_s() - eta);
    eta = t + planner.total_time_s();
  }
  return worst;
}

}  // namespace

TEST_CASE("point_mass: replanning along its own plan never arrives later when the plan is continued") {
  // Re-solving the first segment from a point on itself can be longer (the synchronised per-axis
  // profiles are a heuristic, not consistent along their own solution); the continued plan keeps
  // the rest of that segment, so the arrival can only move earlier.
  CHECK(worst_arrival_rise(true) <= 1e-9);
  CHECK(worst_arrival_rise(false) > 0.1);  // what the continuation prevents, in this very flight
}

TEST_CASE("point_mass: the tube keeps the path off the frame just before and after the plane") {
  // A state that entered height_turns' gate 5 at 47 deg: the passing point alone lets the path swing
  // 0.65 m sideways within the frame's depth (plus the drone's radius), into the bar.
  const std::vector<GateOpening> gates = track_gates("height_turns", 5, 3);
  const PointMassLimits lim = pilot_limits(44.16);  // racer_5inch
  const Eigen::Vector3d p0(-4.11062, 16.0457, -2.84706), v0(-5.9328, 3.15899, -1.7962);
  auto worst_offset = [&](const PlannerConfig& cfg, double depth_m) {
    GateSequencePlanner<6> planner(cfg, lim);
    const auto& traj = planner.plan(p0, v0, gates, 40);
    double worst = 0.0;
    for (double t = 0.0; t <= traj.duration_s(); t += 0.005) {
      const Eigen::Vector3d q =
          gates[0].R_world_gate.transpose() * (traj.sample(t).p_world_ned_m - gates[0].centre_world_ned_m);
      if (std::abs(q.z()) <= depth_m) worst = std::max(worst, q.head<2>().cwiseAbs().maxCoeff());
    }
    return worst;
  };
  PlannerConfig cfg = pilot_planner_config();
  const double frame_reach_m = 0.13 + 0.12;               // half the frame's depth plus the drone's radius
  CHECK(worst_offset(cfg, frame_reach_m) > 0.75 - 0.12);  // the untubed plan touches the bar
  cfg.tube_half_m = 0.55;
  cfg.tube_depth_m = 1.0;
  cfg.tube_weight_s_per_m = 10.0;
  CHECK(worst_offset(cfg, cfg.tube_depth_m) <= cfg.tube_half_m + 0.03);
}
