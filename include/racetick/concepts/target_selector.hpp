// TargetSelector: picks the gate to fly to among a frame's detections.
//   std::optional<std::size_t> select(const Detections&, const SelectionContext&) noexcept;
//   void on_gate_passed() noexcept;   // the current target was just passed: never re-target it
//   void reset() noexcept;
#pragma once

#include <concepts>
#include <cstddef>
#include <optional>

#include "racetick/core/camera.hpp"
#include "racetick/core/detection.hpp"
#include "racetick/core/fused_gate.hpp"

namespace racetick {

struct SelectionContext {
  const FusedGate& fused;  ///< prediction of the current target (check .valid)
  const Camera& camera;
  int gates_passed = 0;   ///< index of the gate being flown to, in track order
  int prev_gate_id = -1;  ///< gate id of the last passed gate, when detections carry ids
};

template <class T>
concept TargetSelector = requires(T& selector, const Detections& detections,
                                  const SelectionContext& context) {
  { selector.select(detections, context) }
  noexcept->std::same_as<std::optional<std::size_t>>;
  { selector.on_gate_passed() }
  noexcept;
  { selector.reset() }
  noexcept;
};

}  // namespace racetick
