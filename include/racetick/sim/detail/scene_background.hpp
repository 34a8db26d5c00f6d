// The renderer's background: a sky and ground gradient in bands of constant elevation, and checker
// tiles on the ground (fogged with distance, a per-tile shade) that give the image motion cues.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdint>
#include <opencv2/core.hpp>

#include "racetick/sim/detail/polygon_painter.hpp"
#include "racetick/sim/detail/scene_lighting.hpp"
#include "racetick/sim/random.hpp"

namespace racetick::sim::detail {

/// Sky and ground gradient seen from T_cam_world; colours lit by `gain`.
inline void draw_background(cv::Mat& img, PolygonPainter& painter, const Eigen::Isometry3d& T_cam_world,
                            const Palette& pal, double gain) {
  // World down in the camera frame: a direction d = (x, y, 1) points below the horizon iff n.d > 0.
  const Eigen::Vector3d n = T_cam_world.linear() * Eigen::Vector3d::UnitZ();
  // Bands of constant n.d approximate elevation; many narrow bands read as a smooth gradient.
  constexpr int sky_bands = 18, ground_bands = 10;
  for (int k = 0; k < sky_bands; ++k) {
    const double a0 = static_cast<double>(k) / sky_bands, a1 = static_cast<double>(k + 1) / sky_bands;
    const double c_hi = -0.9 * a0 * a0, c_lo = (k + 1 == sky_bands) ? -1e9 : -0.9 * a1 * a1;
    const cv::Vec3d c = pal.sky_horizon * (1.0 - a0) + pal.sky_zenith * a0;
    painter.fill_band(img, n, c_lo, c_hi, lit(c, gain));
  }
  for (int k = 0; k < ground_bands; ++k) {
    const double a0 = static_cast<double>(k) / ground_bands, a1 = static_cast<double>(k + 1) / ground_bands;
    const double c_lo = 0.4 * a0 * a0, c_hi = (k + 1 == ground_bands) ? 1e9 : 0.4 * a1 * a1;
    const double f = std::sqrt(a0);
    const cv::Vec3d c = pal.fog * (1.0 - f) + pal.ground * f;
    painter.fill_band(img, n, c_lo, c_hi, lit(c, gain));
  }
}

/// Where and how the ground tiles are drawn (RenderConfig' ground fields).
struct GroundTiles {
  double tile_m = 4.0;
  double range_m = 70.0;  ///< tiles drawn up to this horizontal distance from the camera
  double near_plane_m = 0.05;
};

/// Every other tile of a checkerboard on the ground (z = 0), around the camera at cam_pos_world.
inline void draw_ground_tiles(cv::Mat& img, PolygonPainter& painter, const Eigen::Isometry3d& T_cam_world,
                              const Eigen::Vector3d& cam_pos_world, const GroundTiles& tiles,
                              const Palette& pal, double gain, std::uint64_t seed) {
  const double s = tiles.tile_m;
  const double R = tiles.range_m;
  const Eigen::Matrix3d& Rcw = T_cam_world.linear();
  const Eigen::Vector3d tcw = T_cam_world.translation();
  const double cn = cam_pos_world.x(), ce = cam_pos_world.y();
  const int i0 = static_cast<int>(std::floor((cn - R) / s)), i1 = static_cast<int>(std::ceil((cn + R) / s));
  const int j0 = static_cast<int>(std::floor((ce - R) / s)), j1 = static_cast<int>(std::ceil((ce + R) / s));
  const double fog_d = 0.45 * R;
  for (int i = i0; i < i1; ++i) {
    for (int j = j0; j < j1; ++j) {
      if (((i + j) & 1) == 0) continue;
      const double n0 = i * s, e0 = j * s;
      const double dn = n0 + 0.5 * s - cn, de = e0 + 0.5 * s - ce;
      const double dist = std::sqrt(dn * dn + de * de);
      if (dist > R) continue;
      std::array<Eigen::Vector3d, 4> v{
          Rcw * Eigen::Vector3d(n0, e0, 0) + tcw, Rcw * Eigen::Vector3d(n0 + s, e0, 0) + tcw,
          Rcw * Eigen::Vector3d(n0 + s, e0 + s, 0) + tcw, Rcw * Eigen::Vector3d(n0, e0 + s, 0) + tcw};
      if (v[0].z() < tiles.near_plane_m && v[1].z() < tiles.near_plane_m && v[2].z() < tiles.near_plane_m &&
          v[3].z() < tiles.near_plane_m)
        continue;
      const double fog = 1.0 - std::exp(-dist / fog_d);
      // Per-tile shade variation (hash of the tile) so the ground reads as texture, not a pattern.
      const double var = 0.85 + 0.3 *
                                    static_cast<double>(hash_words(seed, static_cast<std::uint64_t>(i),
                                                                   static_cast<std::uint64_t>(j)) %
                                                        1000) *
                                    1e-3;
      const cv::Vec3d c = pal.ground_alt * var * (1.0 - fog) + pal.fog * fog;
      painter.fill_polygon3d(img, v.data(), static_cast<int>(v.size()), lit(c, gain));
    }
  }
}

}  // namespace racetick::sim::detail
