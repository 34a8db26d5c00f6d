// The log on a failing file system, through the fault-injecting file layer (detail::FileFaults in
// log/detail/posix_files.hpp): a disk that fills up (short write, then ENOSPC) and a run directory
// that cannot be written (EACCES). The log keeps whole lines only, every accepted tick is a line or
// inside a "write_failed" dropout record, and the counters say exactly what was lost.
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "log/log_test_support.hpp"
#include "racetick/log/async_logger.hpp"
#include "racetick/log/log_reader.hpp"
#include "support/catch.hpp"

using namespace racetick;
using namespace racetick::test;

namespace {

/// Arms the fault layer for one scope; always disarmed on the way out (a failing REQUIRE included).
struct ArmedFileFaults {
  ArmedFileFaults() {
    detail::file_faults().disarm();
    detail::file_faults().armed.store(true);
  }
  ~ArmedFileFaults() { detail::file_faults().disarm(); }
  ArmedFileFaults(const ArmedFileFaults&) = delete;
  ArmedFileFaults& operator=(const ArmedFileFaults&) = delete;
  void disk_space(std::int64_t bytes) { detail::file_faults().space_bytes.store(bytes); }
  void deny_open(bool deny) { detail::file_faults().deny_open.store(deny); }
};

std::string faults_read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

AsyncLoggerConfig faults_logger_config(const std::filesystem::path& dir) {
  AsyncLoggerConfig c;
  c.run_dir = dir;
  c.meta.host = "test_file_faults";
  c.max_frame_width_px = 64;
  c.max_frame_height_px = 48;
  c.frame_memory_bytes = std::size_t{64} * 48 * 3 * 16;
  c.queue_capacity = 64;
  return c;
}

}  // namespace

TEST_CASE("a line cut short by a full disk is cut off the file again: the next line is not glued to it") {
  // Before: the torn start of the failed line stayed in ticks.jsonl, and the first line written
  // after space came back was appended to it: one unparseable line, and a written line lost unseen.
  const auto dir = scratch_dir("faults_torn_line");
  ArmedFileFaults faults;
  LineFile f(dir / "lines.jsonl");
  REQUIRE(f.append("{\"a\":1}\n"));
  faults.disk_space(4);  // 4 bytes of the next line fit, then ENOSPC
  CHECK_FALSE(f.append("{\"b\":2}\n"));
  CHECK(faults_read_text(dir / "lines.jsonl") == "{\"a\":1}\n");
  faults.disk_space(-1);  // space again
  REQUIRE(f.append("{\"c\":3}\n"));
  CHECK(faults_read_text(dir / "lines.jsonl") == "{\"a\":1}\n{\"c\":3}\n");
  CHECK(detail::file_faults().injected.load() >= 1);
}

TEST_CASE("an unwritable run directory: AsyncLogger refuses to start and names the file") {
  const auto dir = scratch_dir("faults_unwritable");
  ArmedFileFaults faults;
  faults.deny_open(true);
  try {
    AsyncLogger logger(faults_logger_config(dir));
    FAIL("AsyncLogger started on an unwritable directory");
  } catch (const std::runtime_error& e) {
    CHECK(std::string(e.what()).find("meta.json") != std::string::npos);
  }
}

TEST_CASE("a disk that fills up mid-run and frees again: every tick is a line or in a write_failed record") {
  const auto dir = scratch_dir("faults_disk_full");
  const NoisyFrame frame(64, 48, 3);
  LogCounters k;
  {
    ArmedFileFaults faults;
    AsyncLogger logger(faults_logger_config(dir));
    std::uint64_t seq = 0;
    const auto submit_n = [&](int n) {
      for (int i = 0; i < n; ++i, ++seq) {
        const auto id = static_cast<std::int64_t>(1000 + seq);
        REQUIRE(logger.submit(sample_record(seq, id), frame.view(id, 0.01 * static_cast<double>(seq))));
        logger.flush();  // one tick at a time: each sees the disk as the test set it
      }
    };
    submit_n(30);
    faults.disk_space(700);  // part of the next line or frame, then full
    submit_n(40);
    faults.disk_space(-1);  // space again
    submit_n(30);
    logger.shutdown();
    k = logger.counters();
  }
  CHECK(k.ticks_accepted == 100);
  CHECK(k.line_write_errors >= 39);  // the disk filled within the first tick of the full stretch
  CHECK(k.ticks_accepted == k.lines_written + k.line_write_errors);
  CHECK(k.frames_submitted == k.frames_png + k.frames_spooled + k.frames_dropped);
  CHECK(k.frames_dropped >= 39);

  const RunLog log = read_run(dir);
  INFO(log.report());
  CHECK(log.ok());  // whole lines only: nothing torn, nothing glued
  CHECK_FALSE(log.truncated_tail);
  std::set<std::uint64_t> written, lost;
  for (const TickLine& t : log.ticks) written.insert(*t.seq);
  std::uint64_t write_failed_records = 0;
  for (const DropoutLine& d : log.dropouts) {
    if (d.dropout.what != "tick") continue;
    CHECK(d.dropout.reason == "write_failed");
    ++write_failed_records;
    for (std::uint64_t s = d.dropout.seq_first; s <= d.dropout.seq_last; ++s) lost.insert(s);
  }
  CHECK(write_failed_records == 1);  // one record for the whole full stretch
  CHECK(written.size() == k.lines_written);
  CHECK(lost.size() == k.line_write_errors);
  for (std::uint64_t s = 0; s < 100; ++s) CHECK(written.count(s) + lost.count(s) == 1);
  for (std::uint64_t s = 70; s < 100; ++s) CHECK(written.count(s) == 1);  // back to normal
}

TEST_CASE("a disk that stays full to the end: the counters still say what was lost") {
  const auto dir = scratch_dir("faults_disk_stays_full");
  const NoisyFrame frame(64, 48, 4);
  LogCounters k;
  {
    ArmedFileFaults faults;
    AsyncLogger logger(faults_logger_config(dir));
    for (std::uint64_t seq = 0; seq < 20; ++seq) {
      const auto id = static_cast<std::int64_t>(seq);
      REQUIRE(logger.submit(sample_record(seq, id), frame.view(id, 0.01 * static_cast<double>(seq))));
    }
    logger.flush();
    faults.disk_space(0);
    for (std::uint64_t seq = 20; seq < 50; ++seq) {
      const auto id = static_cast<std::int64_t>(seq);
      REQUIRE(logger.submit(sample_record(seq, id), frame.view(id, 0.01 * static_cast<double>(seq))));
    }
    logger.shutdown();  // summary.json cannot be written either
    k = logger.counters();
  }
  CHECK(k.lines_written == 20);
  CHECK(k.line_write_errors == 30);
  CHECK(k.ticks_accepted == k.lines_written + k.line_write_errors);
  const RunLog log = read_run(dir);
  CHECK(log.ticks.size() == 20);
  CHECK_FALSE(log.truncated_tail);
}
