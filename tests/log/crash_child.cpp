// log_crash_child <run_dir>: logs ticks with frames as fast as a race would, forever, until the
// test that started it kills it with SIGKILL (tests/log/test_crash.cpp).
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include "log/log_test_support.hpp"
#include "racetick/log/async_logger.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: log_crash_child <run_dir>\n");
    return 2;
  }
  racetick::AsyncLoggerConfig cfg;
  cfg.run_dir = argv[1];
  cfg.meta.host = "log_crash_child";
  cfg.max_frame_width_px = 320;
  cfg.max_frame_height_px = 180;
  cfg.frame_memory_bytes = std::size_t{320} * 180 * 3 * 32;
  racetick::AsyncLogger logger(cfg);
  const racetick::test::NoisyFrame frame(320, 180, 7);
  for (std::uint64_t i = 0;; ++i) {
    const auto id = static_cast<std::int64_t>(i);
    const std::string extra = "{\"truth\":{\"i\":" + std::to_string(i) + "}}";
    logger.submit(racetick::test::sample_record(i, id, i % 3 != 0),
                  frame.view(id, 0.002 * static_cast<double>(i)), extra);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}
