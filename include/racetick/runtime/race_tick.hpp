// RaceTick: one camera frame + telemetry in, one guarded command out, in the seed design's order
// (docs/architecture.md, "One tick"): the StateEstimator (IMU samples, telemetry), perception
// (detect, select, corners, square PnP -> gate fix, SAMD, IGPP), state transition, command (Controller or
// fixed behaviour, then the guard), log hand-off. Every stage is timed into the TickRecord and the
// BudgetMonitor; tick() is noexcept and does not allocate. With a TrackMap and a MapSeededFuser each new
// target starts from the map (RaceTickConfig::track_map).
#pragma once

#include <chrono>
#include <cmath>
#include <optional>
#include <span>
#include <type_traits>
#include <utility>

#include "racetick/concepts/controller.hpp"
#include "racetick/concepts/depth_refiner.hpp"
#include "racetick/concepts/detector.hpp"
#include "racetick/concepts/fuser.hpp"
#include "racetick/concepts/keypoint_model.hpp"
#include "racetick/concepts/logger.hpp"
#include "racetick/concepts/pose_solver.hpp"
#include "racetick/concepts/state_estimator.hpp"
#include "racetick/concepts/target_selector.hpp"
#include "racetick/core/camera.hpp"
#include "racetick/core/command_guard.hpp"
#include "racetick/core/drone_state.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/core/image_view.hpp"
#include "racetick/core/telemetry.hpp"
#include "racetick/core/tick_record.hpp"
#include "racetick/core/track_map.hpp"
#include "racetick/estimation/pass_through_estimator.hpp"
#include "racetick/geometry/rolling_shutter.hpp"
#include "racetick/perception/target_selector.hpp"
#include "racetick/runtime/budget_monitor.hpp"
#include "racetick/runtime/map_prior_config.hpp"
#include "racetick/state/race_state_machine.hpp"
#include "racetick/state/state_behaviours.hpp"

namespace racetick {

struct RaceTickConfig {
  Camera camera = Camera::ai_grand_prix();
  GateModel gate;
  RaceStateConfig state;
  StateBehaviourConfig behaviours;
  CommandLimits limits;
  /// Gate poses in the world NED frame of the drone state's q_wb (and position, when present).
  /// Used as a prior for each new target when the Fuser models MapSeededFuser; empty: vision
  /// only. A map-based StateEstimator takes its own copy at construction.
  std::optional<TrackMap> track_map;
  MapPriorConfig map_prior;
  /// Noise of the drone state's velocity (when it has one) fed to a VelocityAidedFuser; <= 0: unused.
  /// An estimated velocity counts with the larger of this and its own sigma.
  double telemetry_velocity_sigma_mps = 0.2;
};

/// The field table of meta.json's "configuration". camera and gate are not in it: meta.json records
/// them in its own "camera" and "gate" (RunMeta), and race_config_from_meta reads them from there.
template <class V>
void fields(V& v, RaceTickConfig& c) {
  v.group("state", c.state);
  v.group("behaviours", c.behaviours);
  v.group("limits", c.limits);
  v.field("track_map", c.track_map);
  v.group("map_prior", c.map_prior);
  v.field("telemetry_velocity_sigma_mps", c.telemetry_velocity_sigma_mps);
}

/// One frame's input. The IMU samples are those taken after the previous frame, up to this one
/// (time order; the StateEstimator and the fuser propagate with each). Empty: the telemetry's
/// own gyro and accelerometer stand in as one sample at the frame's time.
struct TickInput {
  ImageView frame;
  Telemetry telemetry;
  std::span<const ImuSample> imu_since_last_frame{};
};

template <class DetectorT, class KeypointModelT, class PoseSolverT, class FuserT, class ControllerT,
          class DepthRefinerT = NullDepthRefiner, class LoggerT = NullLogger,
          class TargetSelectorT = ContinuitySelector, class EstimatorT = PassThroughEstimator>
class RaceTick {
  // One readable line per missing piece, rather than a page of template noise.
  static_assert(
      Detector<DetectorT>,
      "racetick::RaceTick: the Detector policy needs `Detections detect(const ImageView&) noexcept`");
  static_assert(KeypointModel<KeypointModelT>,
                "racetick::RaceTick: the KeypointModel policy needs `std::optional<GateCorners> "
                "locate(const ImageView&, const Detection&) noexcept`");
  static_assert(PoseSolver<PoseSolverT>,
                "racetick::RaceTick: the PoseSolver policy needs `std::optional<GatePose> solve(const "
                "PoseQuery&) noexcept`");
  static_assert(Fuser<FuserT>,
                "racetick::RaceTick: the Fuser policy needs `propagate(const ImuSample&)`, "
                "`vision_update(const VisionMeasurement&)`, `FusedGate estimate(double) const` and "
                "`reset()`, all noexcept");
  static_assert(Controller<ControllerT>,
                "racetick::RaceTick: the Controller policy needs `Command compute(const ControlInput&) "
                "noexcept` and `reset() noexcept`");
  static_assert(DepthRefiner<DepthRefinerT>,
                "racetick::RaceTick: the DepthRefiner policy needs `observe(const DepthObservation&)`, "
                "`bool has_estimate() const`, `Eigen::Vector3d estimate() const` and `reset()`, all "
                "noexcept");
  static_assert(Logger<LoggerT>,
                "racetick::RaceTick: the Logger policy needs `bool submit(const TickRecord&, const "
                "ImageView&) noexcept`");
  static_assert(TargetSelector<TargetSelectorT>,
                "racetick::RaceTick: the TargetSelector policy needs `std::optional<std::size_t> "
                "select(const Detections&, const SelectionContext&) noexcept`, `on_gate_passed()` and "
                "`reset()`, all noexcept");
  static_assert(StateEstimator<EstimatorT>,
                "racetick::RaceTick: the StateEstimator policy needs `propagate(const ImuSample&)`, "
                "`telemetry_update(const Telemetry&)`, `gate_update(const GateFix&)`, `DroneState "
                "state() const` and `reset()`, all noexcept");

 public:
  using clock = std::chrono::steady_clock;

  explicit RaceTick(RaceTickConfig config, DetectorT detector = DetectorT(),
                    KeypointModelT keypoints = KeypointModelT(), PoseSolverT solver = PoseSolverT(),
                    FuserT fuser = FuserT(), ControllerT controller = ControllerT(),
                    DepthRefinerT refiner = DepthRefinerT(), LoggerT logger = LoggerT(),
                    TargetSelectorT selector = TargetSelectorT(), EstimatorT estimator = EstimatorT())
      : config_(std::move(config)),
        detector_(std::move(detector)),
        keypoints_(std::move(keypoints)),
        solver_(std::move(solver)),
        fuser_(std::move(fuser)),
        controller_(std::move(controller)),
        refiner_(std::move(refiner)),
        logger_(std::move(logger)),
        selector_(std::move(selector)),
        estimator_(std::move(estimator)),
        state_machine_(config_.state),
        behaviours_(config_.behaviours),
        guard_(with_hover(config_.limits, config_.behaviours.hover_throttle)) {}

  /// Runs one tick. Never throws; the returned command is finite and inside the limits.
  TickRecord tick(const TickInput& in) noexcept {
    TickRecord rec;
    rec.sequence = sequence_++;
    rec.frame_id = in.frame.frame_id;
    rec.t_s = in.telemetry.t_s;
    rec.telemetry = in.telemetry;
    const auto t_tick = clock::now();
    const Camera& camera = config_.camera;

    // State estimation and IGPP propagation with the IMU samples since the previous frame (or this
    // frame's telemetry): the fuser gets each sample with the estimator's attitude at it.
    auto t0 = clock::now();
    if (in.imu_since_last_frame.empty()) {
      propagate(ImuSample{in.telemetry.t_s, in.telemetry.omega_frd_radps, in.telemetry.accel_frd_mps2,
                          in.telemetry.q_wb});
    } else {
      for (const ImuSample& s : in.imu_since_last_frame) propagate(s);
    }
    estimator_.telemetry_update(in.telemetry);
    drone_ = estimator_.state();
    if constexpr (VelocityAidedFuser<FuserT>) {
      // A known velocity (VQ1 telemetry, or the estimator's) pins the fuser's closing rate and keeps
      // a map prior's uncertainty from growing with an unobserved velocity.
      if (config_.telemetry_velocity_sigma_mps > 0.0 && drone_.velocity_valid &&
          drone_.v_world_ned_mps.allFinite()) {
        fuser_.velocity_update_world(drone_.v_world_ned_mps, std::max(config_.telemetry_velocity_sigma_mps,
                                                                      drone_.velocity_sigma_mps));
      }
    }
    if constexpr (MapSeededFuser<FuserT>) {
      if (rec.sequence == 0 && config_.map_prior.seed_first_gate) seed_first_gate(in.telemetry.t_s);
    }
    double igpp_s = seconds_since(t0);

    // 1. Perception.
    t0 = clock::now();
    if (!in.frame.empty()) rec.detections = detector_.detect(in.frame);
    rec.times.set(Stage::detector, seconds_since(t0));

    const FusedGate prior = fuser_.estimate(in.telemetry.t_s);
    rec.target_index = selector_.select(
        rec.detections, SelectionContext{prior, camera, state_machine_.gates_passed(), prev_gate_id_});
    if (rec.target_index && rec.detections[*rec.target_index].gate_id >= 0) {
      target_gate_id_ = rec.detections[*rec.target_index].gate_id;
    }

    if (rec.target_index) {
      t0 = clock::now();
      rec.corners = keypoints_.locate(in.frame, rec.detections[*rec.target_index]);
      rec.times.set(Stage::keypoints, seconds_since(t0));
    }
    // The corners the pose is solved from: with a rolling shutter, moved to the frame's time when
    // the pose solves from them (the record keeps the keypoint model's, which lie on the image).
    GateCorners corners_at_frame_time;
    if (rec.corners && rec.corners->complete()) {
      t0 = clock::now();
      corners_at_frame_time = *rec.corners;
      rec.pnp_pose =
          solver_.solve(PoseQuery{*rec.corners, camera, config_.gate, previous_pose_, in.telemetry.t_s});
      if (rec.pnp_pose && camera.rolling_readout_s > 0.0) {
        const GateCorners moved =
            to_reference_time(*rec.corners, camera, config_.gate, *rec.pnp_pose,
                              camera_motion(camera, in.telemetry.omega_frd_radps, drone_));
        if (auto p =
                solver_.solve(PoseQuery{moved, camera, config_.gate, previous_pose_, in.telemetry.t_s})) {
          rec.pnp_pose = p;
          corners_at_frame_time = moved;
        }
      }
      rec.times.set(Stage::pnp, seconds_since(t0));
    }
    if (rec.pnp_pose) {
      GatePose pose = *rec.pnp_pose;
      t0 = clock::now();
      refiner_.observe(DepthObservation{corners_at_frame_time, *rec.pnp_pose, camera, config_.gate,
                                        in.telemetry, drone_, prior, in.telemetry.t_s});
      if (refiner_.has_estimate()) {
        const Eigen::Vector3d refined = refiner_.estimate();
        if (refined.allFinite() && refined.z() > 0.0) {
          pose.p_cam_gate_m = refined;
          rec.depth_refined = true;
        }
      }
      rec.times.set(Stage::samd, seconds_since(t0));
      rec.gate_cam_m = pose.p_cam_gate_m;
      previous_pose_ = pose;

      t0 = clock::now();
      const double conf = rec.detections[*rec.target_index].confidence;
      if (!off_map(pose, camera)) {
        fuser_.vision_update(
            VisionMeasurement{pose, camera.T_body_cam, conf, rec.depth_refined, in.telemetry.t_s});
      }
      igpp_s += seconds_since(t0);
    }
    t0 = clock::now();
    rec.fused = fuser_.estimate(in.telemetry.t_s);
    rec.times.set(Stage::igpp, igpp_s + seconds_since(t0));
    if (rec.pnp_pose) {
      // The gate fix of the drone state (raw PnP: SAMD's range is fused with the state's velocity),
      // at the frame's capture time: a late frame's fix is older than the telemetry.
      estimator_.gate_update(GateFix{*rec.pnp_pose, camera.T_body_cam, gate_to_fly_index(),
                                     rec.detections[*rec.target_index].confidence, rec.fused,
                                     in.frame.t_capture_s});
      drone_ = estimator_.state();
    }
    rec.drone = drone_;
    if (rec.fused.valid && std::isfinite(rec.fused.p_body_gate_m.y())) {
      behaviours_.set_last_bearing_sign(rec.fused.p_body_gate_m.y());
    }

    // 2. State transition. A gate the map prior predicts (not yet seen) counts as the target being
    // tracked: the state machine must not SEEK, nor wait in IDLE, while the prior is fresh.
    t0 = clock::now();
    if constexpr (MapSeededFuser<FuserT>) rec.map_prior = rec.fused.valid && fuser_.prior_only();
    bool detected = rec.target_index.has_value() || rec.map_prior;
    // The frame that would take APPROACH to SEEK reseeds from the map instead (what SEEK would do a
    // frame later): that SEEK frame cost a pilot at speed its plan and a fixed command mid-leg.
    if constexpr (MapSeededFuser<FuserT>) {
      if (!detected && state_machine_.seeks_on_next_miss() && reseed_lost_target(in.telemetry.t_s)) {
        rec.fused = fuser_.estimate(in.telemetry.t_s);
        detected = rec.map_prior = rec.fused.valid && fuser_.prior_only();
      }
    }
    std::optional<double> distance;
    if (rec.fused.valid && std::isfinite(rec.fused.range_m())) distance = rec.fused.range_m();
    rec.transition =
        state_machine_.step(StateInput{detected, distance, &in.telemetry, &drone_, drone_in_target_gate()});
    rec.state = rec.transition.to;
    if (rec.transition.gate_passed) on_gate_passed(rec.fused, in.telemetry.t_s);
    if (rec.transition.changed()) {
      controller_.reset();
      behaviours_.on_enter(rec.state, in.telemetry);
      if constexpr (MapSeededFuser<FuserT>) {
        if (rec.state == RaceState::seek) reseed_lost_target(in.telemetry.t_s);
      }
    }
    rec.times.set(Stage::state, seconds_since(t0));

    // 3. Command.
    t0 = clock::now();
    const double dt = guarded_dt(in.telemetry.t_s);
    if (rec.state == RaceState::approach || rec.state == RaceState::transit) {
      rec.command_raw = controller_.compute(ControlInput{in.telemetry, drone_, rec.fused, rec.corners, camera,
                                                         last_command_, rec.state, detected,
                                                         rec.transition.gates_passed, dt});
    } else {
      rec.command_raw = behaviours_.command(rec.state, in.telemetry, drone_);
    }
    rec.command = guard_.apply(rec.command_raw, dt);
    last_command_ = rec.command;
    last_t_s_ = in.telemetry.t_s;
    rec.times.set(Stage::controller, seconds_since(t0));

    // 4. Log hand-off. The record carries every stage but its own log time and the total.
    t0 = clock::now();
    rec.times.set(Stage::total, seconds_since(t_tick));
    if (!logger_.submit(rec, in.frame)) ++log_rejections_;
    rec.times.set(Stage::log, seconds_since(t0));
    rec.times.set(Stage::total, seconds_since(t_tick));
    budget_monitor_.record(rec.times);
    return rec;
  }

  [[nodiscard]] RaceState state() const noexcept { return state_machine_.state(); }
  [[nodiscard]] int gates_passed() const noexcept { return state_machine_.gates_passed(); }
  [[nodiscard]] std::uint64_t log_rejections() const noexcept { return log_rejections_; }
  [[nodiscard]] const RaceTickConfig& config() const noexcept { return config_; }
  [[nodiscard]] const CommandGuard& guard() const noexcept { return guard_; }
  /// Per-stage latency histograms and overrun counts of every tick so far (seed budgets unless set
  /// otherwise). Read it from the thread that ticks, or between ticks.
  [[nodiscard]] const BudgetMonitor& budget_monitor() const noexcept { return budget_monitor_; }
  BudgetMonitor& budget_monitor() noexcept { return budget_monitor_; }

  DetectorT& detector() noexcept { return detector_; }
  KeypointModelT& keypoints() noexcept { return keypoints_; }
  PoseSolverT& pose_solver() noexcept { return solver_; }
  FuserT& fuser() noexcept { return fuser_; }
  ControllerT& controller() noexcept { return controller_; }
  DepthRefinerT& depth_refiner() noexcept { return refiner_; }
  LoggerT& logger() noexcept { return logger_; }
  TargetSelectorT& selector() noexcept { return selector_; }
  EstimatorT& estimator() noexcept { return estimator_; }
  /// The drone state every consumer of the last tick read (after its gate fix, if any).
  [[nodiscard]] const DroneState& drone_state() const noexcept { return drone_; }

 private:
  static double seconds_since(clock::time_point t0) noexcept {
    return std::chrono::duration<double>(clock::now() - t0).count();
  }
  static CommandLimits with_hover(CommandLimits limits, double hover) noexcept {
    limits.hover_throttle = hover;
    return limits;
  }

  void propagate(ImuSample s) noexcept {
    estimator_.propagate(s);
    const DroneState d = estimator_.state();
    if (d.attitude_valid) s.q_wb = d.q_wb;
    fuser_.propagate(s);
  }

  double guarded_dt(double t_s) const noexcept {
    if (!last_t_s_ || !std::isfinite(t_s)) return config_.limits.nominal_dt_s;
    const double dt = t_s - *last_t_s_;
    if (!std::isfinite(dt) || dt <= 0.0) return config_.limits.nominal_dt_s;
    return std::min(dt, config_.limits.max_dt_s);
  }

  void on_gate_passed(const FusedGate& passed, double t_s) noexcept {
    prev_gate_id_ = target_gate_id_;
    target_gate_id_ = -1;
    fuser_.reset();
    refiner_.reset();
    selector_.on_gate_passed();
    previous_pose_.reset();
    if constexpr (MapSeededFuser<FuserT>) seed_next_gate(passed, t_s);
  }

  // Map prior for the gate after the one just passed (see the header comment).
  void seed_next_gate(const FusedGate& passed, double t_s) noexcept requires MapSeededFuser<FuserT> {
    const TrackGate* next_gate = gate_to_fly();
    if (next_gate == nullptr) return;
    const TrackGate& next = *next_gate;
    const auto& gates = config_.track_map->gates;
    const int n = static_cast<int>(gates.size());
    const TrackGate& prev = gates[static_cast<std::size_t>((state_machine_.gates_passed() + n - 1) % n)];
    const Eigen::Matrix3d R_wb = drone_.q_wb.normalized().toRotationMatrix();
    Eigen::Vector3d p_rel;
    Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
    if (drone_.position_valid && drone_.p_world_ned_m.allFinite()) {
      p_rel = next.p_world_ned_m - drone_.p_world_ned_m;
      P = Eigen::Matrix3d::Identity() * (drone_.position_sigma_m * drone_.position_sigma_m);
    } else {
      // Where the passed gate was (its fused track, by now a short prediction) plus the map's
      // offset between the two gates.
      if (!passed.p_body_gate_m.allFinite() || !passed.P_position_m2.allFinite()) return;
      p_rel = R_wb * passed.p_body_gate_m + (next.p_world_ned_m - prev.p_world_ned_m);
      P = R_wb * passed.P_position_m2 * R_wb.transpose();
    }
    seed(next, p_rel, P, t_s);
  }

  // The target lost with a map and a position: the gate still to fly is where the map puts it (see
  // MapPriorConfig::reseed_on_seek). It counts as tracked: APPROACH goes on, or SEEK ends next tick.
  // True when it seeded one.
  bool reseed_lost_target(double t_s) noexcept requires MapSeededFuser<FuserT> {
    if (!config_.map_prior.reseed_on_seek || !drone_.position_valid || !drone_.p_world_ned_m.allFinite())
      return false;
    const TrackGate* gate = gate_to_fly();
    if (gate == nullptr) return false;
    refiner_.reset();
    previous_pose_.reset();
    const double s = drone_.position_sigma_m;
    seed(*gate, gate->p_world_ned_m - drone_.p_world_ned_m, Eigen::Matrix3d::Identity() * (s * s), t_s);
    return true;
  }

  // True when the map and the drone state put neither the gate to fly nor the one after it within
  // MapPriorConfig::vision_gate_sigmas of `pose` (false without a map, a pose or the check). The
  // one after it: at speed the camera sees the next gate a few frames before the pass is counted,
  // and the fused track moving on to it is what ends TRANSIT then.
  [[nodiscard]] bool off_map(const GatePose& pose, const Camera& camera) const noexcept {
    const double k = config_.map_prior.vision_gate_sigmas;
    const int i = gate_to_fly_index();
    if (!(k > 0.0) || i < 0 || !drone_.position_valid || !drone_.attitude_valid ||
        !drone_.p_world_ned_m.allFinite() || !drone_.q_wb.coeffs().allFinite())
      return false;
    const Eigen::Vector3d seen_rel = drone_.q_wb.normalized() * (camera.T_body_cam * pose.p_cam_gate_m);
    const double s_drone = std::isfinite(drone_.position_sigma_m) ? drone_.position_sigma_m : 0.0;
    const auto& gates = config_.track_map->gates;
    const auto near = [&](std::size_t g) {
      const Eigen::Vector3d map_rel = gates[g].p_world_ned_m - drone_.p_world_ned_m;
      const double s_pos = config_.map_prior.position_sigma_m;
      const double s_heading = config_.map_prior.heading_sigma_rad * map_rel.norm();
      const double sigma2 = s_pos * s_pos + s_heading * s_heading + s_drone * s_drone;
      return (seen_rel - map_rel).squaredNorm() <= k * k * sigma2;
    };
    const std::size_t g = static_cast<std::size_t>(i);
    return !near(g) && !near((g + 1) % gates.size());
  }

  // The drone state's position in the frame of the map's gate the race needs next (the state
  // machine's map-confirmed pass), when there are both.
  [[nodiscard]] std::optional<Eigen::Vector3d> drone_in_target_gate() const noexcept {
    const TrackGate* gate = gate_to_fly();
    if (gate == nullptr || !drone_.position_valid || !drone_.p_world_ned_m.allFinite()) return std::nullopt;
    return Eigen::Vector3d(gate->R_world_gate().transpose() * (drone_.p_world_ned_m - gate->p_world_ned_m));
  }

  // The map's gate the race needs next (after gates_passed() passes, laps wrapping), or none (no map,
  // or the race's gate count reached).
  [[nodiscard]] const TrackGate* gate_to_fly() const noexcept {
    const int i = gate_to_fly_index();
    return i < 0 ? nullptr : &config_.track_map->gates[static_cast<std::size_t>(i)];
  }
  [[nodiscard]] int gate_to_fly_index() const noexcept {
    if (!config_.track_map || config_.track_map->gates.empty()) return -1;
    const int n = static_cast<int>(config_.track_map->gates.size());
    const int passed_count = state_machine_.gates_passed();
    if (config_.state.gate_count > 0 && passed_count >= config_.state.gate_count) return -1;
    return passed_count % n;
  }

  void seed_first_gate(double t_s) noexcept requires MapSeededFuser<FuserT> {
    if (!config_.track_map || config_.track_map->gates.empty()) return;
    const Eigen::Vector3d p_drone = drone_.position_valid && drone_.p_world_ned_m.allFinite()
                                        ? drone_.p_world_ned_m
                                        : config_.track_map->start_p_world_ned_m;
    const TrackGate& first = config_.track_map->gates.front();
    seed(first, first.p_world_ned_m - p_drone, Eigen::Matrix3d::Zero(), t_s);
  }

  void seed(const TrackGate& gate, const Eigen::Vector3d& p_rel, const Eigen::Matrix3d& P_extra,
            double t_s) noexcept requires MapSeededFuser<FuserT> {
    const double s_pos = config_.map_prior.position_sigma_m;
    const double s_heading = config_.map_prior.heading_sigma_rad * p_rel.norm();
    const Eigen::Matrix3d P = P_extra + Eigen::Matrix3d::Identity() * (s_pos * s_pos + s_heading * s_heading);
    const Eigen::Vector3d n_world = gate.R_world_gate().col(2);
    fuser_.seed_target(p_rel, P, n_world, t_s);
  }

  RaceTickConfig config_;
  DetectorT detector_;
  KeypointModelT keypoints_;
  PoseSolverT solver_;
  FuserT fuser_;
  ControllerT controller_;
  DepthRefinerT refiner_;
  LoggerT logger_;
  TargetSelectorT selector_;
  EstimatorT estimator_;
  DroneState drone_;
  RaceStateMachine state_machine_;
  StateBehaviours behaviours_;
  CommandGuard guard_;
  BudgetMonitor budget_monitor_;

  std::optional<GatePose> previous_pose_;
  std::optional<double> last_t_s_;
  Command last_command_{};
  int prev_gate_id_ = -1;    ///< id of the last passed gate (-1: unknown)
  int target_gate_id_ = -1;  ///< id of the current target when detections carry ids
  std::uint64_t sequence_ = 0;
  std::uint64_t log_rejections_ = 0;
};

}  // namespace racetick
