// Shared by the fuzz targets: a byte reader over the input, a scratch directory per process for
// loaders that read files, and the check that turns a broken invariant into a crash the fuzzer sees.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

namespace racetick::fuzz {

/// A broken invariant: report and abort (libFuzzer and the standalone driver both catch it).
[[noreturn]] inline void fail(const char* what, const char* file, int line) {
  std::fprintf(stderr, "racetick fuzz: invariant broken at %s:%d: %s\n", file, line, what);
  std::abort();
}
#define RACETICK_FUZZ_CHECK(cond) ((cond) ? void(0) : ::racetick::fuzz::fail(#cond, __FILE__, __LINE__))

/// Reads typed values off the input; past its end every value is zero.
class Bytes {
 public:
  Bytes(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  [[nodiscard]] std::size_t left() const noexcept { return size_ - pos_; }
  template <class T>
  T take() noexcept {
    T v{};
    const std::size_t n = std::min(sizeof(T), left());
    if (n > 0) std::memcpy(&v, data_ + pos_, n);
    pos_ += n;
    return v;
  }
  /// A number in [lo, hi] from one byte.
  int small(int lo, int hi) noexcept { return lo + take<std::uint8_t>() % (hi - lo + 1); }
  /// Up to n raw bytes (fewer at the end).
  std::string_view bytes(std::size_t n) noexcept {
    n = std::min(n, left());
    const std::string_view s(reinterpret_cast<const char*>(data_ + pos_), n);
    pos_ += n;
    return s;
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

/// A directory of this process's own under the system temp dir (created once).
inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    std::filesystem::path p =
        std::filesystem::temp_directory_path() / ("racetick-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(p);
    return p;
  }();
  return dir;
}

inline void write_text(const std::filesystem::path& path, std::string_view text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
}

}  // namespace racetick::fuzz
