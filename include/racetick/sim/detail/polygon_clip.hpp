// Polygon clipping for the renderer (Sutherland-Hodgman, one edge at a time): a camera-frame polygon
// against the near plane, an image-plane polygon against a half-plane or an axis-aligned rectangle,
// and a point-in-convex-polygon test. Outputs go to caller-owned vectors (no allocation once warm).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

namespace racetick::sim::detail {

/// Keeps the part of the camera-frame polygon v[0..n) with z >= near_z; the vertices created on the
/// plane get z = near_z exactly.
inline void clip_near(const Eigen::Vector3d* v, int n, double near_z, std::vector<Eigen::Vector3d>& out) {
  out.clear();
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d& a = v[k];
    const Eigen::Vector3d& b = v[(k + 1) % n];
    const bool ia = a.z() >= near_z, ib = b.z() >= near_z;
    if (ia) out.push_back(a);
    if (ia != ib) {
      const double t = (near_z - a.z()) / (b.z() - a.z());
      Eigen::Vector3d p = a + t * (b - a);
      p.z() = near_z;
      out.push_back(p);
    }
  }
}

/// Camera-frame points to normalised image coordinates (x / z, y / z).
inline void to_normalised(const std::vector<Eigen::Vector3d>& in, std::vector<Eigen::Vector2d>& out) {
  out.clear();
  for (const auto& p : in) out.emplace_back(p.x() / p.z(), p.y() / p.z());
}

/// Keeps the part of the polygon with a*x + b*y + c >= 0.
inline void clip_half_plane(const std::vector<Eigen::Vector2d>& in, std::vector<Eigen::Vector2d>& out,
                            double a, double b, double c) {
  out.clear();
  const std::size_t n = in.size();
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Vector2d& p = in[k];
    const Eigen::Vector2d& q = in[(k + 1) % n];
    const double fp = a * p.x() + b * p.y() + c, fq = a * q.x() + b * q.y() + c;
    if (fp >= 0) out.push_back(p);
    if ((fp >= 0) != (fq >= 0)) out.push_back(p + (fp / (fp - fq)) * (q - p));
  }
}

/// An axis-aligned rectangle [x0, x1] x [y0, y1].
struct ClipRect {
  double x0 = 0.0, x1 = 0.0, y0 = 0.0, y1 = 0.0;
};

/// Clips poly (in and out) to the rectangle; tmp is scratch.
inline void clip_to_rect(std::vector<Eigen::Vector2d>& poly, std::vector<Eigen::Vector2d>& tmp,
                         const ClipRect& r) {
  clip_half_plane(poly, tmp, 1, 0, -r.x0);
  clip_half_plane(tmp, poly, -1, 0, r.x1);
  clip_half_plane(poly, tmp, 0, 1, -r.y0);
  clip_half_plane(tmp, poly, 0, -1, r.y1);
}

/// True when q is inside the convex polygon or on its boundary (either orientation).
inline bool inside_convex(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& q) {
  int sign = 0;
  for (std::size_t k = 0; k < poly.size(); ++k) {
    const Eigen::Vector2d& a = poly[k];
    const Eigen::Vector2d& b = poly[(k + 1) % poly.size()];
    const double cr = (b.x() - a.x()) * (q.y() - a.y()) - (b.y() - a.y()) * (q.x() - a.x());
    if (cr == 0.0) continue;
    const int s = cr > 0 ? 1 : -1;
    if (sign == 0) sign = s;
    if (s != sign) return false;
  }
  return true;
}

}  // namespace racetick::sim::detail
