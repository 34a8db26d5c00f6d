// AsyncLogger: everything accepted is written in order; a stalled writer or slow encoders never
// block the tick, and every tick or frame that was not written is counted and recorded exactly.
#include <chrono>
#include <set>
#include <thread>

#include "log/log_test_support.hpp"
#include "racetick/log/async_logger.hpp"
#include "racetick/log/log_reader.hpp"
#include "racetick/log/sync_writer.hpp"
#include "support/catch.hpp"
#include "support/fake_policies.hpp"

using namespace racetick;
using namespace racetick::test;

static_assert(Logger<AsyncLogger>, "AsyncLogger models racetick::Logger");
static_assert(Logger<SyncLogWriter>, "SyncLogWriter models racetick::Logger");

namespace {

AsyncLoggerConfig small_config(const std::filesystem::path& dir, int w = 64, int h = 48) {
  AsyncLoggerConfig c;
  c.run_dir = dir;
  c.meta.host = "test_async_logger";
  c.max_frame_width_px = w;
  c.max_frame_height_px = h;
  c.frame_memory_bytes = static_cast<std::size_t>(w * h * 3) * 16;
  c.queue_capacity = 64;
  return c;
}

// Which sequence numbers the log accounts for: written lines and dropout-covered ticks.
struct Accounting {
  std::set<std::uint64_t> written;
  std::set<std::uint64_t> dropped;
};
Accounting account(const RunLog& log) {
  Accounting a;
  for (const TickLine& t : log.ticks) a.written.insert(*t.seq);
  for (const DropoutLine& d : log.dropouts) {
    if (d.dropout.what != "tick") continue;
    for (std::uint64_t s = d.dropout.seq_first; s <= d.dropout.seq_last; ++s) a.dropped.insert(s);
  }
  return a;
}

}  // namespace

TEST_CASE("every accepted tick is written in order with its frame - losslessly") {
  const auto dir = scratch_dir("async_basic");
  const NoisyFrame frame(64, 48, 1);
  AsyncLoggerConfig cfg = small_config(dir);
  cfg.frame_memory_bytes = 64 * 48 * 3 * 64;  // room for the whole burst: nothing may drop
  {
    AsyncLogger logger(cfg);
    for (std::uint64_t i = 0; i < 40; ++i) {
      REQUIRE(logger.submit(sample_record(i, static_cast<std::int64_t>(100 + i)),
                            frame.view(static_cast<std::int64_t>(100 + i), 0.01 * static_cast<double>(i))));
    }
    logger.shutdown();
    const LogCounters c = logger.counters();
    CHECK(c.ticks_accepted == 40);
    CHECK(c.lines_written == 40);
    CHECK(c.frames_submitted == 40);
    CHECK(c.frames_png + c.frames_spooled == 40);
    CHECK(c.frames_dropped == 0);
  }
  const RunLog log = read_run(dir, ReadOptions{true, true});
  INFO(log.report());
  REQUIRE(log.ok());
  REQUIRE(log.ticks.size() == 40);
  for (std::size_t i = 0; i < 40; ++i) {
    CHECK(*log.ticks[i].seq == i);
    CHECK(log.ticks[i].frame_id == static_cast<std::int64_t>(100 + i));
  }
  CHECK(log.ticks[3].frame.rfind("frames/000103.", 0) == 0);
  CHECK(log.summary.is_object());
  CHECK(log.meta["host"] == "test_async_logger");
  CHECK(log.meta["library_version"] == version_string);
  // Lossless: the decoded frame is the submitted frame, byte for byte.
  const cv::Mat img = cv::imread(log.frame_path(log.ticks[5]).string(), cv::IMREAD_UNCHANGED);
  REQUIRE(img.rows == 48);
  REQUIRE(img.cols == 64);
  REQUIRE(img.isContinuous());
  CHECK(std::equal(frame.pixels.begin(), frame.pixels.end(), img.data));
}

TEST_CASE("a slow writer with a small queue: the tick never blocks - every unwritten tick is recorded") {
  const auto dir = scratch_dir("async_slow_writer");
  const NoisyFrame frame(64, 48, 2);
  AsyncLoggerConfig cfg = small_config(dir);
  cfg.queue_capacity = 8;
  cfg.hooks.before_line = [](std::uint64_t) { std::this_thread::sleep_for(std::chrono::milliseconds(3)); };
  const std::uint64_t n = 150;
  double max_submit_s = 0.0;
  std::uint64_t accepted = 0;
  {
    AsyncLogger logger(cfg);
    for (std::uint64_t i = 0; i < n; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      const bool ok = logger.submit(sample_record(i, static_cast<std::int64_t>(i)),
                                    frame.view(static_cast<std::int64_t>(i), 0.0));
      max_submit_s = std::max(max_submit_s,
                              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      if (ok) ++accepted;
      std::this_thread::sleep_for(std::chrono::microseconds(300));
    }
    logger.shutdown();
    const LogCounters c = logger.counters();
    CHECK(c.ticks_submitted == n);
    CHECK(c.ticks_accepted == accepted);
    CHECK(c.ticks_accepted + c.ticks_dropped == n);
    CHECK(c.ticks_dropped > 0);  // the writer (3 ms/line) cannot keep up with 0.3 ms/tick
    CHECK(c.lines_written == accepted);
    CHECK(c.queue_high_water == 8);
  }
  // A sanity bound only (not a performance claim): submit returned rather than waiting for the
  // 3 ms-per-line writer to drain.
  CHECK(max_submit_s < 0.05);
  const RunLog log = read_run(dir);
  INFO(log.report());
  REQUIRE(log.ok());  // also: every seq gap is covered by dropout records exactly
  CHECK(log.ticks.size() == accepted);
  CHECK(log.dropped_ticks == n - accepted);
  const Accounting a = account(log);
  CHECK(a.written.size() == accepted);
  CHECK(a.dropped.size() == n - accepted);
  for (std::uint64_t s = 0; s < n; ++s) CHECK(a.written.count(s) + a.dropped.count(s) == 1);
}

TEST_CASE("slow encoders: frames spool raw first - past the memory bound each frame is recorded null") {
  const auto dir = scratch_dir("async_slow_encoder");
  const NoisyFrame frame(64, 48, 3);
  AsyncLoggerConfig cfg = small_config(dir);
  cfg.frame_memory_bytes = 64 * 48 * 3 * 4;  // four frame buffers
  cfg.encoder_threads = 1;
  cfg.spool_above = 0.5;
  std::atomic<int> frames_seen{0};
  cfg.hooks.before_frame = [&](std::int64_t) {
    frames_seen.fetch_add(1);
    std::this_thread::sleep_for(std::chrono::milliseconds(4));
  };
  const std::uint64_t n = 60;
  LogCounters c;
  {
    AsyncLogger logger(cfg);
    for (std::uint64_t i = 0; i < n; ++i) {
      REQUIRE(logger.submit(sample_record(i, static_cast<std::int64_t>(i)),
                            frame.view(static_cast<std::int64_t>(i), 0.0)));
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
    logger.shutdown();
    c = logger.counters();
  }
  CHECK(c.frame_buffers == 4);
  CHECK(c.frames_submitted == n);
  CHECK(c.frames_png + c.frames_spooled + c.frames_dropped == n);
  CHECK(c.frames_spooled > 0);
  CHECK(c.frames_dropped > 0);
  CHECK(c.frames_converted == c.frames_spooled);  // converted at shutdown
  CHECK(static_cast<std::uint64_t>(frames_seen.load()) == c.frames_png + c.frames_spooled);
  CHECK(c.lines_written == n);

  const RunLog log = read_run(dir, ReadOptions{true, true});
  INFO(log.report());
  REQUIRE(log.ok());
  REQUIRE(log.ticks.size() == n);
  std::uint64_t null_pool_full = 0;
  for (const TickLine& t : log.ticks) {
    if (t.frame.empty()) {
      CHECK(t.frame_error == "frame_pool_full");
      ++null_pool_full;
    }
  }
  CHECK(null_pool_full == c.frames_dropped);
  CHECK(log.frames_null == c.frames_dropped);
  CHECK(log.dropped_frames == c.frames_dropped);
  CHECK(log.frames_referenced == c.frames_png + c.frames_spooled);
  // Spooled frames were logged as .ppm and converted: the PNG is there, the PPM is gone.
  std::size_t ppm_lines = 0;
  for (const TickLine& t : log.ticks) {
    if (t.frame.size() > 4 && t.frame.substr(t.frame.size() - 4) == ".ppm") {
      ++ppm_lines;
      CHECK(log.frame_path(t).extension() == ".png");
    }
  }
  CHECK(ppm_lines == c.frames_spooled);
}

TEST_CASE("with frame_overflow=drop nothing is spooled and drops are still recorded") {
  const auto dir = scratch_dir("async_drop_policy");
  const NoisyFrame frame(64, 48, 4);
  AsyncLoggerConfig cfg = small_config(dir);
  cfg.frame_memory_bytes = 64 * 48 * 3 * 2;
  cfg.encoder_threads = 1;
  cfg.frame_overflow = FrameOverflow::drop;
  cfg.hooks.before_frame = [](std::int64_t) { std::this_thread::sleep_for(std::chrono::milliseconds(3)); };
  LogCounters c;
  {
    AsyncLogger logger(cfg);
    for (std::uint64_t i = 0; i < 30; ++i)
      logger.submit(sample_record(i, static_cast<std::int64_t>(i)),
                    frame.view(static_cast<std::int64_t>(i), 0.0));
    logger.shutdown();
    c = logger.counters();
  }
  CHECK(c.frames_spooled == 0);
  CHECK(c.frames_dropped > 0);
  CHECK(c.frames_png + c.frames_dropped == 30);
  const RunLog log = read_run(dir);
  REQUIRE(log.ok());
  CHECK(log.dropped_frames == c.frames_dropped);
  CHECK(log.frames_null == c.frames_dropped);
}

TEST_CASE("shutdown under load completes and loses nothing that was accepted") {
  const auto dir = scratch_dir("async_shutdown_load");
  const NoisyFrame frame(160, 90, 5);
  AsyncLoggerConfig cfg = small_config(dir, 160, 90);
  cfg.queue_capacity = 128;
  cfg.frame_memory_bytes = 160 * 90 * 3 * 64;
  std::uint64_t accepted = 0;
  LogCounters c;
  {
    AsyncLogger logger(cfg);
    for (std::uint64_t i = 0; i < 400; ++i) {
      if (logger.submit(sample_record(i, static_cast<std::int64_t>(i)),
                        frame.view(static_cast<std::int64_t>(i), 0.0)))
        ++accepted;
    }
    c = logger.counters();
    // No explicit shutdown: the destructor must drain and stop cleanly.
  }
  const RunLog log = read_run(dir, ReadOptions{true, true});
  INFO(log.report());
  REQUIRE(log.ok());
  CHECK(log.summary.is_object());
  CHECK(log.ticks.size() == accepted);
  CHECK(log.ticks.size() + log.dropped_ticks == 400);
  CHECK(log.frames_referenced + log.dropped_frames == accepted);
  CHECK(log.summary["lines_written"].get<std::uint64_t>() == accepted);
  CHECK(log.summary["frames_dropped"].get<std::uint64_t>() == log.dropped_frames);
  CHECK(c.ticks_submitted == 400);
}

TEST_CASE("flush writes what was accepted and the pending dropout record - later submits are refused") {
  const auto dir = scratch_dir("async_flush");
  AsyncLoggerConfig cfg = small_config(dir);
  cfg.queue_capacity = 4;
  std::atomic<bool> stall{true};
  cfg.hooks.before_line = [&](std::uint64_t) {
    while (stall.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  };
  AsyncLogger logger(cfg);
  int accepted = 0;
  for (std::uint64_t i = 0; i < 10; ++i)
    accepted += logger.submit(sample_record(i, static_cast<std::int64_t>(i)), ImageView{}) ? 1 : 0;
  CHECK(accepted == 4);  // 4 records in flight (the first held by the stalled writer)
  stall = false;
  logger.flush();
  RunLog log = read_run(dir);
  INFO(log.report());
  CHECK(log.ticks.size() == 4);
  CHECK(log.dropped_ticks == 6);  // flushed as a trailing dropout record
  logger.shutdown();
  CHECK_FALSE(logger.submit(sample_record(10, 10), ImageView{}));
  CHECK(logger.counters().ticks_rejected_closed == 1);
  log = read_run(dir);
  CHECK(log.ok());
  CHECK(log.ticks.size() == 4);
}

TEST_CASE("a host's extra JSON reaches the line - an oversized extra is flagged - not silently cut") {
  const auto dir = scratch_dir("async_extra");
  AsyncLoggerConfig cfg = small_config(dir);
  cfg.extra_capacity_bytes = 64;
  {
    AsyncLogger logger(cfg);
    logger.submit(sample_record(0, 0), ImageView{}, R"({"truth":{"p_ned":[1.5,2.5,-3]}})");
    logger.submit(sample_record(1, 1), ImageView{}, std::string(200, ' ') + "{}");
    logger.shutdown();
    CHECK(logger.counters().extras_dropped == 1);
  }
  const RunLog log = read_run(dir);
  REQUIRE(log.ok());
  REQUIRE(log.ticks.size() == 2);
  CHECK(log.ticks[0].json["truth"]["p_ned"][0].get<double>() == 1.5);
  CHECK(log.ticks[1].json["extra_dropped_bytes"] == 202);
}

TEST_CASE("RaceTick drives the AsyncLogger through the Logger concept") {
  const auto dir = scratch_dir("async_race_tick");
  CallLog calls;
  Script script;
  script.gate_visible = true;
  using Tick =
      RaceTick<FakeDetector, FakeKeypoints, FakeSolver, FakeFuser, FakeController, FakeRefiner, AsyncLogger>;
  const NoisyFrame frame(64, 48, 6);
  {
    Tick tick(RaceTickConfig{}, FakeDetector{&calls, &script}, FakeKeypoints{&calls},
              FakeSolver{&calls, &script}, FakeFuser{&calls}, FakeController{&calls, &script},
              FakeRefiner{&calls}, AsyncLogger(small_config(dir)));
    for (int i = 0; i < 12; ++i) {
      TickInput in;
      in.frame = frame.view(i, 0.033 * i);
      in.telemetry.t_s = 0.033 * i;
      tick.tick(in);
    }
    CHECK(tick.log_rejections() == 0);
    tick.logger().shutdown();
  }
  const RunLog log = read_run(dir);
  REQUIRE(log.ok());
  REQUIRE(log.ticks.size() == 12);
  CHECK(log.ticks[11].json["seq"] == 11);
  CHECK(log.ticks[11].json["state"] == "APPROACH");
  CHECK(log.ticks[11].json["latency_ms"].contains("detector"));
}

TEST_CASE("a leased frame buffer is handed over without a copy and written losslessly") {
  const auto dir = scratch_dir("async_lease");
  AsyncLoggerConfig cfg = small_config(dir);
  cfg.frame_memory_bytes = 64 * 48 * 3 * 4;  // 4 buffers: leases compete with copies for them
  const NoisyFrame a(64, 48, 11), b(64, 48, 12);
  {
    AsyncLogger logger(cfg);
    // Capture into a lease, submit the lease's view: the line's frame is exactly those pixels.
    AsyncLogger::FrameLease lease = logger.lease_frame();
    REQUIRE(lease.valid());
    CHECK(logger.backlog().frames_waiting == 1);
    std::copy(a.pixels.begin(), a.pixels.end(), lease.data);
    REQUIRE(logger.submit(sample_record(0, 0), lease.view(64, 48, 0, 0.0)));
    // Overwriting the host's memory after submit must not matter for a copied frame ...
    NoisyFrame host = b;
    REQUIRE(logger.submit(sample_record(1, 1), host.view(1, 0.0)));
    std::fill(host.pixels.begin(), host.pixels.end(), std::uint8_t{0});
    // ... and an unused lease goes back to the pool.
    AsyncLogger::FrameLease unused = logger.lease_frame();
    REQUIRE(unused.valid());
    logger.release_frame(unused);
    CHECK(!unused.valid());
    // All buffers leased: the next lease is empty (the host then uses its own memory).
    std::vector<AsyncLogger::FrameLease> all;
    logger.flush();
    for (int i = 0; i < 4; ++i) all.push_back(logger.lease_frame());
    for (const auto& l : all) CHECK(l.valid());
    CHECK(!logger.lease_frame().valid());
    for (auto& l : all) logger.release_frame(l);
    CHECK(logger.backlog().frames_waiting == 0);
    logger.shutdown();
    const LogCounters c = logger.counters();
    CHECK(c.frames_submitted == 2);
    CHECK(c.frames_png + c.frames_spooled == 2);
    CHECK(c.frames_dropped == 0);
  }
  const RunLog log = read_run(dir, ReadOptions{true, true});
  INFO(log.report());
  REQUIRE(log.ok());
  REQUIRE(log.ticks.size() == 2);
  const cv::Mat img0 = cv::imread(log.frame_path(log.ticks[0]).string(), cv::IMREAD_UNCHANGED);
  const cv::Mat img1 = cv::imread(log.frame_path(log.ticks[1]).string(), cv::IMREAD_UNCHANGED);
  REQUIRE(img0.total() * 3 == a.pixels.size());
  REQUIRE(img1.total() * 3 == b.pixels.size());
  CHECK(std::equal(a.pixels.begin(), a.pixels.end(), img0.data));
  CHECK(std::equal(b.pixels.begin(), b.pixels.end(), img1.data));
}
