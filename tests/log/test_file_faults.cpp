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
