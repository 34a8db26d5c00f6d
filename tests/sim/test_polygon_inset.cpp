// The renderer's half-pixel inset (sim/detail/polygon_inset.hpp) against hand-computed polygons:
// squares of either orientation, a right triangle's offset-edge intersections, polygons that vanish.
#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "racetick/sim/detail/polygon_inset.hpp"
#include "sim/polygon_checks.hpp"
#include "support/catch.hpp"

using namespace racetick::sim::detail;
using racetick::test::Poly;
using racetick::test::pt;
using racetick::test::require_vertices;

TEST_CASE("twice_signed_area: positive counter-clockwise (x right, y up), negative clockwise") {
  CHECK(twice_signed_area({pt(0, 0), pt(4, 0), pt(4, 3)}) == Approx(12.0));
  CHECK(twice_signed_area({pt(0, 0), pt(4, 3), pt(4, 0)}) == Approx(-12.0));
}

TEST_CASE("inset_half_pixel: a 10 px square becomes a 9 px square, either orientation") {
  for (bool clockwise : {false, true}) {
    INFO("clockwise " << clockwise);
    Poly sq = clockwise ? Poly{pt(0, 0), pt(0, 10), pt(10, 10), pt(10, 0)}
                        : Poly{pt(0, 0), pt(10, 0), pt(10, 10), pt(0, 10)};
    Poly scratch;
    REQUIRE(inset_half_pixel(sq, scratch));
    CHECK(std::abs(0.5 * twice_signed_area(sq)) == Approx(81.0));  // 9 x 9
    const Poly want = clockwise ? Poly{pt(0.5, 0.5), pt(0.5, 9.5), pt(9.5, 9.5), pt(9.5, 0.5)}
                                : Poly{pt(0.5, 0.5), pt(9.5, 0.5), pt(9.5, 9.5), pt(0.5, 9.5)};
    require_vertices(sq, want);
  }
}

TEST_CASE("inset_half_pixel: a right triangle's vertices move to the offset edges' intersections") {
  // Legs 4 along the axes: inset by 0.5 the legs become x = 0.5, y = 0.5 and the hypotenuse
  // x + y = 4 - 0.5 sqrt(2). The right-angle vertex goes to (0.5, 0.5); the 45 deg vertices go to
  // (4 - 0.5 sqrt 2 - 0.5, 0.5) = (2.7929, 0.5) and (0.5, 2.7929).
  Poly tri{pt(0, 0), pt(4, 0), pt(0, 4)};
  Poly scratch;
  REQUIRE(inset_half_pixel(tri, scratch));
  const double far = 4.0 - 0.5 * std::sqrt(2.0) - 0.5;
  require_vertices(tri, {pt(0.5, 0.5), pt(far, 0.5), pt(0.5, far)});
}

TEST_CASE("inset_half_pixel: a polygon thinner than a pixel vanishes and is left unchanged") {
  Poly sliver{pt(0, 0), pt(10, 0), pt(10, 0.6), pt(0, 0.6)};
  Poly scratch;
  CHECK_FALSE(inset_half_pixel(sliver, scratch));
  require_vertices(sliver, {pt(0, 0), pt(10, 0), pt(10, 0.6), pt(0, 0.6)});
  Poly degenerate{pt(0, 0), pt(1, 1), pt(2, 2)};
  CHECK_FALSE(inset_half_pixel(degenerate, scratch));
}
