// EskfConfig: the settings of the error-state filter (estimation/eskf_estimator.hpp): IMU noise and
// bias walks, initial uncertainty, the rotor-drag model, the gate-fix noise and gate, relative
// updates, relocalisation and late fixes; `fields()` is its JSON table. Meanings and the shipped
// values: docs/estimation.md, "Tuning".
#pragma once

#include "racetick/core/telemetry.hpp"
#include "racetick/estimation/detail/gate_fix_model.hpp"

namespace racetick {

struct EskfConfig {
  // IMU noise per sample and bias random walks (the simulator's ImuConfig defaults, widened for
  // the integration error of a ~55 Hz IMU).
  double gyro_noise_radps = 0.02;
  double accel_noise_mps2 = 0.25;
  double gyro_bias_walk_radps_sqrt_s = 5e-4;
  double accel_bias_walk_mps2_sqrt_s = 5e-3;
  // Initial 1-sigma uncertainty.
  double init_tilt_sigma_rad = 0.02;
  double init_yaw_sigma_rad = 0.03;
  double init_position_sigma_m = 0.2;
  double init_velocity_sigma_mps = 0.1;
  double init_gyro_bias_sigma_radps = 0.01;
  double init_accel_bias_sigma_mps2 = 0.1;
  /// Rotor drag: horizontal body specific force = -(drag_linear_per_s v + drag_cubic_s_per_m2 v^3)
  /// per axis of the body velocity (the vehicle's drag over its mass); thrust acts along body z.
  double drag_linear_per_s = 0.08 / 0.75;
  double drag_cubic_s_per_m2 = 1.5e-3 / 0.75;
  double drag_sigma_mps2 = 0.3;  ///< accelerometer noise + drag model error; <= 0: no drag update
  /// Gate fixes: PnP noise model and the Mahalanobis gate (chi-square, 6 dof; 22.5 ~ 99.9 %).
  GateFixNoise fix;
  double fix_gate_chi2 = 22.5;
  /// A fix that fails fix_gate_chi2 is taken for the gate centre alone (rotation dropped) when that
  /// passes this gate (chi-square, 3 dof; 16.3 ~ 99.9 %): the learned corners' PnP rotations are
  /// often flipped by the planar ambiguity while their centres are good. <= 0: off.
  double fix_position_chi2 = 16.3;
  /// The gate's outer side over its opening's (GateModel: 2.7 m / 1.5 m;
  /// harness::eskf_config_for sets it from the simulated gate). A far gate seen through a
  /// near one's opening is often boxed by its outer frame (the learned detector at a race start), and
  /// its square PnP pose then says "an opening at 1 / ratio of that gate's range": a wrong fix of
  /// whichever gate is near that point. A fix the map explains better with its position scaled by
  /// this ratio (it passes fix_gate_chi2, or fix_position_chi2 for its centre, at a Mahalanobis
  /// distance^2 below the opening's by more than outer_frame_penalty) is dropped, counted, and
  /// neither updates nor relocalises the filter. <= 1: off.
  double outer_frame_ratio = 2.7 / 1.5;
  /// 0: the likelier explanation wins. Its price: a fix of the near gate whose estimate is off, with
  /// a gate standing near `ratio` times its range, can be dropped (1 in ~1,500 in three races). A
  /// positive penalty keeps more of those, and takes more outer frames: in the vq2-look races
  /// 1 flew as 0, 2-4 lost 1-2 of 30 (docs/estimation.md, "Outer frames").
  double outer_frame_penalty = 0.0;
  double min_fix_confidence = 0.3;  ///< detections below this confidence are not used
  double max_imu_dt_s = 0.2;        ///< a longer gap between samples is propagated at this step
  /// Impacts: a specific force above this (8 g; flight gives at most thrust plus drag, ~5 g at
  /// racing speed) is a collision, which the IMU sees as a spike of hundreds of m/s^2. It is
  /// propagated clamped to this norm, the velocity and attitude uncertainty grow by the sigmas below
  /// (the knock's effect is unknown), and the drag update skips it. Integrated raw, one spike put the
  /// velocity thousands of m/s off for good (circuit seed 6, vq2 look). <= 0: off.
  double impact_accel_mps2 = 8.0 * gravity_mps2;
  double impact_velocity_sigma_mps = 3.0;
  double impact_attitude_sigma_rad = 0.1;
  /// Relative updates from fixes no map gate takes: the drone's displacement between two sightings
  /// of one object (within relative_match_m of each other in the world) over a baseline of
  /// [relative_min_baseline_s, relative_max_baseline_s] is a mean-velocity measurement, gated at
  /// relative_chi2 (3 dof; 11.3 ~ 99 %); <= 0 turns them off.
  double relative_chi2 = 11.3;
  double relative_min_baseline_s = 0.4;
  double relative_max_baseline_s = 1.0;
  double relative_match_m = 1.5;
  /// Relocalisation: after this many consecutive rejected fixes (the filter sure of a state the
  /// camera contradicts: a displaced map gate, a wrong calibration, a diverged estimate) the position,
  /// velocity and heading uncertainty is widened by these sigmas and the fix retried, accepted only
  /// against the gate the race flies next. <= 0: never.
  int relocalise_after_rejections = 15;
  double relocalise_position_sigma_m = 3.0;
  double relocalise_velocity_sigma_mps = 1.5;
  double relocalise_yaw_sigma_rad = 0.15;
  /// Late fixes (a frame delivered after its capture time, GateFix::t_s older than the filter): the
  /// filter keeps its state after each of its last history_steps steps (IMU samples, frame times,
  /// fixes), goes back to the capture time, takes the fix there and re-runs the steps since, the
  /// fixes taken since among them. A fix older than max_fix_delay_s or than the history is dropped
  /// (counted). <= 0: a late fix is taken at the filter's time, as if on time.
  double max_fix_delay_s = 0.25;
  int history_steps = 64;
};

template <class V>
void fields(V& v, EskfConfig& c) {
  v.field("gyro_noise_radps", c.gyro_noise_radps);
  v.field("accel_noise_mps2", c.accel_noise_mps2);
  v.field("gyro_bias_walk_radps_sqrt_s", c.gyro_bias_walk_radps_sqrt_s);
  v.field("accel_bias_walk_mps2_sqrt_s", c.accel_bias_walk_mps2_sqrt_s);
  v.field("init_tilt_sigma_rad", c.init_tilt_sigma_rad);
  v.field("init_yaw_sigma_rad", c.init_yaw_sigma_rad);
  v.field("init_position_sigma_m", c.init_position_sigma_m);
  v.field("init_velocity_sigma_mps", c.init_velocity_sigma_mps);
  v.field("init_gyro_bias_sigma_radps", c.init_gyro_bias_sigma_radps);
  v.field("init_accel_bias_sigma_mps2", c.init_accel_bias_sigma_mps2);
  v.field("drag_linear_per_s", c.drag_linear_per_s);
  v.field("drag_cubic_s_per_m2", c.drag_cubic_s_per_m2);
  v.field("drag_sigma_mps2", c.drag_sigma_mps2);
  v.group("fix", c.fix);
  v.field("fix_gate_chi2", c.fix_gate_chi2);
  v.field("fix_position_chi2", c.fix_position_chi2);
  v.field("outer_frame_ratio", c.outer_frame_ratio);
  v.field("outer_frame_penalty", c.outer_frame_penalty);
  v.field("min_fix_confidence", c.min_fix_confidence);
  v.field("max_imu_dt_s", c.max_imu_dt_s);
  v.field("impact_accel_mps2", c.impact_accel_mps2);
  v.field("impact_velocity_sigma_mps", c.impact_velocity_sigma_mps);
  v.field("impact_attitude_sigma_rad", c.impact_attitude_sigma_rad);
  v.field("relative_chi2", c.relative_chi2);
  v.field("relative_min_baseline_s", c.relative_min_baseline_s);
  v.field("relative_max_baseline_s", c.relative_max_baseline_s);
  v.field("relative_match_m", c.relative_match_m);
  v.field("relocalise_after_rejections", c.relocalise_after_rejections);
  v.field("relocalise_position_sigma_m", c.relocalise_position_sigma_m);
  v.field("relocalise_velocity_sigma_mps", c.relocalise_velocity_sigma_mps);
  v.field("relocalise_yaw_sigma_rad", c.relocalise_yaw_sigma_rad);
  v.field("max_fix_delay_s", c.max_fix_delay_s, 0.0, 2.0);
  v.field("history_steps", c.history_steps, 1, 4096);
}

}  // namespace racetick
