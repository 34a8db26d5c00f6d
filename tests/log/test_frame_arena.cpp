#include "racetick/log/detail/frame_arena.hpp"

#include <cstddef>
#include <cstdint>

#include "support/catch.hpp"

using racetick::detail::FrameArena;

namespace {
constexpr std::size_t frame_bytes = 4 * 3 * 3;  // a 4x3 BGR frame
}

TEST_CASE("frame arena: the lowest free buffer is taken first, so freed ones are reused", "[log]") {
  FrameArena arena(frame_bytes, 4, /*huge_pages=*/false);
  CHECK(arena.buffer_count() == 4);
  CHECK(arena.acquire() == 0);
  CHECK(arena.acquire() == 1);
  CHECK(arena.acquire() == 2);
  CHECK(arena.in_use() == 3);
  arena.release(1);
  CHECK(arena.in_use() == 2);
  CHECK(arena.acquire() == 1);  // not 3: the lower one is free again
  arena.release(0);
  arena.release(2);
  CHECK(arena.acquire() == 0);
  CHECK(arena.acquire() == 2);
  CHECK(arena.acquire() == 3);
  CHECK(arena.acquire() == -1);  // all four in use
  CHECK(arena.in_use() == 4);
  CHECK(arena.high_water() == 4);
  for (std::size_t i = 0; i < 4; ++i) arena.release(i);
  CHECK(arena.in_use() == 0);
  CHECK(arena.high_water() == 4);  // the most at once, not the current count
}

TEST_CASE("frame arena: buffers are back to back, zeroed, and aligned", "[log]") {
  FrameArena arena(frame_bytes, 3, /*huge_pages=*/true);
  CHECK(arena.data(1) - arena.data(0) == static_cast<std::ptrdiff_t>(frame_bytes));
  CHECK(arena.data(2) - arena.data(1) == static_cast<std::ptrdiff_t>(frame_bytes));
  CHECK(reinterpret_cast<std::uintptr_t>(arena.data(0)) % FrameArena::huge_page_bytes == 0);
  bool zero = true;
  for (std::size_t i = 0; i < 3 * frame_bytes; ++i) zero = zero && arena.data(0)[i] == 0;
  CHECK(zero);
}

TEST_CASE("frame arena: a lease is found by its start only, and returned only once", "[log]") {
  FrameArena arena(frame_bytes, 3, /*huge_pages=*/false);
  CHECK(arena.acquire() == 0);  // in use by a copied frame, not leased
  const int lease = arena.lease();
  REQUIRE(lease == 1);
  CHECK(arena.in_use() == 2);
  CHECK(arena.leased_buffer_at(arena.data(1)) == 1);
  CHECK(arena.leased_buffer_at(arena.data(1) + 3) == -1);  // inside the buffer, not its start
  CHECK(arena.leased_buffer_at(arena.data(0)) == -1);      // in use, but not leased
  CHECK(arena.leased_buffer_at(arena.data(2)) == -1);      // free
  CHECK(arena.leased_buffer_at(nullptr) == -1);
  std::uint8_t outside[frame_bytes] = {};
  CHECK(arena.leased_buffer_at(outside) == -1);

  CHECK(arena.return_lease(0) == false);  // buffer 0 was never leased: it stays in use
  CHECK(arena.in_use() == 2);
  CHECK(arena.return_lease(lease));
  CHECK(arena.in_use() == 1);
  CHECK(arena.return_lease(lease) == false);  // already returned
  CHECK(arena.return_lease(-1) == false);
  CHECK(arena.return_lease(7) == false);
  CHECK(arena.in_use() == 1);

  // A lease handed over in a submit stays in use but is no longer the host's.
  const int handed = arena.lease();
  REQUIRE(handed == 1);
  arena.end_lease(handed);
  CHECK(arena.leased_buffer_at(arena.data(1)) == -1);
  CHECK(arena.in_use() == 2);
  CHECK(arena.return_lease(handed) == false);
}
