// Test helpers shared by the areas: scratch files in the test output directory, and a CHECK that a
// message contains a part (the message is printed when it does not).
#pragma once

#include <fstream>
#include <string>

#include "support/catch.hpp"

namespace racetick::test {

/// Writes `text` to RACETICK_TEST_OUTPUT_DIR/name and returns the path.
inline std::string write_test_file(const std::string& name, const std::string& text) {
  const std::string path = std::string(RACETICK_TEST_OUTPUT_DIR) + "/" + name;
  std::ofstream(path) << text;
  return path;
}

}  // namespace racetick::test

#define RACETICK_CHECK_CONTAINS(text, part)            \
  do {                                                 \
    const std::string check_text = (text);             \
    INFO(check_text);                                  \
    CHECK(check_text.find(part) != std::string::npos); \
  } while (false)
