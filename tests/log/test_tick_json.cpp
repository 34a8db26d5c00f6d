// The tick line schema: seed fields present and in order, round trip, validation messages.
#include <string>

#include "log/log_test_support.hpp"
#include "racetick/log/tick_json.hpp"
#include "support/catch.hpp"

using namespace racetick;
using namespace racetick::test;

TEST_CASE("a tick line carries the seed's fields first - in the seed's order") {
  const TickRecord r = sample_record(7, 14);
  const LogJson j = tick_to_json(r, TickLineContext{640, 360, "frames/000014.png", "", 0.5, ""});
  const std::vector<std::string> seed{"t",         "frame_id", "detections", "gate_cam_m",
                                      "telemetry", "cmd",      "state"};
  std::vector<std::string> keys;
  for (auto it = j.begin(); it != j.end(); ++it) keys.push_back(it.key());
  REQUIRE(keys.size() > seed.size());
  CHECK(std::vector<std::string>(keys.begin(), keys.begin() + 7) == seed);
  CHECK(j["state"] == "APPROACH");
  CHECK(j["frame"] == "frames/000014.png");
  CHECK(j["detections"][0]["kp"].size() == 8);
  CHECK(j["detections"][1]["kp"].empty());  // kp only for the target
  CHECK(j["detections"][0]["kp"][0].get<double>() == Approx(275.2 / 640.0));
  CHECK(j["detections"][0]["kp"][1].get<double>() == Approx(108.0 / 360.0));
  CHECK(j["latency_ms"]["detector"].get<double>() == Approx(4.1));
  CHECK_FALSE(j["latency_ms"].contains("samd"));  // did not run
  CHECK(j["telemetry"]["q"][0].get<double>() == Approx(r.telemetry.q_wb->w()));
  CHECK(validate_tick_json(nlohmann::json::parse(tick_to_line(r))).empty());
}

TEST_CASE("a tick record survives serialise -> parse -> rebuild") {
  const TickRecord a = sample_record(42, 1042);
  const std::string line = tick_to_line(a, TickLineContext{640, 360, "frames/001042.png", "", 1.25, ""});
  REQUIRE(line.back() == '\n');
  REQUIRE(line.find('\n') == line.size() - 1);  // one line
  const nlohmann::json j = nlohmann::json::parse(line);
  REQUIRE(validate_tick_json(j).empty());
  const TickRecord b = tick_from_json(j, 640, 360);
  CHECK(b.sequence == a.sequence);
  CHECK(b.frame_id == a.frame_id);
  CHECK(b.t_s == a.t_s);  // shortest round-trip formatting: exact
  CHECK(b.telemetry.omega_frd_radps == a.telemetry.omega_frd_radps);
  CHECK(b.telemetry.accel_frd_mps2 == a.telemetry.accel_frd_mps2);
  CHECK(b.telemetry.q_wb->coeffs() == a.telemetry.q_wb->coeffs());
  CHECK(*b.telemetry.p_world_ned_m == *a.telemetry.p_world_ned_m);
  CHECK(*b.telemetry.altitude_m == *a.telemetry.altitude_m);
  REQUIRE(b.detections.size() == 2);
  CHECK(b.detections[0].bbox.cx == a.detections[0].bbox.cx);
  CHECK(b.detections[0].confidence == a.detections[0].confidence);
  CHECK(b.detections[0].gate_id == 3);
  CHECK(b.detections[1].gate_id == -1);
  REQUIRE(b.target_index);
  CHECK(*b.target_index == 0);
  REQUIRE(b.corners);
  for (int k = 0; k < 4; ++k)
    CHECK((b.corners->px[static_cast<std::size_t>(k)] - a.corners->px[static_cast<std::size_t>(k)]).norm() <
          1e-9);
  CHECK(*b.gate_cam_m == *a.gate_cam_m);
  REQUIRE(b.pnp_pose);
  CHECK((b.pnp_pose->R_cam_gate - a.pnp_pose->R_cam_gate).norm() < 1e-12);
  CHECK(b.depth_refined);
  CHECK(b.fused.valid);
  CHECK(b.fused.p_body_gate_m == a.fused.p_body_gate_m);
  CHECK(b.command.throttle == a.command.throttle);
  CHECK(b.command.yaw == a.command.yaw);
  CHECK(b.command_raw.throttle == a.command_raw.throttle);
  CHECK(b.state == RaceState::approach);
  CHECK(b.transition.gates_passed == 2);
  CHECK(b.times[Stage::detector] == Approx(a.times[Stage::detector]).epsilon(1e-12));
  // And the rebuilt record serialises to a line with the same fields.
  const nlohmann::json again =
      nlohmann::json::parse(tick_to_line(b, TickLineContext{640, 360, "frames/001042.png", "", 1.25, ""}));
  std::vector<std::string> ka, kb;
  for (auto it = j.begin(); it != j.end(); ++it) ka.push_back(it.key());
  for (auto it = again.begin(); it != again.end(); ++it) kb.push_back(it.key());
  CHECK(ka == kb);
}

TEST_CASE("non-finite numbers are written as null and still validate") {
  TickRecord r = sample_record(1, 1, false);
  r.telemetry.omega_frd_radps.x() = std::numeric_limits<double>::quiet_NaN();
  const nlohmann::json j = nlohmann::json::parse(tick_to_line(r));
  CHECK(j["telemetry"]["omega"][0].is_null());
  CHECK(j["gate_cam_m"].is_null());
  CHECK(j["frame"].is_null());
  CHECK(j["frame_error"] == "no_frame");
  CHECK(validate_tick_json(j).empty());
}

TEST_CASE("validation names the field and what was expected") {
  const nlohmann::json good = nlohmann::json::parse(tick_to_line(sample_record(3, 3)));
  auto broken = [&](auto mutate) {
    nlohmann::json j = good;
    mutate(j);
    return validate_tick_json(j);
  };
  CHECK(broken([](nlohmann::json& j) { j.erase("cmd"); }) == "field 'cmd': expected a value (missing key)");
  CHECK(broken([](nlohmann::json& j) { j["cmd"]["throttle"] = "high"; }) ==
        "field 'cmd.throttle': expected a number, got string \"high\"");
  CHECK(broken([](nlohmann::json& j) {
          j["detections"][0]["kp"] = {0.1, 0.2};
        }) ==
        "field 'detections[0].kp': expected [] or 8 numbers (TL TR BR BL, normalised), got an array of 2");
  CHECK(broken([](nlohmann::json& j) {
          j["telemetry"]["q"] = {1, 0, 0};
        }) == "field 'telemetry.q': expected an array of 4 numbers, got an array of 3");
  CHECK(broken([](nlohmann::json& j) { j["state"] = "CRUISE"; }) ==
        "field 'state': expected one of IDLE SEEK APPROACH TRANSIT RECOVER DONE, got string \"CRUISE\"");
  CHECK(broken([](nlohmann::json& j) { j["frame_id"] = 1.5; }) ==
        "field 'frame_id': expected an integer, got number 1.5");
  CHECK(broken([](nlohmann::json& j) { j["fused"]["valid"] = 1; }) ==
        "field 'fused.valid': expected a boolean, got number 1");
  // An element's index is in the path; null stands for a non-finite number there.
  CHECK(broken([](nlohmann::json& j) { j["telemetry"]["omega"][2] = "x"; }) ==
        "field 'telemetry.omega[2]': expected a number or null, got string \"x\"");
  CHECK(broken([](nlohmann::json& j) { j["telemetry"]["omega"][2] = nullptr; }).empty());
}

TEST_CASE("a host's extra JSON is merged - clashes and garbage are kept nested - not lost") {
  const TickRecord r = sample_record(5, 5);
  TickLineContext ctx;
  ctx.extra_json = R"({"truth":{"p_ned":[1,2,3]},"cmd":"clash"})";
  nlohmann::json j = nlohmann::json::parse(tick_to_line(r, ctx));
  CHECK(j["truth"]["p_ned"][2] == 3);
  CHECK(j["cmd"]["throttle"].get<double>() == Approx(0.55));  // the tick's own field wins
  CHECK(j["extra"]["cmd"] == "clash");
  ctx.extra_json = "not json";
  j = nlohmann::json::parse(tick_to_line(r, ctx));
  CHECK(j["extra"]["error"] == "not a JSON object");
  CHECK(validate_tick_json(j).empty());
}

TEST_CASE("dropout records round trip and validate") {
  const Dropout d{"tick", "queue_full", 3, 10, 12, 110, 112};
  const nlohmann::json j = nlohmann::json::parse(dropout_to_line(d));
  CHECK(is_dropout_line(j));
  CHECK(validate_dropout_json(j).empty());
  nlohmann::json bad = j;
  bad["dropout"]["count"] = 0;
  CHECK(validate_dropout_json(bad) == "field 'dropout.count': expected a positive integer, got number 0");
}
