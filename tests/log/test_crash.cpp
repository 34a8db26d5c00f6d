// kill -9 of a process mid-run: the log it leaves reads back. Every complete line parses and
// validates, only a torn last line may be ignored, and every frame a line references exists and
// decodes (frames are renamed into place before their line is written).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <string>
#include <thread>

#include "log/log_test_support.hpp"
#include "racetick/log/log_reader.hpp"
#include "support/catch.hpp"

using namespace racetick;

namespace {

std::size_t count_lines(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::size_t n = 0;
  std::string line;
  while (std::getline(in, line)) ++n;
  return n;
}

}  // namespace

TEST_CASE("after kill -9 mid-run the log reads back with every referenced frame decodable") {
  const auto dir = racetick::test::scratch_dir("crash_kill9");
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    execl(RACETICK_LOG_CRASH_CHILD, RACETICK_LOG_CRASH_CHILD, dir.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // Let it log a while (at least 80 lines), then kill it without warning.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (count_lines(dir / ticks_file_name) < 80 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  REQUIRE(kill(pid, SIGKILL) == 0);
  int status = 0;
  REQUIRE(waitpid(pid, &status, 0) == pid);
  REQUIRE(WIFSIGNALED(status));
  CHECK(WTERMSIG(status) == SIGKILL);

  const RunLog log = read_run(dir, ReadOptions{true, true});
  INFO(log.report());
  CHECK(log.ok());
  // The wait above counts every line: tick lines and the dropout records of frames the pool could
  // not take (under ThreadSanitizer and a loaded machine the encoders fall behind at first).
  CHECK(log.ticks.size() + log.dropouts.size() >= 80);
  CHECK(log.ticks.size() >= 40);
  CHECK_FALSE(log.summary.is_object());  // no clean shutdown happened
  CHECK(log.meta["host"] == "log_crash_child");
  // The lines that were written are a prefix of the run: seq 0, 1, 2, ... without holes.
  for (std::size_t i = 0; i < log.ticks.size(); ++i) CHECK(*log.ticks[i].seq == i);
  std::size_t decoded = 0;
  for (const TickLine& t : log.ticks) {
    if (t.frame.empty()) continue;
    const cv::Mat img = cv::imread(log.frame_path(t).string(), cv::IMREAD_UNCHANGED);
    CHECK(img.cols == 320);
    CHECK(img.rows == 180);
    ++decoded;
  }
  CHECK(decoded == log.frames_referenced);
  CHECK(decoded + log.frames_null == log.ticks.size());
}
