// LogCounters: what AsyncLogger did with every tick and frame it was given, as a snapshot
// (AsyncLogger::counters()) and as summary.json writes it at shutdown.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>

namespace racetick {

/// After shutdown():
///   ticks_accepted == lines_written + line_write_errors,
///   frames_submitted == frames_png + frames_spooled + frames_dropped,
///   ticks_dropped == sum of "tick" dropout counts in the log, frames_dropped == "frame" dropouts.
struct LogCounters {
  std::uint64_t ticks_submitted = 0;
  std::uint64_t ticks_accepted = 0;
  std::uint64_t ticks_dropped = 0;          ///< queue full: no line, covered by a dropout record
  std::uint64_t ticks_rejected_closed = 0;  ///< submitted after shutdown (nothing to write them to)
  std::uint64_t lines_written = 0;          ///< tick lines (dropout records not included)
  std::uint64_t line_write_errors = 0;      ///< tick lines not written (disk full): a "write_failed" dropout
  std::uint64_t dropout_records = 0;
  std::uint64_t frames_submitted = 0;  ///< accepted ticks that came with a frame
  std::uint64_t frames_png = 0;        ///< written as PNG by the encoders
  std::uint64_t frames_spooled = 0;    ///< written as raw PPM (lossless) under backlog
  std::uint64_t frames_converted = 0;  ///< spooled frames later converted to PNG
  std::uint64_t frames_dropped = 0;    ///< not written: "frame": null + a dropout record
  std::uint64_t extras_dropped = 0;    ///< extra JSON longer than extra_capacity_bytes
  std::uint64_t queue_high_water = 0;  ///< most records in flight at once
  std::uint64_t frame_buffers = 0;     ///< preallocated frame buffers
  std::uint64_t frame_buffers_high_water = 0;
};

/// The counters as summary.json holds them (one member per field, same names).
inline nlohmann::json log_counters_to_json(const LogCounters& k) {
  return {{"ticks_submitted", k.ticks_submitted},
          {"ticks_accepted", k.ticks_accepted},
          {"ticks_dropped", k.ticks_dropped},
          {"ticks_rejected_closed", k.ticks_rejected_closed},
          {"lines_written", k.lines_written},
          {"line_write_errors", k.line_write_errors},
          {"dropout_records", k.dropout_records},
          {"frames_submitted", k.frames_submitted},
          {"frames_png", k.frames_png},
          {"frames_spooled", k.frames_spooled},
          {"frames_converted", k.frames_converted},
          {"frames_dropped", k.frames_dropped},
          {"extras_dropped", k.extras_dropped},
          {"queue_high_water", k.queue_high_water},
          {"frame_buffers", k.frame_buffers},
          {"frame_buffers_high_water", k.frame_buffers_high_water}};
}

}  // namespace racetick
