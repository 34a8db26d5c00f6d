// tick_json: the race log's line schema. Serialises a TickRecord to one JSONL line (the seed's fields
// t, frame_id, detections, gate_cam_m, telemetry, cmd, state, then racetick's extensions), parses a
// line back, and validates a parsed line with messages that name the field and what was expected.
// Used by the loggers, the reader, the tools and the tests; not on the tick's hot path.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "racetick/core/race_state.hpp"
#include "racetick/core/stage.hpp"
#include "racetick/core/tick_record.hpp"
#include "racetick/io/json_fields.hpp"

namespace racetick {

/// Log lines keep the seed's field order (ordered_json); parsing accepts any order.
using LogJson = nlohmann::ordered_json;

/// Keys a tick line owns; a host's extra JSON may not reuse them (it is then nested under "extra").
inline constexpr std::array<std::string_view, 23> tick_line_keys{
    "t",          "frame_id",     "detections",  "gate_cam_m",    "telemetry", "cmd",           "state",
    "seq",        "mode",         "cmd_raw",     "target",        "pnp",       "depth_refined", "fused",
    "latency_ms", "gates_passed", "gate_passed", "recover_cause", "t_capture", "frame",         "frame_error",
    "extra",      "dropout"};

/// What the line needs beyond the record: the image size (to normalise keypoints), where the frame
/// went (empty: `"frame": null`) and, when it is null, why; the host's extra JSON object text.
struct TickLineContext {
  int image_width_px = 640;
  int image_height_px = 360;
  std::string_view frame_path;   ///< relative to the run directory, e.g. "frames/000014.png"
  std::string_view frame_error;  ///< why frame is null: "no_frame", "frame_pool_full", ...
  double t_capture_s = std::numeric_limits<double>::quiet_NaN();  ///< frame capture time, NaN: none
  std::string_view extra_json;  ///< a JSON object whose members are added to the line (may be empty)
};

namespace log_json_detail {

inline LogJson number(double v) {
  // JSON has no NaN/Inf: non-finite values are written as null (the schema allows null there).
  if (!std::isfinite(v)) return LogJson(nullptr);
  return LogJson(v);
}
inline LogJson vec3(const Eigen::Vector3d& v) {
  return LogJson::array({number(v.x()), number(v.y()), number(v.z())});
}
inline LogJson quat(const Eigen::Quaterniond& q) {
  return LogJson::array({number(q.w()), number(q.x()), number(q.y()), number(q.z())});
}
inline LogJson command(const Command& c) {
  LogJson j = LogJson::object();
  j["throttle"] = number(c.throttle);
  j["roll"] = number(c.roll);
  j["pitch"] = number(c.pitch);
  j["yaw"] = number(c.yaw);
  return j;
}
inline bool reserved_key(std::string_view key) {
  for (std::string_view k : tick_line_keys) {
    if (k == key) return true;
  }
  return false;
}

}  // namespace log_json_detail

/// The tick's line as a JSON object, seed fields first.
inline LogJson tick_to_json(const TickRecord& rec, const TickLineContext& ctx = {}) {
  using namespace log_json_detail;
  LogJson j = LogJson::object();
  j["t"] = number(rec.t_s);
  j["frame_id"] = rec.frame_id;

  const double w = ctx.image_width_px > 0 ? ctx.image_width_px : 1.0;
  const double h = ctx.image_height_px > 0 ? ctx.image_height_px : 1.0;
  LogJson dets = LogJson::array();
  for (std::size_t i = 0; i < rec.detections.size(); ++i) {
    const Detection& d = rec.detections[i];
    LogJson dj = LogJson::object();
    dj["bbox"] = LogJson::array({number(d.bbox.cx), number(d.bbox.cy), number(d.bbox.w), number(d.bbox.h)});
    dj["conf"] = number(d.confidence);
    LogJson kp = LogJson::array();
    // kp only for the target, and only when all four corners were seen (TL TR BR BL, normalised).
    if (rec.target_index && *rec.target_index == i && rec.corners && rec.corners->complete()) {
      for (const Eigen::Vector2d& p : rec.corners->px) {
        kp.push_back(number(p.x() / w));
        kp.push_back(number(p.y() / h));
      }
    }
    dj["kp"] = std::move(kp);
    if (d.gate_id >= 0) dj["gate_id"] = d.gate_id;
    if (d.class_id != 0) dj["class_id"] = d.class_id;
    dets.push_back(std::move(dj));
  }
  j["detections"] = std::move(dets);
  j["gate_cam_m"] = rec.gate_cam_m ? vec3(*rec.gate_cam_m) : LogJson(nullptr);

  LogJson tel = LogJson::object();
  tel["q"] = rec.telemetry.q_wb ? quat(*rec.telemetry.q_wb) : LogJson(nullptr);  // null: host has none
  tel["omega"] = vec3(rec.telemetry.omega_frd_radps);
  tel["accel"] = vec3(rec.telemetry.accel_frd_mps2);
  if (rec.telemetry.p_world_ned_m) tel["p_ned"] = vec3(*rec.telemetry.p_world_ned_m);
  if (rec.telemetry.v_world_ned_mps) tel["v_ned"] = vec3(*rec.telemetry.v_world_ned_mps);
  if (rec.telemetry.altitude_m) tel["altitude_m"] = number(*rec.telemetry.altitude_m);
  if (rec.telemetry.collision) tel["collision"] = true;
  j["telemetry"] = std::move(tel);
  j["cmd"] = command(rec.command);
  j["state"] = to_string(rec.state);

  // Extensions.
  j["seq"] = rec.sequence;
  j["mode"] = to_string(rec.command.mode);
  j["cmd_raw"] = command(rec.command_raw);
  j["target"] = rec.target_index ? LogJson(*rec.target_index) : LogJson(nullptr);
  if (rec.pnp_pose) {
    LogJson pnp = LogJson::object();
    pnp["p_cam_m"] = vec3(rec.pnp_pose->p_cam_gate_m);
    pnp["q_cam_gate"] = quat(Eigen::Quaterniond(rec.pnp_pose->R_cam_gate).normalized());
    pnp["reproj_px"] = number(rec.pnp_pose->reprojection_error_px);
    j["pnp"] = std::move(pnp);
  } else {
    j["pnp"] = nullptr;
  }
  j["depth_refined"] = rec.depth_refined;
  if (rec.drone.estimated) {
    // The StateEstimator's state (absent when the telemetry was passed through).
    LogJson est = LogJson::object();
    est["q"] = quat(rec.drone.q_wb);
    est["p_ned"] = vec3(rec.drone.p_world_ned_m);
    est["v_ned"] = vec3(rec.drone.v_world_ned_mps);
    est["sigma"] = LogJson::array({number(rec.drone.attitude_sigma_rad), number(rec.drone.position_sigma_m),
                                   number(rec.drone.velocity_sigma_mps)});
    est["fix_gate"] = rec.drone.last_fix_gate;
    j["est"] = std::move(est);
  }
  LogJson fused = LogJson::object();
  fused["valid"] = rec.fused.valid;
  fused["p_body_m"] = vec3(rec.fused.p_body_gate_m);
  fused["range_m"] = number(rec.fused.range_m());
  fused["closing_mps"] = number(rec.fused.closing_rate_mps);
  fused["sigma_m"] = number(rec.fused.position_sigma_m());
  fused["age_s"] = number(rec.fused.age_s);
  fused["map_prior"] = rec.map_prior;  // the target was the track map's alone this tick
  j["fused"] = std::move(fused);
  LogJson lat = LogJson::object();
  for (std::size_t s = 0; s < stage_count; ++s) {
    if (rec.times.ran[s]) lat[stage_names[s]] = number(rec.times.seconds[s] * 1e3);
  }
  j["latency_ms"] = std::move(lat);
  j["gates_passed"] = rec.transition.gates_passed;
  j["gate_passed"] = rec.transition.gate_passed;
  if (rec.transition.recover_cause != RecoverCause::none) {
    j["recover_cause"] = to_string(rec.transition.recover_cause);
  }
  if (std::isfinite(ctx.t_capture_s)) j["t_capture"] = ctx.t_capture_s;
  if (ctx.frame_path.empty()) {
    j["frame"] = nullptr;
    j["frame_error"] = ctx.frame_error.empty() ? std::string_view("no_frame") : ctx.frame_error;
  } else {
    j["frame"] = ctx.frame_path;
  }

  if (!ctx.extra_json.empty()) {
    // The host's extra members (e.g. "truth"). Malformed or clashing extras are kept, nested and
    // flagged, rather than dropped: the line must stay valid and the information visible.
    LogJson extra = LogJson::parse(ctx.extra_json.begin(), ctx.extra_json.end(), nullptr, false);
    if (extra.is_discarded() || !extra.is_object()) {
      j["extra"] = LogJson{{"error", "not a JSON object"}, {"text", std::string(ctx.extra_json)}};
    } else {
      LogJson clashing = LogJson::object();
      for (auto it = extra.begin(); it != extra.end(); ++it) {
        if (reserved_key(it.key())) {
          clashing[it.key()] = it.value();
        } else {
          j[it.key()] = it.value();
        }
      }
      if (!clashing.empty()) j["extra"] = std::move(clashing);
    }
  }
  return j;
}

/// One JSONL line (with its newline), ready for a single write(2).
inline std::string tick_to_line(const TickRecord& rec, const TickLineContext& ctx = {}) {
  // Invalid UTF-8 in a host's extra strings is replaced, never thrown.
  std::string s = tick_to_json(rec, ctx).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  s.push_back('\n');
  return s;
}

/// A dropout record: what was not written and why. `what` is "tick" (the whole tick was not
/// accepted: queue full) or "frame" (the line exists, its frame does not).
struct Dropout {
  std::string what;    ///< "tick" or "frame"
  std::string reason;  ///< "queue_full", "frame_pool_full", "frame_too_large", "encode_failed", ...
  std::uint64_t count = 0;
  std::uint64_t seq_first = 0, seq_last = 0;
  std::int64_t frame_id_first = -1, frame_id_last = -1;
};

inline LogJson dropout_to_json(const Dropout& d) {
  LogJson inner = LogJson::object();
  inner["what"] = d.what;
  inner["reason"] = d.reason;
  inner["count"] = d.count;
  inner["seq"] = LogJson::array({d.seq_first, d.seq_last});
  inner["frame_id"] = LogJson::array({d.frame_id_first, d.frame_id_last});
  LogJson j = LogJson::object();
  j["dropout"] = std::move(inner);
  return j;
}
inline std::string dropout_to_line(const Dropout& d) {
  std::string s = dropout_to_json(d).dump();
  s.push_back('\n');
  return s;
}

// ---------------------------------------------------------------------------------------------
// Validation (json_fields' non-throwing flavour). Returns an empty string when the line is valid,
// else the first problem: "field 'a.b[3]': expected ..., got ...".

namespace log_json_detail {

namespace jf = json_fields;

/// obj[key] when present; a missing key is recorded (and read as null).
inline const nlohmann::json& required(const nlohmann::json& obj, const jf::Source& src,
                                      std::string_view prefix, const char* key) {
  return jf::member(obj, src, prefix, key);
}
inline void check_command(const nlohmann::json& c, const jf::Source& src, const std::string& field) {
  jf::object(c, src, field);
  if (!c.is_object()) return;
  for (const char* k : {"throttle", "roll", "pitch", "yaw"})
    (void)jf::number(required(c, src, field, k), src, jf::join(field, k));
}

}  // namespace log_json_detail

/// True for a dropout record line ({"dropout": {...}}).
inline bool is_dropout_line(const nlohmann::json& j) {
  return j.is_object() && j.contains("dropout");
}

/// Validates a dropout record; empty string when valid.
inline std::string validate_dropout_json(const nlohmann::json& j) {
  namespace jf = json_fields;
  std::string error;
  const jf::Source src("", error);
  const nlohmann::json& d = jf::object(j["dropout"], src, "dropout");
  if (!src.ok()) return error;
  for (const char* k : {"what", "reason", "count", "seq", "frame_id"}) (void)jf::member(d, src, "dropout", k);
  if (!src.ok()) return error;
  if (const std::string what = jf::string(d["what"], src, "dropout.what");
      src.ok() && what != "tick" && what != "frame")
    src.fail("dropout.what", "\"tick\" or \"frame\"", jf::describe(d["what"]));
  (void)jf::string(d["reason"], src, "dropout.reason");
  if (src.ok() && (!d["count"].is_number_unsigned() || d["count"].get<std::uint64_t>() == 0))
    src.fail("dropout.count", "a positive integer", jf::describe(d["count"]));
  for (const char* k : {"seq", "frame_id"}) {
    const auto& a = d[k];
    if (src.ok() &&
        (!a.is_array() || a.size() != 2 || !a[0].is_number_integer() || !a[1].is_number_integer()))
      src.fail(std::string("dropout.") + k, "[first, last] integers", jf::describe(a));
  }
  return error;
}

/// Validates a tick line against the schema (docs/logging.md); empty string when valid.
inline std::string validate_tick_json(const nlohmann::json& j) {
  namespace jf = json_fields;
  using log_json_detail::check_command;
  using log_json_detail::required;
  std::string error;
  const jf::Source src("", error);
  if (!j.is_object()) {
    src.fail("<root>", "a JSON object", jf::describe(j));
    return error;
  }
  for (const char* k : {"t", "frame_id", "detections", "gate_cam_m", "telemetry", "cmd", "state"})
    (void)required(j, src, "", k);
  if (!src.ok()) return error;
  (void)jf::number_or_null(j["t"], src, "t");
  (void)jf::integer64(j["frame_id"], src, "frame_id");
  const auto& dets = jf::array(j["detections"], src, "detections");
  if (!src.ok()) return error;
  for (std::size_t i = 0; i < dets.size() && src.ok(); ++i) {
    const std::string f = jf::index("detections", i);
    const auto& d = jf::object(dets[i], src, f);
    if (!src.ok()) break;
    for (const char* k : {"bbox", "conf", "kp"}) (void)required(d, src, f, k);
    if (!src.ok()) break;
    (void)jf::numbers_or_null<4>(d["bbox"], src, f + ".bbox");
    (void)jf::number_or_null(d["conf"], src, f + ".conf");
    const auto& kp = d["kp"];
    if (!kp.is_array() || (kp.size() != 0 && kp.size() != 8)) {
      src.fail(f + ".kp", "[] or 8 numbers (TL TR BR BL, normalised)", jf::describe(kp));
    } else if (kp.size() == 8) {
      (void)jf::numbers_or_null<8>(kp, src, f + ".kp");
    }
  }
  if (!src.ok()) return error;
  if (!j["gate_cam_m"].is_null()) (void)jf::numbers_or_null<3>(j["gate_cam_m"], src, "gate_cam_m");
  const auto& tel = jf::object(j["telemetry"], src, "telemetry");
  if (!src.ok()) return error;
  for (const char* k : {"q", "omega", "accel"}) (void)required(tel, src, "telemetry", k);
  if (!src.ok()) return error;
  if (!tel["q"].is_null()) (void)jf::numbers_or_null<4>(tel["q"], src, "telemetry.q");  // null: no attitude
  (void)jf::numbers_or_null<3>(tel["omega"], src, "telemetry.omega");
  (void)jf::numbers_or_null<3>(tel["accel"], src, "telemetry.accel");
  for (const char* k : {"p_ned", "v_ned"}) {
    if (tel.contains(k)) (void)jf::numbers_or_null<3>(tel[k], src, std::string("telemetry.") + k);
  }
  check_command(j["cmd"], src, "cmd");
  if (src.ok() && (!j["state"].is_string() || !race_state_from_string(j["state"].get<std::string>())))
    src.fail("state", "one of IDLE SEEK APPROACH TRANSIT RECOVER DONE", jf::describe(j["state"]));
  // Extensions: optional, but typed when present.
  if (j.contains("seq")) (void)jf::unsigned_integer(j["seq"], src, "seq");
  if (j.contains("cmd_raw")) check_command(j["cmd_raw"], src, "cmd_raw");
  if (j.contains("latency_ms") && src.ok()) {
    const auto& lat = jf::object(j["latency_ms"], src, "latency_ms");
    if (lat.is_object()) {
      for (auto it = lat.begin(); it != lat.end(); ++it)
        (void)jf::number_or_null(it.value(), src, "latency_ms." + it.key());
    }
  }
  if (j.contains("fused") && src.ok()) {
    const auto& f = jf::object(j["fused"], src, "fused");
    if (f.is_object()) {
      (void)jf::boolean(required(f, src, "fused", "valid"), src, "fused.valid");
      if (f.contains("p_body_m")) (void)jf::numbers_or_null<3>(f["p_body_m"], src, "fused.p_body_m");
    }
  }
  if (j.contains("frame") && !j["frame"].is_null() && !j["frame"].is_string())
    src.fail("frame", "a relative path or null", jf::describe(j["frame"]));
  if (j.contains("frame") && j["frame"].is_null() && j.contains("frame_error"))
    (void)jf::string(j["frame_error"], src, "frame_error");
  if (j.contains("gates_passed")) (void)jf::integer64(j["gates_passed"], src, "gates_passed");
  return error;
}

// ---------------------------------------------------------------------------------------------
// Parsing back (round trip, replay). Expects a line that validate_tick_json accepted; a null (or,
// in a line that was not validated, a mistyped) number reads as NaN.

namespace log_json_detail {

/// Reads what validate_tick_json checked; records nothing anyone reads (the line is valid).
struct Lenient {
  std::string ignored;
  jf::Source src{"", ignored};
};
inline double num(const nlohmann::json& v) {
  Lenient l;
  return jf::number_or_null(v, l.src, "");
}
inline Eigen::Vector3d vec3_from(const nlohmann::json& a) {
  Lenient l;
  const auto v = jf::numbers_or_null<3>(a, l.src, "");
  return {v[0], v[1], v[2]};
}
inline Eigen::Quaterniond quat_from(const nlohmann::json& a) {
  Lenient l;
  const auto v = jf::numbers_or_null<4>(a, l.src, "");
  return {v[0], v[1], v[2], v[3]};
}
inline Command command_from(const nlohmann::json& c) {
  Command cmd;
  cmd.throttle = num(c["throttle"]);
  cmd.roll = num(c["roll"]);
  cmd.pitch = num(c["pitch"]);
  cmd.yaw = num(c["yaw"]);
  return cmd;
}

}  // namespace log_json_detail

/// The telemetry a line recorded (the seed's q, omega, accel and the optional extensions).
inline Telemetry telemetry_from_json(const nlohmann::json& line) {
  using namespace log_json_detail;
  const auto& tel = line.at("telemetry");
  Telemetry t;
  t.t_s = num(line.at("t"));
  if (!tel.at("q").is_null()) t.q_wb = quat_from(tel.at("q"));
  t.omega_frd_radps = vec3_from(tel.at("omega"));
  t.accel_frd_mps2 = vec3_from(tel.at("accel"));
  if (tel.contains("p_ned")) t.p_world_ned_m = vec3_from(tel["p_ned"]);
  if (tel.contains("v_ned")) t.v_world_ned_mps = vec3_from(tel["v_ned"]);
  if (tel.contains("altitude_m") && tel["altitude_m"].is_number())
    t.altitude_m = tel["altitude_m"].get<double>();
  t.collision = tel.contains("collision") && tel["collision"].is_boolean() && tel["collision"].get<bool>();
  return t;
}

inline Command command_from_json(const nlohmann::json& line, const char* key = "cmd") {
  Command c = log_json_detail::command_from(line.at(key));
  if (line.contains("mode") && line["mode"] == "rate") c.mode = CommandMode::rate;
  return c;
}

/// Rebuilds the TickRecord fields that a line carries (what the log keeps of a tick). Corners come
/// back in pixels from the normalised kp; fields the line does not carry keep their defaults.
inline TickRecord tick_from_json(const nlohmann::json& j, int image_width_px = 640,
                                 int image_height_px = 360) {
  using namespace log_json_detail;
  TickRecord rec;
  rec.t_s = num(j.at("t"));
  rec.frame_id = j.at("frame_id").get<std::int64_t>();
  rec.telemetry = telemetry_from_json(j);
  const auto& dets = j.at("detections");
  for (std::size_t i = 0; i < dets.size(); ++i) {
    const auto& d = dets[i];
    Detection det;
    const auto& b = d.at("bbox");
    det.bbox = {num(b[0]), num(b[1]), num(b[2]), num(b[3])};
    det.confidence = num(d.at("conf"));
    if (d.contains("gate_id")) det.gate_id = d["gate_id"].get<int>();
    if (d.contains("class_id")) det.class_id = d["class_id"].get<int>();
    rec.detections.push_back(det);
    const auto& kp = d.at("kp");
    if (kp.size() == 8) {
      GateCorners c;
      for (std::size_t k = 0; k < 4; ++k) {
        c.px[k] = {num(kp[2 * k]) * image_width_px, num(kp[2 * k + 1]) * image_height_px};
        c.visible[k] = true;
      }
      c.confidence = 1.0;
      rec.corners = c;
      rec.target_index = i;
    }
  }
  if (j.contains("target") && j["target"].is_number_unsigned())
    rec.target_index = j["target"].get<std::size_t>();
  if (!j.at("gate_cam_m").is_null()) rec.gate_cam_m = vec3_from(j["gate_cam_m"]);
  rec.command = command_from_json(j, "cmd");
  if (j.contains("cmd_raw")) {
    rec.command_raw = command_from(j["cmd_raw"]);
    rec.command_raw.mode = rec.command.mode;
  }
  rec.state = race_state_from_string(j.at("state").get<std::string>()).value_or(RaceState::idle);
  rec.transition.to = rec.state;
  if (j.contains("seq")) rec.sequence = j["seq"].get<std::uint64_t>();
  if (j.contains("pnp") && j["pnp"].is_object()) {
    GatePose p;
    p.p_cam_gate_m = vec3_from(j["pnp"].at("p_cam_m"));
    p.R_cam_gate = quat_from(j["pnp"].at("q_cam_gate")).normalized().toRotationMatrix();
    p.reprojection_error_px = num(j["pnp"].value("reproj_px", nlohmann::json(0.0)));
    p.t_s = rec.t_s;
    rec.pnp_pose = p;
  }
  if (j.contains("depth_refined")) rec.depth_refined = j["depth_refined"].get<bool>();
  if (j.contains("fused")) {
    const auto& f = j["fused"];
    rec.fused.valid = f.at("valid").get<bool>();
    if (f.contains("map_prior") && f["map_prior"].is_boolean()) rec.map_prior = f["map_prior"].get<bool>();
    if (f.contains("p_body_m")) rec.fused.p_body_gate_m = vec3_from(f["p_body_m"]);
    if (f.contains("closing_mps")) rec.fused.closing_rate_mps = num(f["closing_mps"]);
    if (f.contains("age_s")) rec.fused.age_s = num(f["age_s"]);
    rec.fused.t_s = rec.t_s;
  }
  if (j.contains("latency_ms")) {
    for (std::size_t s = 0; s < stage_count; ++s) {
      if (j["latency_ms"].contains(stage_names[s])) {
        rec.times.set(static_cast<Stage>(s), num(j["latency_ms"][stage_names[s]]) * 1e-3);
      }
    }
  }
  if (j.contains("gates_passed")) rec.transition.gates_passed = j["gates_passed"].get<int>();
  if (j.contains("gate_passed")) rec.transition.gate_passed = j["gate_passed"].get<bool>();
  return rec;
}

}  // namespace racetick
