// The one translation unit with Catch2's main (v2); v3 brings its own main.
#if !defined(RACETICK_CATCH2_V3)
#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>
#endif
