#include "racetick/runtime/command_failsafe.hpp"

#include <limits>

#include "support/catch.hpp"

using namespace racetick;

namespace {
PublishedCommand published_at(double t_publish_s,
                              Command c = Command{0.62, 0.3, -0.1, 0.2, CommandMode::angle}) {
  PublishedCommand p;
  p.command = c;
  p.t_capture_s = t_publish_s - 0.01;
  p.t_publish_s = t_publish_s;
  p.sequence = 1;
  p.frame_id = 7;
  return p;
}
FailsafeConfig config() {
  FailsafeConfig c;
  c.timeout_s = 0.2;
  c.hover_hold_s = 1.0;
  c.hover_throttle = 0.5;
  c.descent_throttle_drop = 0.08;
  return c;
}
}  // namespace

TEST_CASE("a fresh command passes through unchanged") {
  const CommandFailsafe fs(config());
  const HostCommand h = fs.evaluate(published_at(10.0), 10.15);
  CHECK(h.source == CommandSource::fresh);
  CHECK(h.command.throttle == 0.62);
  CHECK(h.command.roll == 0.3);
  CHECK(h.command.yaw == 0.2);
  CHECK(h.age_s == Approx(0.15));
  CHECK(h.latest.frame_id == 7);
}

TEST_CASE("the failsafe sequence: fresh, then level at hover after the timeout, then a slow descent") {
  const CommandFailsafe fs(config());
  const PublishedCommand p = published_at(10.0);
  CHECK(fs.evaluate(p, 10.2).source == CommandSource::fresh);  // exactly at the timeout: still fresh

  const HostCommand hover = fs.evaluate(p, 10.2001);
  CHECK(hover.source == CommandSource::failsafe_hover);
  CHECK(hover.command.throttle == 0.5);
  CHECK(hover.command.roll == 0.0);
  CHECK(hover.command.pitch == 0.0);
  CHECK(hover.command.yaw == 0.0);
  CHECK(hover.command.mode == CommandMode::angle);
  CHECK(fs.evaluate(p, 11.2).source == CommandSource::failsafe_hover);  // timeout + hover hold

  const HostCommand descent = fs.evaluate(p, 11.2001);
  CHECK(descent.source == CommandSource::failsafe_descent);
  CHECK(descent.command.throttle == Approx(0.42));  // hover - drop: below hover
  CHECK(descent.command.roll == 0.0);
  CHECK(descent.command.pitch == 0.0);
  CHECK(fs.evaluate(p, 500.0).source == CommandSource::failsafe_descent);
}

TEST_CASE("a new command releases the failsafe at once") {
  const CommandFailsafe fs(config());
  CHECK(fs.evaluate(published_at(10.0), 12.0).source == CommandSource::failsafe_descent);
  const HostCommand h = fs.evaluate(published_at(11.99), 12.0);
  CHECK(h.source == CommandSource::fresh);
  CHECK(h.command.throttle == 0.62);
}

TEST_CASE("before any command the host gets the configured initial command, not a failsafe") {
  FailsafeConfig c = config();
  const CommandFailsafe fs(c);
  const HostCommand h = fs.evaluate(PublishedCommand{}, 100.0);
  CHECK(h.source == CommandSource::none);
  CHECK(h.command.throttle == 0.0);
  CHECK_FALSE(is_failsafe(h.source));
}

TEST_CASE("a non-finite time, or a command far in the future, is treated as stale (level, hover)") {
  const CommandFailsafe fs(config());
  CHECK(fs.evaluate(published_at(10.0), std::numeric_limits<double>::quiet_NaN()).source ==
        CommandSource::failsafe_hover);
  CHECK(fs.evaluate(published_at(10.0), 9.0).source == CommandSource::failsafe_hover);
}

TEST_CASE("odd configuration is sanitised: descent throttle never below zero") {
  FailsafeConfig c;
  c.hover_throttle = 0.3;
  c.descent_throttle_drop = 0.9;
  c.timeout_s = -1.0;
  const CommandFailsafe fs(c);
  CHECK(fs.config().timeout_s == 0.0);
  CHECK(fs.descent_command().throttle == 0.0);
  CHECK(fs.hover_command().throttle == 0.3);
}
