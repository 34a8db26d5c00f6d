// The race loop race_sim flies, built in one place for every case: the vision pipeline (colour
// detector and corner model, or the learned GateNet, then square PnP, SAMD, IGPP) or the truth-fed one
// (the simulator's truth for perception and fusion, PnP on the exact corners), with any controller and
// logger. The RaceTick lives on the stack for the call of `fly(tick)`, whose result is returned.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <utility>

#include "racetick/concepts/logger.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/sim/point_mass_bound.hpp"

namespace racetick::race_sim {

/// The vision pipeline's perception: "color" (colour detector + corner model) or "learned" (GateNet
/// as `gate_net` configures it, OpenCV dnn on one thread).
struct PerceptionChoice {
  std::string detector = "color";
  dnn::GateNetConfig gate_net{};
  ContinuitySelectorConfig selector{};  ///< every pipeline's target selector
};

/// meta.json's `selector_after_pass`: how the selector treats large or border-cut boxes right after
/// a pass. "track": taken when the fused track expects the target there (the default since
/// 2026-12-25); "seed": never (the seed's rule; runs logged before the field existed flew it).
inline constexpr const char* selector_after_pass_track = "track";
inline constexpr const char* selector_after_pass_seed = "seed";

/// The learned pipeline's corner refinement as meta.json's `gate_corner_refinement` names it: the
/// one race_sim flies, and the one runs logged before the field existed flew
/// (dnn::with_strongest_edge_refinement).
inline constexpr const char* front_face_refinement = "front_face_mid_plane";
inline constexpr const char* strongest_edge_refinement = "strongest_edge";

/// `pipeline` is "vision" or "truth"; `truth` is read only by the truth-fed stages. With `eskf` the
/// drone state is estimated by it (IMU-only telemetry), else the telemetry passes through.
template <class Controller, class Logger, class Fly>
decltype(auto) with_race_tick(const std::string& pipeline, const RaceTickConfig& config,
                              const harness::TruthSource* truth, Controller controller, Logger logger,
                              const std::optional<EskfEstimator>& eskf, const PerceptionChoice& perception,
                              Fly&& fly) {
  auto with_estimator = [&](auto estimator) -> decltype(auto) {
    using Estimator = decltype(estimator);
    if (pipeline == "vision" && perception.detector == "learned") {
      cv::setNumThreads(1);  // the network's forward pass on the calling thread (one core)
      dnn::GateNetConfig gate_net = perception.gate_net;
      gate_net.camera = config.camera;  // the camera and gate the pipeline is told, as the PnP's
      gate_net.gate = config.gate;
      auto [detector, keypoints] = dnn::make_gate_net(std::move(gate_net));
      harness::LearnedRaceTick<Controller, Logger, Estimator> tick(
          config, std::move(detector), std::move(keypoints), SquarePnpSolver(), IgppFuser(),
          std::move(controller), SamdDepthRefiner(), std::move(logger),
          ContinuitySelector(perception.selector), std::move(estimator));
      return fly(tick);
    }
    if (pipeline == "vision") {
      harness::VisionRaceTick<Controller, Logger, Estimator> tick(
          config, ColorGateDetector(), GateCornerModel(harness::corner_model_config_for(config)),
          SquarePnpSolver(), IgppFuser(), std::move(controller), SamdDepthRefiner(), std::move(logger),
          ContinuitySelector(perception.selector), std::move(estimator));
      return fly(tick);
    }
    harness::TruthRaceTick<Controller, SquarePnpSolver, Logger, Estimator> tick(
        config, harness::TruthDetector(truth), harness::TruthKeypoints(truth), SquarePnpSolver(),
        harness::TruthFuser(truth), std::move(controller), NullDepthRefiner(), std::move(logger),
        ContinuitySelector(perception.selector), std::move(estimator));
    return fly(tick);
  };
  if (eskf) return with_estimator(*eskf);
  return with_estimator(PassThroughEstimator());
}

}  // namespace racetick::race_sim
