#include "racetick/runtime/async_runtime.hpp"
#include "racetick/runtime/async_runtime_json.hpp"

#include <atomic>
#include <chrono>
#include <future>
#include <thread>
#include <vector>

#include "support/catch.hpp"
#include "support/fake_policies.hpp"

using namespace racetick;

namespace {

/// What the stub tick saw, for the test to inspect (after stop() or in step_once mode).
struct Seen {
  std::int64_t frame_id = -1;
  std::size_t imu = 0;
  double first_imu_t = -1.0;
  double last_imu_t = -1.0;
  double telemetry_t = 0.0;
  std::uint8_t first_pixel = 0;
};
struct EchoLog {
  std::vector<Seen> seen;
  bool ids_increase = true;
  std::int64_t last_id = -1;
  std::uint64_t ticks = 0;
};

/// A RaceTick stand-in: echoes the frame id into the command (roll = id / 1000).
struct EchoTick {
  EchoLog* log = nullptr;
  bool keep = true;  // false under load: count only, no allocation
  TickRecord tick(const TickInput& in) noexcept {
    ++log->ticks;
    log->ids_increase = log->ids_increase && in.frame.frame_id > log->last_id;
    log->last_id = in.frame.frame_id;
    if (keep) {
      Seen s;
      s.frame_id = in.frame.frame_id;
      s.imu = in.imu_since_last_frame.size();
      if (!in.imu_since_last_frame.empty()) {
        s.first_imu_t = in.imu_since_last_frame.front().t_s;
        s.last_imu_t = in.imu_since_last_frame.back().t_s;
      }
      s.telemetry_t = in.telemetry.t_s;
      s.first_pixel = in.frame.data[0];
      log->seen.push_back(s);
    }
    TickRecord r;
    r.frame_id = in.frame.frame_id;
    r.command = Command{0.55, static_cast<double>(in.frame.frame_id) / 1000.0, 0.0, 0.0, CommandMode::angle};
    r.state = RaceState::approach;
    return r;
  }
};

struct Frames {
  std::vector<std::uint8_t> px = std::vector<std::uint8_t>(16 * 8 * 3, 0);
  ImageView at(std::int64_t id, double t_capture_s) {
    px[0] = static_cast<std::uint8_t>(id % 256);
    return ImageView{px.data(), 16, 8, 16 * 3, id, t_capture_s};
  }
};

AsyncRuntimeConfig small_config() {
  AsyncRuntimeConfig c;
  c.max_width_px = 16;
  c.max_height_px = 8;
  c.failsafe.timeout_s = 0.2;
  c.failsafe.hover_hold_s = 1.0;
  c.failsafe.hover_throttle = 0.5;
  c.failsafe.descent_throttle_drop = 0.1;
  return c;
}

using ManualRuntime = AsyncRuntime<EchoTick, ManualClock>;

/// Runs f on another thread and reports whether it finished within `limit` (a hang bound, not a
/// timing assertion: a healthy stop() takes microseconds).
template <class F>
bool returns_within(F f, std::chrono::seconds limit) {
  std::packaged_task<void()> task(std::move(f));
  auto done = task.get_future();
  std::thread t(std::move(task));
  const bool ok = done.wait_for(limit) == std::future_status::ready;
  if (ok) {
    t.join();
  } else {
    t.detach();  // hung: the test fails; do not hang the suite as well
  }
  return ok;
}

}  // namespace

TEST_CASE("step_once ticks the newest frame, stale frames are dropped and counted exactly") {
  EchoLog log;
  ManualClock clock(1.0);
  ManualRuntime rt(EchoTick{&log}, small_config(), clock);
  Frames frames;
  CHECK_FALSE(rt.step_once());  // nothing yet
  for (std::int64_t id = 1; id <= 4; ++id)
    REQUIRE(rt.push_frame(frames.at(id, 0.9 + 0.01 * static_cast<double>(id))));
  REQUIRE(rt.step_once());
  CHECK_FALSE(rt.step_once());
  REQUIRE(log.seen.size() == 1);
  CHECK(log.seen[0].frame_id == 4);
  CHECK(log.seen[0].first_pixel == 4);
  const RuntimeStats s = rt.stats();
  CHECK(s.frames.published == 4);
  CHECK(s.frames.dropped == 3);
  CHECK(s.frames.consumed == 1);
  CHECK(s.ticks == 1);
}

TEST_CASE(
    "the published command carries its frame, capture and publish times; latency is publish - capture") {
  EchoLog log;
  ManualClock clock(2.0);
  ManualRuntime rt(EchoTick{&log}, small_config(), clock);
  Frames frames;
  rt.push_frame(frames.at(12, 1.96));
  rt.step_once();
  const PublishedCommand p = rt.latest_command();
  CHECK(p.sequence == 1);
  CHECK(p.frame_id == 12);
  CHECK(p.t_capture_s == 1.96);
  CHECK(p.t_publish_s == 2.0);
  CHECK(p.command.roll == Approx(0.012));
  CHECK(p.state == RaceState::approach);
  const RuntimeStats s = rt.stats();
  CHECK(s.end_to_end.count() == 1);
  CHECK(s.end_to_end.max() == Approx(0.04));
  CHECK(s.end_to_end_overruns == 0);   // 40 ms < 50 ms
  rt.push_frame(frames.at(13, 1.93));  // 70 ms old when published: over the 50 ms budget
  rt.step_once();
  CHECK(rt.stats().end_to_end_overruns == 1);
  CHECK(rt.stats().end_to_end.max() == Approx(0.07));
}

TEST_CASE(
    "command_at: fresh, then failsafe hover after the timeout, descent later, released by a new command") {
  EchoLog log;
  ManualClock clock(0.0);
  ManualRuntime rt(EchoTick{&log}, small_config(), clock);
  Frames frames;
  CHECK(rt.command_at(0.0).source == CommandSource::none);

  clock.set(10.0);
  rt.push_frame(frames.at(1, 9.99));
  rt.step_once();  // published at t = 10.0
  HostCommand h = rt.command_at(10.1);
  CHECK(h.source == CommandSource::fresh);
  CHECK(h.command.roll == Approx(0.001));

  h = rt.command_at(10.25);  // 0.25 s old > 0.2 s timeout
  CHECK(h.source == CommandSource::failsafe_hover);
  CHECK(h.command.throttle == 0.5);
  CHECK(h.command.roll == 0.0);
  CHECK(h.command.pitch == 0.0);
  CHECK(h.command.yaw == 0.0);
  CHECK(rt.stats().failsafe_engagements == 1);
  rt.command_at(10.3);  // still engaged: not a second engagement
  CHECK(rt.stats().failsafe_engagements == 1);

  h = rt.command_at(11.5);  // 1.5 s > timeout + hover hold (1.2 s)
  CHECK(h.source == CommandSource::failsafe_descent);
  CHECK(h.command.throttle == Approx(0.4));

  clock.set(11.6);
  rt.push_frame(frames.at(2, 11.58));
  rt.step_once();
  h = rt.command_at(11.61);
  CHECK(h.source == CommandSource::fresh);
  CHECK(h.command.roll == Approx(0.002));
  const RuntimeStats s = rt.stats();
  CHECK(s.failsafe_engagements == 1);
  CHECK(s.failsafe_releases == 1);
}

TEST_CASE("IMU samples up to the frame's capture time go with it, later ones wait for the next frame") {
  EchoLog log;
  ManualClock clock(1.0);
  ManualRuntime rt(EchoTick{&log}, small_config(), clock);
  Frames frames;
  for (int i = 1; i <= 5; ++i) {
    ImuSample s;
    s.t_s = static_cast<double>(i) / 10.0;  // 3 / 10.0 == 0.3 exactly
    s.omega_frd_radps = Eigen::Vector3d(0.0, 0.0, 0.1 * i);
    REQUIRE(rt.push_imu(s));
  }
  rt.push_frame(frames.at(1, 0.3));  // no telemetry: built from the latest IMU sample up to 0.3 s
  rt.step_once();
  rt.push_frame(frames.at(2, 0.6));
  rt.step_once();
  REQUIRE(log.seen.size() == 2);
  CHECK(log.seen[0].imu == 3);
  CHECK(log.seen[0].first_imu_t == Approx(0.1));
  CHECK(log.seen[0].last_imu_t == Approx(0.3));
  CHECK(log.seen[0].telemetry_t == Approx(0.3));
  CHECK(log.seen[1].imu == 2);
  CHECK(log.seen[1].first_imu_t == Approx(0.4));
  CHECK(log.seen[1].last_imu_t == Approx(0.5));
  CHECK(rt.stats().imu_pushed == 5);
}

TEST_CASE("a repeated frame (same id or capture time) is dropped and counted; its IMU samples wait") {
  EchoLog log;
  ManualRuntime rt(EchoTick{&log}, small_config(), ManualClock(1.0));
  Frames frames;
  auto push_imu_at = [&](double t) {
    ImuSample s;
    s.t_s = t;
    REQUIRE(rt.push_imu(s));
  };
  push_imu_at(0.10);
  rt.push_frame(frames.at(1, 0.10));
  rt.step_once();
  push_imu_at(0.12);
  rt.push_frame(frames.at(1, 0.10));  // the camera delivers frame 1 again
  rt.step_once();
  push_imu_at(0.14);
  rt.push_frame(frames.at(7, 0.10));  // a new id, but the same capture time
  rt.step_once();
  push_imu_at(0.16);
  rt.push_frame(frames.at(2, 0.16));
  rt.step_once();
  REQUIRE(log.seen.size() == 2);
  CHECK(rt.stats().frames_repeated == 2);
  CHECK(rt.stats().ticks == 2);
  // The samples that arrived with the two dropped frames go with frame 2.
  CHECK(log.seen[1].imu == 3);
  CHECK(log.seen[1].first_imu_t == Approx(0.12));
  CHECK(log.seen[1].last_imu_t == Approx(0.16));
}

TEST_CASE("telemetry pushed with the frame is what the tick sees") {
  EchoLog log;
  ManualRuntime rt(EchoTick{&log}, small_config(), ManualClock(1.0));
  Frames frames;
  Telemetry tel;
  tel.t_s = 0.77;
  rt.push_frame(frames.at(1, 0.75), tel);
  rt.step_once();
  REQUIRE(log.seen.size() == 1);
  CHECK(log.seen[0].telemetry_t == 0.77);
}

TEST_CASE("stop() under load returns and joins, ticks, drops and publishes add up") {
  EchoLog log;
  AsyncRuntime<EchoTick> rt(EchoTick{&log, false}, small_config());
  rt.start();
  CHECK(rt.running());
  std::atomic<bool> stop_pushing{false};
  std::atomic<std::int64_t> pushed{0};
  std::thread camera([&] {
    Frames frames;
    for (std::int64_t id = 1; !stop_pushing.load(); ++id) {
      rt.push_frame(frames.at(id, rt.now_s()));
      pushed.store(id);
    }
  });
  std::thread imu([&] {
    ImuSample s;
    while (!stop_pushing.load()) {
      s.t_s = rt.now_s();
      rt.push_imu(s);
      std::this_thread::yield();
    }
  });
  // The host control loop meanwhile.
  int fresh = 0;
  for (int i = 0; i < 2000 && (fresh < 50 || pushed.load() < 200); ++i) {
    if (rt.command_now().source == CommandSource::fresh) ++fresh;
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
  CHECK(returns_within([&] { rt.stop(); }, std::chrono::seconds(10)));
  CHECK_FALSE(rt.running());
  stop_pushing.store(true);
  camera.join();
  imu.join();

  CHECK(fresh > 0);
  const RuntimeStats s = rt.stats();
  CHECK(log.ids_increase);
  CHECK(s.ticks == log.ticks);
  CHECK(s.frames.consumed == s.ticks);
  CHECK(s.frames.published == static_cast<std::uint64_t>(pushed.load()));
  CHECK(s.frames.published == s.frames.consumed + s.frames.dropped + (rt.mailbox().has_fresh() ? 1 : 0));
  CHECK(s.end_to_end.count() == s.ticks);
  CHECK(rt.latest_command().sequence == s.ticks);
}

TEST_CASE("start and stop are idempotent, repeatable under load, and the destructor stops") {
  EchoLog log;
  std::atomic<bool> stop_pushing{false};
  {
    AsyncRuntime<EchoTick> rt(EchoTick{&log, false}, small_config());
    rt.stop();  // never started: no-op
    std::thread camera([&] {
      Frames frames;
      for (std::int64_t id = 1; !stop_pushing.load(); ++id) rt.push_frame(frames.at(id, rt.now_s()));
    });
    bool all_returned = true;
    for (int round = 0; round < 10; ++round) {
      rt.start();
      rt.start();  // already running: no second worker
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      all_returned = all_returned && returns_within([&] { rt.stop(); }, std::chrono::seconds(10));
      rt.stop();  // again: no-op
    }
    CHECK(all_returned);
    rt.start();  // left running: the destructor must stop it
    stop_pushing.store(true);
    camera.join();
  }
  CHECK(log.ids_increase);
}

TEST_CASE("with the real RaceTick the host reads the budget monitor through stats()") {
  using namespace racetick::test;
  using FakeTick = RaceTick<FakeDetector, FakeKeypoints, FakeSolver, FakeFuser, FakeController, FakeRefiner>;
  CallLog calls;
  Script script;
  script.gate_visible = true;
  FakeTick tick(RaceTickConfig{}, FakeDetector{&calls, &script}, FakeKeypoints{&calls},
                FakeSolver{&calls, &script}, FakeFuser{&calls}, FakeController{&calls, &script},
                FakeRefiner{&calls});
  AsyncRuntime<FakeTick, ManualClock> rt(std::move(tick), small_config(), ManualClock(5.0));
  Frames frames;
  for (int i = 0; i < 3; ++i) {
    rt.push_frame(frames.at(i, 4.97 + 0.01 * i));
    rt.step_once();
  }
  const RuntimeStats s = rt.stats();
  CHECK(s.ticks == 3);
  CHECK(s.budget.ticks() == 3);
  CHECK(s.budget.histogram(Stage::pnp).count() == 3);
  CHECK(rt.race_tick().budget_monitor().ticks() == 3);
  CHECK(rt.latest_command().state == RaceState::approach);
}

TEST_CASE("runtime stats serialise to JSON with the mailbox, failsafe and latency figures") {
  EchoLog log;
  ManualClock clock(3.0);
  ManualRuntime rt(EchoTick{&log}, small_config(), clock);
  Frames frames;
  rt.push_frame(frames.at(1, 2.98));
  rt.push_frame(frames.at(2, 2.99));
  rt.step_once();
  rt.command_at(10.0);  // stale: one engagement
  const nlohmann::json j = rt.stats();
  CHECK(j["ticks"] == 1);
  CHECK(j["frames"]["dropped"] == 1);
  CHECK(j["frames"]["published"] == 2);
  CHECK(j["failsafe"]["engagements"] == 1);
  CHECK(j["end_to_end"]["count"] == 1);
  CHECK(j["end_to_end"]["max_s"].get<double>() == Approx(0.01));
  CHECK(j["end_to_end"]["budget_s"].get<double>() == 0.05);
  CHECK(j["budget"]["stages"].size() == stage_count);
}
