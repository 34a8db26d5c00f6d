#include "racetick/control/attitude_target.hpp"

#include <cmath>
#include <limits>
#include <numbers>

#include "support/catch.hpp"

using namespace racetick;

namespace {
constexpr double deg = std::numbers::pi / 180.0;

Eigen::Quaterniond as_eigen(const AttitudeTarget& t) {
  return Eigen::Quaterniond(static_cast<double>(t.q[0]), static_cast<double>(t.q[1]),
                            static_cast<double>(t.q[2]), static_cast<double>(t.q[3]));
}
}  // namespace

TEST_CASE("angle mode: roll 0.5 at max tilt 55 deg, heading 90 deg, gives the hand-computed quaternion") {
  // roll = 0.5 * 55 deg = 27.5 deg, pitch 0, yaw (heading) 90 deg. ZYX: q = q_z(90) * q_x(27.5).
  //   q_z(90)   = [cos 45, 0, 0, sin 45]          = [0.707107, 0, 0, 0.707107]
  //   q_x(27.5) = [cos 13.75, sin 13.75, 0, 0]    = [0.971342, 0.237686, 0, 0]
  //   product   w = 0.707107 * 0.971342                     = 0.686843
  //             x = 0.707107 * 0.237686                     = 0.168069
  //             y = (z-axis x x-axis) 0.707107 * 0.237686   = 0.168069
  //             z = 0.971342 * 0.707107                     = 0.686843
  CommandLimits limits;  // max_tilt 55 deg, max_yaw_rate 3 rad/s
  const Command cmd{0.6, 0.5, 0.0, 0.2, CommandMode::angle};
  const AttitudeTarget t = to_attitude_target(cmd, limits, 90.0 * deg, 1234);
  CHECK(t.time_boot_ms == 1234);
  CHECK(t.q[0] == Approx(0.686843).margin(1e-5));
  CHECK(t.q[1] == Approx(0.168069).margin(1e-5));
  CHECK(t.q[2] == Approx(0.168069).margin(1e-5));
  CHECK(t.q[3] == Approx(0.686843).margin(1e-5));
  // Angle mode: roll and pitch rates ignored, the yaw rate is used (yaw axis is a rate), thrust used.
  CHECK(t.type_mask == 0x03);
  CHECK(t.body_yaw_rate == Approx(0.2 * 3.0));
  CHECK(t.body_roll_rate == 0.0F);
  CHECK(t.body_pitch_rate == 0.0F);
  CHECK(t.thrust == Approx(0.6));
}

TEST_CASE("angle mode: pitch -0.2 (nose down 11 deg) at heading 0") {
  // q = q_y(-11 deg) = [cos(-5.5 deg), 0, sin(-5.5 deg), 0] = [0.995396, 0, -0.095846, 0].
  const AttitudeTarget t =
      to_attitude_target(Command{0.5, 0.0, -0.2, 0.0, CommandMode::angle}, CommandLimits{}, 0.0);
  CHECK(t.q[0] == Approx(0.995396).margin(1e-5));
  CHECK(t.q[1] == Approx(0.0).margin(1e-6));
  CHECK(t.q[2] == Approx(-0.095846).margin(1e-5));
  CHECK(t.q[3] == Approx(0.0).margin(1e-6));
  // Physically: nose down means the body x axis (forward) points below the horizon (+z in NED).
  const Eigen::Vector3d forward_ned = as_eigen(t).toRotationMatrix() * Eigen::Vector3d::UnitX();
  CHECK(forward_ned.z() == Approx(std::sin(11.0 * deg)).margin(1e-5));
}

TEST_CASE("angle mode: +roll puts the right side down, and the attitude is a unit quaternion") {
  const AttitudeTarget t =
      to_attitude_target(Command{0.5, 0.3, 0.4, 0.0, CommandMode::angle}, CommandLimits{}, -2.0);
  const Eigen::Quaterniond q = as_eigen(t);
  CHECK(q.norm() == Approx(1.0).margin(1e-6));
  const Eigen::Vector3d right_ned = q.toRotationMatrix() * Eigen::Vector3d::UnitY();
  CHECK(right_ned.z() > 0.0);  // right wing below the horizon
  // Same rotation as Eigen's Z * Y * X composition of the scaled angles.
  const double tilt = CommandLimits{}.max_tilt_rad;
  const Eigen::Quaterniond expected = Eigen::AngleAxisd(-2.0, Eigen::Vector3d::UnitZ()) *
                                      Eigen::AngleAxisd(0.4 * tilt, Eigen::Vector3d::UnitY()) *
                                      Eigen::AngleAxisd(0.3 * tilt, Eigen::Vector3d::UnitX());
  CHECK(std::abs(q.dot(expected)) == Approx(1.0).margin(1e-6));
}

TEST_CASE("angle mode takes the heading from the vehicle attitude q_wb") {
  const Eigen::Quaterniond q_wb = Eigen::AngleAxisd(1.2, Eigen::Vector3d::UnitZ()) *
                                  Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitY()) *
                                  Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitX());
  CHECK(heading_rad(q_wb) == Approx(1.2).margin(1e-9));
  const AttitudeTarget level =
      to_attitude_target(Command{0.5, 0.0, 0.0, 0.0, CommandMode::angle}, CommandLimits{}, q_wb);
  // Level at the current heading: a pure yaw of 1.2 rad.
  CHECK(level.q[0] == Approx(std::cos(0.6)).margin(1e-6));
  CHECK(level.q[3] == Approx(std::sin(0.6)).margin(1e-6));
  CHECK(level.q[1] == Approx(0.0).margin(1e-6));
  CHECK(level.q[2] == Approx(0.0).margin(1e-6));
}

TEST_CASE("rate mode: body rates from the limits, attitude ignored") {
  CommandLimits limits;  // max roll/pitch rate 8 rad/s, body yaw rate 4 rad/s
  const AttitudeTarget t =
      to_attitude_target(Command{0.7, 0.25, -0.5, 1.0, CommandMode::rate}, limits, 1.0, 99);
  CHECK(t.type_mask == 0x80);
  CHECK(t.body_roll_rate == Approx(2.0));
  CHECK(t.body_pitch_rate == Approx(-4.0));
  CHECK(t.body_yaw_rate == Approx(4.0));
  CHECK(t.thrust == Approx(0.7));
  CHECK(t.q == std::array<float, 4>{1.0F, 0.0F, 0.0F, 0.0F});
}

TEST_CASE("out-of-range and non-finite commands leave finite and inside the limits") {
  CommandLimits limits;
  limits.throttle_max = 0.9;
  limits.hover_throttle = 0.4;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const AttitudeTarget rate =
      to_attitude_target(Command{nan, 3.0, nan, -7.0, CommandMode::rate}, limits, 0.0);
  CHECK(rate.thrust == Approx(0.4));  // non-finite throttle -> hover
  CHECK(rate.body_roll_rate == Approx(8.0));
  CHECK(rate.body_pitch_rate == 0.0F);
  CHECK(rate.body_yaw_rate == Approx(-4.0));
  const AttitudeTarget angle =
      to_attitude_target(Command{1.5, 0.0, 0.0, 0.0, CommandMode::angle}, limits, nan);
  CHECK(angle.thrust == Approx(0.9));
  CHECK(angle.q[0] == Approx(1.0));  // non-finite heading -> north, level
  for (float v : angle.q) CHECK(std::isfinite(v));
}

TEST_CASE("time_boot_ms wraps like the MAVLink field and rejects bad times") {
  CHECK(time_boot_ms_from_s(1.2345) == 1234);
  CHECK(time_boot_ms_from_s(4294967.296 + 0.5) == 500);
  CHECK(time_boot_ms_from_s(-1.0) == 0);
  CHECK(time_boot_ms_from_s(std::numeric_limits<double>::infinity()) == 0);
}
