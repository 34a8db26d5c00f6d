// AsyncLogger's hand-over: submit never wakes the workers (they poll with a back-off), so these
// tests put the workers to sleep between ticks and check that nothing is late for good: every
// record and frame is written, counters are exact, flush() and shutdown() of an idle logger finish
// with everything on disk. Also: a run directory that holds a previous run's log is refused.
#include <chrono>
#include <fstream>
#include <set>
#include <string>
#include <thread>

#include "log/log_test_support.hpp"
#include "racetick/log/async_logger.hpp"
#include "racetick/log/log_reader.hpp"
#include "racetick/log/sync_writer.hpp"
#include "support/catch.hpp"

using namespace racetick;
using namespace racetick::test;

namespace {

AsyncLoggerConfig idle_config(const std::filesystem::path& dir, double idle_poll_s) {
  AsyncLoggerConfig c;
  c.run_dir = dir;
  c.meta.host = "test_async_handover";
  c.max_frame_width_px = 64;
  c.max_frame_height_px = 48;
  c.frame_memory_bytes = std::size_t{64 * 48 * 3} * 32;
  c.queue_capacity = 64;
  c.idle_poll_s = idle_poll_s;
  return c;
}

void sleep_ms(double ms) {
  std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(ms));
}

// Every seq in [0, n) is a line, in order, with frame_id 1000 + seq and a decodable frame that is
// exactly `frame` (or `frame_b` for odd seq when given).
void check_all_written(const RunLog& log, std::uint64_t n, const NoisyFrame& frame,
                       const NoisyFrame* frame_b) {
  INFO(log.report());
  REQUIRE(log.ok());
  REQUIRE(log.ticks.size() == n);
  CHECK(log.dropped_ticks == 0);
  CHECK(log.dropped_frames == 0);
  for (std::uint64_t i = 0; i < n; ++i) {
    const TickLine& t = log.ticks[i];
    REQUIRE(t.seq.has_value());
    CHECK(*t.seq == i);
    CHECK(t.frame_id == static_cast<std::int64_t>(1000 + i));
    REQUIRE_FALSE(t.frame.empty());
    const cv::Mat img = cv::imread(log.frame_path(t).string(), cv::IMREAD_UNCHANGED);
    REQUIRE(img.rows == 48);
    REQUIRE(img.cols == 64);
    const NoisyFrame& want = (frame_b != nullptr && i % 2 == 1) ? *frame_b : frame;
    CHECK(std::equal(want.pixels.begin(), want.pixels.end(), img.data));
  }
}

}  // namespace

TEST_CASE("ticks separated by idle gaps (workers asleep) are all written - counters exact") {
  const auto dir = scratch_dir("handover_idle_gaps");
  const NoisyFrame a(64, 48, 21), b(64, 48, 22);
  // Gaps longer than the longest idle sleep, bursts with no gap at all, and gaps in between, so
  // ticks arrive while the workers are busy, backing off and fully asleep.
  AsyncLoggerConfig cfg = idle_config(dir, 0.002);
  const std::uint64_t n = 90;
  LogCounters c;
  {
    AsyncLogger logger(cfg);
    for (std::uint64_t i = 0; i < n; ++i) {
      const NoisyFrame& f = i % 2 == 1 ? b : a;
      const auto fid = static_cast<std::int64_t>(1000 + i);
      if (i % 3 == 0) {
        // Zero-copy path: capture into a lease (the pool has room: the lease must be valid).
        AsyncLogger::FrameLease lease = logger.lease_frame();
        REQUIRE(lease.valid());
        std::copy(f.pixels.begin(), f.pixels.end(), lease.data);
        REQUIRE(logger.submit(sample_record(i, fid), lease.view(64, 48, fid, 0.0)));
      } else {
        REQUIRE(logger.submit(sample_record(i, fid), f.view(fid, 0.0)));
      }
      if (i % 30 < 10) continue;          // a burst
      sleep_ms(i % 30 < 20 ? 0.3 : 6.0);  // backing off / asleep at the longest sleep
    }
    // Everything accepted is written by the time an idle logger shuts down.
    sleep_ms(10.0);
    logger.shutdown();
    c = logger.counters();
  }
  CHECK(c.ticks_submitted == n);
  CHECK(c.ticks_accepted == n);
  CHECK(c.ticks_dropped == 0);
  CHECK(c.lines_written == n);
  CHECK(c.line_write_errors == 0);
  CHECK(c.dropout_records == 0);
  CHECK(c.frames_submitted == n);
  CHECK(c.frames_png + c.frames_spooled == n);
  CHECK(c.frames_converted == c.frames_spooled);
  CHECK(c.frames_dropped == 0);
  const RunLog log = read_run(dir, ReadOptions{true, true});
  check_all_written(log, n, a, &b);
  CHECK(log.summary["lines_written"].get<std::uint64_t>() == n);
}

TEST_CASE("flush of a logger whose workers sleep long writes everything accepted before it returns") {
  const auto dir = scratch_dir("handover_flush_sleeping");
  const NoisyFrame a(64, 48, 23);
  // A long idle sleep (0.2 s): after the pause below the workers are surely asleep at it.
  AsyncLoggerConfig cfg = idle_config(dir, 0.2);
  AsyncLogger logger(cfg);
  std::uint64_t seq = 0;
  for (int round = 0; round < 3; ++round) {
    sleep_ms(round == 0 ? 5.0 : 250.0);
    for (int k = 0; k < 5; ++k, ++seq) {
      const auto fid = static_cast<std::int64_t>(1000 + seq);
      REQUIRE(logger.submit(sample_record(seq, fid), a.view(fid, 0.0)));
    }
    logger.flush();
    // flush returned: the lines and their frames are in the files now, while the logger runs.
    const RunLog log = read_run(dir, ReadOptions{true, true});
    check_all_written(log, seq, a, nullptr);
    const LogCounters c = logger.counters();
    CHECK(c.lines_written == seq);
    CHECK(c.frames_png + c.frames_spooled == seq);
  }
  logger.shutdown();
  CHECK(logger.counters().lines_written == seq);
}

TEST_CASE("shutdown of an idle logger - and of one that never got a tick - loses nothing") {
  SECTION("idle after a few ticks") {
    const auto dir = scratch_dir("handover_shutdown_idle");
    const NoisyFrame a(64, 48, 24);
    AsyncLoggerConfig cfg = idle_config(dir, 0.1);
    {
      AsyncLogger logger(cfg);
      for (std::uint64_t i = 0; i < 7; ++i) {
        const auto fid = static_cast<std::int64_t>(1000 + i);
        REQUIRE(logger.submit(sample_record(i, fid), a.view(fid, 0.0)));
      }
      sleep_ms(150.0);  // workers done and asleep
      logger.shutdown();
      logger.shutdown();  // idempotent
      const LogCounters c = logger.counters();
      CHECK(c.lines_written == 7);
      CHECK(c.frames_png + c.frames_spooled == 7);
      CHECK_FALSE(logger.submit(sample_record(7, 1007), a.view(1007, 0.0)));
      CHECK(logger.counters().ticks_rejected_closed == 1);
    }
    const RunLog log = read_run(dir, ReadOptions{true, true});
    check_all_written(log, 7, a, nullptr);
    REQUIRE(log.summary.is_object());
    // summary.json is the state at shutdown: the refused submit came after it.
    CHECK(log.summary["ticks_submitted"].get<std::uint64_t>() == 7);
    CHECK(log.summary["lines_written"].get<std::uint64_t>() == 7);
  }
  SECTION("no tick at all (the destructor shuts down)") {
    const auto dir = scratch_dir("handover_shutdown_empty");
    { AsyncLogger logger(idle_config(dir, 0.1)); }
    const RunLog log = read_run(dir);
    INFO(log.report());
    CHECK(log.ok());
    CHECK(log.ticks.empty());
    REQUIRE(log.summary.is_object());
    CHECK(log.summary["ticks_submitted"].get<std::uint64_t>() == 0);
  }
}

TEST_CASE("a run directory that holds a previous run's log is refused - naming the file and the option") {
  const auto dir = scratch_dir("existing_run");
  const NoisyFrame a(64, 48, 25);
  {
    AsyncLogger first(idle_config(dir, 0.001));
    for (std::uint64_t i = 0; i < 4; ++i)
      first.submit(sample_record(i, static_cast<std::int64_t>(50 + i)),
                   a.view(static_cast<std::int64_t>(50 + i), 0.0));
  }
  { std::ofstream(dir / "budget.json") << "{\"host\":\"kept\"}\n"; }  // a host's own file
  std::string message;
  try {
    AsyncLogger second(idle_config(dir, 0.001));
  } catch (const std::runtime_error& e) {
    message = e.what();
  }
  INFO(message);
  CHECK(message.find("racetick AsyncLogger") != std::string::npos);
  CHECK(message.find((dir / ticks_file_name).string()) != std::string::npos);  // which file
  CHECK(message.find("previous run") != std::string::npos);
  CHECK(message.find("ExistingRun::overwrite") != std::string::npos);  // what to do
  // The refused constructor touched nothing: the first run still reads back whole.
  RunLog log = read_run(dir, ReadOptions{true, true});
  REQUIRE(log.ok());
  CHECK(log.ticks.size() == 4);

  SECTION("a leftover frame alone is a previous run too") {
    std::filesystem::remove(dir / ticks_file_name);
    std::filesystem::remove(dir / meta_file_name);
    std::filesystem::remove(dir / summary_file_name);
    std::string m2;
    try {
      AsyncLogger again(idle_config(dir, 0.001));
    } catch (const std::runtime_error& e) {
      m2 = e.what();
    }
    INFO(m2);
    CHECK(m2.find((dir / frames_dir_name).string()) != std::string::npos);
  }
  SECTION("ExistingRun::overwrite replaces that run - and keeps the host's files") {
    AsyncLoggerConfig cfg = idle_config(dir, 0.001);
    cfg.existing_run = ExistingRun::overwrite;
    {
      AsyncLogger second(cfg);
      for (std::uint64_t i = 0; i < 2; ++i)
        second.submit(sample_record(i, static_cast<std::int64_t>(1000 + i)),
                      a.view(static_cast<std::int64_t>(1000 + i), 0.0));
    }
    log = read_run(dir, ReadOptions{true, true});
    check_all_written(log, 2, a, nullptr);
    CHECK(log.summary["lines_written"].get<std::uint64_t>() == 2);
    // The first run's frames went with it; the host's file did not.
    std::size_t frames = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir / frames_dir_name)) {
      CHECK(e.path().filename().string().rfind("0010", 0) == 0);
      ++frames;
    }
    CHECK(frames == 2);
    CHECK(std::filesystem::exists(dir / "budget.json"));
  }
  SECTION("the sync writer refuses it the same way") {
    std::string m3;
    try {
      SyncLogWriter w(dir, RunMeta{});
    } catch (const std::runtime_error& e) {
      m3 = e.what();
    }
    INFO(m3);
    CHECK(m3.find("racetick SyncLogWriter") != std::string::npos);
    CHECK(m3.find((dir / ticks_file_name).string()) != std::string::npos);
    SyncLogWriter w(dir, RunMeta{}, PngConfig{}, ExistingRun::overwrite);
    CHECK(w.write(sample_record(0, 7), ImageView{}));
    w.sync();
    log = read_run(dir);
    REQUIRE(log.ok());
    CHECK(log.ticks.size() == 1);
  }
}
