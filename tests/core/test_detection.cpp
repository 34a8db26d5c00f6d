#include "racetick/core/detection.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/version.hpp"
#include "support/catch.hpp"

#include <string>

using racetick::Detection;
using racetick::Detections;

TEST_CASE("detections hold up to capacity and count what they drop") {
  Detections d;
  for (std::size_t i = 0; i < Detections::capacity; ++i) {
    REQUIRE(d.push_back(Detection{{0.5, 0.5, 0.1, 0.1}, 0.9, 0, static_cast<int>(i)}));
  }
  CHECK(d.full());
  CHECK_FALSE(d.push_back(Detection{}));
  CHECK_FALSE(d.push_back(Detection{}));
  CHECK(d.size() == Detections::capacity);
  CHECK(d.overflow_count() == 2);
  CHECK(d[3].gate_id == 3);
  d.clear();
  CHECK(d.empty());
  CHECK(d.overflow_count() == 0);
}

TEST_CASE("GATE_3D is the 1.5 m inner opening, TL TR BR BL, in the gate frame") {
  const auto& g = racetick::GATE_3D;
  CHECK(g[0] == Eigen::Vector3d(-0.75, -0.75, 0.0));
  CHECK(g[1] == Eigen::Vector3d(0.75, -0.75, 0.0));
  CHECK(g[2] == Eigen::Vector3d(0.75, 0.75, 0.0));
  CHECK(g[3] == Eigen::Vector3d(-0.75, 0.75, 0.0));
  const racetick::GateModel m;
  CHECK(m.outer_size_m == 2.7);
  CHECK(m.depth_m == 0.26);
}

TEST_CASE("corners are complete only when all four are visible") {
  racetick::GateCorners c;
  c.visible = {true, true, true, false};
  CHECK_FALSE(c.complete());
  c.visible[3] = true;
  CHECK(c.complete());
}

TEST_CASE("version header agrees with the CMake project version") {
  CHECK(std::string(racetick::version_string) == RACETICK_PROJECT_VERSION);
}
