#include <algorithm>
#include <limits>
#include "racetick/perception/target_selector.hpp"

#include "support/catch.hpp"

using namespace racetick;

namespace {
Detection det(double cx, double cy, double size, double conf = 0.9, int id = -1) {
  return Detection{{cx, cy, size, size * 16.0 / 9.0}, conf, 0, id};
}
}  // namespace

TEST_CASE("a new target is the most prominent candidate") {
  ContinuitySelector s;
  Detections d;
  d.push_back(det(0.2, 0.5, 0.05));
  d.push_back(det(0.7, 0.5, 0.2));
  d.push_back(det(0.5, 0.3, 0.1));
  const Camera cam;
  const FusedGate none;
  CHECK(s.select(d, SelectionContext{none, cam, 0, -1}) == std::optional<std::size_t>(1));
}

TEST_CASE("the target is kept across frames even when another gate grows larger") {
  ContinuitySelector s;
  const Camera cam;
  const FusedGate none;
  Detections d;
  d.push_back(det(0.3, 0.5, 0.15));
  d.push_back(det(0.8, 0.5, 0.05));
  REQUIRE(s.select(d, SelectionContext{none, cam, 0, -1}) == std::optional<std::size_t>(0));
  Detections next;
  next.push_back(det(0.8, 0.5, 0.3));    // other gate, now bigger
  next.push_back(det(0.32, 0.5, 0.16));  // our target, moved a little
  CHECK(s.select(next, SelectionContext{none, cam, 0, -1}) == std::optional<std::size_t>(1));
}

TEST_CASE("the fused prediction decides which candidate is the target") {
  ContinuitySelector s;
  const Camera cam;
  FusedGate fused;
  fused.valid = true;
  fused.p_body_gate_m = cam.T_body_cam * Eigen::Vector3d(2.0, 0.0, 10.0);  // right of centre
  const Eigen::Vector2d px = cam.project(cam.T_body_cam.inverse() * fused.p_body_gate_m);
  Detections d;
  d.push_back(det(0.5, 0.5, 0.08));
  d.push_back(det(px.x() / 640.0, px.y() / 360.0, 0.075));
  CHECK(s.select(d, SelectionContext{fused, cam, 0, -1}) == std::optional<std::size_t>(1));
}

TEST_CASE("the gate just passed is never re-targeted") {
  ContinuitySelector s;
  const Camera cam;
  const FusedGate none;
  s.on_gate_passed();
  Detections d;
  d.push_back(det(0.1, 0.5, 0.9));  // the passed gate's frame filling the view edge
  d.push_back(det(0.6, 0.4, 0.1));
  CHECK(s.select(d, SelectionContext{none, cam, 1, -1}) == std::optional<std::size_t>(1));
  Detections with_ids;
  with_ids.push_back(det(0.5, 0.5, 0.3, 0.9, 4));  // id of the passed gate
  with_ids.push_back(det(0.6, 0.4, 0.1, 0.9, 5));
  ContinuitySelector fresh;
  CHECK(fresh.select(with_ids, SelectionContext{none, cam, 1, 4}) == std::optional<std::size_t>(1));
}

TEST_CASE("with ids, the next gate in sequence is preferred over a bigger one") {
  ContinuitySelector s;
  const Camera cam;
  const FusedGate none;
  Detections d;
  d.push_back(det(0.5, 0.5, 0.3, 0.9, 7));
  d.push_back(det(0.6, 0.4, 0.1, 0.9, 3));
  CHECK(s.select(d, SelectionContext{none, cam, 3, 2}) == std::optional<std::size_t>(1));
}

TEST_CASE("low-confidence candidates are not targets") {
  ContinuitySelector s;
  const Camera cam;
  const FusedGate none;
  Detections d;
  d.push_back(det(0.5, 0.5, 0.3, 0.1));
  CHECK_FALSE(s.select(d, SelectionContext{none, cam, 0, -1}).has_value());
}

TEST_CASE("at the start, with ids, the first gate of the sequence is the target") {
  ContinuitySelector s;
  const Camera cam;
  const FusedGate none;
  Detections d;
  d.push_back(det(0.5, 0.5, 0.25, 0.9, 1));  // gate 1, nearer / bigger
  d.push_back(det(0.3, 0.5, 0.08, 0.9, 0));  // gate 0, the first to fly
  CHECK(s.select(d, SelectionContext{none, cam, 0, -1}) == std::optional<std::size_t>(1));
  CHECK(s.target_id() == 0);
}

TEST_CASE("with ids, the current target's id is kept even when another gate sits on the prediction") {
  ContinuitySelector s;
  const Camera cam;
  const FusedGate none;
  Detections first;
  first.push_back(det(0.4, 0.5, 0.1, 0.9, 2));
  REQUIRE(s.select(first, SelectionContext{none, cam, 2, 1}) == std::optional<std::size_t>(0));
  Detections next;
  next.push_back(det(0.41, 0.5, 0.1, 0.9, 5));  // where the target was
  next.push_back(det(0.7, 0.5, 0.1, 0.9, 2));   // the target, after a jump of the image
  CHECK(s.select(next, SelectionContext{none, cam, 2, 1}) == std::optional<std::size_t>(1));
}

TEST_CASE("right after a pass a border-cut box is not the new target, then later it may be") {
  ContinuitySelector s;
  const Camera cam;
  const FusedGate none;
  s.on_gate_passed();
  Detections d;
  d.push_back(det(0.04, 0.5, 0.07));  // cut by the left border: what is left of the passed gate
  CHECK_FALSE(s.select(d, SelectionContext{none, cam, 1, -1}).has_value());
  Detections d2;
  d2.push_back(det(0.04, 0.5, 0.07));
  d2.push_back(det(0.55, 0.45, 0.05));  // the next gate, small and ahead
  CHECK(s.select(d2, SelectionContext{none, cam, 1, -1}) == std::optional<std::size_t>(1));
  ContinuitySelector later;
  later.on_gate_passed();
  for (int i = 0; i < ContinuitySelectorConfig{}.frames_after_pass; ++i) {
    CHECK_FALSE(later.select(d, SelectionContext{none, cam, 1, -1}).has_value());
  }
  CHECK(later.select(d, SelectionContext{none, cam, 1, -1}) == std::optional<std::size_t>(0));
}

TEST_CASE("right after a pass a large box is the new target where the fused track expects the next gate") {
  // A short leg: the next gate 2 m ahead (240 px, 0.67 of the frame's height) from the pass on.
  const Camera cam;
  FusedGate fused;
  fused.valid = true;
  fused.p_body_gate_m = cam.T_body_cam * Eigen::Vector3d(0.0, 0.0, 2.0);
  fused.P_position_m2 = Eigen::Matrix3d::Identity() * 0.04;
  const double side_px = cam.intrinsics.fx_px * 1.5 / 2.0;
  const Detection next_gate{{0.5, 0.5, side_px / 640.0, side_px / 360.0}, 0.8, 0, -1};
  REQUIRE(std::max(next_gate.bbox.w, next_gate.bbox.h) > ContinuitySelectorConfig{}.max_box_after_pass);
  ContinuitySelector s;
  s.on_gate_passed();
  Detections d;
  d.push_back(Detection{{0.05, 0.5, 0.1, 0.9}, 0.9, 0, -1});  // the passed gate's frame at the border
  d.push_back(next_gate);
  CHECK(s.select(d, SelectionContext{fused, cam, 1, -1}) == std::optional<std::size_t>(1));
  // The remnant alone, where the track does not expect the gate: still not taken.
  ContinuitySelector remnant_only;
  remnant_only.on_gate_passed();
  Detections remnant;
  remnant.push_back(d[0]);
  CHECK_FALSE(remnant_only.select(remnant, SelectionContext{fused, cam, 1, -1}).has_value());
  // Twice the size the track allows at its range (a nearer frame in the same place): not taken.
  ContinuitySelector too_big;
  too_big.on_gate_passed();
  Detections big;
  big.push_back(Detection{{0.5, 0.5, 0.99, 0.99}, 0.9, 0, -1});
  CHECK_FALSE(too_big.select(big, SelectionContext{fused, cam, 1, -1}).has_value());
  // Cut by the border where the track expects the gate (the next gate partly out of view): taken.
  ContinuitySelector cut;
  cut.on_gate_passed();
  Detections cut_box;
  cut_box.push_back(Detection{{0.5, 0.5 * 0.6, side_px / 640.0, 0.6}, 0.9, 0, -1});
  CHECK(cut.select(cut_box, SelectionContext{fused, cam, 1, -1}) == std::optional<std::size_t>(0));
  // The seed's rule alone waits out the window whatever the track says.
  ContinuitySelector seed_rule(ContinuitySelectorConfig{.track_vouches_after_pass = false});
  seed_rule.on_gate_passed();
  CHECK_FALSE(seed_rule.select(d, SelectionContext{fused, cam, 1, -1}).has_value());
  // Without a track the window holds too.
  ContinuitySelector no_track;
  no_track.on_gate_passed();
  CHECK_FALSE(no_track.select(d, SelectionContext{FusedGate{}, cam, 1, -1}).has_value());
}

TEST_CASE("while the fused track is valid, a lost target is not swapped for another gate") {
  ContinuitySelector s;
  const Camera cam;
  FusedGate fused;
  fused.valid = true;
  fused.p_body_gate_m = cam.T_body_cam * Eigen::Vector3d(0.0, 0.0, 12.0);  // straight ahead
  Detections d;
  d.push_back(det(0.9, 0.3, 0.06));  // another gate, far from the prediction
  CHECK_FALSE(s.select(d, SelectionContext{fused, cam, 0, -1}).has_value());
  d.push_back(det(0.51, 0.5, 0.07));  // the target reappears where predicted
  CHECK(s.select(d, SelectionContext{fused, cam, 0, -1}) == std::optional<std::size_t>(1));
}

TEST_CASE("a brief miss keeps the target, then a long one lets a new target be acquired") {
  ContinuitySelector s;
  const Camera cam;
  const FusedGate none;
  Detections target;
  target.push_back(det(0.3, 0.5, 0.1));
  REQUIRE(s.select(target, SelectionContext{none, cam, 0, -1}));
  Detections other;
  other.push_back(det(0.8, 0.5, 0.1));  // far from the target's box
  for (int i = 0; i < ContinuitySelectorConfig{}.max_missed_frames; ++i) {
    CHECK_FALSE(s.select(other, SelectionContext{none, cam, 0, -1}).has_value());
  }
  CHECK(s.select(other, SelectionContext{none, cam, 0, -1}) == std::optional<std::size_t>(0));
}

TEST_CASE("non-finite boxes are never targets") {
  ContinuitySelector s;
  const Camera cam;
  const FusedGate none;
  Detections d;
  d.push_back(det(std::numeric_limits<double>::quiet_NaN(), 0.5, 0.3));
  d.push_back(det(0.5, 0.5, 0.05));
  CHECK(s.select(d, SelectionContext{none, cam, 0, -1}) == std::optional<std::size_t>(1));
}

TEST_CASE("with a fused track, a candidate of the wrong size is not the target (a gate seen through it)") {
  ContinuitySelector s;
  const Camera cam;
  FusedGate fused;
  fused.valid = true;
  fused.p_body_gate_m = cam.T_body_cam * Eigen::Vector3d(0.0, 0.0, 10.0);  // 48 px opening expected
  fused.P_position_m2 = Eigen::Matrix3d::Identity() * 0.25;
  // The far gate's opening, 20 m away, in the same place of the image: half the size.
  Detections d;
  d.push_back(det(0.5, 0.5, 24.0 / 640.0));
  CHECK_FALSE(s.select(d, SelectionContext{fused, cam, 0, -1}).has_value());
  // The gate itself: accepted.
  d.push_back(det(0.5, 0.5, 46.0 / 640.0));
  CHECK(s.select(d, SelectionContext{fused, cam, 0, -1}) == std::optional<std::size_t>(1));
  // A loose track (3 m range sigma) lets the small one through: the veto follows the uncertainty.
  ContinuitySelector loose;
  fused.P_position_m2 = Eigen::Matrix3d::Identity() * 9.0;
  Detections only_far;
  only_far.push_back(det(0.5, 0.5, 24.0 / 640.0));
  CHECK(loose.select(only_far, SelectionContext{fused, cam, 0, -1}) == std::optional<std::size_t>(0));
}

TEST_CASE("a border-cut candidate may be smaller than the track expects, never larger") {
  ContinuitySelector s;
  const Camera cam;
  FusedGate fused;
  fused.valid = true;
  const Eigen::Vector3d p_cam(-4.0, 0.0, 5.0);  // near the left edge: u = 320 - 256 = 64 px
  fused.p_body_gate_m = cam.T_body_cam * p_cam;
  fused.P_position_m2 = Eigen::Matrix3d::Identity() * 0.04;
  const double u = (320.0 - 320.0 * 4.0 / 5.0) / 640.0;
  Detections d;
  d.push_back(Detection{{0.5 * 0.06, 0.5, 0.06, 0.15}, 0.9, 0, -1});  // cut by the left border: 54 px
  CHECK(s.select(d, SelectionContext{fused, cam, 0, -1}) == std::optional<std::size_t>(0));
  ContinuitySelector s2;
  Detections big;
  big.push_back(Detection{{u, 0.5, 0.5, 0.8}, 0.9, 0, -1});  // far larger than 96 px: not it
  CHECK_FALSE(s2.select(big, SelectionContext{fused, cam, 0, -1}).has_value());
}

TEST_CASE("when the fused track puts the target out of view, no other gate in view is taken") {
  ContinuitySelector s;
  const Camera cam;
  FusedGate fused;
  fused.valid = true;
  fused.p_body_gate_m = Eigen::Vector3d(3.0, -6.0, 0.0);  // 63 deg to the left: outside the image
  Detections d;
  d.push_back(det(0.5, 0.5, 0.2));  // a prominent gate straight ahead
  CHECK_FALSE(s.select(d, SelectionContext{fused, cam, 0, -1}).has_value());
  const FusedGate none;
  CHECK(s.select(d, SelectionContext{none, cam, 0, -1}).has_value());  // without a track it would be
}
