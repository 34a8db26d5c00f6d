// bench_log: the race log under sustained load, and the PNG settings study behind its defaults.
//   bench_log [--seconds S] [--rates 30,60,90,120] [--encoders N] [--frame-mib M] [--dir D] [--lease] [--rt]
//             [--no-huge-pages]
//   bench_log --png-study [--frames N]
// Sustained mode logs noisy 640x360 frames at each rate for S seconds (default 30) with the default
// AsyncLogger configuration, each rate in its own child process (so VmHWM is per rate), and prints
// frames lost, tick-side hand-over time (p50/p99/max of submit(), plus lease_frame() with --lease), the
// spool/drop counters and the memory high-water mark. The PNG study prints encode time and size per
// compression level and strategy. Both go into docs/logging.md. It ends with what an idle logger costs.
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "racetick/log/async_logger.hpp"
#include "support/machine.hpp"
#include "support/percentiles.hpp"
#include "support/realtime.hpp"

namespace {

using racetick::bench::load_average;
using racetick::bench::percentile;
using clock_type = std::chrono::steady_clock;

// A camera-like 640x360 frame: sky/ground gradient, a gate-coloured square, sensor noise sigma ~6.
cv::Mat noisy_frame(int w, int h, std::uint32_t seed) {
  cv::Mat img(h, w, CV_8UC3);
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 6.0);
  auto c8 = [](double v) { return static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0)); };
  for (int y = 0; y < h; ++y) {
    auto* row = img.ptr<std::uint8_t>(y);
    for (int x = 0; x < w; ++x) {
      double b = y < h / 2 ? 200.0 - 0.2 * y : 60.0 + 0.025 * x;
      double g = y < h / 2 ? 160.0 - 0.1 * y : 90.0;
      double r = y < h / 2 ? 120.0 : 70.0;
      const int a = std::abs(x - w / 2 - static_cast<int>(seed % 40)), c = std::abs(y - h / 2);
      if (std::max(a, c) < h / 4 && std::max(a, c) > h / 6) {
        b = 30.0;
        g = 120.0;
        r = 240.0;
      }
      row[3 * x + 0] = c8(b + noise(rng));
      row[3 * x + 1] = c8(g + noise(rng));
      row[3 * x + 2] = c8(r + noise(rng));
    }
  }
  return img;
}

// CPU time of the calling thread, ms: the PNG study reports it next to wall time because the
// machine is shared (under load, wall time measures the neighbours as much as the encoder).
double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

long vm_hwm_kib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::atol(line.c_str() + 6);
  }
  return -1;
}

int png_study(int n_frames) {
  std::vector<cv::Mat> frames;
  for (int i = 0; i < n_frames; ++i)
    frames.push_back(noisy_frame(640, 360, static_cast<std::uint32_t>(i + 1)));
  struct Setting {
    std::string name;
    std::string ext;
    std::vector<int> params;
  };
  // No parameters at all: OpenCV's speed path (zlib level 1, SUB row filter, RLE strategy).
  std::vector<Setting> settings{{"no params (OpenCV speed path: level 1, SUB filter, rle)", ".png", {}}};
  // Only a strategy: the speed path is kept (no level given), the strategy replaced.
  settings.push_back(
      {"strategy only: default", ".png", {cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_DEFAULT}});
  settings.push_back({"strategy only: huffman_only (racetick's choice)",
                      ".png",
                      {cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY}});
  const std::pair<const char*, int> strategies[] = {{"default", cv::IMWRITE_PNG_STRATEGY_DEFAULT},
                                                    {"filtered", cv::IMWRITE_PNG_STRATEGY_FILTERED},
                                                    {"huffman_only", cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY},
                                                    {"rle", cv::IMWRITE_PNG_STRATEGY_RLE}};
  for (const int level : {0, 1, 3, 6, 9}) {
    for (const auto& [name, value] : strategies) {
      if (level == 0 && value != cv::IMWRITE_PNG_STRATEGY_DEFAULT) continue;
      settings.push_back({"level " + std::to_string(level) + ", " + name,
                          ".png",
                          {cv::IMWRITE_PNG_COMPRESSION, level, cv::IMWRITE_PNG_STRATEGY, value}});
    }
  }
  settings.push_back({"raw PPM (the spool)", ".ppm", {}});
  std::printf("Encode of noisy 640x360 BGR frames (%d frames per setting, one thread), load average %s\n",
              n_frames, load_average().c_str());
  std::printf("| setting | CPU p50 ms | CPU p99 ms | wall p50 ms | wall p99 ms | size KiB | ratio |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  std::vector<uchar> buf;
  for (const Setting& st : settings) {
    std::vector<double> cpu, wall;
    std::size_t bytes = 0;
    for (const auto& f : frames) {
      const double c0 = thread_cpu_ms();
      const auto t0 = clock_type::now();
      cv::imencode(st.ext, f, buf, st.params);
      wall.push_back(std::chrono::duration<double, std::milli>(clock_type::now() - t0).count());
      cpu.push_back(thread_cpu_ms() - c0);
      bytes += buf.size();
    }
    const double kib = static_cast<double>(bytes) / static_cast<double>(frames.size()) / 1024.0;
    std::printf("| %s | %.2f | %.2f | %.2f | %.2f | %.0f | %.2f |\n", st.name.c_str(), percentile(cpu, 0.5),
                percentile(cpu, 0.99), percentile(wall, 0.5), percentile(wall, 0.99), kib,
                640.0 * 360 * 3 / 1024.0 / kib);
  }
  return 0;
}

struct RunArgs {
  double seconds = 30.0;
  int encoders = 2;
  std::size_t frame_mib = 128;
  std::string dir = "/tmp/racetick_bench_log";
  bool lease = false;      ///< capture into the logger's buffers (FrameLease): zero-copy hand-over
  bool huge_pages = true;  ///< AsyncLoggerConfig::frame_pool_huge_pages (--no-huge-pages: off, for the A/B)
  bool rt = false;         ///< the tick thread at SCHED_FIFO 10, as a flight computer runs its loop
};

// One rate, in a child process. Prints one table row.
int run_rate(double rate_hz, const RunArgs& a) {
  const std::filesystem::path dir =
      std::filesystem::path(a.dir) / ("rate_" + std::to_string(static_cast<int>(rate_hz)));
  std::filesystem::remove_all(dir);
  std::vector<cv::Mat> frames;
  for (int i = 0; i < 8; ++i) frames.push_back(noisy_frame(640, 360, static_cast<std::uint32_t>(100 + i)));
  racetick::AsyncLoggerConfig cfg;
  cfg.run_dir = dir;
  cfg.meta.host = "bench_log";
  cfg.encoder_threads = a.encoders;
  cfg.frame_memory_bytes = a.frame_mib << 20;
  cfg.frame_pool_huge_pages = a.huge_pages;
  const auto n = static_cast<std::size_t>(a.seconds * rate_hz);
  std::vector<double> submit_us, copy_us;
  submit_us.reserve(n);
  copy_us.reserve(n);
  // The "capture": a host-side copy of the frame (what a camera driver or renderer does before the
  // tick). Timed too, as the reference for what a frame copy costs here at that moment.
  std::vector<std::uint8_t> scratch(640 * 360 * 3);
  racetick::LogCounters c;
  double shutdown_s = 0.0;
  {
    racetick::AsyncLogger logger(cfg);
    if (a.rt) {
      // After the logger's threads exist: they set their own (background) policy anyway.
      try {
        racetick::bench::use_sched_fifo("bench_log", false);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "%s\n", e.what());
        return 3;
      }
    }
    racetick::TickRecord rec;
    rec.detections.push_back(racetick::Detection{{0.5, 0.5, 0.2, 0.2}, 0.9, 0, -1});
    const auto period = std::chrono::duration<double>(1.0 / rate_hz);
    const auto progress_every = static_cast<std::size_t>(10.0 * rate_hz);  // every 10 s, on stderr
    const auto start = clock_type::now();
    for (std::size_t i = 0; i < n; ++i) {
      std::this_thread::sleep_until(
          start + std::chrono::duration_cast<clock_type::duration>(period * static_cast<double>(i)));
      rec.sequence = i;
      rec.frame_id = static_cast<std::int64_t>(i);
      rec.t_s = static_cast<double>(i) / rate_hz;
      const cv::Mat& f = frames[i % frames.size()];
      // The hand-over is what the tick spends in the logger: submit(), plus lease_frame() when leasing.
      racetick::AsyncLogger::FrameLease lease;
      double lease_us = 0.0;
      if (a.lease) {
        const auto tl = clock_type::now();
        lease = logger.lease_frame();
        lease_us = std::chrono::duration<double, std::micro>(clock_type::now() - tl).count();
      }
      std::uint8_t* dst = lease.valid() ? lease.data : scratch.data();
      const auto tc = clock_type::now();
      std::memcpy(dst, f.data, scratch.size());
      copy_us.push_back(std::chrono::duration<double, std::micro>(clock_type::now() - tc).count());
      const racetick::ImageView view =
          lease.valid()
              ? lease.view(f.cols, f.rows, rec.frame_id, rec.t_s)
              : racetick::ImageView{scratch.data(), f.cols, f.rows, f.step[0], rec.frame_id, rec.t_s};
      const auto t0 = clock_type::now();
      const bool accepted = logger.submit(rec, view);
      submit_us.push_back(lease_us +
                          std::chrono::duration<double, std::micro>(clock_type::now() - t0).count());
      if (!accepted && lease.valid()) logger.release_frame(lease);
      if (progress_every > 0 && (i + 1) % progress_every == 0) {
        std::fprintf(stderr, "  %.0f Hz: %zu/%zu ticks (%.0f s)\n", rate_hz, i + 1, n,
                     static_cast<double>(i + 1) / rate_hz);
      }
    }
    const auto t_shut = clock_type::now();
    logger.shutdown();
    shutdown_s = std::chrono::duration<double>(clock_type::now() - t_shut).count();
    c = logger.counters();
  }
  const std::uint64_t lost = c.ticks_dropped + c.frames_dropped;
  std::printf(
      "| %.0f Hz | %zu | %llu | %llu | %llu | %llu | %.1f | %.1f | %.1f | %.1f | %.1f | %llu/%llu | %.0f | "
      "%.2f |\n",
      rate_hz, n, static_cast<unsigned long long>(lost), static_cast<unsigned long long>(c.frames_png),
      static_cast<unsigned long long>(c.frames_spooled), static_cast<unsigned long long>(c.frames_converted),
      percentile(submit_us, 0.5), percentile(submit_us, 0.99), percentile(submit_us, 1.0),
      percentile(copy_us, 0.5), percentile(copy_us, 0.99),
      static_cast<unsigned long long>(c.frame_buffers_high_water),
      static_cast<unsigned long long>(c.frame_buffers), static_cast<double>(vm_hwm_kib()) / 1024.0,
      shutdown_s);
  std::fflush(stdout);
  std::filesystem::remove_all(dir);
  return lost == 0 ? 0 : 1;
}

// What an idle logger costs (its workers poll instead of being woken by submit): process CPU time
// and voluntary context switches (= worker wake-ups) over `seconds` with no tick at all.
int idle_cost(double seconds, const RunArgs& a) {
  const std::filesystem::path dir = std::filesystem::path(a.dir) / "idle";
  std::filesystem::remove_all(dir);
  racetick::AsyncLoggerConfig cfg;
  cfg.run_dir = dir;
  cfg.meta.host = "bench_log";
  cfg.encoder_threads = a.encoders;
  cfg.frame_memory_bytes = a.frame_mib << 20;
  racetick::AsyncLogger logger(cfg);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // settle at the longest idle sleep
  rusage r0{}, r1{};
  getrusage(RUSAGE_SELF, &r0);
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  getrusage(RUSAGE_SELF, &r1);
  auto cpu_s = [](const rusage& r) {
    return static_cast<double>(r.ru_utime.tv_sec + r.ru_stime.tv_sec) +
           1e-6 * static_cast<double>(r.ru_utime.tv_usec + r.ru_stime.tv_usec);
  };
  std::printf(
      "idle logger (no ticks, %d worker threads, idle_poll_s %.4f): CPU %.1f ms per s, %.0f wake-ups per s\n",
      a.encoders + 1, cfg.idle_poll_s, 1e3 * (cpu_s(r1) - cpu_s(r0)) / seconds,
      static_cast<double>(r1.ru_nvcsw - r0.ru_nvcsw) / seconds);
  std::fflush(stdout);
  logger.shutdown();
  std::filesystem::remove_all(dir);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  RunArgs a;
  std::vector<double> rates{30, 60, 90, 120};
  bool study = false;
  int study_frames = 20;
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (s == "--seconds") {
      a.seconds = std::atof(next().c_str());
    } else if (s == "--encoders") {
      a.encoders = std::atoi(next().c_str());
    } else if (s == "--frame-mib") {
      a.frame_mib = static_cast<std::size_t>(std::atol(next().c_str()));
    } else if (s == "--dir") {
      a.dir = next();
    } else if (s == "--rates") {
      rates.clear();
      std::string list = next();
      for (std::size_t p = 0; p < list.size();) {
        const std::size_t q = list.find(',', p);
        rates.push_back(std::atof(list.substr(p, q - p).c_str()));
        p = q == std::string::npos ? list.size() : q + 1;
      }
    } else if (s == "--no-huge-pages") {
      a.huge_pages = false;
    } else if (s == "--rt") {
      a.rt = true;
    } else if (s == "--lease") {
      a.lease = true;
    } else if (s == "--png-study") {
      study = true;
    } else if (s == "--frames") {
      study_frames = std::atoi(next().c_str());
    } else {
      std::printf(
          "usage: bench_log [--seconds S] [--rates 30,60,90,120] [--encoders N] [--frame-mib M] [--dir D]\n"
          "                 [--lease]   (capture into the logger's buffers: zero-copy hand-over)\n"
          "                 [--rt]      (the tick thread at SCHED_FIFO 10; needs root or CAP_SYS_NICE)\n"
          "                 [--no-huge-pages]   (frame pool without transparent huge pages)\n"
          "       bench_log --png-study [--frames N]\n");
      return s == "--help" ? 0 : 2;
    }
  }
  if (study) return png_study(study_frames);

  std::printf(
      "AsyncLogger, noisy 640x360 frames, %.0f s per rate, %d encoder threads, %zu MiB frame memory, "
      "hand-over: %s, tick thread %s, frame pool %s, load average %s\n",
      a.seconds, a.encoders, a.frame_mib, a.lease ? "FrameLease (zero-copy)" : "copy",
      a.rt ? "SCHED_FIFO 10" : "SCHED_OTHER", a.huge_pages ? "huge pages" : "4 KiB pages",
      load_average().c_str());
  std::printf(
      "| rate | ticks | frames lost | PNG | spooled raw | converted | hand-over p50 us | p99 us | max us | "
      "capture copy p50 us | p99 us | buffers high-water | VmHWM MiB | shutdown s |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::fflush(stdout);
  int worst = 0;
  for (const double r : rates) {
    const pid_t pid = fork();  // one process per rate: VmHWM is per rate
    if (pid == 0) _exit(run_rate(r, a));
    int status = 0;
    waitpid(pid, &status, 0);
    worst = std::max(worst, WIFEXITED(status) ? WEXITSTATUS(status) : 9);
  }
  if (const pid_t pid = fork(); pid == 0) {
    _exit(idle_cost(3.0, a));
  } else {
    waitpid(pid, nullptr, 0);
  }
  std::printf("load average after: %s\n", load_average().c_str());
  return worst > 1 ? worst : 0;
}
