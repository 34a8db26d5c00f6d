// Shared by the polygon tests (tests/sim): a 2D point and a vertex-by-vertex comparison.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "support/catch.hpp"

namespace racetick::test {

using Poly = std::vector<Eigen::Vector2d>;

inline Eigen::Vector2d pt(double x, double y) {
  return {x, y};
}

/// Same vertex count, each vertex equal to 1e-12.
inline void require_vertices(const Poly& got, const Poly& want) {
  REQUIRE(got.size() == want.size());
  for (std::size_t k = 0; k < want.size(); ++k) {
    INFO("vertex " << k);
    CHECK(got[k].x() == Approx(want[k].x()).margin(1e-12));
    CHECK(got[k].y() == Approx(want[k].y()).margin(1e-12));
  }
}

}  // namespace racetick::test
