// Accuracy of the colour detector and the corner model on frames rendered by racetick::sim (noise on),
// poses sampled along the three shipped tracks (seeded). Figures and the gap to issue 4's targets:
// docs/perception.md.
#include <algorithm>
#include <vector>

#include "perception/sim_frames.hpp"
#include "racetick/perception/color_gate_detector.hpp"
#include "racetick/perception/corner_keypoints.hpp"
#include "support/catch.hpp"

using namespace racetick;

namespace {

struct Scores {
  int eligible = 0, found = 0;  // gates fully visible, opening >= 20 px wide
  int detections = 0, false_dets = 0;
  std::vector<double> corner_err;  // px, all four corners of found eligible gates
  int corners_missing = 0;
};

Scores evaluate(const sim::RenderOptions& options, int per_track, std::uint64_t seed) {
  Scores s;
  ColorGateDetector detector;
  GateCornerModel corners;
  for (const test::SimFrame& f : test::sim_frames(options, per_track, seed)) {
    const Detections d = detector.detect(f.view());
    s.detections += static_cast<int>(d.size());
    for (const Detection& det : d) {
      bool matches_gate = false;  // any gate, partial views included
      for (const sim::GateTruth& g : f.truth.gates)
        matches_gate = matches_gate || test::iou(det.bbox, g.bbox) > 0.3;
      if (!matches_gate) ++s.false_dets;
    }
    for (const sim::GateTruth& g : f.truth.gates) {
      if (!g.fully_visible || g.inner_width_px < 20.0) continue;
      ++s.eligible;
      const Detection* best = nullptr;
      double best_iou = 0.5;
      for (const Detection& det : d) {
        const double u = test::iou(det.bbox, g.bbox);
        if (u > best_iou) best_iou = u, best = &det;
      }
      if (best == nullptr) continue;
      ++s.found;
      const auto c = corners.locate(f.view(), *best);
      if (!c || !c->complete()) {
        ++s.corners_missing;
        continue;
      }
      for (std::size_t k = 0; k < 4; ++k) s.corner_err.push_back((c->px[k] - g.inner_corners_px[k]).norm());
    }
  }
  return s;
}

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

}  // namespace

TEST_CASE("vq1 look, shipped tracks: detector recall, precision and corner error on sim frames") {
  sim::RenderOptions options;  // vq1, sensor noise sigma 2
  options.noise_sigma = 2.0;
  const Scores s = evaluate(options, 60, 7);
  const double recall = static_cast<double>(s.found) / s.eligible;
  const double precision = 1.0 - static_cast<double>(s.false_dets) / std::max(1, s.detections);
  const double median = quantile(s.corner_err, 0.5);
  const double p95 = quantile(s.corner_err, 0.95);
  WARN("vq1: eligible " << s.eligible << " recall " << recall << " precision " << precision
                        << " corner median " << median << " px p95 " << p95 << " px, corners missing "
                        << s.corners_missing);
  REQUIRE(s.eligible > 150);
  // Regression guards at the measured level (issue 4 asks recall >= 0.98, median <= 0.5 px,
  // p95 <= 1.5 px: not reached yet, see docs/perception.md "Gaps").
  CHECK(recall >= 0.85);
  CHECK(precision >= 0.95);
  CHECK(median <= 1.0);
  CHECK(static_cast<double>(s.corners_missing) <= 0.05 * s.found);
}

TEST_CASE("vq2 frames: gate-coloured distractor boxes and poles are not taken for gates") {
  sim::RenderOptions options;
  options.look = sim::Look::vq2;  // 12 distractors, 70 % gate-orange; the gates themselves are grey
  const Scores s = evaluate(options, 60, 11);
  WARN("vq2: " << s.detections << " detections, " << s.false_dets << " not on a gate, over 180 frames");
  // The grey gates are not highlighted, so the colour detector sees only distractors here: at
  // most one false box per 100 frames.
  CHECK(s.false_dets <= 2);
}
