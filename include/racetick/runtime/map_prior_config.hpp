// MapPriorConfig: how RaceTick uses a track map prior (runtime/race_tick.hpp): seeding each new
// target from the map, reseeding a lost one, and keeping vision far from the map out of the fuser.
#pragma once

namespace racetick {

/// How RaceTick uses a track map prior (with a MapSeededFuser): gate 0 is seeded from the start
/// pose; after a pass the next gate is seeded at the map's (next - passed) offset from where the
/// passed gate was, or from the drone state's position when it has one, so the selector knows
/// where to look and the pilot turns towards a gate that is not in view yet.
struct MapPriorConfig {
  /// Position error of a seeded gate: map survey error plus where in the opening the drone passed.
  double position_sigma_m = 0.5;
  /// Heading (attitude yaw) error: the seeded gate's error grows with its distance by this much.
  double heading_sigma_rad = 0.05;
  /// Seed gate 0 on the first tick from the map's start pose (or the telemetry position).
  bool seed_first_gate = true;
  /// When the target is lost and the drone state has a position, seed the gate the race needs next
  /// again from the map: on the frame that would take APPROACH to SEEK (APPROACH goes on), and on
  /// entering SEEK otherwise. Without it, SEEK takes whichever gate comes into view first, and a
  /// wrong one passed desynchronises the gate count for the rest of the race.
  bool reseed_on_seek = true;
  /// A gate vision puts further than this many sigmas from where the map and the drone state put
  /// the gate to fly, and from the one after it (sigma^2 = position_sigma^2 + (heading_sigma *
  /// range)^2 + the state's position sigma^2), is neither: a distractor or another gate. It does
  /// not update the fuser (the drone state's estimator still sees the fix and associates it
  /// itself). Needs a map and a drone pose; <= 0: off.
  double vision_gate_sigmas = 4.0;
};

/// The field table (io/config_json.hpp): one line per member, its JSON key as in meta.json.
template <class V>
void fields(V& v, MapPriorConfig& c) {
  v.field("position_sigma_m", c.position_sigma_m);
  v.field("heading_sigma_rad", c.heading_sigma_rad);
  v.field("seed_first_gate", c.seed_first_gate);
  v.field("reseed_on_seek", c.reseed_on_seek);
  v.field("vision_gate_sigmas", c.vision_gate_sigmas);
}

}  // namespace racetick
