#include "racetick/perception/detail/corner_order.hpp"

#include <array>
#include <cmath>
#include <numbers>

#include "support/catch.hpp"

using racetick::corner_count;
using racetick::GateCorners;
using racetick::detail::labelled_sides;
using racetick::detail::order_corners;

namespace {

using Px = std::array<Eigen::Vector2d, corner_count>;

// A square of half-side h about (cx, cy), rolled by `roll` (rad, clockwise on screen), corners in the
// gate frame's order TL TR BR BL when seen from the front.
Px square(double cx, double cy, double h, double roll) {
  const std::array<Eigen::Vector2d, corner_count> unit{Eigen::Vector2d(-h, -h), Eigen::Vector2d(h, -h),
                                                       Eigen::Vector2d(h, h), Eigen::Vector2d(-h, h)};
  Px out;
  for (std::size_t k = 0; k < 4; ++k) {
    const Eigen::Vector2d& p = unit[k];
    out[k] = Eigen::Vector2d(cx + std::cos(roll) * p.x() - std::sin(roll) * p.y(),
                             cy + std::sin(roll) * p.x() + std::cos(roll) * p.y());
  }
  return out;
}

}  // namespace

TEST_CASE("corner order: an upright square in any input order comes out TL TR BR BL") {
  const Px s = square(320.0, 180.0, 50.0, 0.0);
  const Px shuffled{s[2], s[0], s[3], s[1]};  // BR TL BL TR
  const std::array<bool, corner_count> vis{true, false, true, true};
  std::array<std::size_t, corner_count> src{};
  const GateCorners out = order_corners(shuffled, vis, src);
  const std::array<std::size_t, corner_count> expected_src{1, 3, 0, 2};
  CHECK(src == expected_src);
  for (std::size_t k = 0; k < 4; ++k) CHECK(out.px[k] == s[k]);
  CHECK(out.visible[0] == false);  // the TL corner was flagged (input index 1)
  CHECK(out.visible[1]);
}

TEST_CASE("corner order: a rolled square starts from the corner nearest the top-left diagonal") {
  // Rolled by 30 deg clockwise: the frame's TL corner is at -135 + 30 = -105 deg, 30 deg from the
  // diagonal; its BL corner at 165 deg, 60 deg from it: TL stays TL.
  const Px s30 = square(100.0, 100.0, 20.0, 30.0 * std::numbers::pi / 180.0);
  std::array<std::size_t, corner_count> src{};
  order_corners(s30, {true, true, true, true}, src);
  CHECK(src == std::array<std::size_t, corner_count>{0, 1, 2, 3});
  // Rolled by 60 deg: the BL corner (at 195 deg = -165 deg) is now 30 deg from the diagonal and the
  // frame's TL (at -75 deg) 60 deg: the labels move on by one.
  const Px s60 = square(100.0, 100.0, 20.0, 60.0 * std::numbers::pi / 180.0);
  order_corners(s60, {true, true, true, true}, src);
  CHECK(src == std::array<std::size_t, corner_count>{3, 0, 1, 2});
}

TEST_CASE("corner order: a gate seen from its back gets the mirror of its frame's labels") {
  // From the back the frame's TL TR BR BL appear mirrored left-right: TR TL BL BR on screen.
  const Px front = square(300.0, 200.0, 40.0, 0.0);
  const Px back{front[1], front[0], front[3], front[2]};
  std::array<std::size_t, corner_count> src{};
  const GateCorners out = order_corners(back, {true, true, true, true}, src);
  CHECK(src == std::array<std::size_t, corner_count>{1, 0, 3, 2});
  for (std::size_t k = 0; k < 4; ++k) CHECK(out.px[k] == front[k]);  // labels follow the image
  // The mirrored quadrilateral's sides run the other way round: labelled side 0 (TL-TR) joins its
  // corners 1 and 0, its side 0.
  const auto sides = labelled_sides(src);
  REQUIRE(sides.has_value());
  CHECK(*sides == std::array<std::size_t, corner_count>{0, 3, 2, 1});
}

TEST_CASE("labelled sides: identity and rotations map side to side; a crossed order has none") {
  CHECK(*labelled_sides({0, 1, 2, 3}) == std::array<std::size_t, corner_count>{0, 1, 2, 3});
  CHECK(*labelled_sides({3, 0, 1, 2}) == std::array<std::size_t, corner_count>{3, 0, 1, 2});
  CHECK_FALSE(labelled_sides({0, 2, 1, 3}).has_value());
}
