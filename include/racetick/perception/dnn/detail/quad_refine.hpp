// Colour-agnostic refinement of a gate opening's four corners from a network's estimate: along each
// side, profiles across the estimated line find an edge near it (QuadEdge: the strongest colour edge,
// sub-pixel by a parabola through the gradient peak, or the front face's inner edge, where the bar's
// colour ends), a line is fitted through those points (one pass of outlier rejection) and
// neighbouring lines are intersected. A side with too few edge points keeps the estimate.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "racetick/core/gate.hpp"
#include "racetick/core/image_view.hpp"

namespace racetick::dnn::detail {

/// Which edge a profile across an estimated side takes.
enum class QuadEdge : std::uint8_t {
  /// The strongest colour gradient near the estimate. Where the frame's inner side face is seen (a
  /// band between the opening's visible boundary and the front face), that is either of the band's
  /// two edges, whichever contrasts more.
  strongest,
  /// The front face's inner edge: from a sample of the bar's colour outside the side, inwards to
  /// where the colour leaves it. The same edge whether the side face is seen or not (the near face's
  /// inner edge), so a parallax correction with side-face score 0 puts it on the mid-plane.
  front_face,
};

struct QuadRefineConfig {
  int profiles_per_side = 16;
  double search_px = 6.0;         ///< profile half-length across the side (at least)
  double search_fraction = 0.06;  ///< ... or this fraction of the side's length, whichever is larger
  double max_search_px = 14.0;
  double min_gradient = 12.0;  ///< colour gradient (grey levels per px, L1 over BGR) to count as an edge
  double max_move_px = 10.0;   ///< a refined corner further than this from the estimate: keep the estimate
  QuadEdge edge = QuadEdge::strongest;
  /// front_face: the bar's colour is sampled this fraction of the side's length outside the estimated
  /// side (the bar is 0.4 of the opening wide seen square-on), at least 3 px.
  double face_offset_fraction = 0.15;
  /// front_face: a sample further than this from the bar's colour (L1 over BGR, grey levels) is off
  /// the face; the edge is where the colour is half-way to the first such sample's.
  double face_tolerance = 20.0;
};

namespace quad_refine_impl {

/// Bilinear BGR sample (x, y in pixels, pixel centres at integers), clamped to the image.
inline Eigen::Vector3d sample(const ImageView& f, double x, double y) noexcept {
  x = std::clamp(x, 0.0, f.width_px - 1.001);
  y = std::clamp(y, 0.0, f.height_px - 1.001);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double ax = x - x0, ay = y - y0;
  const std::uint8_t* r0 = f.row(y0) + 3 * x0;
  const std::uint8_t* r1 = f.row(y0 + 1) + 3 * x0;
  Eigen::Vector3d out;
  for (int c = 0; c < 3; ++c) {
    const double top = r0[c] * (1 - ax) + r0[3 + c] * ax, bot = r1[c] * (1 - ax) + r1[3 + c] * ax;
    out[c] = top * (1 - ay) + bot * ay;
  }
  return out;
}

/// Line n.p = d with unit normal n through weighted points (total least squares).
struct Line {
  Eigen::Vector2d n;
  double d = 0.0;
};

inline bool fit_line(const Eigen::Vector2d* p, const bool* use, int count, Line& out) noexcept {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  int m = 0;
  for (int i = 0; i < count; ++i)
    if (use[i]) mean += p[i], ++m;
  if (m < 3) return false;
  mean /= m;
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (int i = 0; i < count; ++i)
    if (use[i]) cov += (p[i] - mean) * (p[i] - mean).transpose();
  // Normal = eigenvector of the smaller eigenvalue (closed form for 2x2).
  const double a = cov(0, 0), b = cov(0, 1), c = cov(1, 1);
  const double theta = 0.5 * std::atan2(2 * b, a - c);  // direction of the larger spread
  const Eigen::Vector2d dir(std::cos(theta), std::sin(theta));
  out.n = Eigen::Vector2d(-dir.y(), dir.x());
  out.d = out.n.dot(mean);
  return true;
}

inline bool intersect(const Line& l1, const Line& l2, Eigen::Vector2d& p) noexcept {
  const double det = l1.n.x() * l2.n.y() - l1.n.y() * l2.n.x();
  if (std::abs(det) < 1e-9) return false;
  p = Eigen::Vector2d((l1.d * l2.n.y() - l2.d * l1.n.y()) / det, (l1.n.x() * l2.d - l2.n.x() * l1.d) / det);
  return true;
}

/// front_face: the front face's inner edge on the profile through `base` along the outward normal
/// `n`, searched from `face_s` (px outward, where the bar's colour is sampled) inwards down to
/// `-inward_px`; false when the sample is not of one colour or no edge is found.
inline bool front_face_edge(const ImageView& f, const Eigen::Vector2d& base, const Eigen::Vector2d& n,
                            double face_s, double inward_px, double tolerance,
                            Eigen::Vector2d& edge) noexcept {
  const auto at = [&](double s) {
    const Eigen::Vector2d q = base + s * n;
    return sample(f, q.x(), q.y());
  };
  const auto inside = [&](double s) {
    const Eigen::Vector2d q = base + s * n;
    return q.x() >= 1 && q.y() >= 1 && q.x() < f.width_px - 2 && q.y() < f.height_px - 2;
  };
  if (!inside(face_s + 1.0) || !inside(-inward_px)) return false;
  const Eigen::Vector3d c0 = at(face_s - 1.0), c1 = at(face_s), c2 = at(face_s + 1.0);
  const Eigen::Vector3d face = (c0 + c1 + c2) / 3.0;
  const double spread =
      std::max({(c0 - face).cwiseAbs().sum(), (c1 - face).cwiseAbs().sum(), (c2 - face).cwiseAbs().sum()});
  if (spread > 0.5 * tolerance) return false;  // a pattern or an edge, not a face
  constexpr double step = 0.5;
  double s_off = 0.0;
  bool left = false;
  for (double s = face_s - step; s >= -inward_px; s -= step) {
    if ((at(s) - face).cwiseAbs().sum() > tolerance) {
      s_off = s;
      left = true;
      break;
    }
  }
  if (!left) return false;
  // The colour beyond the edge, 2 px further in; the edge is where the distance from the face's
  // colour crosses half of that colour's (linear between the 0.5 px samples).
  const double beyond = (at(s_off - 2.0) - face).cwiseAbs().sum();
  const double half = 0.5 * std::max(beyond, tolerance);
  double prev_s = s_off + 2.0, prev_d = (at(prev_s) - face).cwiseAbs().sum();
  for (double s = prev_s - step; s >= s_off - 2.0; s -= step) {
    const double d = (at(s) - face).cwiseAbs().sum();
    if (d >= half && prev_d < half) {
      const double t = (half - prev_d) / (d - prev_d);
      edge = base + (prev_s - t * step) * n;
      return true;
    }
    prev_s = s;
    prev_d = d;
  }
  edge = base + s_off * n;
  return true;
}

}  // namespace quad_refine_impl

/// Refines `c` (TL TR BR BL) in place on `frame`; returns the number of sides refined (0..4).
inline int refine_quad(const ImageView& frame, GateCorners& c, const QuadRefineConfig& cfg = {}) noexcept {
  using namespace quad_refine_impl;
  constexpr int max_profiles = 64;
  constexpr int max_steps = 193;  // a profile of +-48 px at 0.5 px steps
  std::array<Line, 4> lines{};
  std::array<bool, 4> refined{};
  const Eigen::Vector2d centre = 0.25 * (c.px[0] + c.px[1] + c.px[2] + c.px[3]);
  int sides = 0;
  for (std::size_t s = 0; s < 4; ++s) {
    const Eigen::Vector2d a = c.px[s], b = c.px[(s + 1) % 4];
    const double len = (b - a).norm();
    if (len < 8.0) continue;
    const Eigen::Vector2d t = (b - a) / len;
    Eigen::Vector2d n(-t.y(), t.x());
    if (n.dot(0.5 * (a + b) - centre) < 0) n = -n;  // outward, from the opening towards the bar
    constexpr double step = 0.5;
    const double R = std::clamp(std::max(cfg.search_px, cfg.search_fraction * len), 2.0,
                                std::clamp(cfg.max_search_px, 2.0, 0.5 * (max_steps - 1) * step));
    const int steps = std::min(max_steps, static_cast<int>(2 * R / step) + 1);
    const int np = std::clamp(cfg.profiles_per_side, 3, max_profiles);
    std::array<Eigen::Vector2d, max_profiles> pts;
    std::array<bool, max_profiles> use{};
    int found = 0;
    for (int k = 0; k < np; ++k) {
      const double u = 0.15 + 0.7 * (k + 0.5) / np;
      const Eigen::Vector2d base = a + u * (b - a);
      use[static_cast<std::size_t>(k)] = false;
      if (cfg.edge == QuadEdge::front_face) {
        const double face_s = std::max(3.0, cfg.face_offset_fraction * len);
        if (front_face_edge(frame, base, n, face_s, R, cfg.face_tolerance,
                            pts[static_cast<std::size_t>(k)])) {
          use[static_cast<std::size_t>(k)] = true;
          ++found;
        }
        continue;
      }
      std::array<Eigen::Vector3d, max_steps> v;
      bool inside = true;
      for (int i = 0; i < steps; ++i) {
        const Eigen::Vector2d q = base + (-R + i * step) * n;
        inside =
            inside && q.x() >= 1 && q.y() >= 1 && q.x() < frame.width_px - 2 && q.y() < frame.height_px - 2;
        v[static_cast<std::size_t>(i)] = sample(frame, q.x(), q.y());
      }
      if (!inside) continue;
      // Strongest colour gradient, favouring the estimate's position a little.
      int best = -1;
      double best_score = 0.0;
      std::array<double, max_steps> g{};
      for (int i = 1; i + 1 < steps; ++i) {
        const auto iu = static_cast<std::size_t>(i);
        g[iu] = (v[iu + 1] - v[iu - 1]).cwiseAbs().sum() / (2 * step);
        const double off = (-R + i * step) / R;
        const double score = g[iu] * (1.0 - 0.3 * off * off);
        if (g[iu] >= cfg.min_gradient && score > best_score) best_score = score, best = i;
      }
      if (best < 2 || best > steps - 3) continue;
      const auto ib = static_cast<std::size_t>(best);
      const double gm = g[ib - 1], g0 = g[ib], gp = g[ib + 1];
      const double den = gm - 2 * g0 + gp;
      const double sub = std::abs(den) > 1e-9 ? std::clamp(0.5 * (gm - gp) / den, -0.5, 0.5) : 0.0;
      pts[static_cast<std::size_t>(k)] = base + (-R + (best + sub) * step) * n;
      use[static_cast<std::size_t>(k)] = true;
      ++found;
    }
    if (found < std::max(4, np / 2)) continue;
    Line l;
    if (!fit_line(pts.data(), use.data(), np, l)) continue;
    // One pass of outlier rejection: drop points more than 1 px (or 2.5 x the RMS) off the line.
    double ss = 0.0;
    for (int k = 0; k < np; ++k)
      if (use[static_cast<std::size_t>(k)])
        ss += std::pow(l.n.dot(pts[static_cast<std::size_t>(k)]) - l.d, 2);
    const double thr = std::max(1.0, 2.5 * std::sqrt(ss / found));
    int kept = 0;
    for (int k = 0; k < np; ++k) {
      auto& u = use[static_cast<std::size_t>(k)];
      if (u && std::abs(l.n.dot(pts[static_cast<std::size_t>(k)]) - l.d) > thr) u = false;
      kept += u ? 1 : 0;
    }
    if (kept < std::max(4, np / 2) || !fit_line(pts.data(), use.data(), np, l)) continue;
    lines[s] = l;
    refined[s] = true;
    ++sides;
  }
  // Corner k joins side k-1 (into it) and side k (out of it).
  for (std::size_t k = 0; k < 4; ++k) {
    const std::size_t prev = (k + 3) % 4;
    if (!refined[k] || !refined[prev]) continue;
    Eigen::Vector2d p;
    if (intersect(lines[prev], lines[k], p) && (p - c.px[k]).norm() <= cfg.max_move_px) c.px[k] = p;
  }
  return sides;
}

}  // namespace racetick::dnn::detail
