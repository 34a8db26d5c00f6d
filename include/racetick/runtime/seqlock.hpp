// SeqLock<T>: one writer publishes a small trivially copyable value, any number of readers take
// consistent copies without ever blocking the writer. Readers retry while a write is in flight
// (a few stores long). The value lives in relaxed atomic words, so there is no data race in the
// C++ memory model (and ThreadSanitizer agrees); the sequence counter orders the words
// (release/acquire per word, Boehm's fence-free variant).
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <thread>
#include <type_traits>

namespace racetick {

template <class T>
class SeqLock {
  static_assert(std::is_trivially_copyable_v<T>, "racetick::SeqLock: T must be trivially copyable");
  static constexpr std::size_t words = (sizeof(T) + sizeof(std::uint64_t) - 1) / sizeof(std::uint64_t);

 public:
  explicit SeqLock(const T& initial = T{}) noexcept { store(initial); }

  /// Writer thread only (one writer). Wait-free.
  void store(const T& value) noexcept {
    std::array<std::uint64_t, words> raw{};
    std::memcpy(raw.data(), static_cast<const void*>(&value), sizeof(T));
    const std::uint64_t s = sequence_.load(std::memory_order_relaxed);
    sequence_.store(s + 1, std::memory_order_relaxed);  // odd: write in progress
    // Release on each word: a reader that sees any new word also sees the odd sequence above.
    // (No standalone fences: ThreadSanitizer does not model them.)
    for (std::size_t i = 0; i < words; ++i) data_[i].store(raw[i], std::memory_order_release);
    sequence_.store(s + 2, std::memory_order_release);
  }

  /// Any thread. Lock-free: retries only while a store overlaps; yields after a few spins so a
  /// writer preempted mid-store cannot make a reader burn its time slice.
  [[nodiscard]] T load() const noexcept {
    std::array<std::uint64_t, words> raw{};
    for (int attempt = 0;; ++attempt) {
      const std::uint64_t s1 = sequence_.load(std::memory_order_acquire);
      if ((s1 & 1u) == 0) {
        // Acquire on each word keeps the second sequence load after them.
        for (std::size_t i = 0; i < words; ++i) raw[i] = data_[i].load(std::memory_order_acquire);
        if (sequence_.load(std::memory_order_relaxed) == s1) break;
      }
      if (attempt >= 64) std::this_thread::yield();
    }
    T out;
    std::memcpy(static_cast<void*>(&out), raw.data(), sizeof(T));  // T is trivially copyable
    return out;
  }

  /// Number of completed stores (the initial value counts as one).
  [[nodiscard]] std::uint64_t version() const noexcept {
    return sequence_.load(std::memory_order_acquire) / 2;
  }

 private:
  std::atomic<std::uint64_t> sequence_{0};
  std::array<std::atomic<std::uint64_t>, words> data_{};
};

}  // namespace racetick
