// Scripted stand-ins for the five stages, for testing RaceTick's orchestration without perception.
// Each records its calls in a shared CallLog so tests can check the tick's order.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "racetick/racetick.hpp"

namespace racetick::test {

struct CallLog {
  std::vector<std::string> calls;
  void add(const char* c) { calls.emplace_back(c); }
  void clear() { calls.clear(); }
};

/// What the scripted world shows this frame.
struct Script {
  bool gate_visible = false;
  Eigen::Vector3d p_cam_gate_m{0.0, 0.0, 10.0};
  double confidence = 0.9;
  Command controller_command{0.5, 0.1, -0.2, 0.0, CommandMode::angle};
};

struct FakeDetector {
  CallLog* log = nullptr;
  const Script* script = nullptr;
  /// The opening's box where the scripted gate projects in the default camera (so that the
  /// selector's size and position checks against the fused track agree with the script).
  [[nodiscard]] BBoxNorm box() const noexcept {
    const Camera cam = Camera::ai_grand_prix();
    const Eigen::Vector3d& p = script->p_cam_gate_m;
    if (!(p.z() > 0.1)) return {0.5, 0.5, 0.2, 0.2};
    const Eigen::Vector2d px = cam.project_pinhole(p);
    const double side_px = cam.intrinsics.fx_px * 1.5 / p.z();
    return {px.x() / cam.intrinsics.width_px, px.y() / cam.intrinsics.height_px,
            side_px / cam.intrinsics.width_px, side_px / cam.intrinsics.height_px};
  }
  Detections detect(const ImageView&) noexcept {
    log->add("detect");
    Detections d;
    if (script->gate_visible) d.push_back(Detection{box(), script->confidence, 0, -1});
    return d;
  }
};

struct FakeKeypoints {
  CallLog* log = nullptr;
  std::optional<GateCorners> locate(const ImageView&, const Detection&) noexcept {
    log->add("locate");
    GateCorners c;
    c.visible = {true, true, true, true};
    c.confidence = 1.0;
    return c;
  }
};

struct FakeSolver {
  CallLog* log = nullptr;
  const Script* script = nullptr;
  std::optional<GatePose> solve(const PoseQuery& q) noexcept {
    log->add("solve");
    GatePose p;
    p.p_cam_gate_m = script->p_cam_gate_m;
    p.t_s = q.t_s;
    return p;
  }
};

/// Passes the vision position straight through (in body frame); counts IMU samples.
struct FakeFuser {
  CallLog* log = nullptr;
  int imu_samples = 0;
  int resets = 0;
  FusedGate last{};
  void propagate(const ImuSample&) noexcept { ++imu_samples; }
  void vision_update(const VisionMeasurement& m) noexcept {
    log->add("vision_update");
    last.valid = true;
    last.p_body_gate_m = m.T_body_cam * m.pose_cam.p_cam_gate_m;
    last.t_s = m.t_s;
  }
  FusedGate estimate(double) const noexcept { return last; }
  void reset() noexcept {
    ++resets;
    last = FusedGate{};
  }
};

struct FakeController {
  CallLog* log = nullptr;
  const Script* script = nullptr;
  int resets = 0;
  Command compute(const ControlInput&) noexcept {
    log->add("compute");
    return script->controller_command;
  }
  void reset() noexcept { ++resets; }
};

struct FakeRefiner {
  CallLog* log = nullptr;
  std::optional<Eigen::Vector3d> refined{};
  void observe(const DepthObservation&) noexcept { log->add("observe"); }
  bool has_estimate() const noexcept { return refined.has_value(); }
  Eigen::Vector3d estimate() const noexcept { return refined.value_or(Eigen::Vector3d::Zero()); }
  void reset() noexcept {}
};

struct RecordingLogger {
  CallLog* log = nullptr;
  std::vector<TickRecord>* records = nullptr;
  bool submit(const TickRecord& r, const ImageView&) noexcept {
    log->add("submit");
    records->push_back(r);  // tests only: a real logger must not allocate here
    return true;
  }
};

}  // namespace racetick::test
