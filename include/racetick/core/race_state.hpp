// The race state machine's vocabulary: the six race states and their names (as written in the log),
// why RECOVER was entered, and what one step of the machine did (state/race_state_machine.hpp).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

namespace racetick {

enum class RaceState : std::uint8_t { idle = 0, seek, approach, transit, recover, done };
inline constexpr std::size_t race_state_count = 6;

inline constexpr std::array<const char*, race_state_count> race_state_names{"IDLE",    "SEEK",    "APPROACH",
                                                                            "TRANSIT", "RECOVER", "DONE"};

inline constexpr const char* to_string(RaceState s) noexcept {
  return race_state_names[static_cast<std::size_t>(s)];
}

inline std::optional<RaceState> race_state_from_string(std::string_view name) noexcept {
  for (std::size_t i = 0; i < race_state_count; ++i) {
    if (name == race_state_names[i]) return static_cast<RaceState>(i);
  }
  return std::nullopt;
}

/// True in the states where the drone is expected to be flying (crash detection applies).
inline constexpr bool is_flying(RaceState s) noexcept {
  return s == RaceState::seek || s == RaceState::approach || s == RaceState::transit ||
         s == RaceState::recover;
}

enum class RecoverCause : std::uint8_t { none = 0, collision, accel_spike, attitude, altitude };

inline constexpr const char* to_string(RecoverCause c) noexcept {
  switch (c) {
    case RecoverCause::collision: return "collision";
    case RecoverCause::accel_spike: return "accel_spike";
    case RecoverCause::attitude: return "attitude";
    case RecoverCause::altitude: return "altitude";
    case RecoverCause::none: break;
  }
  return "none";
}

/// What happened in one step.
struct StateStep {
  RaceState from = RaceState::idle;
  RaceState to = RaceState::idle;
  bool gate_passed = false;  ///< a gate was passed this frame (counted once)
  int gates_passed = 0;      ///< total after this step
  RecoverCause recover_cause = RecoverCause::none;

  [[nodiscard]] bool changed() const noexcept { return from != to; }
};

}  // namespace racetick
