// The log's POSIX file calls, so that no public header includes <unistd.h>: LineFile (ticks.jsonl,
// one write(2) per line on an O_APPEND descriptor) and write_file_atomic (temporary name, then
// rename(2)), both public in namespace racetick; whole-file reads and unlink for the spool.
// FileFaults injects disk-full and not-writable errors into those calls, for the failure-path tests.
#pragma once

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace racetick {
namespace detail {

/// Faults injected into the log's writes (process-wide; tests arm it, nothing else does). Disarmed,
/// each write and open costs one relaxed atomic load.
struct FileFaults {
  std::atomic<bool> armed{false};
  /// Opens for writing fail with EACCES (the log directory is not writable).
  std::atomic<bool> deny_open{false};
  /// Bytes the "disk" still takes (-1: no limit); a write past it is short, then fails with ENOSPC.
  std::atomic<std::int64_t> space_bytes{-1};
  std::atomic<std::uint64_t> injected{0};  ///< calls failed (or shortened) by a fault

  /// Back to no faults.
  void disarm() noexcept {
    armed.store(false);
    deny_open.store(false);
    space_bytes.store(-1);
  }
};

inline FileFaults& file_faults() noexcept {
  static FileFaults faults;
  return faults;
}

// open(2) for writing, or the injected EACCES.
inline int open_for_write(const char* path, int flags) noexcept {
  FileFaults& f = file_faults();
  if (f.armed.load(std::memory_order_relaxed) && f.deny_open.load()) {
    f.injected.fetch_add(1);
    errno = EACCES;
    return -1;
  }
  return ::open(path, flags, 0644);
}

// write(2), or its injected short write / ENOSPC.
inline ssize_t write_some(int fd, const char* p, std::size_t n) noexcept {
  FileFaults& f = file_faults();
  if (f.armed.load(std::memory_order_relaxed)) {
    std::int64_t space = f.space_bytes.load();
    while (space >= 0) {
      const auto take =
          static_cast<std::int64_t>(std::min<std::uint64_t>(n, static_cast<std::uint64_t>(space)));
      if (take == 0) {
        f.injected.fetch_add(1);
        errno = ENOSPC;
        return -1;
      }
      if (f.space_bytes.compare_exchange_weak(space, space - take)) {
        if (static_cast<std::size_t>(take) < n) f.injected.fetch_add(1);
        n = static_cast<std::size_t>(take);
        break;
      }
    }
  }
  return ::write(fd, p, n);
}

/// Writes all `size` bytes to `fd`, continuing after a short write or EINTR. False on any other error;
/// `written` (if given) then says how many bytes did reach the file.
inline bool write_all(int fd, const void* bytes, std::size_t size, std::size_t* written = nullptr) noexcept {
  const char* p = static_cast<const char*>(bytes);
  std::size_t left = size;
  while (left > 0) {
    const ssize_t n = write_some(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      if (written != nullptr) *written = size - left;
      return false;
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  if (written != nullptr) *written = size;
  return true;
}

/// Read size per read(2) call of read_file_bytes.
inline constexpr std::size_t read_chunk_bytes = std::size_t{1} << 16;

/// The whole file; empty when it cannot be opened, what was read so far when a read fails.
inline std::vector<char> read_file_bytes(const std::filesystem::path& path) {
  std::vector<char> bytes;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return bytes;
  char chunk[read_chunk_bytes];
  for (;;) {
    const ssize_t n = ::read(fd, chunk, sizeof chunk);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    bytes.insert(bytes.end(), chunk, chunk + n);
  }
  ::close(fd);
  return bytes;
}

/// unlink(2); errors are ignored (the caller keeps going without the file removed).
inline void remove_file(const std::filesystem::path& path) noexcept {
  ::unlink(path.c_str());
}

}  // namespace detail

/// ticks.jsonl: append-only, one write(2) per line. Kernel appends with O_APPEND are atomic with
/// respect to the file offset, and a line is only ever handed over whole, so a kill -9 can leave at
/// most a short last line (when the kernel itself was interrupted mid-copy: disk full, signal).
class LineFile {
 public:
  LineFile() = default;
  explicit LineFile(const std::filesystem::path& path) { open(path); }
  LineFile(const LineFile&) = delete;
  LineFile& operator=(const LineFile&) = delete;
  LineFile(LineFile&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  LineFile& operator=(LineFile&& o) noexcept {
    if (this != &o) {
      close();
      fd_ = o.fd_;
      o.fd_ = -1;
    }
    return *this;
  }
  ~LineFile() { close(); }

  void open(const std::filesystem::path& path) {
    close();
    fd_ = detail::open_for_write(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC);
    if (fd_ < 0) {
      throw std::runtime_error("racetick log: cannot open " + path.string() +
                               " for appending: " + std::strerror(errno));
    }
  }
  [[nodiscard]] bool is_open() const noexcept { return fd_ >= 0; }

  /// Writes the whole line (it must end with '\n'). One write(2) in the normal case; a short write
  /// (signal) is continued. A line that still fails part-way (disk full) is cut off the file again,
  /// so the next line does not land on its torn start when space comes back: the file holds whole
  /// lines only, and false means this line is not in it.
  bool append(std::string_view line) noexcept {
    if (fd_ < 0) return false;
    std::size_t written = 0;
    if (detail::write_all(fd_, line.data(), line.size(), &written)) return true;
    struct stat st {};
    if (written > 0 && ::fstat(fd_, &st) == 0 && st.st_size >= static_cast<off_t>(written)) {
      (void)::ftruncate(fd_, st.st_size - static_cast<off_t>(written));
    }
    return false;
  }
  bool sync() noexcept { return fd_ >= 0 && ::fdatasync(fd_) == 0; }
  void close() noexcept {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  int fd_ = -1;
};

/// Writes `bytes` to dir/name through dir/.name.tmp and rename(2): readers (and a crash) see either
/// no file or the whole file. Returns false on any error (the temporary is removed).
inline bool write_file_atomic(const std::filesystem::path& dir, const std::string& name, const void* bytes,
                              std::size_t size, bool fsync_file = false) noexcept {
  const std::string final_path = (dir / name).string();
  const std::string tmp_path = (dir / ("." + name + ".tmp")).string();
  const int fd = detail::open_for_write(tmp_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC);
  if (fd < 0) return false;
  bool ok = detail::write_all(fd, bytes, size);
  if (ok && fsync_file) ok = ::fdatasync(fd) == 0;
  ok = (::close(fd) == 0) && ok;
  if (ok) ok = ::rename(tmp_path.c_str(), final_path.c_str()) == 0;
  if (!ok) ::unlink(tmp_path.c_str());
  return ok;
}
inline bool write_file_atomic(const std::filesystem::path& dir, const std::string& name,
                              std::string_view text, bool fsync_file = false) noexcept {
  return write_file_atomic(dir, name, text.data(), text.size(), fsync_file);
}

}  // namespace racetick
