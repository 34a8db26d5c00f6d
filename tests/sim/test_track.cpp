#include <cmath>
#include <fstream>
#include <numbers>
#include <string>

#include "racetick/sim/track.hpp"
#include "support/catch.hpp"
#include "support/test_files.hpp"

using racetick::sim::Track;

namespace {
std::string track_path(const std::string& name) {
  return std::string(RACETICK_DATA_DIR) + "/tracks/" + name + ".json";
}

std::string load_error(const std::string& path) {
  try {
    (void)racetick::load_track_map(path);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

double wrap(double a) {
  return std::remainder(a, 2.0 * std::numbers::pi);
}
}  // namespace

TEST_CASE("shipped tracks load with race-like spacing and heights") {
  for (const char* name : {"circuit", "height_turns", "split_s"}) {
    INFO(name);
    const Track t = racetick::load_track_map(track_path(name));
    CHECK(t.name == name);
    REQUIRE(t.gates.size() >= 5);
    CHECK(t.gate_count_total() == static_cast<int>(t.gates.size()) * t.laps);
    for (std::size_t i = 0; i < t.gates.size(); ++i) {
      const auto& g = t.gates[i];
      CHECK(-g.p_world_ned_m.z() >= 1.5);  // NED: negative z is up
      CHECK(-g.p_world_ned_m.z() <= 6.0);
      const auto& next = t.gates[(i + 1) % t.gates.size()];
      const double d = (next.p_world_ned_m - g.p_world_ned_m).norm();
      const double drop = next.p_world_ned_m.z() - g.p_world_ned_m.z();
      if (drop < 2.5) {  // ordinary pair (not a split-S dive): race spacing
        CHECK(d >= 8.0);
        CHECK(d <= 21.0);
      }
    }
  }
}

TEST_CASE("shipped tracks are flyable: the next gate is within a short turn of the gate's heading") {
  // After a gate the drone heads along its yaw; the next gate must be within +-100 deg of that heading
  // (a turn of <= 55 deg brings it into the 90 deg camera), except for a deliberate split-S dive.
  int dives = 0;
  for (const char* name : {"circuit", "height_turns", "split_s"}) {
    const Track t = racetick::load_track_map(track_path(name));
    for (std::size_t i = 0; i < t.gates.size(); ++i) {
      INFO(name << " gate " << i);
      const auto& g = t.gates[i];
      const auto& next = t.gates[(i + 1) % t.gates.size()];
      const Eigen::Vector3d d = next.p_world_ned_m - g.p_world_ned_m;
      const double bearing = std::atan2(d.y(), d.x());
      const double turn = std::abs(wrap(bearing - g.yaw_rad));
      if (d.z() > 2.5) {
        ++dives;
        // Split-S: the next gate is below and behind, facing back.
        CHECK(turn > 2.5);
        CHECK(std::abs(wrap(next.yaw_rad - g.yaw_rad)) > 3.0);
        CHECK(d.head<2>().norm() < 3.0);
        continue;
      }
      CHECK(turn < 100.0 * std::numbers::pi / 180.0);
      // Climb/descent angle small enough for the up-tilted camera.
      CHECK(std::abs(std::atan2(-d.z(), d.head<2>().norm())) < 25.0 * std::numbers::pi / 180.0);
    }
  }
  CHECK(dives == 1);  // the split-S track has its dive
}

TEST_CASE("gate frame: z through the gate along the yaw, x right, y down") {
  const Track t = racetick::track_map_from_json(
      nlohmann::json::parse(R"({"start": {"position_ned_m": [0, 0, -1], "yaw_deg": 0},
      "gates": [{"id": 7, "position_ned_m": [5, 1, -2], "yaw_deg": 90}]})"),
      "inline.json");
  const Eigen::Isometry3d T = t.T_world_gate(0);
  CHECK((T.linear().col(2) - Eigen::Vector3d(0, 1, 0)).norm() < 1e-12);   // through = east
  CHECK((T.linear().col(0) - Eigen::Vector3d(-1, 0, 0)).norm() < 1e-12);  // right of east-facing = south
  CHECK((T.linear().col(1) - Eigen::Vector3d(0, 0, 1)).norm() < 1e-12);   // down
  CHECK((T.translation() - Eigen::Vector3d(5, 1, -2)).norm() < 1e-12);
  CHECK(t.gates[0].id == 7);
  CHECK(t.laps == 1);
}

TEST_CASE("bad track files give messages naming the file and the field") {
  const std::string missing =
      racetick::test::write_test_file("track_missing_yaw.json",
                                      R"({"start": {"position_ned_m": [0, 0, -1], "yaw_deg": 0},
      "gates": [{"id": 0, "position_ned_m": [5, 0, -2]}]})");
  std::string msg = load_error(missing);
  CHECK(msg.find("track_missing_yaw.json") != std::string::npos);
  CHECK(msg.find("gates[0].yaw_deg") != std::string::npos);

  const std::string bad_pos =
      racetick::test::write_test_file("track_bad_pos.json",
                                      R"({"start": {"position_ned_m": [0, 0], "yaw_deg": 0},
      "gates": [{"id": 0, "position_ned_m": [5, 0, -2], "yaw_deg": 0}]})");
  msg = load_error(bad_pos);
  CHECK(msg.find("track_bad_pos.json") != std::string::npos);
  CHECK(msg.find("start.position_ned_m") != std::string::npos);
  CHECK(msg.find("3 numbers") != std::string::npos);

  const std::string bad_laps =
      racetick::test::write_test_file("track_bad_laps.json",
                                      R"({"laps": 0, "start": {"position_ned_m": [0, 0, -1], "yaw_deg": 0},
      "gates": [{"id": 0, "position_ned_m": [5, 0, -2], "yaw_deg": 0}]})");
  CHECK(load_error(bad_laps).find("'laps'") != std::string::npos);

  const std::string dup = racetick::test::write_test_file(
      "track_dup_id.json", R"({"start": {"position_ned_m": [0, 0, -1], "yaw_deg": 0},
      "gates": [{"id": 0, "position_ned_m": [5, 0, -2], "yaw_deg": 0},
                {"id": 0, "position_ned_m": [15, 0, -2], "yaw_deg": 0}]})");
  CHECK(load_error(dup).find("gates[1].id") != std::string::npos);

  const std::string no_gates = racetick::test::write_test_file(
      "track_no_gates.json", R"({"start": {"position_ned_m": [0, 0, -1], "yaw_deg": 0}, "gates": []})");
  CHECK(load_error(no_gates).find("'gates'") != std::string::npos);

  const std::string not_json = racetick::test::write_test_file("track_not_json.json", "{ this is not json");
  msg = load_error(not_json);
  CHECK(msg.find("track_not_json.json") != std::string::npos);
  CHECK(msg.find("JSON") != std::string::npos);

  msg = load_error("/nonexistent/track.json");
  CHECK(msg.find("/nonexistent/track.json") != std::string::npos);
}
