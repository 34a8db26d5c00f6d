// LogReader: reads a run directory (meta.json, ticks.jsonl, frames/), validates every line against
// the schema (errors name the file, line and field), checks that referenced frames exist (and
// optionally decode), and reports sequence gaps, frame-id gaps and dropout records. A torn last
// line (no newline: the writer was killed mid-line) is tolerated and reported, not an error.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "racetick/io/json_fields.hpp"
#include "racetick/log/run_files.hpp"
#include "racetick/log/tick_json.hpp"

namespace racetick {

struct LogIssue {
  std::size_t line = 0;  ///< 1-based line of ticks.jsonl; 0: the run directory or meta.json
  std::string message;   ///< "ticks.jsonl:12: field 'cmd.throttle': expected a number, got string"
};

struct TickLine {
  std::size_t line = 0;  ///< 1-based line number in ticks.jsonl
  nlohmann::json json;
  std::optional<std::uint64_t> seq;
  std::int64_t frame_id = -1;
  double t_s = 0.0;
  std::string frame;        ///< relative path as logged; empty when "frame" is null
  std::string frame_error;  ///< why the frame is null ("no_frame", "frame_pool_full", ...)
};

struct DropoutLine {
  std::size_t line = 0;
  Dropout dropout;
};

/// A jump in seq between two consecutive tick lines.
struct SeqGap {
  std::size_t line = 0;  ///< the line after the gap
  std::uint64_t from_seq = 0, to_seq = 0;
  std::uint64_t missing = 0;
  std::uint64_t explained = 0;  ///< ticks covered by "tick" dropout records between the two lines
};

/// A jump in frame_id between consecutive tick lines (the host may skip frames: informational).
struct FrameIdGap {
  std::size_t line = 0;
  std::int64_t from_id = 0, to_id = 0;
};

struct ReadOptions {
  bool check_frames = true;    ///< every referenced frame must exist
  bool decode_frames = false;  ///< ... and decode to an image
};

struct RunLog {
  std::filesystem::path run_dir;
  nlohmann::json meta;     ///< null when missing or unreadable (an error then)
  nlohmann::json summary;  ///< summary.json (clean shutdown), null when absent
  std::vector<TickLine> ticks;
  std::vector<DropoutLine> dropouts;
  std::vector<LogIssue> errors;
  std::vector<SeqGap> seq_gaps;
  std::vector<FrameIdGap> frame_id_gaps;
  bool truncated_tail = false;  ///< the last line had no newline and was ignored
  std::size_t truncated_tail_bytes = 0;
  std::size_t frames_referenced = 0;
  std::size_t frames_null = 0;       ///< lines whose frame is null because it was not written
  std::uint64_t dropped_ticks = 0;   ///< sum of "tick" dropout counts
  std::uint64_t dropped_frames = 0;  ///< sum of "frame" dropout counts

  [[nodiscard]] bool ok() const noexcept { return errors.empty(); }

  /// Where a line's frame is on disk. A spooled frame ("frames/x.ppm") may since have been
  /// converted to PNG: the same stem with .png is used when the logged file is gone.
  [[nodiscard]] std::filesystem::path frame_path(const TickLine& t) const {
    if (t.frame.empty()) return {};
    std::filesystem::path p = run_dir / t.frame;
    if (!std::filesystem::exists(p)) {
      std::filesystem::path png = p;
      png.replace_extension(".png");
      if (std::filesystem::exists(png)) return png;
    }
    return p;
  }

  [[nodiscard]] std::string report() const {
    std::ostringstream o;
    o << run_dir.string() << ": " << ticks.size() << " tick lines, " << dropouts.size()
      << " dropout records (" << dropped_ticks << " ticks, " << dropped_frames << " frames not written), "
      << frames_referenced << " frames referenced, " << frames_null << " frame-null lines\n";
    for (const SeqGap& g : seq_gaps) {
      o << "  seq gap at line " << g.line << ": " << g.from_seq << " -> " << g.to_seq << " (" << g.missing
        << " missing, " << g.explained << " covered by dropout records)\n";
    }
    if (!frame_id_gaps.empty())
      o << "  frame_id gaps: " << frame_id_gaps.size() << " (host-side, informational)\n";
    if (truncated_tail) o << "  torn last line ignored (" << truncated_tail_bytes << " bytes)\n";
    if (summary.is_object()) o << "  summary.json present (clean shutdown)\n";
    for (const LogIssue& e : errors) o << "  error: " << e.message << "\n";
    o << (ok() ? "OK" : "INVALID") << "\n";
    return o.str();
  }
};

namespace log_reader_detail {
inline void error(RunLog& log, std::size_t line, const std::string& msg) {
  const std::string where = line > 0 ? std::string(ticks_file_name) + ":" + std::to_string(line) + ": " : "";
  log.errors.push_back(LogIssue{line, where + msg});
}
}  // namespace log_reader_detail

/// Reads and validates a run directory. Never throws for bad content (it is reported in errors);
/// throws std::runtime_error only when run_dir is not a directory.
inline RunLog read_run(const std::filesystem::path& run_dir, const ReadOptions& options = {}) {
  using log_reader_detail::error;
  RunLog log;
  log.run_dir = run_dir;
  if (!std::filesystem::is_directory(run_dir)) {
    throw std::runtime_error("racetick log: " + run_dir.string() + " is not a run directory");
  }
  {
    namespace jf = json_fields;
    const std::filesystem::path meta_path = run_dir / meta_file_name;
    std::string why;
    if (!std::filesystem::exists(meta_path)) {
      error(log, 0, std::string(meta_file_name) + ": missing");
    } else if (std::optional<nlohmann::json> meta = jf::try_load_file(meta_path.string(), why);
               !meta || !meta->is_object()) {
      error(log, 0, std::string(meta_file_name) + ": not a JSON object");
    } else {
      log.meta = std::move(*meta);
      for (const char* k : {"library_version", "start_time_utc", "camera", "gate"}) {
        std::string missing;
        (void)jf::member(log.meta, jf::Source(meta_file_name, missing), "", k);
        if (!missing.empty()) error(log, 0, missing);
      }
    }
    std::string ignored;
    if (std::optional<nlohmann::json> summary =
            jf::try_load_file((run_dir / summary_file_name).string(), ignored))
      log.summary = std::move(*summary);
  }

  std::ifstream in(run_dir / ticks_file_name, std::ios::binary);
  if (!in) {
    error(log, 0, std::string(ticks_file_name) + ": missing");
    return log;
  }
  std::stringstream buf;
  buf << in.rdbuf();
  const std::string text = buf.str();

  std::optional<std::uint64_t> prev_seq;
  std::optional<std::int64_t> prev_fid;
  std::uint64_t tick_drops_since_prev = 0;
  std::uint64_t broken_since_prev = 0;  // invalid lines already reported: a gap there is no news
  std::size_t pos = 0;
  std::size_t line_no = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    ++line_no;
    if (nl == std::string::npos) {
      // Torn tail: the writer died inside its last write(2). Only the last line may be like this.
      log.truncated_tail = true;
      log.truncated_tail_bytes = text.size() - pos;
      break;
    }
    const std::string_view line(text.data() + pos, nl - pos);
    pos = nl + 1;
    if (line.empty()) {
      error(log, line_no, "empty line");
      ++broken_since_prev;
      continue;
    }
    const nlohmann::json j = nlohmann::json::parse(line.begin(), line.end(), nullptr, false);
    if (j.is_discarded()) {
      error(log, line_no, "not valid JSON");
      ++broken_since_prev;
      continue;
    }
    if (is_dropout_line(j)) {
      if (std::string e = validate_dropout_json(j); !e.empty()) {
        error(log, line_no, e);
        continue;
      }
      const auto& d = j["dropout"];
      DropoutLine dl;
      dl.line = line_no;
      dl.dropout.what = d["what"].get<std::string>();
      dl.dropout.reason = d["reason"].get<std::string>();
      dl.dropout.count = d["count"].get<std::uint64_t>();
      dl.dropout.seq_first = d["seq"][0].get<std::uint64_t>();
      dl.dropout.seq_last = d["seq"][1].get<std::uint64_t>();
      dl.dropout.frame_id_first = d["frame_id"][0].get<std::int64_t>();
      dl.dropout.frame_id_last = d["frame_id"][1].get<std::int64_t>();
      if (dl.dropout.what == "tick") {
        log.dropped_ticks += dl.dropout.count;
        tick_drops_since_prev += dl.dropout.count;
      } else {
        log.dropped_frames += dl.dropout.count;
      }
      log.dropouts.push_back(std::move(dl));
      continue;
    }
    if (std::string e = validate_tick_json(j); !e.empty()) {
      error(log, line_no, e);
      ++broken_since_prev;
      continue;
    }
    TickLine t;
    t.line = line_no;
    t.json = j;
    if (j.contains("seq")) t.seq = j["seq"].get<std::uint64_t>();
    t.frame_id = j["frame_id"].get<std::int64_t>();
    t.t_s = j["t"].is_number() ? j["t"].get<double>() : 0.0;
    if (j.contains("frame") && j["frame"].is_string()) t.frame = j["frame"].get<std::string>();
    if (t.frame.empty()) {
      t.frame_error = j.value("frame_error", std::string("no_frame"));
      if (t.frame_error != "no_frame") ++log.frames_null;
    }

    if (t.seq && prev_seq) {
      if (*t.seq <= *prev_seq) {
        error(log, line_no,
              "field 'seq': " + std::to_string(*t.seq) + " does not follow " + std::to_string(*prev_seq));
      } else if (*t.seq > *prev_seq + 1) {
        SeqGap g{line_no, *prev_seq, *t.seq, *t.seq - *prev_seq - 1, tick_drops_since_prev};
        log.seq_gaps.push_back(g);
        if (g.explained > g.missing || g.missing > g.explained + broken_since_prev) {
          error(log, line_no,
                "field 'seq': jumps from " + std::to_string(g.from_seq) + " to " + std::to_string(g.to_seq) +
                    " (" + std::to_string(g.missing) + " ticks missing) but dropout records account for " +
                    std::to_string(g.explained));
        }
      } else if (tick_drops_since_prev != 0 && broken_since_prev == 0) {
        error(log, line_no,
              "dropout record claims " + std::to_string(tick_drops_since_prev) +
                  " ticks dropped before seq " + std::to_string(*t.seq) + " but there is no gap");
      }
    }
    if (prev_fid && t.frame_id >= 0 && *prev_fid >= 0 && t.frame_id != *prev_fid + 1) {
      log.frame_id_gaps.push_back(FrameIdGap{line_no, *prev_fid, t.frame_id});
    }
    if (t.seq) prev_seq = t.seq;
    prev_fid = t.frame_id;
    tick_drops_since_prev = 0;
    broken_since_prev = 0;

    if (!t.frame.empty()) {
      ++log.frames_referenced;
      if (options.check_frames) {
        const std::filesystem::path p = log.frame_path(t);
        if (!std::filesystem::exists(p)) {
          error(log, line_no, "field 'frame': " + t.frame + " does not exist");
        } else if (options.decode_frames) {
          const cv::Mat img = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
          if (img.empty()) error(log, line_no, "field 'frame': " + t.frame + " does not decode");
        }
      }
    }
    log.ticks.push_back(std::move(t));
  }
  return log;
}

}  // namespace racetick
