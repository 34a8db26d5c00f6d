// Polygon clipping of the renderer (sim/detail/polygon_clip.hpp) against hand-computed polygons:
// near-plane clipping in the camera frame, half-plane and rectangle clipping in the image plane,
// the point-in-convex-polygon test.
#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "racetick/sim/detail/polygon_clip.hpp"
#include "sim/polygon_checks.hpp"
#include "support/catch.hpp"

using namespace racetick::sim::detail;
using racetick::test::Poly;
using racetick::test::pt;
using racetick::test::require_vertices;

namespace {
// Shoelace area (positive for counter-clockwise vertices in x-right, y-up axes).
double area(const Poly& p) {
  double a2 = 0.0;
  for (std::size_t k = 0; k < p.size(); ++k)
    a2 += p[k].x() * p[(k + 1) % p.size()].y() - p[k].y() * p[(k + 1) % p.size()].x();
  return 0.5 * a2;
}

}  // namespace

TEST_CASE("clip_near: a quad crossing the near plane keeps its front part, new vertices on the plane") {
  // Camera-frame quad in the plane y = 0 from z = -1 to z = 3 (x 0..2): the part z >= 1 remains.
  const std::vector<Eigen::Vector3d> quad{Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(2, 0, -1),
                                          Eigen::Vector3d(2, 0, 3), Eigen::Vector3d(0, 0, 3)};
  std::vector<Eigen::Vector3d> out;
  clip_near(quad.data(), 4, 1.0, out);
  // Edge 1 -> 2 enters at z = 1, vertices 2 and 3 stay, edge 3 -> 0 leaves at z = 1.
  REQUIRE(out.size() == 4);
  CHECK(out[0].isApprox(Eigen::Vector3d(2, 0, 1)));
  CHECK(out[1].isApprox(Eigen::Vector3d(2, 0, 3)));
  CHECK(out[2].isApprox(Eigen::Vector3d(0, 0, 3)));
  CHECK(out[3].isApprox(Eigen::Vector3d(0, 0, 1)));
  CHECK(out[0].z() == 1.0);  // exactly on the plane
  CHECK(out[3].z() == 1.0);

  clip_near(quad.data(), 4, 5.0, out);  // all behind
  CHECK(out.empty());
  clip_near(quad.data(), 4, -2.0, out);  // all in front: unchanged
  CHECK(out.size() == 4);
}

TEST_CASE("to_normalised divides by depth") {
  std::vector<Eigen::Vector2d> out;
  to_normalised({Eigen::Vector3d(2, -4, 2), Eigen::Vector3d(3, 6, 3)}, out);
  require_vertices(out, {pt(1, -2), pt(1, 2)});
}

TEST_CASE("clip_half_plane: a unit square cut by x + y >= 0.5 loses a corner triangle of area 1/8") {
  const Poly square{pt(0, 0), pt(1, 0), pt(1, 1), pt(0, 1)};
  Poly out;
  clip_half_plane(square, out, 1, 1, -0.5);
  // (0,0) is outside: the cut enters at (0.5, 0) and leaves at (0, 0.5).
  require_vertices(out, {pt(0.5, 0), pt(1, 0), pt(1, 1), pt(0, 1), pt(0, 0.5)});
  CHECK(area(out) == Approx(0.875));
}

TEST_CASE("clip_half_plane: x <= 0.25 keeps a quarter of the square, vertices at the cut") {
  const Poly square{pt(0, 0), pt(1, 0), pt(1, 1), pt(0, 1)};
  Poly out;
  clip_half_plane(square, out, -1, 0, 0.25);
  require_vertices(out, {pt(0, 0), pt(0.25, 0), pt(0.25, 1), pt(0, 1)});
  CHECK(area(out) == Approx(0.25));
}

TEST_CASE("clip_to_rect: a diamond clipped to a square is an octagon of hand-computed area") {
  // Diamond |x| + |y| <= 2 (area 8) clipped to [-1.5, 1.5]^2: beyond each side a triangle of base
  // 1 (|y| <= 0.5 at x = 1.5) and height 0.5 is cut off (0.25 each) -> area 7, eight vertices.
  Poly diamond{pt(2, 0), pt(0, 2), pt(-2, 0), pt(0, -2)};
  Poly tmp;
  clip_to_rect(diamond, tmp, ClipRect{-1.5, 1.5, -1.5, 1.5});
  CHECK(diamond.size() == 8);
  CHECK(area(diamond) == Approx(7.0));
  for (const auto& p : diamond) {
    CHECK(std::abs(p.x()) <= 1.5 + 1e-12);
    CHECK(std::abs(p.y()) <= 1.5 + 1e-12);
  }
}

TEST_CASE("clip_to_rect: a polygon outside the rectangle vanishes, one inside is unchanged") {
  Poly outside{pt(5, 5), pt(6, 5), pt(6, 6)};
  Poly tmp;
  clip_to_rect(outside, tmp, ClipRect{0, 1, 0, 1});
  CHECK(outside.empty());
  Poly inside{pt(0.2, 0.2), pt(0.8, 0.2), pt(0.5, 0.9)};
  clip_to_rect(inside, tmp, ClipRect{0, 1, 0, 1});
  require_vertices(inside, {pt(0.2, 0.2), pt(0.8, 0.2), pt(0.5, 0.9)});
}

TEST_CASE("inside_convex: inside, outside, on an edge, either orientation") {
  const Poly ccw{pt(0, 0), pt(2, 0), pt(2, 1), pt(0, 1)};
  const Poly cw{pt(0, 0), pt(0, 1), pt(2, 1), pt(2, 0)};
  for (const Poly* p : {&ccw, &cw}) {
    CHECK(inside_convex(*p, pt(1.0, 0.5)));
    CHECK(inside_convex(*p, pt(2.0, 0.5)));  // on an edge
    CHECK_FALSE(inside_convex(*p, pt(2.5, 0.5)));
    CHECK_FALSE(inside_convex(*p, pt(1.0, -0.1)));
  }
}
