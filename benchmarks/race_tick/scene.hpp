// bench_race_tick's scenes: frames rendered by racetick::sim with the telemetry and IMU samples a
// host would pass with them, and the renderer's truth. Approaches to a gate at a given range (the
// pose changes every frame, as in flight) and the frames of a truth-fed PID race on a track.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "racetick/control/pid_pilot.hpp"
#include "racetick/core/image_view.hpp"
#include "racetick/core/image_view_mat.hpp"  // view_of
#include "racetick/core/telemetry.hpp"
#include "racetick/sim/renderer.hpp"
#include "racetick/sim/simulator.hpp"
#include "racetick/sim/track.hpp"

namespace racetick::bench {

/// One approach: frames rendered by racetick::sim with the telemetry and IMU samples a host would
/// pass with them, and the renderer's truth (to score detection and PnP accuracy).
struct Scene {
  std::string name;  ///< e.g. "near/vq1"
  sim::Look look = sim::Look::vq1;
  double range_m = 0.0;  ///< nominal range to the gate in the middle of the approach
  std::vector<cv::Mat> frames;
  std::vector<Telemetry> telemetry;
  std::vector<std::vector<ImuSample>> imu;  ///< samples since the previous frame (simulator rate)
  std::vector<sim::FrameTruth> truth;
  std::vector<int> target_gate_id;  ///< the gate the race flies next, per frame
};

/// The target gate 40 m north at 2 m height, facing north; a second one further on (background).
sim::Track bench_track();

/// A straight approach from 1.25 r to 0.75 r with a lateral and vertical weave, the nose-down pitch
/// of forward flight and attitude wobble.
Scene make_scene(const std::string& range_name, double range_m, sim::Look look, int n_frames,
                 const sim::SimConfig& sc, const sim::Track& track);

/// The frames of a race flown by the PID pilot on truth-fed perception (it passes the gates),
/// rendered in the given look: the views a race really produces.
Scene race_scene(const std::string& track_name, sim::Look look, int n_frames, const PidPilotConfig& pilot);

/// The truth of the target gate in frame k if all its corners are in front of the camera.
const sim::GateTruth* target_truth(const Scene& s, std::size_t k);

}  // namespace racetick::bench
