// Flies each shipped track in the simulator with a ground-truth follower (no perception): a smooth
// reference path through the gate centres, tracked with a position/velocity loop that outputs angle-mode
// commands: how a host drives racetick::sim::Simulator with its own controller (reset, then step with
// a command per camera period). Writes frames as PNG so a person can look, and prints the gates passed.
// (examples/sim_looks renders single frames with the Renderer alone.)
//
//   sim_scripted_flight [--out DIR] [--track NAME_OR_PATH] [--look vq1|vq2] [--every N] [--speed M_PER_S]
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "racetick/sim/simulator.hpp"

using racetick::Command;
using racetick::CommandMode;
using namespace racetick::sim;

namespace {

// Reference path: Catmull-Rom spline through points before, at and after each gate (along its axis),
// sampled by arc length.
class Path {
 public:
  explicit Path(const Track& t) {
    pts_.push_back(t.start_p_world_ned_m);
    Eigen::Vector3d prev_z =
        Eigen::AngleAxisd(t.start_yaw_rad, Eigen::Vector3d::UnitZ()) * Eigen::Vector3d::UnitX();
    for (int lap = 0; lap < t.laps; ++lap) {
      for (std::size_t i = 0; i < t.gates.size(); ++i) {
        const Eigen::Isometry3d T = t.T_world_gate(i);
        const Eigen::Vector3d z = T.linear().col(2);
        const Eigen::Vector3d c = T.translation();
        const Eigen::Vector3d before = c - 2.0 * z;
        // A next gate behind this one (split-S): turn back through a descending loop-like detour.
        if (prev_z.dot(z) < -0.5) {
          const Eigen::Vector3d prev = pts_.back();
          const Eigen::Vector3d back = prev_z;  // direction we were flying
          const Eigen::Vector3d right = Eigen::Vector3d(-back.y(), back.x(), 0.0).normalized();
          pts_.push_back(prev + 2.5 * back + 2.2 * right + 0.25 * (c - prev).z() * Eigen::Vector3d::UnitZ());
          pts_.push_back(prev + 1.5 * back + 4.4 * right + 0.6 * (c - prev).z() * Eigen::Vector3d::UnitZ());
          pts_.push_back(c + 3.5 * back + 2.0 * right);
        }
        pts_.push_back(before);
        pts_.push_back(c);
        pts_.push_back(c + 2.0 * z);
        prev_z = z;
      }
    }
    pts_.push_back(pts_.back() + (pts_.back() - pts_[pts_.size() - 2]).normalized() * 3.0);
    // Dense samples and cumulative length.
    for (std::size_t i = 0; i + 1 < pts_.size(); ++i) {
      for (int k = 0; k < 40; ++k) samples_.push_back(eval(i, k / 40.0));
    }
    samples_.push_back(pts_.back());
    s_.push_back(0.0);
    for (std::size_t i = 1; i < samples_.size(); ++i)
      s_.push_back(s_.back() + (samples_[i] - samples_[i - 1]).norm());
  }
  [[nodiscard]] double length() const { return s_.back(); }
  [[nodiscard]] Eigen::Vector3d at(double s) const {
    s = std::clamp(s, 0.0, length());
    const auto it = std::upper_bound(s_.begin(), s_.end(), s);
    const std::size_t j = std::min<std::size_t>(static_cast<std::size_t>(it - s_.begin()), s_.size() - 1);
    if (j == 0) return samples_.front();
    const double f = (s - s_[j - 1]) / std::max(1e-9, s_[j] - s_[j - 1]);
    return samples_[j - 1] + f * (samples_[j] - samples_[j - 1]);
  }

 private:
  [[nodiscard]] Eigen::Vector3d eval(std::size_t i, double u) const {
    const Eigen::Vector3d& p1 = pts_[i];
    const Eigen::Vector3d& p2 = pts_[i + 1];
    const Eigen::Vector3d p0 = i > 0 ? pts_[i - 1] : 2 * p1 - p2;
    const Eigen::Vector3d p3 = i + 2 < pts_.size() ? pts_[i + 2] : 2 * p2 - p1;
    const double u2 = u * u, u3 = u2 * u;
    return 0.5 * ((2 * p1) + (-p0 + p2) * u + (2 * p0 - 5 * p1 + 4 * p2 - p3) * u2 +
                  (-p0 + 3 * p1 - 3 * p2 + p3) * u3);
  }
  std::vector<Eigen::Vector3d> pts_, samples_;
  std::vector<double> s_;
};

double wrap(double a) {
  return std::remainder(a, 2.0 * std::numbers::pi);
}

// Ground-truth follower: PD on position/velocity to a carrot on the path, then thrust vector -> angle mode.
Command follow(const QuadState& s, const Path& path, double& s_ref, double speed, double dt,
               const SimConfig& cfg) {
  // Advance the carrot at the cruise speed but never run away from the drone.
  const double lead = 1.5;
  s_ref = std::min(s_ref + speed * dt, path.length());
  while ((path.at(s_ref) - s.p_world_ned_m).norm() > lead + 3.0 && s_ref > 0.0) s_ref -= 0.05;
  const Eigen::Vector3d p_ref = path.at(s_ref);
  const Eigen::Vector3d v_ref = (path.at(s_ref + 0.5) - path.at(s_ref - 0.5)).normalized() * speed;
  // Centripetal feed-forward from the path's curvature (second difference over +-1 m).
  const Eigen::Vector3d a_ff = (path.at(s_ref + 1.0) - 2.0 * p_ref + path.at(s_ref - 1.0)) * (speed * speed);
  Eigen::Vector3d a_des = a_ff + 6.0 * (p_ref - s.p_world_ned_m) + 4.5 * (v_ref - s.v_world_ned_mps);
  if (a_des.norm() > 14.0) a_des *= 14.0 / a_des.norm();
  const Eigen::Vector3d f = cfg.quad.mass_kg * (a_des - Eigen::Vector3d(0, 0, racetick::gravity_mps2));
  const Eigen::Matrix3d R = s.q_wb.toRotationMatrix();
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  const double yaw_des = std::atan2(v_ref.y(), v_ref.x());
  const Eigen::Vector3d zb = -(Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitZ()) * f).normalized();
  const double roll = std::asin(std::clamp(-zb.y(), -1.0, 1.0));
  const double pitch = std::atan2(zb.x(), zb.z());
  // Collective: the thrust component along the current body axis (tilt compensation).
  const double along = std::max(0.0, f.dot(-R.col(2)));
  Command c;
  c.mode = CommandMode::angle;
  c.throttle = std::clamp(along / cfg.quad.max_thrust_n(), 0.0, 1.0);
  c.roll = std::clamp(roll / cfg.limits.max_tilt_rad, -1.0, 1.0);
  c.pitch = std::clamp(pitch / cfg.limits.max_tilt_rad, -1.0, 1.0);
  c.yaw = std::clamp(2.5 * wrap(yaw_des - yaw) / cfg.limits.max_yaw_rate_radps, -1.0, 1.0);
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_dir = "sim_scripted_flight_out";
  std::vector<std::string> tracks{"circuit", "height_turns", "split_s"};
  Look look = Look::vq1;
  int every = 3;
  double speed = 4.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--out") {
      out_dir = next();
    } else if (a == "--track") {
      tracks = {next()};
    } else if (a == "--look") {
      look = next() == "vq2" ? Look::vq2 : Look::vq1;
    } else if (a == "--every") {
      every = std::max(1, std::atoi(next().c_str()));
    } else if (a == "--speed") {
      speed = std::atof(next().c_str());
    } else {
      std::fprintf(stderr,
                   "usage: %s [--out DIR] [--track NAME_OR_PATH] [--look vq1|vq2] [--every N] [--speed V]\n",
                   argv[0]);
      return 2;
    }
  }
  int failures = 0;
  for (const std::string& name : tracks) {
    const std::string path = name.find('/') != std::string::npos
                                 ? name
                                 : std::string(RACETICK_DATA_DIR) + "/tracks/" + name + ".json";
    const Track track = racetick::load_track_map(path);
    SimConfig cfg;
    cfg.render.look = look;
    cfg.seed = 7;
    Simulator sim(cfg, track);
    const Path ref(track);
    const std::filesystem::path dir = std::filesystem::path(out_dir) / track.name;
    std::filesystem::create_directories(dir);
    double s_ref = 0.0;
    const double dt = sim.camera_period_s();
    const int max_frames = static_cast<int>((ref.length() / speed + 10.0) / dt);
    const SimStep* st = &sim.reset();
    int saved = 0;
    for (int k = 0; k < max_frames && !st->finished; ++k) {
      const Command c = follow(st->state, ref, s_ref, speed, dt, cfg);
      st = &sim.step(c);
      if (st->gate_passed_this_step)
        std::printf("  %-13s t=%6.2f s  passed gate id %d (%d/%d)\n", track.name.c_str(), st->t_s,
                    st->passed_gate_id, st->gates_passed, track.gate_count_total());
      if (st->collided_this_step)
        std::printf("  %-13s t=%6.2f s  collision at (%.2f, %.2f, %.2f)\n", track.name.c_str(), st->t_s,
                    st->state.p_world_ned_m.x(), st->state.p_world_ned_m.y(), st->state.p_world_ned_m.z());
      if (st->frame_id % every == 0) {
        char file[32];
        std::snprintf(file, sizeof file, "%06lld.png", static_cast<long long>(st->frame_id));
        cv::imwrite((dir / file).string(), st->frame_bgr);
        ++saved;
      }
    }
    std::printf("%s: gates passed %d/%d, collisions %d, %s in %.2f s, %d frames in %s\n", track.name.c_str(),
                st->gates_passed, track.gate_count_total(), st->collisions,
                st->finished ? "finished" : "NOT finished", st->t_s, saved, dir.string().c_str());
    failures += st->finished ? 0 : 1;
  }
  return failures == 0 ? 0 : 1;
}
