// RACETICK_ASSERT: checks for programming errors (broken invariants), not for bad input.
// Bad input is handled by validation at load time and by safe degradation in the hot path.
// The handler is replaceable so a flight stack can route failures to its own failsafe.
#pragma once

#include <atomic>
#include <cstdio>
#include <cstdlib>

namespace racetick {

/// Called with the failed expression, file and line. Must not return for a real flight stack
/// (the default prints and aborts); tests may install one that throws or records.
using AssertHandler = void (*)(const char* expression, const char* file, int line);

namespace detail {
inline void default_assert_handler(const char* expression, const char* file, int line) {
  std::fprintf(stderr, "racetick: assertion failed: %s (%s:%d)\n", expression, file, line);
  std::abort();
}
inline std::atomic<AssertHandler>& assert_handler_slot() {
  static std::atomic<AssertHandler> handler{&default_assert_handler};
  return handler;
}
}  // namespace detail

/// Installs `handler` (nullptr restores the default) and returns the previous one.
inline AssertHandler set_assert_handler(AssertHandler handler) noexcept {
  return detail::assert_handler_slot().exchange(handler != nullptr ? handler
                                                                   : &detail::default_assert_handler);
}

inline void assert_fail(const char* expression, const char* file, int line) {
  detail::assert_handler_slot().load()(expression, file, line);
}

}  // namespace racetick

#if defined(RACETICK_DISABLE_ASSERTS)
#define RACETICK_ASSERT(expr) static_cast<void>(0)
#else
#define RACETICK_ASSERT(expr) \
  ((expr) ? static_cast<void>(0) : ::racetick::assert_fail(#expr, __FILE__, __LINE__))
#endif
