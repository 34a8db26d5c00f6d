// LogReader: torn tails are tolerated, everything else wrong is reported with file, line and field.
#include <fstream>

#include "log/log_test_support.hpp"
#include "racetick/log/log_reader.hpp"
#include "racetick/log/sync_writer.hpp"
#include "support/catch.hpp"

using namespace racetick;
using namespace racetick::test;

namespace {

std::filesystem::path write_run(const std::string& name, int n, bool frames = true) {
  const auto dir = scratch_dir(name);
  SyncLogWriter w(dir, RunMeta{});
  const NoisyFrame frame(64, 48, 9);
  for (int i = 0; i < n; ++i) {
    const auto id = static_cast<std::int64_t>(i);
    w.write(sample_record(static_cast<std::uint64_t>(i), id), frames ? frame.view(id, 0.0) : ImageView{});
  }
  return dir;
}

void append(const std::filesystem::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::app | std::ios::binary);
  out << text;
}

std::vector<std::string> lines_of(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::vector<std::string> v;
  for (std::string l; std::getline(in, l);) v.push_back(l);
  return v;
}

void rewrite(const std::filesystem::path& file, const std::vector<std::string>& lines) {
  std::ofstream out(file, std::ios::trunc | std::ios::binary);
  for (const auto& l : lines) out << l << '\n';
}

}  // namespace

TEST_CASE("a log with a truncated last line reads back - the torn line is ignored and reported") {
  const auto dir = write_run("reader_torn", 5);
  const std::string whole = tick_to_line(sample_record(5, 5));
  append(dir / ticks_file_name, whole.substr(0, whole.size() / 2));  // killed mid-write
  const RunLog log = read_run(dir, ReadOptions{true, true});
  INFO(log.report());
  CHECK(log.ok());
  CHECK(log.ticks.size() == 5);
  CHECK(log.truncated_tail);
  CHECK(log.truncated_tail_bytes == whole.size() / 2);
  CHECK(log.frames_referenced == 5);
}

TEST_CASE("a broken line in the middle is an error naming the line and the field") {
  const auto dir = write_run("reader_broken", 4, false);
  auto lines = lines_of(dir / ticks_file_name);
  REQUIRE(lines.size() == 4);
  nlohmann::json j = nlohmann::json::parse(lines[1]);
  j["cmd"]["throttle"] = "full";
  lines[1] = j.dump();
  lines[2] = lines[2].substr(0, 20);  // garbage with a newline is not a torn tail
  rewrite(dir / ticks_file_name, lines);
  const RunLog log = read_run(dir);
  REQUIRE(log.errors.size() == 2);
  CHECK(log.errors[0].line == 2);
  CHECK(log.errors[0].message ==
        "ticks.jsonl:2: field 'cmd.throttle': expected a number, got string \"full\"");
  CHECK(log.errors[1].message == "ticks.jsonl:3: not valid JSON");
  CHECK_FALSE(log.truncated_tail);
  CHECK(log.ticks.size() == 2);
}

TEST_CASE("a seq gap without a dropout record is an error - with one it is accounted for") {
  const auto dir = write_run("reader_gap", 6, false);
  auto lines = lines_of(dir / ticks_file_name);
  std::vector<std::string> silent{lines[0], lines[1], lines[4], lines[5]};  // seq 2, 3 vanished
  rewrite(dir / ticks_file_name, silent);
  RunLog log = read_run(dir);
  REQUIRE(log.seq_gaps.size() == 1);
  CHECK(log.seq_gaps[0].missing == 2);
  CHECK(log.seq_gaps[0].explained == 0);
  REQUIRE(log.errors.size() == 1);
  CHECK(log.errors[0].message ==
        "ticks.jsonl:3: field 'seq': jumps from 1 to 4 (2 ticks missing) but dropout records account for 0");
  CHECK(log.frame_id_gaps.size() == 1);  // frame ids 1 -> 4 as well (informational)

  std::vector<std::string> recorded{
      lines[0], lines[1], dropout_to_line(Dropout{"tick", "queue_full", 2, 2, 3, 2, 3}), lines[4], lines[5]};
  recorded[2].pop_back();  // rewrite() adds the newline
  rewrite(dir / ticks_file_name, recorded);
  log = read_run(dir);
  INFO(log.report());
  CHECK(log.ok());
  CHECK(log.dropped_ticks == 2);
  CHECK(log.seq_gaps[0].explained == 2);
}

TEST_CASE("a referenced frame that is missing is an error - a missing meta.json too") {
  const auto dir = write_run("reader_missing_frame", 3);
  std::filesystem::remove(dir / "frames" / "000001.png");
  std::filesystem::remove(dir / meta_file_name);
  const RunLog log = read_run(dir);
  REQUIRE(log.errors.size() == 2);
  CHECK(log.errors[0].message == "meta.json: missing");
  CHECK(log.errors[1].message == "ticks.jsonl:2: field 'frame': frames/000001.png does not exist");
}

TEST_CASE("the sync writer records a frame it could not write instead of leaving it out") {
  const auto dir = scratch_dir("reader_sync_failed_frame");
  SyncLogWriter w(dir, RunMeta{});
  const NoisyFrame frame(64, 48, 10);
  w.write(sample_record(0, 0), frame.view(0, 0.0));
  std::filesystem::remove_all(dir / "frames");  // the disk "fails" under the writer
  w.write(sample_record(1, 1), frame.view(1, 0.0));
  CHECK(w.frames_dropped() == 1);
  std::filesystem::create_directories(dir / "frames");
  const RunLog log = read_run(dir, ReadOptions{false, false});
  INFO(log.report());
  CHECK(log.ok());
  REQUIRE(log.ticks.size() == 2);
  CHECK(log.ticks[1].frame.empty());
  CHECK(log.ticks[1].frame_error == "write_failed");
  CHECK(log.dropped_frames == 1);
}
