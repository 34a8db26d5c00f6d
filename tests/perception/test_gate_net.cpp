// The learned gate perception (perception/dnn/gate_net.hpp): the adapter's decode path on a constant
// ONNX model (boxes, NMS, the corners of the target from the detector's forward pass), and the shipped
// model (data/models/gate_net.onnx) on vq2-look frames it never saw (random held-out tracks and other
// renderer seeds), against the targets. Figures and the commands: docs/perception.md.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "perception/frame_scores.hpp"
#include "perception/sim_frames.hpp"
#include "racetick/estimation/eskf_config.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/io/config_json.hpp"
#include "racetick/perception/detail/corner_order.hpp"
#include "racetick/perception/dnn/gate_net.hpp"
#include "racetick/sim/gate_dataset.hpp"
#include "racetick/sim/renderer.hpp"
#include "support/catch.hpp"
#include "support/onnx_writer.hpp"

using namespace racetick;

namespace {

// A 320x192 GateNet-layout model [1, rows, N] whose output is `rows` (17 rows of N anchors each).
std::string write_gate_net_model(const std::string& name, const std::vector<std::vector<float>>& rows) {
  const std::string path = std::string(RACETICK_TEST_OUTPUT_DIR) + "/" + name;
  std::vector<float> flat;
  for (const auto& r : rows) flat.insert(flat.end(), r.begin(), r.end());
  test::onnx::write_file(path, test::onnx::constant_output_model(
                                   192, 320,
                                   {1, static_cast<std::int64_t>(rows.size()),
                                    static_cast<std::int64_t>(rows.empty() ? 0 : rows.front().size())},
                                   flat));
  return path;
}

// The shipped model, or the one RACETICK_GATE_NET_MODEL names (to score a model of one's own on
// the same frames: docs/perception.md).
std::string gate_net_model_path() {
  const char* env = std::getenv("RACETICK_GATE_NET_MODEL");
  return env != nullptr && *env != '\0' ? std::string(env)
                                        : std::string(RACETICK_DATA_DIR) + "/models/gate_net.onnx";
}

// The detector's thresholds for the held-out scoring: GateNetConfig's defaults, or
// RACETICK_GATE_NET_CONFIDENCE / RACETICK_GATE_NET_MIN_BOX (to measure an operating point chosen on the
// validation set below, docs/perception.md "Operating points").
dnn::GateNetConfig held_out_thresholds() {
  dnn::GateNetConfig cfg;
  if (const char* c = std::getenv("RACETICK_GATE_NET_CONFIDENCE"); c != nullptr && *c != '\0')
    cfg.confidence_threshold = std::stof(c);
  if (const char* m = std::getenv("RACETICK_GATE_NET_MIN_BOX"); m != nullptr && *m != '\0')
    cfg.min_box_px = std::stod(m);
  if (const char* r = std::getenv("RACETICK_GATE_NET_DUPLICATE_RATIO"); r != nullptr && *r != '\0')
    cfg.duplicate_size_ratio = std::stod(r);
  return cfg;
}

using LearnedScores = test::FrameScores;

double gate_net_quantile(const std::vector<double>& v, double q) {
  return test::score_quantile(v, q);
}

// `per_track` frames on each track, vq2 look (12 distractors, lighting changes, noise 2), the
// colour study's poses (sim::pose_towards_gate), scored like test_sim_accuracy.cpp. With
// `extra_roll_rad`, each pose is rolled further about the body x axis by a uniform angle in that
// range (a racing drone banks 60-100 deg in a turn).
void score_gate_net(const std::vector<sim::Track>& tracks, int per_track, std::uint64_t seed, bool refine,
                    LearnedScores& s, double extra_roll_rad = 0.0, dnn::GateNetConfig cfg = {}) {
  cfg.model_path = gate_net_model_path();
  cfg.refine_corners = refine;
  auto [detector, keypoints] = dnn::make_gate_net(cfg);
  SquarePnpSolver pnp;
  sim::RenderConfig rc;
  rc.look = sim::Look::vq2;
  std::int64_t index = 0;
  for (const sim::Track& track : tracks) {
    sim::Renderer renderer(Camera::ai_grand_prix(), GateModel{}, rc, seed);
    sim::Rng rng(sim::hash_words(seed, static_cast<std::uint64_t>(index), 0x6c6e6574ull));
    cv::Mat img;
    for (int i = 0; i < per_track; ++i, ++index) {
      const std::size_t next = static_cast<std::size_t>(i) % track.gates.size();
      Eigen::Isometry3d T_wb = sim::pose_towards_gate(track, next, rng);
      if (extra_roll_rad > 0.0)
        T_wb = sim::rolled_about_body_x(T_wb, rng.uniform(-extra_roll_rad, extra_roll_rad));
      const sim::FrameTruth truth = renderer.render(track, T_wb, static_cast<std::uint64_t>(index), img);
      test::score_frame(view_of(img, index), truth, detector, keypoints, pnp,
                        test::CornerLabels::keypoint_convention, s);
    }
  }
}

}  // namespace

TEST_CASE("gate net layout: boxes in frame pixels, NMS, the target's corners from the same forward pass") {
  // 640x360 letterboxed into 320x192: scale 0.5, 6 px of padding above and below.
  // Anchors: 0 a gate (box 40x40 net px at (160, 96)), 1 its duplicate, 2 below the threshold.
  const std::vector<std::vector<float>> rows{
      {160, 161, 60},     {96, 97, 40},   {40, 40, 20},       {40, 40, 20},
      {0.9f, 0.8f, 0.1f}, {140, 141, 50}, {76, 77, 30},       {0.9f, 0.9f, 0.9f},  // TL
      {180, 181, 70},     {76, 77, 30},   {0.9f, 0.9f, 0.9f},                      // TR
      {180, 181, 70},     {116, 117, 50}, {0.2f, 0.9f, 0.9f},                      // BR: not visible
      {140, 141, 50},     {116, 117, 50}, {0.9f, 0.9f, 0.9f}};                     // BL
  auto [detector, keypoints] =
      dnn::make_gate_net({.model_path = write_gate_net_model("gate_net_const.onnx", rows)});
  const cv::Mat img(360, 640, CV_8UC3, cv::Scalar(60, 90, 120));
  const ImageView view = view_of(img, 7);
  const Detections d = detector.detect(view);
  REQUIRE(d.size() == 1);
  CHECK(d[0].bbox.cx == Approx(320.0 / 640.0).margin(1e-6));
  CHECK(d[0].bbox.cy == Approx(180.0 / 360.0).margin(1e-6));
  CHECK(d[0].bbox.w == Approx(80.0 / 640.0).margin(1e-6));
  CHECK(d[0].bbox.h == Approx(80.0 / 360.0).margin(1e-6));
  CHECK(d[0].confidence == Approx(0.9).margin(1e-6));
  const auto c = keypoints.locate(view, d[0]);
  REQUIRE(c);
  CHECK(detector.net().forward_count() == 1);  // the detector's pass reused
  CHECK(c->px[0].x() == Approx(280.0).margin(1e-4));
  CHECK(c->px[0].y() == Approx(140.0).margin(1e-4));
  CHECK(c->px[2].x() == Approx(360.0).margin(1e-4));
  CHECK(c->px[2].y() == Approx(220.0).margin(1e-4));
  CHECK(c->visible[0]);
  CHECK_FALSE(c->visible[2]);
  CHECK_FALSE(c->complete());
  // Another frame: the keypoint stage runs the net itself.
  CHECK(keypoints.locate(view_of(img, 8), d[0]));
  CHECK(detector.net().forward_count() == 2);
  // No candidate on a box elsewhere.
  Detection elsewhere = d[0];
  elsewhere.bbox.cx = 0.1;
  CHECK_FALSE(keypoints.locate(view_of(img, 8), elsewhere));
  // min_box_px drops boxes by their longer side in frame pixels (this one is 80 x 80).
  for (const auto& [min_box_px, expected] :
       {std::pair{79.0, std::size_t{1}}, std::pair{81.0, std::size_t{0}}}) {
    auto [small_cut, unused] = dnn::make_gate_net(
        {.model_path = write_gate_net_model("gate_net_const.onnx", rows), .min_box_px = min_box_px});
    CHECK(small_cut.detect(view_of(img, 9)).size() == expected);
  }
}

TEST_CASE("gate net layout: duplicate_size_ratio drops overlapping boxes of a similar size only") {
  // Net-pixel boxes (frame = 2 x net, 6 px padding): A 40x40 at (160, 96), conf 0.9; B the same size
  // 25 px to its right (IoU 0.23: NMS keeps it), 0.8; C 16x16 inside A (2.5x smaller), 0.7; D 40x40
  // apart from all, 0.6.
  const std::vector<float> cx{160, 185, 160, 260}, cy{96, 96, 96, 96}, side{40, 40, 16, 40},
      conf{0.9f, 0.8f, 0.7f, 0.6f};
  std::vector<std::vector<float>> rows{cx, cy, side, side, conf};
  for (int k = 0; k < 4; ++k) rows.insert(rows.end(), {cx, cy, std::vector<float>(4, 0.9f)});
  const std::string path = write_gate_net_model("gate_net_duplicates.onnx", rows);
  const cv::Mat img(360, 640, CV_8UC3, cv::Scalar(60, 90, 120));
  const auto confidences = [&](double ratio) {
    auto [detector, unused] = dnn::make_gate_net({.model_path = path, .duplicate_size_ratio = ratio});
    std::vector<float> c;
    for (const Detection& d : detector.detect(view_of(img, 1))) c.push_back(static_cast<float>(d.confidence));
    return c;
  };
  CHECK(confidences(0.0) == std::vector<float>{0.9f, 0.8f, 0.7f, 0.6f});  // off: what NMS keeps
  CHECK(confidences(1.5) == std::vector<float>{0.9f, 0.7f, 0.6f});        // B is A's duplicate
  CHECK(confidences(3.0) == std::vector<float>{0.9f, 0.6f});              // C within 3x of A too
}

TEST_CASE("gate net layout: a model of another layout is rejected at load time") {
  const std::vector<std::vector<float>> five(5, std::vector<float>{1.0f, 2.0f, 3.0f});
  const std::string path = write_gate_net_model("gate_net_detect_layout.onnx", five);
  try {
    dnn::GateNet net({.model_path = path});
    FAIL("a [1, 5, N] model loaded as a GateNet");
  } catch (const std::runtime_error& e) {
    CHECK_THAT(e.what(), Catch::Matchers::Contains("[1, 5, 3]") && Catch::Matchers::Contains("[1, 17, N]"));
  }
}

namespace {

// The held-out set: 4 random tracks the model never saw and split_s, 30 frames each, renderer seed
// 4242; the targets asserted on it, with `extra_roll_rad` as in score_gate_net.
void check_learned_targets(const char* what, double extra_roll_rad) {
  std::vector<sim::Track> tracks;
  for (std::uint64_t k = 0; k < 4; ++k)
    tracks.push_back(sim::random_track(sim::hash_words(0x686f6c64ull, k)));
  tracks.push_back(load_track_map(std::string(RACETICK_DATA_DIR) + "/tracks/split_s.json"));
  LearnedScores raw;
  const dnn::GateNetConfig thresholds = held_out_thresholds();
  WARN(what << ": confidence threshold " << thresholds.confidence_threshold << ", min box "
            << thresholds.min_box_px << " px, duplicate size ratio " << thresholds.duplicate_size_ratio);
  score_gate_net(tracks, 30, 4242, false, raw, extra_roll_rad, thresholds);
  WARN(what << ", network corners (no edge refinement): corner median "
            << gate_net_quantile(raw.corner_err, 0.5) << " px, p95 "
            << gate_net_quantile(raw.corner_err, 0.95) << " px, PnP range error p95 "
            << gate_net_quantile(raw.pnp_rel_err, 0.95));
  LearnedScores s;
  score_gate_net(tracks, 30, 4242, true, s, extra_roll_rad, thresholds);
  const double recall = s.eligible ? static_cast<double>(s.found) / s.eligible : 0.0;
  const double precision = s.detections ? 1.0 - static_cast<double>(s.false_dets) / s.detections : 0.0;
  const double med = gate_net_quantile(s.corner_err, 0.5), p95 = gate_net_quantile(s.corner_err, 0.95);
  const double pnp95 = gate_net_quantile(s.pnp_rel_err, 0.95);
  WARN(what << ": recall " << recall << " (" << s.found << "/" << s.eligible << "), precision " << precision
            << " (" << s.false_dets << " false of " << s.detections << "), corner median " << med
            << " px, p95 " << p95 << " px, corners missing " << s.corners_missing << ", PnP range error p95 "
            << pnp95);
  WARN(what << ": square PnP error, 68th percentiles (about one sigma): camera x / y "
            << gate_net_quantile(s.lateral_per_m, 0.68) << " m per m of range, camera z "
            << gate_net_quantile(s.depth_per_m, 0.68) << " m per m, gate plane normal "
            << gate_net_quantile(s.normal_err_rad, 0.68) * 180.0 / std::numbers::pi << " deg (p95 "
            << gate_net_quantile(s.normal_err_rad, 0.95) * 180.0 / std::numbers::pi << ")");
  CHECK(s.eligible >= 100);
  CHECK(recall >= 0.95);
  CHECK(precision >= 0.98);
  CHECK(med <= 1.0);
  CHECK(p95 <= 3.0);
  CHECK(pnp95 <= 0.05);
}

}  // namespace

// The targets on frames the model never saw. Tagged [!mayfail][learned-targets] while the
// shipped model misses some of them (docs/perception.md has the figures): the assertions stay the
// targets.
TEST_CASE("learned gate net: held-out vq2 frames meet the issue's accuracy targets",
          "[!mayfail][learned-targets]") {
  check_learned_targets("learned (150 held-out vq2 frames)", 0.0);
}

// The same frames banked as a racing drone banks in a turn (up to 100 deg more roll): the corners'
// labels then are not the gate frame's, and a model trained on level views alone misses them.
TEST_CASE("learned gate net: held-out vq2 frames at racing attitudes meet the issue's accuracy targets",
          "[!mayfail][learned-targets]") {
  check_learned_targets("learned (150 held-out vq2 frames, rolled up to 100 deg)",
                        100.0 * std::numbers::pi / 180.0);
}

namespace {

// Close to a gate (0.8-6 m: the last 10-35 % of each leg), where its frame's inner side faces show as
// bands tens of pixels wide: the target gate's corners and square PnP pose on 8 random tracks the model
// never saw, renderer seed 99, vq2 look, with the refinement `cfg` configures.
struct CloseRangeScores {
  int scored = 0;
  std::vector<double> corner_px, depth_m, lateral_m, normal_deg;
};

CloseRangeScores score_close_range(dnn::GateNetConfig cfg) {
  cfg.model_path = gate_net_model_path();
  auto [detector, keypoints] = dnn::make_gate_net(cfg);
  SquarePnpSolver pnp;
  sim::RenderConfig rc;
  rc.look = sim::Look::vq2;
  sim::PoseSpread spread;
  spread.along_min = 0.65;
  spread.along_max = 0.9;
  spread.across_m = 0.5;
  spread.vertical_m = 0.4;
  constexpr std::uint64_t seed = 99;
  CloseRangeScores s;
  std::int64_t index = 0;
  cv::Mat img;
  for (std::uint64_t k = 0; k < 8; ++k) {
    const sim::Track track = sim::random_track(sim::hash_words(0x636c6f73ull, k));
    sim::Renderer renderer(Camera::ai_grand_prix(), GateModel{}, rc, seed);
    sim::Rng rng(sim::hash_words(seed, static_cast<std::uint64_t>(index), 0x6c6e6574ull));
    for (int i = 0; i < 40; ++i, ++index) {
      const std::size_t next = static_cast<std::size_t>(i) % track.gates.size();
      const sim::FrameTruth truth = renderer.render(track, sim::pose_towards_gate(track, next, rng, spread),
                                                    static_cast<std::uint64_t>(index), img);
      const ImageView view = view_of(img, index);
      const Detections d = detector.detect(view);
      for (const sim::GateTruth& g : truth.gates) {
        if (g.gate_id != track.gates[next].id || !g.fully_visible) continue;
        const Detection* best = test::best_match(d, g);
        if (best == nullptr) continue;
        const std::optional<GateCorners> c = keypoints.locate(view, *best);
        if (!c || !c->complete()) continue;
        const std::optional<GatePose> none;
        const auto pose = pnp.solve(PoseQuery{*c, Camera::ai_grand_prix(), GateModel{}, none, 0.0});
        if (!pose) continue;
        ++s.scored;
        const auto truth_px = test::keypoint_convention_corners(g);
        for (std::size_t q = 0; q < corner_count; ++q) s.corner_px.push_back((c->px[q] - truth_px[q]).norm());
        const Eigen::Vector3d e = pose->p_cam_gate_m - g.p_cam_gate_m;
        s.depth_m.push_back(std::abs(e.z()));
        s.lateral_m.push_back(std::hypot(e.x(), e.y()));
        const double cos_n = std::abs(pose->R_cam_gate.col(2).dot(g.R_cam_gate.col(2)));
        s.normal_deg.push_back(std::acos(std::min(1.0, cos_n)) * 180.0 / std::numbers::pi);
      }
    }
  }
  return s;
}

std::string describe_close(const CloseRangeScores& s) {
  std::ostringstream o;
  o << s.scored << " gates: corner median " << gate_net_quantile(s.corner_px, 0.5) << " px (p95 "
    << gate_net_quantile(s.corner_px, 0.95) << "), depth error median " << gate_net_quantile(s.depth_m, 0.5)
    << " m (p95 " << gate_net_quantile(s.depth_m, 0.95) << "), lateral "
    << gate_net_quantile(s.lateral_m, 0.5) << " m (p95 " << gate_net_quantile(s.lateral_m, 0.95)
    << "), plane normal " << gate_net_quantile(s.normal_deg, 0.5) << " deg (p95 "
    << gate_net_quantile(s.normal_deg, 0.95) << ")";
  return o.str();
}

}  // namespace

// The corner refinement where the fixes matter most, the last metres before a gate: the front face's
// inner edges moved onto the frame's mid-plane (the shipped GateNetConfig) against the strongest edge
// near each side with no parallax correction (the refinement before 2026-12-25), which takes either
// edge of a seen side face's band, whichever contrasts more. Figures: docs/perception.md.
TEST_CASE("learned gate net: close to a gate the front-face refinement puts the corners on the mid-plane") {
  const CloseRangeScores shipped = score_close_range({});
  const CloseRangeScores strongest = score_close_range(dnn::with_strongest_edge_refinement({}));
  WARN("close range, front face + mid-plane (shipped): " << describe_close(shipped));
  WARN("close range, strongest edge, no parallax correction: " << describe_close(strongest));
  CHECK(shipped.scored >= 200);
  CHECK(gate_net_quantile(shipped.corner_px, 0.5) <= 1.5);
  CHECK(gate_net_quantile(shipped.depth_m, 0.5) <= 0.02);
  CHECK(gate_net_quantile(shipped.lateral_m, 0.5) <= 0.02);
  CHECK(gate_net_quantile(shipped.normal_deg, 0.5) <= 5.0);
  CHECK(gate_net_quantile(shipped.corner_px, 0.5) < 0.5 * gate_net_quantile(strongest.corner_px, 0.5));
  CHECK(gate_net_quantile(shipped.depth_m, 0.5) < 0.5 * gate_net_quantile(strongest.depth_m, 0.5));
}

// The shipped model's estimator sidecar (race_sim loads MODEL.eskf.json beside MODEL.onnx for a
// VQ2-telemetry run): EskfConfig fields, strictly read, wider gate-fix noise than the colour
// pipeline's defaults (docs/estimation.md, "The gate-fix noise is the perception's").
TEST_CASE("gate net: the shipped model's estimator sidecar is EskfConfig fields with its wider fix noise") {
  const std::string path = std::string(RACETICK_DATA_DIR) + "/models/gate_net.eskf.json";
  EskfConfig learned;
  config_from_json(json_fields::load_file(path), path, "", learned, /*strict=*/true);
  const EskfConfig colour;
  CHECK(learned.fix.lateral_sigma_per_m > colour.fix.lateral_sigma_per_m);
  CHECK(learned.fix.depth_sigma_per_m > colour.fix.depth_sigma_per_m);
  CHECK(learned.fix.rotation_sigma_rad > colour.fix.rotation_sigma_rad);
  CHECK(learned.fix.rotation_sigma_per_m > colour.fix.rotation_sigma_per_m);
  CHECK(learned.fix_gate_chi2 == colour.fix_gate_chi2);  // only the noise model differs
}

// Opt-in study: what the detector's two thresholds and the duplicate drop buy on a validation set (4
// other random tracks and height_turns, renderer seed 777, level and banked views), to choose an
// operating point before it is measured once on the held-out set above.
// `test_perception '[gate-net-operating-points]' -s` (~20 min).
TEST_CASE("learned gate net: operating points on the validation set", "[.][gate-net-operating-points]") {
  std::vector<sim::Track> tracks;
  for (std::uint64_t k = 0; k < 4; ++k)
    tracks.push_back(sim::random_track(sim::hash_words(0x76616c69ull, k)));
  tracks.push_back(load_track_map(std::string(RACETICK_DATA_DIR) + "/tracks/height_turns.json"));
  for (const double duplicate_ratio : {0.0, 1.5}) {
    for (const float confidence : {0.4f, 0.5f, 0.55f, 0.58f, 0.6f, 0.65f, 0.7f}) {
      for (const double min_box : {0.0, 16.0, 20.0, 24.0}) {
        dnn::GateNetConfig cfg;
        cfg.confidence_threshold = confidence;
        cfg.min_box_px = min_box;
        cfg.duplicate_size_ratio = duplicate_ratio;
        LearnedScores level, banked;
        score_gate_net(tracks, 30, 777, true, level, 0.0, cfg);
        score_gate_net(tracks, 30, 777, true, banked, 100.0 * std::numbers::pi / 180.0, cfg);
        WARN("duplicate ratio " << duplicate_ratio << ", confidence " << confidence << ", min box " << min_box
                                << " px: level " << test::describe(level) << "; banked "
                                << test::describe(banked));
      }
    }
  }
}
