// Sub-pixel edge points along one side of the opening: profiles of the continuous colour score
// across the side, from the opening out onto the frame's front face; the edge is where a perfect
// step with the profile's area would be.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include "racetick/core/image_view.hpp"
#include "racetick/perception/gate_color.hpp"

namespace racetick::detail {

/// Edge points (profiles) per side at most.
inline constexpr std::size_t max_edge_points = 48;
/// Samples per profile at most (0.5 px apart on short sides, 1 px on long ones).
inline constexpr std::size_t max_profile_samples = 256;

/// The colour score (GateColor) with its normalisation folded into the weights, in float.
struct EdgeScore {
  float wb, wg, wr, w0;
  explicit EdgeScore(const GateColor& c) noexcept {
    const double inv = 1.0 / (c.score_hi - c.score_lo);
    wb = static_cast<float>(c.score_wb * inv);
    wg = static_cast<float>(c.score_wg * inv);
    wr = static_cast<float>(c.score_wr * inv);
    w0 = static_cast<float>(-c.score_lo * inv);
  }
  [[nodiscard]] float operator()(const std::uint8_t* p) const noexcept {
    const float v =
        wb * static_cast<float>(p[0]) + wg * static_cast<float>(p[1]) + wr * static_cast<float>(p[2]) + w0;
    return std::min(1.0f, std::max(0.0f, v));
  }
  // Bilinear at (x, y), pixel centres at integer coordinates; 0 <= x < width - 1, same for y.
  [[nodiscard]] float at(const ImageView& f, double x, double y) const noexcept {
    const int x0 = static_cast<int>(x);
    const int y0 = static_cast<int>(y);
    const auto ax = static_cast<float>(x - x0);
    const auto ay = static_cast<float>(y - y0);
    const std::uint8_t* p = f.row(y0) + 3 * static_cast<std::size_t>(x0);
    const std::uint8_t* q = p + f.stride_bytes;
    const float top = (*this)(p) + ax * ((*this)(p + 3) - (*this)(p));
    const float bottom = (*this)(q) + ax * ((*this)(q + 3) - (*this)(q));
    return top + ay * (bottom - top);
  }
};

/// How the profiles of one side are placed (GateCornerModelConfig's fields of the same names).
struct EdgeProfileSettings {
  int samples_per_side = 24;
  int first_pass_samples_per_side = 12;
  double refined_inside_px = 3.0;
};

/// The profile buffer and the edge points of one side.
struct EdgeProfileBuffers {
  std::array<float, max_profile_samples> profile{};
  std::array<Eigen::Vector2d, max_edge_points> points{};
};

/// The edge points of side a -> b (full-resolution px; `centroid` inside the opening, `stride` the
/// coarse mask's). Along normals through points of the coarse side, the
/// profile of the score runs from the opening (0) outward into the ring's front face (1); where the
/// frame's shaded inner side face is seen (off-axis views) there is a band at side_face_score in
/// between, up to a quarter of the side wide at close range. The profile therefore walks outward
/// until it has been on the front face for a few pixels (or gives up), and is normalised by that
/// face's measured level. The edge is where a perfect step with the same area would be; with the
/// band that is part-way across it (the parallax correction models both cases).
/// `refined`: the side comes from a first pass (sub-pixel): the profiles start closer to it, and
/// further in only where that start is not in the opening (a side face's band). Returns the number of edge
/// points written to buf.points (0 for a side shorter than 3 px).
inline std::size_t sample_edge_points(const ImageView& f, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                      const Eigen::Vector2d& centroid, int stride, bool refined,
                                      const GateColor& color, const EdgeProfileSettings& settings,
                                      EdgeProfileBuffers& buf) noexcept {
  std::array<float, max_profile_samples>& prof = buf.profile;
  const Eigen::Vector2d ab = b - a;
  const double len = ab.norm();
  if (len < 3.0) return 0;
  const Eigen::Vector2d t = ab / len;
  Eigen::Vector2d n(-t.y(), t.x());
  if (n.dot(0.5 * (a + b) - centroid) < 0.0) n = -n;  // from the opening into the ring
  // Start this far inside the opening (the coarse side is off by up to the mask's stride).
  const double inside_far = std::max(std::max(2.0, 1.5 * stride), std::min(0.1 * len, 8.0));
  double inside = refined ? std::min(inside_far, settings.refined_inside_px) : inside_far;
  const double reach = std::clamp(0.35 * len, 4.0, 90.0);  // the band is at most ~0.25 * len
  const double step = len > 160.0 ? 1.0 : 0.5;
  const int plateau = std::max(3, static_cast<int>(std::lround(1.5 / step)));  // samples on the face
  const int count_cap =
      std::clamp(static_cast<int>(len / 1.5), 3,
                 std::clamp(settings.samples_per_side, 3, static_cast<int>(max_edge_points)));
  int count = refined ? count_cap : std::min(count_cap, std::max(3, settings.first_pass_samples_per_side));
  const EdgeScore score(color);
  const double x_max = f.width_px - 1.001, y_max = f.height_px - 1.001;
  std::size_t np = 0;
  double walked = inside + 4.0;  // length of the last profile, px
  for (int i = 0; i < count; ++i) {
    if (i == count - 1 && !refined && count < count_cap &&
        4 * (np + 1) < 3 * static_cast<std::size_t>(count)) {
      // Many profiles rejected (something touches the edge): the few points left are not enough
      // for the final pass's directions; sample the side as densely as the final pass does.
      count = count_cap;
      np = 0;
      i = -1;
      continue;
    }
    const double u = 0.12 + 0.76 * (i + 0.5) / count;  // stay clear of the corners
    if (i + 1 < count) {
      // Each sample of a profile across a horizontal side is on another row of the frame, a cache
      // miss when the frame is cold: ask for the next profile's pixels (as long as the last one
      // walked) while this one is read.
      const double u_next = 0.12 + 0.76 * (i + 1.5) / count;
      const Eigen::Vector2d c_next = a + u_next * ab - inside * n;
      for (double d = 0.0; d <= walked + 2.0; d += 1.0) {
        const double qx = c_next.x() + n.x() * d, qy = c_next.y() + n.y() * d;
        if (!(qx >= 0.0 && qy >= 0.0 && qx <= x_max && qy <= y_max)) break;
        const std::uint8_t* p = f.row(static_cast<int>(qy)) + 3 * static_cast<std::size_t>(qx);
        __builtin_prefetch(p);
        __builtin_prefetch(p + f.stride_bytes);
      }
    }
    Eigen::Vector2d c;
    int ns = 0;
    int run = 0;  // consecutive samples on the front face
    bool in_image = true;
    bool in_opening = true;
    for (;;) {
      const int max_samples =
          std::min(static_cast<int>((inside + reach) / step) + 1, static_cast<int>(prof.size()));
      c = a + u * ab - inside * n;
      ns = 0;
      run = 0;
      in_image = true;
      in_opening = true;
      for (; ns < max_samples && run < plateau; ++ns) {
        const double qx = c.x() + n.x() * (ns * step);
        const double qy = c.y() + n.y() * (ns * step);
        // A profile leaving the image (a side cut by the border) reads no edge.
        if (!(qx >= 0.0 && qy >= 0.0 && qx <= x_max && qy <= y_max)) {
          in_image = false;
          break;
        }
        const float v = score.at(f, qx, qy);
        prof[static_cast<std::size_t>(ns)] = v;
        // The profile must start in the opening.
        if (ns < 2 && v > 0.2f) {
          in_opening = false;
          break;
        }
        run = v >= 0.8f ? run + 1 : 0;
      }
      if (in_opening || inside >= inside_far) break;
      inside = inside_far;  // started on a side face's band: from further in, for the whole side
    }
    walked = ns * step;
    // The profile must end on the front face.
    if (!in_image || !in_opening || run < plateau) continue;
    double level = 0.0;  // the front face's level in this profile (noise is clipped at 1)
    for (int j = ns - plateau; j < ns; ++j) level += prof[static_cast<std::size_t>(j)];
    level /= plateau;
    double area = 0.0;  // integral of (1 - score / level), trapezoids
    for (int j = 0; j + 1 < ns; ++j) {
      const double v0 = std::min(1.0, prof[static_cast<std::size_t>(j)] / level);
      const double v1 = std::min(1.0, prof[static_cast<std::size_t>(j + 1)] / level);
      area += step * (1.0 - 0.5 * (v0 + v1));
    }
    buf.points[np++] = c + n * area;
  }
  return np;
}

}  // namespace racetick::detail
