# Helpers for racetick's own targets (tests, examples, benchmarks). Consumers never see these.

# Strict warnings on one of racetick's own targets.
function(racetick_strict_warnings target)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wconversion -Wshadow)
    if(RACETICK_WARNINGS_AS_ERRORS)
      target_compile_options(${target} PRIVATE -Werror)
    endif()
  endif()
endfunction()

# An executable of racetick's own: links the library, strict warnings, knows where data lives.
function(racetick_add_executable target)
  add_executable(${target} ${ARGN})
  target_link_libraries(${target} PRIVATE racetick::racetick)
  target_compile_definitions(${target} PRIVATE
    RACETICK_DATA_DIR="${RACETICK_DATA_DIR}"
    RACETICK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  racetick_strict_warnings(${target})
  set_target_properties(${target} PROPERTIES UNITY_BUILD ${RACETICK_UNITY_BUILD} UNITY_BUILD_BATCH_SIZE 0)
endfunction()
