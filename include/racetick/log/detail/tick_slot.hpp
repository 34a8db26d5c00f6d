// TickSlot: one preallocated entry of the logger's record ring: the tick record, room for the
// host's extra JSON, the frame's buffer and fate (decided by an encoder), and the run of ticks not
// accepted just before it. What the writer thread turns into the slot's tick line.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "racetick/core/tick_record.hpp"
#include "racetick/log/detail/frame_encoder.hpp"
#include "racetick/log/run_files.hpp"
#include "racetick/log/tick_json.hpp"

namespace racetick::detail {

/// TickSlot::frame_state: where the slot's frame is.
inline constexpr std::uint32_t frame_none = 0;     // no frame to encode (or decided at submit)
inline constexpr std::uint32_t frame_pending = 1;  // waiting for an encoder
inline constexpr std::uint32_t frame_done = 2;     // encoder finished (see TickSlot::result)

/// Ticks not accepted in a row (record queue full): one "tick" dropout record before the next line.
struct DropRun {
  std::uint64_t count = 0;
  std::uint64_t seq_first = 0, seq_last = 0;
  std::int64_t frame_id_first = -1, frame_id_last = -1;

  void add(std::uint64_t seq, std::int64_t frame_id) noexcept {
    if (count == 0) {
      seq_first = seq;
      frame_id_first = frame_id;
    }
    seq_last = seq;
    frame_id_last = frame_id;
    ++count;
  }
  [[nodiscard]] Dropout dropout() const {
    return Dropout{"tick", "queue_full", count, seq_first, seq_last, frame_id_first, frame_id_last};
  }
};

struct TickSlot {
  TickRecord record;
  std::vector<char> extra;  // capacity preallocated
  std::size_t extra_size = 0;
  std::size_t extra_dropped_bytes = 0;
  bool marker = false;  // carries only pending dropouts (flush/shutdown)
  int width_px = 0;
  int height_px = 0;
  double t_capture_s = std::numeric_limits<double>::quiet_NaN();
  int buffer = -1;
  const char* frame_error = "no_frame";  // static strings only
  FrameResult result = FrameResult::none;
  std::atomic<std::uint32_t> frame_state{frame_none};
  DropRun dropped_before;

  /// Copies the host's extra JSON into the preallocated room; false (and only its size kept) when
  /// it does not fit.
  bool copy_extra(std::string_view text) noexcept {
    if (text.size() <= extra.size()) {
      if (!text.empty()) std::memcpy(extra.data(), text.data(), text.size());
      extra_size = text.size();
      extra_dropped_bytes = 0;
      return true;
    }
    extra_size = 0;
    extra_dropped_bytes = text.size();
    return false;
  }
};

/// The slot's frame file relative to the run directory; empty when none was written.
inline std::string slot_frame_path(const TickSlot& s) {
  if (s.result == FrameResult::png) return frame_rel_path(s.record.frame_id, s.record.sequence, ".png");
  if (s.result == FrameResult::ppm) return frame_rel_path(s.record.frame_id, s.record.sequence, ".ppm");
  return {};
}

/// The slot's tick line. A slot without a frame size takes the camera's; an extra too long for the
/// slot is recorded as {"extra_dropped_bytes": n}; an extra that does not serialise is left out.
inline std::string slot_tick_line(const TickSlot& s, std::string_view frame_path, int default_width_px,
                                  int default_height_px) {
  std::string extra_text;
  std::string_view extra(s.extra.data(), s.extra_size);
  if (s.extra_dropped_bytes > 0) {
    extra_text = "{\"extra_dropped_bytes\":" + std::to_string(s.extra_dropped_bytes) + "}";
    extra = extra_text;
  }
  TickLineContext ctx;
  ctx.image_width_px = s.width_px > 0 ? s.width_px : default_width_px;
  ctx.image_height_px = s.height_px > 0 ? s.height_px : default_height_px;
  ctx.frame_path = frame_path;
  ctx.frame_error = frame_path.empty() ? std::string_view(s.frame_error) : std::string_view();
  ctx.t_capture_s = s.t_capture_s;
  ctx.extra_json = extra;
  try {
    return tick_to_line(s.record, ctx);
  } catch (...) {
    ctx.extra_json = {};  // the record itself always serialises; only the extra can be bad
    return tick_to_line(s.record, ctx);
  }
}

}  // namespace racetick::detail
