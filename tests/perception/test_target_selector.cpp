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
