// Test support: body poses sampled along the shipped tracks (on the line from the previous gate, or the
// start, to the next gate, looking at the next gate, with seeded random offsets in position, heading,
// pitch and roll) and frames rendered by racetick::sim at those poses, with the renderer's truth.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "racetick/core/image_view.hpp"
#include "racetick/core/image_view_mat.hpp"
#include "racetick/sim/gate_dataset.hpp"
#include "racetick/sim/random.hpp"
#include "racetick/sim/renderer.hpp"
#include "racetick/sim/track.hpp"

namespace racetick::test {

inline std::vector<std::string> shipped_tracks() {
  const std::string dir = std::string(RACETICK_DATA_DIR) + "/tracks/";
  return {dir + "circuit.json", dir + "height_turns.json", dir + "split_s.json"};
}

/// A body pose on the way to gate `next` of `track` (the library's, sim/gate_dataset.hpp): on the segment
/// from the previous gate (or the start) to it, nose on the gate, +-1.2 m across, +-0.6 m vertically,
/// +-12 deg heading, +-8 deg pitch, +-15 deg roll.
using sim::pose_towards_gate;

struct SimFrame {
  cv::Mat bgr;
  sim::FrameTruth truth;
  [[nodiscard]] ImageView view() const { return view_of(bgr); }
};

/// `per_track` frames on each shipped track, rendered with `options` (noise on by default), seeded.
inline std::vector<SimFrame> sim_frames(const sim::RenderConfig& options, int per_track, std::uint64_t seed) {
  std::vector<SimFrame> frames;
  std::uint64_t index = 0;
  for (const std::string& path : shipped_tracks()) {
    const sim::Track track = racetick::load_track_map(path);
    sim::Renderer renderer(Camera::ai_grand_prix(), GateModel{}, options, seed);
    sim::Rng rng(sim::hash_words(seed, index, 0x70657263ull));
    for (int i = 0; i < per_track; ++i) {
      const std::size_t next = static_cast<std::size_t>(i) % track.gates.size();
      SimFrame f;
      f.truth = renderer.render(track, pose_towards_gate(track, next, rng), index++, f.bgr);
      frames.push_back(std::move(f));
    }
  }
  return frames;
}

/// The gate's inner corners in the keypoint convention (TL TR BR BL as seen in the image). From its
/// back a gate looks like its front mirrored, so the gate frame's TL is then seen at the top right:
/// swap TL/TR and BL/BR. Front or back: which side of the gate's plane the camera centre is on.
inline std::array<Eigen::Vector2d, 4> image_ordered_corners(const sim::GateTruth& g) {
  const Eigen::Vector3d camera_in_gate = -g.R_cam_gate.transpose() * g.p_cam_gate_m;
  const auto& c = g.inner_corners_px;
  if (camera_in_gate.z() <= 0.0) return c;  // in front (gate z = direction of passage)
  return {c[1], c[0], c[3], c[2]};
}

}  // namespace racetick::test
