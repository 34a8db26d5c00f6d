// Test support for races on the learned perception (tests/harness): the shipped gate network as race_sim
// builds it for `--look vq2`, and the estimator config with that model's gate-fix noise
// (data/models/gate_net.eskf.json), as race_sim loads it on VQ2 telemetry.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "racetick/estimation/eskf_config.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/io/config_json.hpp"
#include "racetick/io/json_fields.hpp"
#include "racetick/perception/dnn/gate_net.hpp"
#include "racetick/sim/simulator.hpp"

namespace racetick::test {

/// The shipped GateNet's detector and keypoint stages, told `cfg`'s camera and gate; OpenCV on the
/// calling thread (one core), as race_sim runs it.
inline auto shipped_gate_net(const RaceTickConfig& cfg) {
  cv::setNumThreads(1);
  return dnn::make_gate_net({.model_path = std::string(RACETICK_DATA_DIR) + "/models/gate_net.onnx",
                             .camera = cfg.camera,
                             .gate = cfg.gate});
}

/// harness::eskf_config_for(simulator) with the shipped model's gate-fix noise.
inline EskfConfig learned_eskf_config_for(const sim::Simulator& simulator) {
  EskfConfig eskf = harness::eskf_config_for(simulator);
  const std::string sidecar = std::string(RACETICK_DATA_DIR) + "/models/gate_net.eskf.json";
  config_from_json(json_fields::load_file(sidecar), json_fields::Source(sidecar), "", eskf, /*strict=*/true);
  return eskf;
}

}  // namespace racetick::test
