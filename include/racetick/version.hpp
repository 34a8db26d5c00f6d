// racetick version, kept in step with project(VERSION) in CMakeLists.txt (a test checks they agree).
#pragma once

#define RACETICK_VERSION_MAJOR 0
#define RACETICK_VERSION_MINOR 1
#define RACETICK_VERSION_PATCH 0
#define RACETICK_VERSION_STRING "0.1.0"

namespace racetick {
inline constexpr const char* version_string = RACETICK_VERSION_STRING;
}  // namespace racetick
