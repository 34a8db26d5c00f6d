// Fuzz target: the run-log reader and the decision replay (log/log_reader.hpp, log/replay.hpp).
// The input is a run directory in one file: meta.json, a line "--ticks.jsonl--", then ticks.jsonl.
// read_run never throws for bad content (it reports it); a log it calls ok replays, or throws
// std::runtime_error naming the field; nothing else (no crash, no other exception).
#include <filesystem>
#include <string_view>

#include "fuzz_support.hpp"
#include "racetick/log/log_reader.hpp"
#include "racetick/log/replay.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace fs = std::filesystem;
  const std::string_view all(reinterpret_cast<const char*>(data), size);
  constexpr std::string_view split = "\n--ticks.jsonl--\n";
  const std::size_t at = all.find(split);
  const std::string_view meta = at == std::string_view::npos ? all : all.substr(0, at);
  const std::string_view ticks =
      at == std::string_view::npos ? std::string_view{} : all.substr(at + split.size());

  const fs::path dir = racetick::fuzz::scratch_dir() / "run";
  fs::remove_all(dir);
  fs::create_directories(dir);
  racetick::fuzz::write_text(dir / racetick::meta_file_name, meta);
  if (at != std::string_view::npos) racetick::fuzz::write_text(dir / racetick::ticks_file_name, ticks);

  const racetick::RunLog log = racetick::read_run(dir);  // must not throw: bad content is reported
  (void)log.report();
  if (!log.ok()) return 0;
  try {
    racetick::ReplayOptions options;
    options.max_ticks = 2000;
    const racetick::ReplayResult r = racetick::replay_decisions(log, options);
    RACETICK_FUZZ_CHECK(r.lines.size() <= log.ticks.size());
  } catch (const std::runtime_error&) {
  }
  return 0;
}
