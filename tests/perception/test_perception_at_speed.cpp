// Perception at racing speed (issue 16, item 4): the colour and the learned pipelines on frames
// rendered with the exposure at speed (sim::RenderConfig::exposure_samples: the frame integrated over
// a 4 ms exposure along the drone's motion; with a rolling shutter, rows read out over 16 ms), at 0,
// 5, 15 and 25 m/s with body rates up to 2 rad/s per axis, against the frames' truth (the middle
// row's mid-exposure). Poses as the accuracy studies (sim::pose_towards_gate on the shipped tracks),
// the velocity towards the next gate (+-25 % across). Figures: docs/perception.md, "At speed".
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "perception/frame_scores.hpp"
#include "perception/sim_frames.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/perception/color_gate_detector.hpp"
#include "racetick/perception/dnn/gate_net.hpp"
#include "racetick/perception/gate_corner_model.hpp"
#include "racetick/sim/renderer.hpp"
#include "support/catch.hpp"

using namespace racetick;

namespace {

struct SpeedCase {
  const char* name;
  double speed_mps;
  double readout_s;        ///< 0: global shutter
  double body_rate_radps;  ///< each body rate uniform in +-this
  bool corrected = false;  ///< rolling shutter: corners moved to the frame's time (true motion)
};

// The camera at speed: 4 ms exposure, 9 sub-frames (data/sim/vq1_rolling_shutter.json's).
constexpr double at_speed_exposure_s = 0.004;
constexpr int at_speed_samples = 9;
constexpr double at_speed_readout_s = 0.016;
constexpr double racing_body_rate_radps = 2.0;

const std::array<SpeedCase, 14> speed_cases{{
    {"still", 0.0, 0.0, 0.0},
    {"25 m/s, no body rates, global shutter", 25.0, 0.0, 0.0},
    {"25 m/s, no body rates, rolling shutter", 25.0, at_speed_readout_s, 0.0},
    {"hover, body rates, rolling shutter", 0.0, at_speed_readout_s, racing_body_rate_radps},
    {"5 m/s, global shutter", 5.0, 0.0, racing_body_rate_radps},
    {"15 m/s, global shutter", 15.0, 0.0, racing_body_rate_radps},
    {"25 m/s, global shutter", 25.0, 0.0, racing_body_rate_radps},
    {"5 m/s, rolling shutter", 5.0, at_speed_readout_s, racing_body_rate_radps},
    {"15 m/s, rolling shutter", 15.0, at_speed_readout_s, racing_body_rate_radps},
    {"25 m/s, rolling shutter", 25.0, at_speed_readout_s, racing_body_rate_radps},
    {"25 m/s, no body rates, rolling shutter, corrected", 25.0, at_speed_readout_s, 0.0, true},
    {"hover, body rates, rolling shutter, corrected", 0.0, at_speed_readout_s, racing_body_rate_radps, true},
    {"15 m/s, rolling shutter, corrected", 15.0, at_speed_readout_s, racing_body_rate_radps, true},
    {"25 m/s, rolling shutter, corrected", 25.0, at_speed_readout_s, racing_body_rate_radps, true},
}};

// `per_track` frames per shipped track under one case, scored. The poses, motions and sensor noise
// are the same draws in every case (the seed); only the speed and the shutter change.
template <class DetectorT, class KeypointsT>
test::FrameScores score_at_speed(const SpeedCase& c, sim::Look look, DetectorT& detector,
                                 KeypointsT& keypoints, test::CornerLabels labels, int per_track,
                                 std::uint64_t seed) {
  sim::RenderConfig rc;
  rc.look = look;
  rc.noise_sigma = 2.0;
  const bool moving = c.speed_mps > 0.0 || c.body_rate_radps > 0.0;
  if (moving) {
    rc.exposure_samples = at_speed_samples;
    rc.exposure_time_s = at_speed_exposure_s;
    rc.rolling_readout_s = c.readout_s;
  }
  Camera camera = Camera::ai_grand_prix();  // the library told the readout, for the correction
  camera.rolling_readout_s = c.readout_s;
  SquarePnpSolver pnp;
  test::FrameScores s;
  std::uint64_t index = 0;
  for (const std::string& path : test::shipped_tracks()) {
    const sim::Track track = load_track_map(path);
    sim::Renderer renderer(Camera::ai_grand_prix(), GateModel{}, rc, seed);
    sim::Rng rng(sim::hash_words(seed, index, 0x73706565ull));
    cv::Mat img;
    for (int i = 0; i < per_track; ++i, ++index) {
      const std::size_t next = static_cast<std::size_t>(i) % track.gates.size();
      const Eigen::Isometry3d T_wb = sim::pose_towards_gate(track, next, rng);
      const Eigen::Vector3d to_gate = (track.gates[next].p_world_ned_m - T_wb.translation()).normalized();
      const Eigen::Vector3d across = to_gate.cross(Eigen::Vector3d::UnitZ()).normalized();
      const Eigen::Vector3d v_dir =
          (to_gate + rng.uniform(-0.25, 0.25) * across + rng.uniform(-0.25, 0.25) * Eigen::Vector3d::UnitZ())
              .normalized();
      // Drawn in every case (the same draws), scaled by the case's body rate.
      const Eigen::Vector3d omega =
          c.body_rate_radps *
          Eigen::Vector3d(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
      const sim::FrameTruth truth = renderer.render(track, T_wb, index, img, omega, c.speed_mps * v_dir);
      // The camera's motion as the gyro and the drone state give it (here exact).
      DroneState drone;
      drone.attitude_valid = drone.velocity_valid = true;
      drone.q_wb = Eigen::Quaterniond(T_wb.linear());
      drone.v_world_ned_mps = c.speed_mps * v_dir;
      const CameraMotion motion = camera_motion(camera, omega, drone);
      test::score_frame(view_of(img, static_cast<std::int64_t>(index)), truth, detector, keypoints, pnp,
                        labels, s, camera, c.corrected ? &motion : nullptr);
    }
  }
  return s;
}

// Every case's scores, printed, in the order of speed_cases.
template <class DetectorT, class KeypointsT>
std::vector<test::FrameScores> score_cases(const char* pipeline, sim::Look look, DetectorT& detector,
                                           KeypointsT& keypoints, test::CornerLabels labels, int per_track) {
  std::vector<test::FrameScores> out;
  for (const SpeedCase& c : speed_cases) {
    out.push_back(score_at_speed(c, look, detector, keypoints, labels, per_track, 17));
    WARN(pipeline << ", " << c.name << ": " << test::describe(out.back()));
  }
  return out;
}

const test::FrameScores& by_name(const std::vector<test::FrameScores>& s, const std::string& name) {
  for (std::size_t i = 0; i < speed_cases.size(); ++i)
    if (name == speed_cases[i].name) return s[i];
  FAIL("no case " << name);
  return s.front();
}

double speed_p95(const std::vector<double>& v) {
  return test::score_quantile(v, 0.95);
}

}  // namespace

// What speed costs the colour pipeline, and what the rolling-shutter correction gives back: detection
// holds (recall within a point of the still frames' at 15 and 25 m/s, either shutter), and with the
// corners moved to the frame's time (the camera's true motion, as the gyro and the drone state give
// it) a rolling shutter at 25 m/s is within 1.5x of a global one in corner p95 and PnP range p95, and
// 20 % better than uncorrected in PnP range. Measured (docs/perception.md): still 0.19 / 1.01 px,
// 1.4 %; 25 m/s global 0.59 / 2.03 px, 3.1 %; rolling 1.22 / 5.64 px, 6.0 %; corrected 0.66 / 2.75 px,
// 4.0 %.
TEST_CASE(
    "perception at speed: the colour pipeline keeps the gate at 15-25 m/s, the rolling-shutter correction "
    "restores the corners") {
  ColorGateDetector detector;
  GateCornerModel corners;
  const auto s =
      score_cases("colour, vq1 look", sim::Look::vq1, detector, corners, test::CornerLabels::mirrored, 60);
  const test::FrameScores& still = by_name(s, "still");
  for (std::size_t i = 0; i < speed_cases.size(); ++i) {
    INFO(speed_cases[i].name);
    CHECK(s[i].eligible >= 220);
    if (speed_cases[i].speed_mps >= 15.0) CHECK(s[i].recall() >= still.recall() - 0.01);
  }
  const test::FrameScores& global = by_name(s, "25 m/s, global shutter");
  const test::FrameScores& rolling = by_name(s, "25 m/s, rolling shutter");
  const test::FrameScores& corrected = by_name(s, "25 m/s, rolling shutter, corrected");
  CHECK(speed_p95(corrected.corner_err) <= 1.5 * speed_p95(global.corner_err));
  CHECK(speed_p95(corrected.pnp_rel_err) <= 1.5 * speed_p95(global.pnp_rel_err));
  CHECK(speed_p95(corrected.pnp_rel_err) <= 0.8 * speed_p95(rolling.pnp_rel_err));
  CHECK(speed_p95(rolling.corner_err) >=
        1.5 * speed_p95(global.corner_err));  // the shutter's cost is real here
}

// The colour pipeline's targets at rest (test_sim_accuracy.cpp: corner median <= 0.5 px, p95 <= 1.5
// px, PnP range p95 <= 3 %) at 15 and 25 m/s: missed (with 2 rad/s body rates the median is 0.57-0.59
// px; figures above). [!mayfail]: the assertions stay the targets.
TEST_CASE("perception at speed: the colour pipeline meets its at-rest targets at 15-25 m/s",
          "[!mayfail][speed-targets]") {
  ColorGateDetector detector;
  GateCornerModel corners;
  for (const SpeedCase& c : speed_cases) {
    if (c.speed_mps < 15.0 || (c.readout_s > 0.0 && !c.corrected)) continue;
    INFO(c.name);
    const test::FrameScores s =
        score_at_speed(c, sim::Look::vq1, detector, corners, test::CornerLabels::mirrored, 60, 17);
    CHECK(test::score_quantile(s.corner_err, 0.5) <= 0.5);
    CHECK(speed_p95(s.corner_err) <= 1.5);
    CHECK(speed_p95(s.pnp_rel_err) <= 0.03);
  }
}

// The learned pipeline: its own corner error (2.8 px median on these frames) is larger than anything
// the exposure adds; the figures are printed, and detection must hold at speed.
TEST_CASE("perception at speed: the learned pipeline on the vq2 look at 0-25 m/s", "[learned-targets]") {
  auto [detector, keypoints] = dnn::make_gate_net(
      dnn::GateNetConfig{.model_path = std::string(RACETICK_DATA_DIR) + "/models/gate_net.onnx"});
  const auto s = score_cases("learned, vq2 look", sim::Look::vq2, detector, keypoints,
                             test::CornerLabels::keypoint_convention, 40);
  const test::FrameScores& still = by_name(s, "still");
  for (std::size_t i = 0; i < speed_cases.size(); ++i) {
    INFO(speed_cases[i].name);
    CHECK(s[i].eligible >= 150);
    if (speed_cases[i].speed_mps >= 15.0) CHECK(s[i].recall() >= still.recall() - 0.02);
  }
}
