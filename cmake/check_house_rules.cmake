# cmake -DRACETICK_INCLUDE_DIR=<repo>/include -P check_house_rules.cmake
# The house rules of include/racetick/ that a reviewer should not have to check by eye
# (docs/architecture.md, "Areas"):
#   1. an area includes only areas of a lower layer (the order data flows through a tick);
#   2. public headers keep POSIX headers out (they go into <area>/detail/);
#   3. no header is longer than 500 lines;
#   4. pi is std::numbers::pi, not a literal or M_PI.
# Exits with an error listing every violation.

# Layer of each area: an area may include its own headers and those of areas with a smaller number.
set(layer_core 0)        # vocabulary types, frames, camera, gate, command, telemetry
set(layer_version 0)
set(layer_concepts 1)    # one C++20 concept per stage
set(layer_io 1)          # the JSON layer (field paths, one error format)
set(layer_geometry 2)    # square PnP
set(layer_state 2)       # race state machine and fixed behaviours
set(layer_perception 3)  # detector, corner model, target selector, DNN adapters
set(layer_estimation 3)  # SAMD, IGPP
set(layer_control 3)     # PID pilot, policy controller, trajectory pilot
set(layer_planning 2)    # point-mass minimum-time trajectories through gate openings
set(layer_runtime 4)     # RaceTick, budgets, failsafe, async runtime
set(layer_log 5)         # run log, replay (re-runs RaceTick), reader
set(layer_sim 6)         # the simulator (dynamics, renderer, tracks, IMU)
set(layer_harness 7)     # the simulated race: truth stages, race loop, pipelines
set(max_header_lines 500)
set(posix_headers "unistd\\.h|fcntl\\.h|pthread\\.h|sched\\.h|dirent\\.h|sys/[a-z_]+\\.h|poll\\.h|signal\\.h")

cmake_policy(SET CMP0007 NEW)
if(NOT RACETICK_INCLUDE_DIR)
  message(FATAL_ERROR "set -DRACETICK_INCLUDE_DIR=<repo>/include")
endif()
set(root "${RACETICK_INCLUDE_DIR}/racetick")
file(GLOB_RECURSE headers RELATIVE "${root}" "${root}/*.hpp")
list(SORT headers)
set(violations "")
foreach(rel IN LISTS headers)
  # The area is the first path component; a header at the top (racetick.hpp, version.hpp) is named
  # by its stem. The umbrella header racetick.hpp gathers the light core on purpose: exempt from 1.
  string(REGEX MATCH "^[^/]+" first "${rel}")
  string(REGEX REPLACE "\\.hpp$" "" area "${first}")
  set(file "${root}/${rel}")
  file(READ "${file}" text)
  string(REGEX MATCHALL "\n" newlines "${text}")
  list(LENGTH newlines n_lines)
  if(n_lines GREATER max_header_lines)
    list(APPEND violations "${rel}: ${n_lines} lines (at most ${max_header_lines})")
  endif()
  if(text MATCHES "M_PI|3\\.1415")
    list(APPEND violations "${rel}: writes pi as a literal or M_PI (use std::numbers::pi)")
  endif()
  if(NOT DEFINED layer_${area} AND NOT rel STREQUAL "racetick.hpp")
    list(APPEND violations "${rel}: area '${area}' has no layer in cmake/check_house_rules.cmake")
    continue()
  endif()
  file(STRINGS "${file}" includes REGEX "^[ \t]*#[ \t]*include[ \t]*[<\"]")
  foreach(line IN LISTS includes)
    if(line MATCHES "#[ \t]*include[ \t]*\"racetick/([^/\"]+)")
      string(REGEX REPLACE "\\.hpp$" "" to "${CMAKE_MATCH_1}")
      if(rel STREQUAL "racetick.hpp" OR to STREQUAL area)
        continue()
      endif()
      if(NOT DEFINED layer_${to})
        list(APPEND violations "${rel}: includes unknown area '${to}'")
      elseif(NOT layer_${to} LESS layer_${area})
        list(APPEND violations
          "${rel}: ${area} (layer ${layer_${area}}) includes ${to} (layer ${layer_${to}}): only lower layers")
      endif()
    elseif(NOT rel MATCHES "/detail/")
      string(REGEX MATCH "<(${posix_headers})>" posix "${line}")
      if(posix)
        list(APPEND violations "${rel}: public header includes ${posix} (POSIX headers go into detail/)")
      endif()
    endif()
  endforeach()
endforeach()

list(LENGTH headers n_headers)
if(violations)
  list(LENGTH violations n)
  string(REPLACE ";" "\n  " text "${violations}")
  message(FATAL_ERROR "house rules: ${n} violation(s) in ${n_headers} headers:\n  ${text}")
endif()
message(STATUS "house rules: ${n_headers} headers, every include goes down the layers, no POSIX header in a public header, none over ${max_header_lines} lines, pi from <numbers>")
